//! The rendering contract every backend keeps, as functions over a `render` closure: each
//! backend's test binary (`render_mitsuba`, `render_blender`) runs them on its own renderer.
#![allow(dead_code)] // each test binary uses a different subset

use quintet::frame::FrameBuffers;
use quintet::render::{ColorPass, Request};
use quintet::scene::surface_class::surface_class;
use quintet::scene::{self, MaterialSlot, PrimitiveKind, Scene};
use quintet_contract::{SurfaceClass, NO_ID};

pub const BOTH: Request =
    Request { color: Some(ColorPass { spp: 4, seed: 0 }), auxiliary: true, denoise: None, fault: None, halves: None };
pub const AUX: Request = Request { color: None, auxiliary: true, denoise: None, fault: None, halves: None };

pub fn load(json: &str) -> Scene {
    let (_dir, path) = super::write_scene(json);
    scene::load(&path).unwrap()
}

pub fn assert_finite(frame: &FrameBuffers, what: &str) {
    let color = frame.color.as_ref().into_iter().flatten().flatten();
    let albedo = frame.albedo.as_ref().into_iter().flatten().flatten();
    let normal = frame.normal.as_ref().into_iter().flatten().flatten();
    assert!(color.chain(albedo).chain(normal).all(|v| v.is_finite()), "{what}: colour, albedo and normal are finite");
    let depth = frame.depth.as_ref().unwrap();
    assert!(depth.iter().all(|z| !z.is_nan() && *z != f32::NEG_INFINITY), "{what}: depth is a number or +inf");
}

pub fn real_scenes_render_plausibly(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    for relative in ["cornell-box/scene.json", "spaceship/scene.json", "materialtest/materialtest.json"] {
        let Some(path) = super::shared_scene(relative) else { continue };
        let mut scene = scene::load(&path).unwrap();
        scene.camera.resolution = (160, 90);
        let frame = render(
            &scene,
            Request { color: Some(ColorPass { spp: 16, seed: 1 }), auxiliary: true, ..Request::default() },
        );
        assert_finite(&frame, relative);
        let color = frame.color.as_ref().unwrap();
        let mean = color.iter().flatten().map(|&v| v as f64).sum::<f64>() / (color.len() * 3) as f64;
        assert!(mean > 0.01, "{relative}: mean colour {mean} is not black");
        let hits = frame.id.as_ref().unwrap().iter().filter(|&&id| id != NO_ID).count();
        assert!(hits > color.len() / 4, "{relative}: {hits} pixels see a surface");
    }
}

/// For the analytic quad scene: whether the centre ray of pixel (x, y) hits the quad, or
/// `None` where it passes within `margin` of the edge.
pub fn hits_quad(x: u32, y: u32, (w, h): (u32, u32), fov: f64, margin: f64) -> Option<bool> {
    let t = (fov.to_radians() / 2.0).tan();
    let px = 5.0 * t * (2.0 * (x as f64 + 0.5) / w as f64 - 1.0);
    let py = 5.0 * t * (1.0 - 2.0 * (y as f64 + 0.5) / h as f64) * h as f64 / w as f64;
    let edge = px.abs().max(py.abs());
    ((edge - 2.0).abs() > margin).then_some(edge < 2.0)
}

/// Checks a render of `super::quad_scene(s, …)` against the analytic answer.
pub fn check_quad(frame: &FrameBuffers, s: f64, resolution: (u32, u32), fov: f64) {
    let (w, h) = resolution;
    let (depth, id, normal, albedo, class) = (
        frame.depth.as_ref().unwrap(),
        frame.id.as_ref().unwrap(),
        frame.normal.as_ref().unwrap(),
        frame.albedo.as_ref().unwrap(),
        frame.surface_class.as_ref().unwrap(),
    );
    let mut hit_count = 0;
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            match hits_quad(x, y, resolution, fov, 1e-3) {
                Some(true) => {
                    hit_count += 1;
                    let expected = (5.0 * s) as f32;
                    assert!(
                        (depth[i] - expected).abs() <= 2e-6 * expected,
                        "Z at ({x}, {y}) is {} not {expected}",
                        depth[i]
                    );
                    assert_eq!(id[i], 0, "id at ({x}, {y})");
                    let n = normal[i];
                    assert!(
                        n[0].abs() < 1e-6 && n[1].abs() < 1e-6 && (n[2] - 1.0).abs() < 1e-6,
                        "normal {n:?} at ({x}, {y})"
                    );
                    assert_eq!(albedo[i], [0.25, 0.5, 0.75], "albedo at ({x}, {y})");
                    assert_eq!(class[i], SurfaceClass::Opaque.code(), "surface class at ({x}, {y})");
                }
                Some(false) => {
                    assert_eq!(depth[i], f32::INFINITY, "Z at ({x}, {y})");
                    assert_eq!(id[i], NO_ID, "id at ({x}, {y})");
                    assert_eq!(normal[i], [0.0; 3]);
                    assert_eq!(albedo[i], [0.0; 3]);
                    assert_eq!(class[i], SurfaceClass::Environment.code(), "surface class at ({x}, {y})");
                }
                None => {}
            }
        }
    }
    assert!(hit_count > 0, "the quad is in view");
}

pub fn auxiliary_buffers_match_the_analytic_answer(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let resolution = (32, 24);
    let scene = load(&super::quad_scene(1.0, resolution, 60.0, 0.0));
    check_quad(&render(&scene, AUX), 1.0, resolution, 60.0);
}

pub fn the_same_scene_twice_gives_identical_auxiliary_buffers(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let scene = match super::shared_scene("cornell-box/scene.json") {
        Some(path) => scene::load(&path).unwrap(),
        None => load(&super::quad_scene(1.0, (32, 24), 60.0, 1.0)),
    };
    let mut scene = scene;
    scene.camera.resolution = (48, 27);
    let first = render(&scene, AUX);
    let second = render(&scene, AUX);
    assert_eq!(first, second);
}

pub fn extreme_fields_of_view(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    for fov in [0.5, 179.0] {
        let resolution = (33, 21);
        let scene = load(&super::quad_scene(1.0, resolution, fov, 1.0));
        let frame = render(&scene, BOTH);
        assert_finite(&frame, &format!("fov {fov}"));
        check_quad(&frame, 1.0, resolution, fov);
    }
}

pub fn tiny_and_odd_resolutions(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    for resolution in [(1, 1), (7, 3)] {
        let scene = load(&super::quad_scene(1.0, resolution, 60.0, 1.0));
        let frame = render(&scene, BOTH);
        assert_eq!(frame.pixel_count(), (resolution.0 * resolution.1) as usize);
        assert_finite(&frame, &format!("{resolution:?}"));
        check_quad(&frame, 1.0, resolution, 60.0);
    }
}

pub fn tiny_and_huge_scenes(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    for s in [1e-4, 1e4] {
        let resolution = (24, 16);
        let scene = load(&super::quad_scene(s, resolution, 60.0, 1.0));
        let frame = render(&scene, BOTH);
        assert_finite(&frame, &format!("scale {s}"));
        check_quad(&frame, s, resolution, 60.0);
    }
}

pub fn up_parallel_to_the_view_renders(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let scene = load(
        r#"{"primitives": [{"type": "quad", "transform": {"scale": 20}}, {"type": "infinite_sphere", "emission": 1}],
            "camera": {"resolution": [9, 7], "transform": {"position": [0, 5, 0], "look_at": [0, 0, 0], "up": [0, 1, 0]}}}"#,
    );
    let frame = render(&scene, BOTH);
    assert_finite(&frame, "up parallel to the view");
    assert!(frame.id.as_ref().unwrap().iter().all(|&id| id == 0), "the floor quad fills the view");
}

pub fn zero_and_huge_emission(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    // Zero emission: a black, finite image.
    let scene = load(
        &super::quad_scene(1.0, (16, 12), 60.0, 0.0)
            .replace("\"bsdf\": \"paint\", \"emission\": 0", "\"bsdf\": \"paint\""),
    );
    let frame = render(&scene, BOTH);
    assert!(frame.color.as_ref().unwrap().iter().flatten().all(|&v| v == 0.0));

    // 1e6 facing the camera: beyond the half range, clamped and counted, never Inf in the file.
    let mut scene = load(
        &super::quad_scene(1.0, (16, 12), 60.0, 1e6).replace("\"rotation\": [-90, 0, 0]", "\"rotation\": [90, 0, 0]"),
    );
    scene.primitives[1].to_world = glam::DMat4::from_translation(glam::DVec3::new(0.0, 0.0, 1.0))
        * glam::DMat4::from_mat3(quintet::scene::transform::rot_yxz_degrees(glam::DVec3::new(90.0, 0.0, 0.0)))
        * glam::DMat4::from_scale(glam::DVec3::splat(20.0));
    let frame = render(&scene, BOTH);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frame.exr");
    let stats = frame.write_exr(&path).unwrap();
    assert_eq!(stats.clamped_pixels, 16 * 12, "every pixel sees the 1e6 light");
    let image = exr::prelude::read_all_flat_layers_from_file(&path).unwrap();
    for channel in &image.layer_data[0].channel_data.list {
        if ["R", "G", "B"].contains(&channel.name.to_string().as_str()) {
            assert!(channel.sample_data.values_as_f32().all(|v| v.is_finite() && v <= quintet_contract::HALF_MAX));
        }
    }
}

/// A 1×2 texture, red on the top row and blue on the bottom, on a mesh and on a `quad` facing
/// the camera. Tungsten shows the texture's top row where v = 1: the mesh has v = 1 at the top,
/// so red is on top; the quad's v is its local z + ½, and `rotation` [90, 0, 0] turns local +z
/// to world −y, so v = 1 is at the bottom and the quad shows blue on top.
pub fn textures_are_the_right_way_up(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let (dir, path) = super::write_scene(
        r#"{"bsdfs": [{"name": "t", "type": "lambert", "albedo": {"type": "bitmap", "file": "t.png", "interpolate": false, "gamma_correct": false}}],
            "primitives": [
                {"type": "mesh", "file": "m.obj", "bsdf": "t", "transform": {"position": [-1.1, 0, 0]}},
                {"type": "quad", "bsdf": "t", "transform": {"position": [1.1, 0, 0], "scale": 2, "rotation": [90, 0, 0]}}
            ],
            "camera": {"fov": 60, "resolution": [40, 16], "transform": {"position": [0, 0, 4], "look_at": [0, 0, 0]}}}"#,
    );
    let texture =
        image::RgbImage::from_fn(1, 2, |_, y| if y == 0 { image::Rgb([255, 0, 0]) } else { image::Rgb([0, 0, 255]) });
    texture.save(dir.path().join("t.png")).unwrap();
    std::fs::write(
        dir.path().join("m.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    let frame = render(&scene::load(&path).unwrap(), AUX);
    let albedo = frame.albedo.unwrap();
    let ids = frame.id.unwrap();
    let (red, blue) = ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
    for (x, id, top_colour, bottom_colour) in [(10usize, 0u32, red, blue), (30, 1, blue, red)] {
        let top = 3 * 40 + x;
        let bottom = 12 * 40 + x;
        assert_eq!((ids[top], ids[bottom]), (id, id), "primitive {id} covers column {x}");
        assert_eq!(albedo[top], top_colour, "primitive {id}: top");
        assert_eq!(albedo[bottom], bottom_colour, "primitive {id}: bottom");
    }
}

/// Tungsten's `skydome` at its extremes: the sun at the zenith, at the horizon and below it,
/// turbidity at and past its limits. Never a worker error, a NaN or a black frame.
pub fn skydome_extremes(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    for (elevation, turbidity) in
        [(90.0, 3.0), (0.0, 3.0), (-30.0, 3.0), (45.0, 1.0), (45.0, 10.0), (45.0, 0.2), (45.0, 40.0)]
    {
        let scene = load(&format!(
            r#"{{"bsdfs": [{{"name": "ground", "type": "lambert", "albedo": 0.5}}],
                "primitives": [{{"type": "quad", "bsdf": "ground", "transform": {{"scale": 20}}}},
                               {{"type": "skydome", "turbidity": {turbidity}, "intensity": 2,
                                 "transform": {{"rotation": [{tilt}, 0, 0]}}}}],
                "camera": {{"fov": 90, "resolution": [16, 12],
                            "transform": {{"position": [0, 2, 6], "look_at": [0, 1, 0]}}}}}}"#,
            tilt = 90.0 - elevation,
        ));
        let frame = render(&scene, BOTH);
        let what = format!("sun elevation {elevation}°, turbidity {turbidity}");
        assert_finite(&frame, &what);
        let color = frame.color.unwrap();
        let mean = color.iter().flatten().map(|&v| f64::from(v)).sum::<f64>() / (color.len() * 3) as f64;
        assert!(mean > 1e-4, "{what}: not black (mean {mean})");
    }
}

/// A 2×2 checker on a `quad` facing the camera, in the albedo buffer. Tungsten's texel is `on`
/// where (int(u·res_u) XOR int(v·res_v)) & 1, so cell (0, 0) is `off`; the quad's u is local
/// x + ½ and `rotation` [90, 0, 0] puts v = 0 at the top, so the top-left cell is `off` (blue),
/// the top-right and bottom-left `on` (red).
pub fn checkers_have_tungstens_parity(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let scene = load(
        r#"{"bsdfs": [{"name": "c", "type": "lambert", "albedo": {"type": "checker", "on_color": [1, 0, 0], "off_color": [0, 0, 1], "res_u": 2, "res_v": 2}}],
            "primitives": [{"type": "quad", "bsdf": "c", "transform": {"scale": 2, "rotation": [90, 0, 0]}}],
            "camera": {"fov": 60, "resolution": [32, 32], "transform": {"position": [0, 0, 4], "look_at": [0, 0, 0]}}}"#,
    );
    let frame = render(&scene, AUX);
    let (albedo, ids) = (frame.albedo.unwrap(), frame.id.unwrap());
    let (on, off) = ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
    for (x, y, colour, cell) in [
        (12, 12, off, "top left"),
        (20, 12, on, "top right"),
        (12, 20, on, "bottom left"),
        (20, 20, off, "bottom right"),
    ] {
        let i = y * 32 + x;
        assert_eq!(ids[i], 0, "the quad covers the {cell} pixel");
        assert_eq!(albedo[i], colour, "{cell} cell");
    }
}

/// The shipped kitchen (a `dielectric` glass, rough metals below the specular threshold, the sky
/// through its window) from its own camera at `resolution`.
pub fn kitchen(resolution: (u32, u32)) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/kitchen/scene.json");
    let mut scene = scene::load(&path).unwrap();
    scene.camera.resolution = resolution;
    scene
}

/// Checks a render's `surface_class` against the scene: every pixel has a defined code, the
/// environment's exactly where depth is +inf, and a pixel that hit a primitive of one material
/// has that material's class (glass transmissive, the metals specular). Returns the pixels per
/// class, by code.
pub fn check_surface_classes(scene: &Scene, frame: &FrameBuffers, what: &str) -> [usize; 5] {
    let expected: Vec<Option<SurfaceClass>> = scene
        .primitives
        .iter()
        .map(|p| match &p.kind {
            PrimitiveKind::Surface(s) => match s.material {
                MaterialSlot::One(m) => Some(surface_class(&scene.materials[m], s.emission.is_some())),
                MaterialSlot::PerTriangle(_) => None,
            },
            _ => None,
        })
        .collect();
    let (class, depth, id) =
        (frame.surface_class.as_ref().unwrap(), frame.depth.as_ref().unwrap(), frame.id.as_ref().unwrap());
    let mut counts = [0; 5];
    for (i, ((&code, &z), &id)) in class.iter().zip(depth).zip(id).enumerate() {
        let class =
            SurfaceClass::from_code(code).unwrap_or_else(|| panic!("{what}: surface class {code} at pixel {i}"));
        counts[code as usize] += 1;
        assert_eq!(
            class == SurfaceClass::Environment,
            z == f32::INFINITY,
            "{what}: class {code} and depth {z} at pixel {i}"
        );
        if let Some(Some(of_id)) = expected.get(id as usize) {
            assert_eq!(class, *of_id, "{what}: pixel {i} hit primitive {id}");
        }
    }
    counts
}

/// The kitchen's classes follow its materials ([`check_surface_classes`]), with glass and metal
/// in view.
pub fn surface_classes_follow_the_materials(render: &mut dyn FnMut(&Scene, Request) -> FrameBuffers) {
    let scene = kitchen((64, 48));
    let counts = check_surface_classes(&scene, &render(&scene, AUX), "kitchen");
    let [specular, transmissive] =
        [SurfaceClass::Specular, SurfaceClass::Transmissive].map(|c| counts[c.code() as usize]);
    assert!(specular > 0 && transmissive > 0, "metal and glass are in view: {counts:?}");
}
