//! Rendering through the real Blender (Cycles on the CPU, through `bpy`) at tiny resolutions:
//! the same contract checks and extremes as the Mitsuba backend (`common::contract`), the
//! cross-check against Mitsuba on the shipped scenes and the Cornell box, and the conversion
//! of Cycles' Vector pass to the contract's flow. Skipped, with the reason printed, where the
//! `bpy` environment cannot be set up.

mod common;

use common::compare::{downsampled_srgb_mse, psnr_of};
use common::contract;
use glam::{DMat4, DVec3};
use quintet::frame::{srgb_preview, FrameBuffers};
use quintet::motion::{self, CameraModel, FrameGeometry};
use quintet::render::{ColorPass, Request};
use quintet::scene::{self, PixelFilter, Scene};
use quintet_contract::{SurfaceClass, NO_ID};

type Check = fn(&mut dyn FnMut(&Scene, Request) -> FrameBuffers);

fn with_blender(check: Check) {
    let Some(mut blender) = common::blender() else { return };
    check(&mut |scene, request| blender.render(scene, request).unwrap().buffers);
}

#[test]
fn auxiliary_buffers_match_the_analytic_answer() {
    with_blender(contract::auxiliary_buffers_match_the_analytic_answer);
}

#[test]
fn the_same_scene_twice_gives_identical_auxiliary_buffers() {
    with_blender(contract::the_same_scene_twice_gives_identical_auxiliary_buffers);
}

#[test]
fn extreme_fields_of_view() {
    with_blender(contract::extreme_fields_of_view);
}

#[test]
fn tiny_and_odd_resolutions() {
    with_blender(contract::tiny_and_odd_resolutions);
}

#[test]
fn tiny_and_huge_scenes() {
    with_blender(contract::tiny_and_huge_scenes);
}

#[test]
fn up_parallel_to_the_view_renders() {
    with_blender(contract::up_parallel_to_the_view_renders);
}

#[test]
fn zero_and_huge_emission() {
    with_blender(contract::zero_and_huge_emission);
}

#[test]
fn textures_are_the_right_way_up() {
    with_blender(contract::textures_are_the_right_way_up);
}

#[test]
fn skydome_extremes() {
    with_blender(contract::skydome_extremes);
}

#[test]
fn checkers_have_tungstens_parity() {
    with_blender(contract::checkers_have_tungstens_parity);
}

/// The scenes both backends are compared on: the shipped ones and the shared Cornell box.
fn comparison_scenes() -> Vec<std::path::PathBuf> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut scenes: Vec<_> =
        ["kitchen", "living-room", "study"].iter().map(|s| root.join("scenes").join(s).join("scene.json")).collect();
    scenes.extend(common::shared_scene("cornell-box/scene.json"));
    scenes
}

/// Per-pixel agreement of two renders' auxiliary buffers.
#[derive(Debug, Default)]
struct Agreement {
    id: f64,
    depth: f64,
    normal: f64,
}

fn agreement(a: &FrameBuffers, b: &FrameBuffers) -> Agreement {
    let n = a.pixel_count() as f64;
    let (ia, ib) = (a.id.as_ref().unwrap(), b.id.as_ref().unwrap());
    let (da, db) = (a.depth.as_ref().unwrap(), b.depth.as_ref().unwrap());
    let (na, nb) = (a.normal.as_ref().unwrap(), b.normal.as_ref().unwrap());
    let id = ia.iter().zip(ib).filter(|(x, y)| x == y).count() as f64 / n;
    let depth = da
        .iter()
        .zip(db)
        .filter(|(&x, &y)| (x.is_infinite() && y.is_infinite()) || (x - y).abs() <= 1e-3 * x.abs().max(y.abs()))
        .count() as f64
        / n;
    let cos_1deg = 1f32.to_radians().cos();
    let normal = na
        .iter()
        .zip(nb)
        .filter(|(x, y)| {
            let dot = x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
            (*x == &[0.0; 3] && *y == &[0.0; 3]) || dot >= cos_1deg
        })
        .count() as f64
        / n;
    Agreement { id, depth, normal }
}

/// PSNR of two renders' colour on the sRGB preview curve (clamp, sRGB curve, 8 bits).
fn preview_psnr(a: &FrameBuffers, b: &FrameBuffers) -> f64 {
    let (ca, cb) = (a.color.as_ref().unwrap(), b.color.as_ref().unwrap());
    let mse = ca
        .iter()
        .flatten()
        .zip(cb.iter().flatten())
        .map(|(&x, &y)| (f64::from(srgb_preview(x)) / 255.0 - f64::from(srgb_preview(y)) / 255.0).powi(2))
        .sum::<f64>()
        / (3 * ca.len()) as f64;
    psnr_of(mse)
}

/// The project's flow from `here` (rendered from `from`'s camera) to `there` (from `to`'s),
/// objects still.
fn flow_between(from: &Scene, to: &Scene, here: &FrameBuffers, there: &FrameBuffers) -> motion::Flow {
    let (w, h) = from.camera.resolution;
    let camera = |s: &Scene| {
        let c = &s.camera;
        CameraModel::look_at(c.position, c.look_at, c.up, c.fov_x_deg, w, h).unwrap()
    };
    let poses: Vec<DMat4> = from.primitives.iter().map(|p| p.to_world).collect();
    let a = FrameGeometry {
        camera: camera(from),
        depth: here.depth.as_deref().unwrap(),
        id: here.id.as_deref().unwrap(),
        object_to_world: &poses,
    };
    let b = FrameGeometry {
        camera: camera(to),
        depth: there.depth.as_deref().unwrap(),
        id: there.id.as_deref().unwrap(),
        object_to_world: &poses,
    };
    motion::flow(&a, &b).unwrap()
}

/// Both backends on the same scenes, same camera, same resolution: the auxiliary buffers
/// agree per the issue's thresholds (the colour: [`colour_matches_mitsuba_within_the_noise_floor`]).
/// Prints the figures (`cargo test --release --test render_blender -- --nocapture`).
#[test]
fn agrees_with_mitsuba_on_the_shipped_scenes() {
    let Some(mut blender) = common::blender() else { return };
    let (w, h) = (64, 40);
    let request = Request { auxiliary: true, ..Request::default() };
    println!("scene | id equal | depth within 0.1% | normal within 1° | flow within 0.01 px");
    for path in comparison_scenes() {
        let mut scene = scene::load(&path).unwrap();
        scene.camera.resolution = (w, h);
        let mitsuba = common::mitsuba().render(&scene, request).unwrap();
        let cycles = blender.render(&scene, request).unwrap();
        let a = agreement(&mitsuba.buffers, &cycles.buffers);
        // Flows from each backend's own depth and ids to a second frame whose camera moved.
        let mut moved = scene.clone();
        let right = (scene.camera.look_at - scene.camera.position).cross(scene.camera.up).normalize();
        moved.camera.position += 0.05 * right;
        moved.camera.look_at += 0.05 * right;
        let flow_m =
            flow_between(&scene, &moved, &mitsuba.buffers, &common::mitsuba().render(&moved, request).unwrap().buffers);
        let flow_b = flow_between(&scene, &moved, &cycles.buffers, &blender.render(&moved, request).unwrap().buffers);
        let finite = |f: [f32; 2]| f[0].is_finite() && f[1].is_finite();
        let flow = flow_m
            .xy
            .iter()
            .zip(&flow_b.xy)
            .filter(|(m, b)| {
                (!finite(**m) && !finite(**b)) || ((m[0] - b[0]).abs() <= 0.01 && (m[1] - b[1]).abs() <= 0.01)
            })
            .count() as f64
            / (w * h) as f64;
        println!(
            "{} | {:.2}% | {:.2}% | {:.2}% | {:.2}%",
            scene.name,
            100.0 * a.id,
            100.0 * a.depth,
            100.0 * a.normal,
            100.0 * flow,
        );
        assert!(flow >= 0.99, "{}: flows agree on {:.2}% of pixels", scene.name, 100.0 * flow);
        assert!(a.id >= 0.995, "{}: id agrees on {:.2}% of pixels", scene.name, 100.0 * a.id);
        assert!(a.depth >= 0.99, "{}: depth agrees on {:.2}% of pixels", scene.name, 100.0 * a.depth);
        assert!(a.normal >= 0.99, "{}: normals agree on {:.2}% of pixels", scene.name, 100.0 * a.normal);
    }
}

/// Both backends write the same `surface_class` on the kitchen (glass, rough metals, the sky
/// through the window) at 64×48, each following the scene's materials
/// ([`contract::check_surface_classes`], run here on both, with glass and metal in view), on at
/// least 99 % of pixels. Prints the pixels per class of each backend, the agreement, and how
/// many of the pixels where the classes differ have different ids too
/// (`cargo test --release --test render_blender surface_classes -- --nocapture`).
#[test]
fn surface_classes_agree_with_mitsuba() {
    let Some(mut blender) = common::blender() else { return };
    let scene = contract::kitchen((64, 48));
    let mitsuba = common::mitsuba().render(&scene, contract::AUX).unwrap().buffers;
    let cycles = blender.render(&scene, contract::AUX).unwrap().buffers;
    for (what, frame) in [("Mitsuba", &mitsuba), ("Blender", &cycles)] {
        let counts = contract::check_surface_classes(&scene, frame, what);
        let by_name: Vec<String> =
            SurfaceClass::ALL.iter().map(|c| format!("{} {}", c.name(), counts[c.code() as usize])).collect();
        println!("{what}: {}", by_name.join(", "));
        assert!(
            counts[SurfaceClass::Specular.code() as usize] > 0
                && counts[SurfaceClass::Transmissive.code() as usize] > 0,
            "{what}: metal and glass are in view"
        );
    }
    let (class_m, class_b) = (mitsuba.surface_class.as_ref().unwrap(), cycles.surface_class.as_ref().unwrap());
    let (id_m, id_b) = (mitsuba.id.as_ref().unwrap(), cycles.id.as_ref().unwrap());
    let differ: Vec<usize> = (0..class_m.len()).filter(|&i| class_m[i] != class_b[i]).collect();
    let ids_differ = differ.iter().filter(|&&i| id_m[i] != id_b[i]).count();
    let agreement = 1.0 - differ.len() as f64 / class_m.len() as f64;
    println!(
        "surface_class agrees on {:.2}% of {} pixels; of the {} that differ, {ids_differ} have different ids too",
        100.0 * agreement,
        class_m.len(),
        differ.len()
    );
    assert!(agreement >= 0.99, "surface_class agrees on {:.2}% of pixels", 100.0 * agreement);
}

/// Mitsuba and Cycles render the same colour on every shipped scene (and the Cornell box),
/// up to their noise. The noise floor is measured, not assumed: each backend renders the scene
/// twice with different seeds; for independent noise the mean squared difference of two
/// renders is the sum of their variances, so two unbiased renderers with these noise levels
/// differ by MSE_floor = (MSE(M₁, M₂) + MSE(B₁, B₂)) / 2 on average. The test asserts
/// PSNR(Mitsuba, Blender) ≥ PSNR_floor − 2 dB, PSNR(Mitsuba, Blender) from the mean of the four
/// cross-backend MSEs (M₁B₁, M₁B₂, M₂B₁, M₂B₂); PSNR_floor is at least the lower of the two
/// backends' own floors, so this is stricter than "within 2 dB of the noisier backend". All
/// PSNRs are after a 4×4 box downsample and the sRGB curve ([`downsampled_srgb_mse`]), of
/// 128×80 renders at 64 spp (32×20 compared pixels of 1024 samples each; a 2 dB gap is then
/// an rms bias of about 0.8 % of the sRGB range) with the box filter, which both backends have
/// (Cycles renders Tungsten's default tent as a Gaussian). Mitsuba's scalar variants (no
/// libLLVM) render rough plastics with Mitsuba's own `roughplastic`, up to 6.5 % darker than
/// Tungsten's: there the figures are printed and not asserted.
/// Prints the figures (`cargo test --release --test render_blender colour -- --nocapture`).
#[test]
fn colour_matches_mitsuba_within_the_noise_floor() {
    let Some(mut blender) = common::blender() else { return };
    let (w, h, spp) = (128, 80, 64);
    let seeds = [3, 4];
    println!("scene | Mitsuba vs Mitsuba | Blender vs Blender | noise floor | Mitsuba vs Blender (dB) | s");
    let mut failures = Vec::new();
    for path in comparison_scenes() {
        let start = std::time::Instant::now();
        let mut scene = scene::load(&path).unwrap();
        scene.camera.resolution = (w, h);
        scene.render.filter = PixelFilter::Box;
        let colour = |rendered: quintet::render::Rendered| rendered.buffers.color.unwrap();
        let request = |seed| Request { color: Some(ColorPass { spp, seed }), ..Request::default() };
        let m = seeds.map(|seed| colour(common::mitsuba().render(&scene, request(seed)).unwrap()));
        let b = seeds.map(|seed| colour(blender.render(&scene, request(seed)).unwrap()));
        let mse = |x: &[[f32; 3]], y: &[[f32; 3]]| downsampled_srgb_mse(w as usize, h as usize, x, y);
        let (mitsuba, cycles) = (mse(&m[0], &m[1]), mse(&b[0], &b[1]));
        let floor = psnr_of((mitsuba + cycles) / 2.0);
        let across = psnr_of(m.iter().flat_map(|x| b.iter().map(|y| mse(x, y))).sum::<f64>() / 4.0);
        println!(
            "{} | {:.2} | {:.2} | {floor:.2} | {across:.2} | {:.1}",
            scene.name,
            psnr_of(mitsuba),
            psnr_of(cycles),
            start.elapsed().as_secs_f64()
        );
        if across < floor - 2.0 {
            failures.push(format!("{}: {across:.2} dB against a noise floor of {floor:.2} dB", scene.name));
        }
    }
    if common::mitsuba().mitsuba_variant.name.starts_with("scalar") {
        eprintln!("note: not asserted: Mitsuba's scalar variant renders rough plastics approximately ({failures:?})");
        return;
    }
    assert!(failures.is_empty(), "colour differs beyond the noise: {failures:?}");
}

/// Cycles' Vector pass converted to the contract's flow agrees with the project's own
/// reprojection in the interior of moving objects. Cycles stores (R, G) = previous − current
/// and (B, A) = current − next in pixels with y up, so the flow to the next frame is
/// (−B, +A) in the contract's y-down pixels, and the flow to the previous frame is (R, −G).
#[test]
fn vector_pass_converts_to_the_projects_flow() {
    let Some(mut blender) = common::blender() else { return };
    let (w, h) = (48, 30);
    let mut scene = contract::load(&common::quad_scene(1.0, (w, h), 60.0, 1.0));
    scene.camera.resolution = (w, h);
    // The facing quad (primitive 0) slides right and up and turns a little about the view axis.
    let current = scene.primitives[0].to_world;
    let motion_to = |t: f64| {
        DMat4::from_translation(DVec3::new(0.12 * t, 0.05 * t, 0.0)) * DMat4::from_rotation_z(0.03 * t) * current
    };
    let previous: Vec<DMat4> = scene.primitives.iter().map(|p| p.to_world).collect();
    let mut next = previous.clone();
    let mut before = previous.clone();
    before[0] = motion_to(-1.0);
    next[0] = motion_to(1.0);
    let (rendered, vector) = blender
        .render_with_vector_pass(&scene, &before, &next, Request { auxiliary: true, ..Request::default() })
        .unwrap();
    let frame = rendered.buffers;
    let camera = CameraModel::look_at(
        scene.camera.position,
        scene.camera.look_at,
        scene.camera.up,
        scene.camera.fov_x_deg,
        w,
        h,
    )
    .unwrap();
    let depth = frame.depth.as_ref().unwrap();
    let id = frame.id.as_ref().unwrap();
    let current_poses: Vec<DMat4> = scene.primitives.iter().map(|p| p.to_world).collect();
    let here = FrameGeometry { camera, depth, id, object_to_world: &current_poses };
    // The project's flow to the next and the previous frame needs those frames' geometry
    // only for visibility: render them too.
    let mut check = |poses: &[DMat4], from_vector: &dyn Fn([f32; 4]) -> [f32; 2], what: &str| {
        let mut moved = scene.clone();
        for (p, m) in moved.primitives.iter_mut().zip(poses) {
            p.to_world = *m;
        }
        let other = blender.render(&moved, Request { auxiliary: true, ..Request::default() }).unwrap().buffers;
        let there = FrameGeometry {
            camera,
            depth: other.depth.as_ref().unwrap(),
            id: other.id.as_ref().unwrap(),
            object_to_world: poses,
        };
        let flow = motion::flow(&here, &there).unwrap();
        let mut compared = 0;
        let mut worst = 0.0f32;
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let i = (y * w + x) as usize;
                // The interior of the quad: the pixel and its 4 neighbours all see it.
                let neighbours = [i, i - 1, i + 1, i - w as usize, i + w as usize];
                if !neighbours.iter().all(|&j| id[j] == 0) || flow.visible[i] < 0.5 {
                    continue;
                }
                let ours = flow.xy[i];
                let theirs = from_vector(vector[i]);
                worst = worst.max((ours[0] - theirs[0]).abs()).max((ours[1] - theirs[1]).abs());
                compared += 1;
            }
        }
        println!("{what}: {compared} interior pixels, largest difference {worst:.5} px");
        assert!(compared > 100, "{what}: the quad's interior is in view ({compared} pixels)");
        assert!(worst <= 0.01, "{what}: the Vector pass and the project's flow differ by {worst} px");
    };
    check(&next, &|v| [-v[2], v[3]], "to the next frame");
    check(&before, &|v| [v[0], -v[1]], "to the previous frame");
    assert!(id.contains(&NO_ID), "the background is in view");
}

/// The lights' units: a point light of intensity I over a Lambertian quad of albedo ρ at
/// distance d gives radiance ρ/π · I/d²; an emitting quad seen face-on shows its radiance; a
/// constant environment shows its radiance (with the box filter: no blending across pixels).
#[test]
fn lights_have_the_same_radiance() {
    let Some(mut blender) = common::blender() else { return };
    let scene = contract::load(
        r#"{"bsdfs": [{"name": "paint", "type": "lambert", "albedo": 0.5}, {"name": "black", "type": "lambert", "albedo": 0}],
            "primitives": [
                {"type": "quad", "bsdf": "paint", "transform": {"scale": 4, "rotation": [90, 0, 0]}},
                {"type": "point", "emission": 10, "transform": {"position": [0, 0, 2]}},
                {"type": "quad", "bsdf": "black", "emission": 3, "transform": {"position": [-1.5, 0, 1], "scale": 1, "rotation": [90, 0, 0]}},
                {"type": "infinite_sphere", "emission": 0.25}
            ],
            "camera": {"fov": 60, "resolution": [32, 32], "reconstruction_filter": "box",
                       "transform": {"position": [0, 0, 5], "look_at": [0, 0, 0]}},
            "integrator": {"type": "path_tracer", "max_bounces": 2}}"#,
    );
    let request = Request { color: Some(ColorPass { spp: 64, seed: 0 }), auxiliary: true, ..Request::default() };
    let frame = blender.render(&scene, request).unwrap().buffers;
    let (color, id) = (frame.color.unwrap(), frame.id.unwrap());
    let at = |x: usize, y: usize| color[y * 32 + x];
    // The centre pixel sees the floor straight below the light, 2 away, plus the environment's
    // 0.25·ρ (the emitting quad faces away from the floor and emits from its front only).
    let point = 0.5 / std::f32::consts::PI * 10.0 / 4.0 + 0.25 * 0.5;
    let centre = (at(15, 15)[0] + at(16, 15)[0] + at(15, 16)[0] + at(16, 16)[0]) / 4.0;
    assert!((centre - point).abs() < 0.05 * point, "point light: {centre} not ≈ {point}");
    // A pixel inside the emitting quad (its neighbours see it too: no edge blending).
    let light = (33..32 * 31)
        .find(|&i| [i, i - 1, i + 1, i - 32, i + 32].iter().all(|&j| id[j] == 2))
        .expect("the emitting quad is in view");
    assert!((color[light][0] - 3.0).abs() < 0.05, "emitting quad: {:?}", color[light]);
    assert!((at(0, 0)[0] - 0.25).abs() < 1e-3, "environment: {:?}", at(0, 0));
}

/// An environment map looks the same through both backends in several directions (its
/// orientation in Blender is derived from Mitsuba's lookup; a wrong axis or a mirror shows as
/// a much lower PSNR).
#[test]
fn environment_maps_face_the_same_way() {
    let Some(map) = common::shared_scene("materialtest/envmap.hdr") else { return };
    let Some(mut blender) = common::blender() else { return };
    let request = Request { color: Some(ColorPass { spp: 4, seed: 0 }), auxiliary: true, ..Request::default() };
    for look in ["0, 0, -1", "1, 0.3, 0", "0, 0.9, 0.3"] {
        let scene = contract::load(&format!(
            r#"{{"primitives": [{{"type": "infinite_sphere", "emission": "{}", "transform": {{"rotation": [0, -67.2614, 0]}}}}],
                "camera": {{"fov": 90, "resolution": [64, 40], "reconstruction_filter": "box",
                            "transform": {{"position": [0, 0, 0], "look_at": [{look}]}}}}}}"#,
            map.display()
        ));
        let mitsuba = common::mitsuba().render(&scene, request).unwrap().buffers;
        let cycles = blender.render(&scene, request).unwrap().buffers;
        let psnr = preview_psnr(&mitsuba, &cycles);
        println!("looking at ({look}): colour PSNR {psnr:.1} dB");
        assert!(psnr >= 24.0, "looking at ({look}): the environment differs, PSNR {psnr:.1} dB");
    }
}

#[test]
fn diffuse_transmission_splits_light_in_half() {
    with_blender(common::tungsten_types::diffuse_transmission_splits_light_in_half);
}

#[test]
fn cylinders_are_tungstens_size() {
    with_blender(common::tungsten_types::cylinders_are_tungstens_size);
}

#[test]
fn fibre_bsdfs_render_on_surfaces() {
    with_blender(common::tungsten_types::fibre_bsdfs_render_on_surfaces);
}
