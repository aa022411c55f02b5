//! Rendering through the real Mitsuba 3 at tiny resolutions: plausible colour on the real
//! scenes, exact auxiliary buffers on an analytic scene, determinism, and the extremes (the
//! contract's checks live in `common::contract`, shared with the Blender backend's tests).

mod common;

use common::contract;
use quintet::frame::FrameBuffers;
use quintet::render::Request;
use quintet::scene::Scene;

fn render(scene: &Scene, request: Request) -> FrameBuffers {
    common::mitsuba().render(scene, request).unwrap().buffers
}

#[test]
fn real_scenes_render_plausibly() {
    contract::real_scenes_render_plausibly(&mut render);
}

#[test]
fn auxiliary_buffers_match_the_analytic_answer() {
    contract::auxiliary_buffers_match_the_analytic_answer(&mut render);
}

#[test]
fn the_same_scene_twice_gives_identical_auxiliary_buffers() {
    contract::the_same_scene_twice_gives_identical_auxiliary_buffers(&mut render);
}

#[test]
fn surface_classes_follow_the_materials() {
    contract::surface_classes_follow_the_materials(&mut render);
}

#[test]
fn extreme_fields_of_view() {
    contract::extreme_fields_of_view(&mut render);
}

#[test]
fn tiny_and_odd_resolutions() {
    contract::tiny_and_odd_resolutions(&mut render);
}

#[test]
fn tiny_and_huge_scenes() {
    contract::tiny_and_huge_scenes(&mut render);
}

#[test]
fn up_parallel_to_the_view_renders() {
    contract::up_parallel_to_the_view_renders(&mut render);
}

#[test]
fn zero_and_huge_emission() {
    contract::zero_and_huge_emission(&mut render);
}

#[test]
fn textures_are_the_right_way_up() {
    contract::textures_are_the_right_way_up(&mut render);
}

#[test]
fn checkers_have_tungstens_parity() {
    contract::checkers_have_tungstens_parity(&mut render);
}

/// Mitsuba's C++ logger writes its warnings to file descriptor 1, the worker's original
/// stdout: they must reach the renderer's messages, not the reply channel. A smooth mesh whose
/// vertex normals cancel makes the scalar variants (the fallback without libLLVM) warn
/// "computed vertex normals (… invalid vertices!)"; the LLVM variant computes them silently.
#[test]
fn native_warnings_do_not_break_the_worker() {
    let (dir, path) = common::write_scene(&common::quad_scene(1.0, (16, 12), 60.0, 1.0).replacen(
        r#""primitives": ["#,
        r#""primitives": [{"type": "mesh", "file": "degenerate.obj", "smooth": true, "bsdf": "paint"},"#,
        1,
    ));
    // A proper triangle, and one twice with opposite windings: the normals at its vertices
    // cancel, and Mitsuba counts those vertices invalid.
    std::fs::write(
        dir.path().join("degenerate.obj"),
        "v -1 -1 0.5\nv 1 -1 0.5\nv 0 1 0.5\nv 3 3 0.5\nv 4 3 0.5\nv 3 4 0.5\nf 1 2 3\nf 4 5 6\nf 4 6 5\n",
    )
    .unwrap();
    let scene = quintet::scene::load(&path).unwrap();
    let scalar = quintet::render::mitsuba::mitsuba_variant::MitsubaVariant {
        name: "scalar_rgb".into(),
        libllvm: None,
        note: String::new(),
    };
    let mut mitsuba = quintet::render::Mitsuba::start_mitsuba_variant(scalar).unwrap();
    mitsuba.label = "the degenerate mesh".into();
    for _ in 0..2 {
        let rendered = mitsuba.render(&scene, contract::BOTH).expect("a warning is not a failure");
        contract::assert_finite(&rendered.buffers, "degenerate mesh");
        assert!(
            rendered.messages.iter().any(|m| m.contains("invalid vertices")),
            "Mitsuba's warning is among the frame's messages: {:?}",
            rendered.messages
        );
        assert!(
            rendered.messages.iter().all(|m| !m.contains('\u{1b}')),
            "no terminal colours: {:?}",
            rendered.messages
        );
    }
}

#[test]
fn skydome_extremes() {
    contract::skydome_extremes(&mut render);
}

#[test]
fn diffuse_transmission_splits_light_in_half() {
    common::tungsten_types::diffuse_transmission_splits_light_in_half(&mut render);
}

#[test]
fn cylinders_are_tungstens_size() {
    common::tungsten_types::cylinders_are_tungstens_size(&mut render);
}

#[test]
fn fibre_bsdfs_render_on_curves() {
    common::tungsten_types::fibre_bsdfs_render_on_curves(&mut render);
}

#[test]
fn rayleigh_media_render() {
    common::tungsten_types::rayleigh_media_render(&mut render);
}
