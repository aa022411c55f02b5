//! Render checks of the Tungsten types whose conversion only a real renderer can confirm
//! (`docs/tungsten-format.md` §11), as functions over a `render` closure like `contract`.
#![allow(dead_code)] // each test binary uses a different subset

use std::sync::Arc;

use glam::DVec3;
use quintet::frame::FrameBuffers;
use quintet::render::{ColorPass, Request};
use quintet::scene::{Curves, PrimitiveKind, Scene, Shape};
use quintet_contract::NO_ID;

use super::contract::{assert_finite, load};

/// The mean red of the central 4×4 pixels of a 16×16 frame.
fn centre_red(frame: &FrameBuffers) -> f64 {
    let color = frame.color.as_ref().unwrap();
    let pixels: Vec<f64> = (6..10).flat_map(|y| (6..10).map(move |x| color[y * 16 + x][0] as f64)).collect();
    pixels.iter().sum::<f64>() / pixels.len() as f64
}

/// Tungsten's `diffuse_transmission` reflects half and transmits half of its albedo: a sheet of
/// albedo 0.6 under a uniform sky of radiance 1 shows 0.3 + 0.3; with a black absorber right
/// behind it, only the reflected 0.3.
pub fn diffuse_transmission_splits_light_in_half(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let scene = |behind: &str| {
        load(&format!(
            r#"{{"bsdfs": [{{"name": "sheet", "type": "diffuse_transmission", "albedo": 0.6}}],
                "primitives": [
                    {{"type": "quad", "bsdf": "sheet", "transform": {{"scale": 4, "rotation": [90, 0, 0]}}}},
                    {behind}
                    {{"type": "infinite_sphere", "emission": 1}}],
                "camera": {{"fov": 30, "resolution": [16, 16], "reconstruction_filter": "box",
                           "transform": {{"position": [0, 0, 5], "look_at": [0, 0, 0]}}}},
                "integrator": {{"type": "path_tracer", "max_bounces": 2}}}}"#
        ))
    };
    let request = Request { color: Some(ColorPass { spp: 256, seed: 3 }), auxiliary: true, ..Request::default() };
    let open = render(&scene(""), request);
    assert_finite(&open, "sheet under the sky");
    let both = centre_red(&open);
    assert!((both - 0.6).abs() < 0.03, "reflected + transmitted: {both} not ≈ 0.6");
    let absorber = r#"{"type": "quad", "bsdf": {"type": "null"},
                       "transform": {"position": [0, 0, -0.01], "scale": 1000, "rotation": [90, 0, 0]}},"#;
    let reflected = centre_red(&render(&scene(absorber), request));
    assert!((reflected - 0.3).abs() < 0.02, "reflected only: {reflected} not ≈ 0.3");
}

/// A `cylinder` of radius 1 (scale 2) about the y axis, seen from (0, 0, 5): the centre pixel's
/// depth is 4 and its normal faces the camera; the caps do not show from the side.
pub fn cylinders_are_tungstens_size(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let scene = load(
        r#"{"primitives": [{"type": "cylinder", "transform": {"scale": [2, 6, 2]}}, {"type": "infinite_sphere", "emission": 1}],
            "camera": {"fov": 30, "resolution": [16, 16], "transform": {"position": [0, 0, 5], "look_at": [0, 0, 0]}}}"#,
    );
    let frame = render(&scene, super::contract::AUX);
    let at = |x: usize, y: usize| y * 16 + x;
    let (depth, normal, id) = (frame.depth.unwrap(), frame.normal.unwrap(), frame.id.unwrap());
    // The ray through a pixel centre meets x² + z² = 1 at depth t, where (t·dx)² + (5 − t)² = 1.
    // The normal there is the radial (t·dx, 0, 5 − t).
    for (x, y) in [(7, 7), (8, 8), (5, 9)] {
        let dx = 15f64.to_radians().tan() * (2.0 * (x as f64 + 0.5) / 16.0 - 1.0);
        let a = dx * dx + 1.0;
        let t = (10.0 - (100.0 - 96.0 * a).sqrt()) / (2.0 * a);
        let pixel = at(x, y);
        assert_eq!(id[pixel], 0);
        assert!((depth[pixel] as f64 - t).abs() < 1e-3, "depth {} not {t}", depth[pixel]);
        let radial = DVec3::new(t * dx, 0.0, 5.0 - t);
        assert!(DVec3::from(normal[pixel].map(f64::from)).abs_diff_eq(radial, 1e-2), "normal {:?}", normal[pixel]);
    }
    // The silhouette, asin(1/5) off the axis, spans ±0.76 of the image's half-width.
    assert_eq!(id[at(0, 8)], NO_ID, "left of the cylinder");
    assert_eq!(id[at(2, 8)], 0, "inside the silhouette");
}

/// Three spheres with the fibre BCSDFs (`hair`, `rough_wire`, `lambertian_fiber`) under a sky.
fn fibre_scene() -> Scene {
    load(
        r#"{"bsdfs": [{"name": "hair", "type": "hair", "melanin_concentration": 0.5},
                      {"name": "wire", "type": "rough_wire", "material": "Au"},
                      {"name": "fibre", "type": "lambertian_fiber", "albedo": 0.5}],
            "primitives": [
                {"type": "sphere", "bsdf": "hair", "transform": {"position": [-1.2, 0, 0]}},
                {"type": "sphere", "bsdf": "wire"},
                {"type": "sphere", "bsdf": "fibre", "transform": {"position": [1.2, 0, 0]}},
                {"type": "infinite_sphere", "emission": 1}],
            "camera": {"fov": 50, "resolution": [24, 16], "transform": {"position": [0, 0, 5], "look_at": [0, 0, 0]}},
            "integrator": {"type": "path_tracer", "max_bounces": 8}}"#,
    )
}

/// Each primitive in `0..3` is in view and lit.
fn each_is_lit(frame: &FrameBuffers, what: &str) {
    assert_finite(frame, what);
    let (color, id) = (frame.color.as_ref().unwrap(), frame.id.as_ref().unwrap());
    for primitive in 0..3u32 {
        let lit: Vec<f32> =
            (0..id.len()).filter(|&i| id[i] == primitive).map(|i| color[i].iter().sum::<f32>()).collect();
        assert!(!lit.is_empty(), "{what} {primitive} is in view");
        let mean = lit.iter().sum::<f32>() / lit.len() as f32;
        assert!(mean > 0.05, "{what} {primitive} is lit: {mean}");
    }
}

/// The fibre BCSDFs on spheres (the Blender backend draws no curves yet, but does draw the
/// BSDFs on any surface).
pub fn fibre_bsdfs_render_on_surfaces(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let frame =
        render(&fibre_scene(), Request { color: Some(ColorPass { spp: 16, seed: 1 }), ..super::contract::BOTH });
    each_is_lit(&frame, "sphere");
}

/// The fibre BCSDFs on real curves render finite and lit: three bundles of vertical fibres side
/// by side under a sky.
pub fn fibre_bsdfs_render_on_curves(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let mut scene = fibre_scene();
    // Each sphere becomes 21 vertical fibres of radius 0.02 across its width.
    let mut points = Vec::new();
    let mut curve_ends = Vec::new();
    for i in 0..21 {
        let x = -0.5 + 0.05 * i as f32;
        points.extend((0..6).map(|j| [x, -1.0 + 0.4 * j as f32, 0.0, 0.02]));
        curve_ends.push(points.len() as u32);
    }
    let curves = Arc::new(Curves { source: "fibres".into(), points, curve_ends });
    for primitive in &mut scene.primitives[..3] {
        let PrimitiveKind::Surface(surface) = &mut primitive.kind else { unreachable!() };
        surface.shape = Shape::Curves(curves.clone());
        primitive.to_world = glam::DMat4::from_translation(primitive.to_world.transform_point3(DVec3::ZERO));
    }
    let frame = render(&scene, Request { color: Some(ColorPass { spp: 16, seed: 1 }), ..super::contract::BOTH });
    each_is_lit(&frame, "fibre bundle");
}

/// A homogeneous medium with Rayleigh's phase function renders (Mitsuba's `rayleigh`).
pub fn rayleigh_media_render(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let scene = load(
        r#"{"media": [{"name": "air", "type": "homogeneous", "sigma_s": 0.5, "phase_function": {"type": "rayleigh"}}],
            "primitives": [{"type": "sphere", "bsdf": {"type": "forward"}, "int_medium": "air"},
                           {"type": "infinite_sphere", "emission": 1}],
            "camera": {"fov": 40, "resolution": [16, 16], "transform": {"position": [0, 0, 5], "look_at": [0, 0, 0]}}}"#,
    );
    let frame = render(&scene, Request { color: Some(ColorPass { spp: 16, seed: 1 }), ..super::contract::BOTH });
    assert_finite(&frame, "Rayleigh medium");
    let centre = centre_red(&frame);
    assert!(centre > 0.3 && centre < 1.05, "a scattering, non-absorbing ball under a white sky: {centre}");
}
