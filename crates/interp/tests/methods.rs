//! Interpolation methods on synthetic quintuplets with exactly known frame K.

use quintet_interp::image::Image;
use quintet_interp::methods::Method;
use quintet_interp::metrics::psnr;
use quintet_interp::quintuplet::{Frame, Quintuplet};
use quintet_interp::synthetic::Scene;
use quintet_interp::tonemap::aces_srgb;

const KEYS: [usize; 2] = [0, 4];
const K: usize = 2;

fn psnr_of(method: Method, quintuplet: &Quintuplet) -> f64 {
    let (color, seconds) = method.run(quintuplet, KEYS, K).unwrap();
    let value = psnr(&aces_srgb(&quintuplet.frame(K).color), &aces_srgb(&color));
    println!("{method}: {value:.2} dB in {seconds:.4} s");
    value
}

#[test]
fn aux_mv_beats_color_flow_beats_blend() {
    let quintuplet = Scene::occluding_planes(160, 96, 2.0).quintuplet();
    let [blend, color_flow, aux_mv, aux_flow] = Method::ALL.map(|m| psnr_of(m, &quintuplet));
    assert!(aux_mv > color_flow + 3.0, "aux-mv {aux_mv} vs color-flow {color_flow}");
    assert!(color_flow > blend + 3.0, "color-flow {color_flow} vs blend {blend}");
    assert!(aux_flow > blend + 3.0, "aux-flow {aux_flow} vs blend {blend}");
}

fn assert_all_finite(quintuplet: &Quintuplet, case: &str) {
    for method in Method::ALL {
        let (color, seconds) = method.run(quintuplet, KEYS, K).unwrap();
        assert!(seconds.is_finite() && seconds >= 0.0);
        assert_eq!((color.width(), color.height(), color.channels()), (quintuplet.width(), quintuplet.height(), 3));
        assert!(color.data().iter().all(|v| v.is_finite()), "{case}: {method} wrote a non-finite value");
    }
}

/// The standard scene with every frame changed by `alter`.
fn altered(width: usize, height: usize, alter: impl Fn(&mut Frame)) -> Quintuplet {
    let mut frames = Scene::occluding_planes(width, height, 2.0).quintuplet().into_frames();
    frames.iter_mut().for_each(alter);
    Quintuplet::new(frames).unwrap()
}

fn fill(image: &mut Image, value: f32) {
    image.data_mut().fill(value);
}

#[test]
fn extremes_give_finite_colour() {
    assert_all_finite(
        &altered(24, 16, |f| {
            fill(&mut f.color, 0.0);
            fill(&mut f.albedo, 0.0);
            fill(&mut f.normal, 0.0)
        }),
        "all black",
    );
    assert_all_finite(&altered(24, 16, |f| fill(&mut f.depth, f32::INFINITY)), "infinite depth");
    assert_all_finite(&altered(24, 16, |f| fill(&mut f.depth, f32::NAN)), "NaN depth");
    assert_all_finite(&altered(24, 16, |f| fill(&mut f.color, f32::INFINITY)), "infinite colour");
    assert_all_finite(
        &altered(24, 16, |f| {
            for motion in f.motion.iter_mut().flatten() {
                fill(&mut motion.flow, 1.0e6);
                fill(&mut motion.visible, 0.0);
            }
        }),
        "flows leaving the frame",
    );
    assert_all_finite(
        &altered(24, 16, |f| f.motion.iter_mut().flatten().for_each(|m| fill(&mut m.flow, f32::NAN))),
        "NaN flow",
    );
    assert_all_finite(&Scene::occluding_planes(1, 1, 2.0).quintuplet(), "1x1");
    assert_all_finite(&Scene::occluding_planes(2, 7, 2.0).quintuplet(), "2x7");
}

#[test]
fn identical_keys_reproduce_the_key() {
    let still = Scene::occluding_planes(32, 24, 0.0).quintuplet();
    assert_all_finite(&still, "identical keys");
    for method in Method::ALL {
        let (color, _) = method.run(&still, KEYS, K).unwrap();
        let value = psnr(&aces_srgb(&still.frame(0).color), &aces_srgb(&color));
        assert!(value > 60.0, "{method}: {value} dB on a still scene");
    }
}

#[test]
fn aux_mv_needs_the_rendered_motion() {
    let quintuplet = altered(8, 8, |f| f.motion[0] = None);
    let error = Method::AuxMv.run(&quintuplet, KEYS, K).unwrap_err().to_string();
    assert!(error.contains("frame 2 has no flow_to_0.X, flow_to_0.Y, flow_to_0.V channels"), "{error}");
}
