//! The methods of the key-mv and extrapolate tasks on synthetic quintuplets: they read only
//! what their task allows, and beat their task's baseline.

use quintet_interp::image::Image;
use quintet_interp::methods::Method;
use quintet_interp::metrics::psnr;
use quintet_interp::quintuplet::{Frame, Motion, Quintuplet};
use quintet_interp::synthetic::Scene;
use quintet_interp::task::Task;
use quintet_interp::tonemap::aces_srgb;

const KEYS: [usize; 2] = [0, 4];

fn moving() -> Quintuplet {
    Scene::occluding_planes(160, 96, 2.0).quintuplet()
}

fn color(method: Method, quintuplet: &Quintuplet, k: usize) -> Image {
    method.run(quintuplet, KEYS, k).unwrap().0
}

fn psnr_of(method: Method, quintuplet: &Quintuplet, k: usize) -> f64 {
    let value = psnr(&aces_srgb(&quintuplet.frame(k).color), &aces_srgb(&color(method, quintuplet, k)));
    println!("{method} on frame {k}: {value:.2} dB");
    value
}

/// `quintuplet` with the frames `which` changed by `alter`.
fn altered(quintuplet: &Quintuplet, which: &[usize], alter: impl Fn(&mut Frame)) -> Quintuplet {
    let mut frames = quintuplet.clone().into_frames();
    which.iter().for_each(|&i| alter(&mut frames[i]));
    Quintuplet::new(frames).unwrap()
}

/// Every buffer of a frame replaced by values unlike the scene's, its colour too.
fn scramble(frame: &mut Frame) {
    let noise = |image: &mut Image, scale: f32| {
        image.data_mut().iter_mut().enumerate().for_each(|(i, v)| *v = scale * ((i * 7919 % 101) as f32 / 100.0));
    };
    noise(&mut frame.color, 5.0);
    noise(&mut frame.albedo, 1.0);
    noise(&mut frame.normal, 1.0);
    noise(&mut frame.depth, 50.0);
    frame.id.iter_mut().for_each(|id| *id = 7);
    for motion in frame.motion.iter_mut().flatten() {
        noise(&mut motion.flow, 9.0);
        motion.visible.data_mut().fill(0.0);
    }
}

#[test]
fn key_mv_reads_nothing_of_the_in_between_frames() {
    let quintuplet = moving();
    let scrambled = altered(&quintuplet, &[1, 2, 3], scramble);
    for k in 1..=3 {
        for &method in Task::KeyMv.methods() {
            assert_eq!(
                color(method, &quintuplet, k).data(),
                color(method, &scrambled, k).data(),
                "{method} on frame {k} changed with the in-between frames' buffers"
            );
        }
        // The check has teeth: aux-mv reads the in-between frame's buffers.
        assert_ne!(color(Method::AuxMv, &quintuplet, k).data(), color(Method::AuxMv, &scrambled, k).data());
    }
}

#[test]
fn extrapolation_never_reads_the_predicted_frames_colour() {
    let quintuplet = moving();
    let scrambled = altered(&quintuplet, &[4], |frame| scramble_color(&mut frame.color));
    for &method in Task::Extrapolate.methods() {
        assert_eq!(color(method, &quintuplet, 4).data(), color(method, &scrambled, 4).data(), "{method}");
    }
    // Only aux-mv-next reads frame 4's buffers.
    let buffers = altered(&quintuplet, &[4], scramble);
    for method in [Method::Repeat, Method::MvExtrapolate] {
        assert_eq!(color(method, &quintuplet, 4).data(), color(method, &buffers, 4).data(), "{method}");
    }
    assert_ne!(color(Method::AuxMvNext, &quintuplet, 4).data(), color(Method::AuxMvNext, &buffers, 4).data());
}

fn scramble_color(image: &mut Image) {
    image.data_mut().iter_mut().enumerate().for_each(|(i, v)| *v = (i % 13) as f32);
}

/// On this scene frame 4 shows background that frames 0–3 never did (behind the rectangles),
/// about 2 % of the pixels, which bounds every extrapolation; the two motion methods differ
/// mostly there, so only their margin over `repeat` is asserted (`docs/interp.md`).
#[test]
fn each_task_beats_its_baseline_on_a_moving_scene() {
    let quintuplet = moving();
    let scores = Task::Extrapolate.methods().iter().map(|&m| (m, psnr_of(m, &quintuplet, 4))).collect::<Vec<_>>();
    let repeat = scores[0].1;
    assert_eq!(scores[0].0, Method::Repeat);
    for &(method, value) in &scores[1..] {
        assert!(value > repeat + 3.0, "{method} {value} vs repeat {repeat}");
    }
    // Key-to-key motion splatted to time t errs by a pixel at moving edges (rounded landing
    // points), as color-flow's does: rendered vectors tie with estimated ones on this smooth
    // texture, so only the margin over blend is asserted.
    let [blend, key_mv] = [Method::Blend, Method::KeyMvWarp].map(|m| psnr_of(m, &quintuplet, 2));
    assert!(key_mv > blend + 3.0, "key-mv-warp {key_mv} vs blend {blend}");
}

#[test]
fn the_new_methods_give_finite_colour_on_extremes() {
    let quintuplet = Scene::occluding_planes(24, 16, 2.0).quintuplet();
    let every = [0, 1, 2, 3, 4];
    let cases = [
        (
            "all black",
            altered(&quintuplet, &every, |f| {
                for image in [&mut f.color, &mut f.albedo, &mut f.normal] {
                    image.data_mut().fill(0.0);
                }
            }),
        ),
        ("infinite depth", altered(&quintuplet, &every, |f| f.depth.data_mut().fill(f32::INFINITY))),
        ("NaN depth", altered(&quintuplet, &every, |f| f.depth.data_mut().fill(f32::NAN))),
        (
            "NaN flow",
            altered(&quintuplet, &every, |f| {
                f.motion.iter_mut().flatten().for_each(|m| m.flow.data_mut().fill(f32::NAN))
            }),
        ),
        (
            "flow out of frame",
            altered(&quintuplet, &every, |f| f.motion.iter_mut().flatten().for_each(|m| m.flow.data_mut().fill(1e6))),
        ),
    ];
    for (case, quintuplet) in &cases {
        for method in [Method::KeyMvWarp, Method::Repeat, Method::MvExtrapolate, Method::AuxMvNext] {
            let k = if method.extrapolates() { 4 } else { 2 };
            let image = color(method, quintuplet, k);
            assert_eq!((image.width(), image.height(), image.channels()), (24, 16, 3));
            assert!(image.data().iter().all(|v| v.is_finite()), "{case}: {method} wrote a non-finite value");
        }
    }
}

#[test]
fn a_still_scene_is_reproduced() {
    let still = Scene::occluding_planes(40, 24, 0.0).quintuplet();
    for method in [Method::KeyMvWarp, Method::Repeat, Method::MvExtrapolate, Method::AuxMvNext] {
        let k = if method.extrapolates() { 4 } else { 2 };
        assert!(psnr_of(method, &still, k) > 60.0, "{method}");
    }
}

#[test]
fn missing_motion_is_named() {
    let quintuplet = moving();
    let without = |frame: usize, to: usize| altered(&quintuplet, &[frame], |f| f.motion[to] = None::<Motion>);
    let error = Method::KeyMvWarp.run(&without(0, 4), KEYS, 2).unwrap_err().to_string();
    assert!(error.contains("frame 0 has no flow_to_4.X"), "{error}");
    let error = Method::MvExtrapolate.run(&without(3, 2), KEYS, 4).unwrap_err().to_string();
    assert!(error.contains("frame 3 has no flow_to_2.X"), "{error}");
    let error = Method::AuxMvNext.run(&without(4, 3), KEYS, 4).unwrap_err().to_string();
    assert!(error.contains("frame 4 has no flow_to_3.X"), "{error}");
    let error = Method::Repeat.run(&quintuplet, KEYS, 1).unwrap_err().to_string();
    assert!(error.contains("from the two before it"), "{error}");
}
