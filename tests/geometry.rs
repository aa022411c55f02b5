//! The `geometry` module on loaded scenes: ray casts, occlusion, clearance, overlap and
//! enclosure against analytic answers, the real scenes, scale invariance and degenerate input.

mod common;

use glam::{DMat4, DVec3};
use quintet::geometry::{primitive_triangles, scene_triangles, Bvh, CIRCLE_SEGMENTS};
use quintet::scene::{self, Scene};

/// A scene of `primitives` (JSON objects, comma-separated) and nothing else.
fn load(primitives: &str) -> Scene {
    let (_dir, path) = common::write_scene(&format!(r#"{{"primitives": [{primitives}]}}"#));
    scene::load(&path).unwrap()
}

/// A `type` primitive at `position` with `scale` (uniform) and `rotation` in degrees.
fn shape(kind: &str, position: DVec3, scale: f64, rotation: [f64; 3]) -> String {
    format!(
        r#"{{"type": "{kind}", "transform": {{"position": {:?}, "scale": {scale:?}, "rotation": {rotation:?}}}}}"#,
        position.to_array()
    )
}

/// A 4 × 4 quad in the plane z = 0 facing +z, a unit cube at (3, 0, 0) and a sphere of radius 1
/// at (−3, 0, 0); every length times `s`.
fn props(s: f64) -> Scene {
    load(
        &[
            shape("quad", DVec3::ZERO, 4.0 * s, [90.0, 0.0, 0.0]),
            shape("cube", DVec3::new(3.0, 0.0, 0.0) * s, s, [0.0; 3]),
            shape("sphere", DVec3::new(-3.0, 0.0, 0.0) * s, s, [0.0; 3]),
        ]
        .join(","),
    )
}

/// A closed room: a cube of side 10 about the origin (seen from inside).
fn room(s: f64) -> Scene {
    load(&shape("cube", DVec3::ZERO, 10.0 * s, [0.0; 3]))
}

fn close(a: f64, b: f64, relative: f64) -> bool {
    (a - b).abs() <= relative * b.abs()
}

#[test]
fn rays_hit_quad_cube_and_sphere_at_analytic_distances() {
    let bvh = Bvh::for_scene(&props(1.0));
    let hit = bvh.intersect(DVec3::new(0.5, 0.5, 5.0), DVec3::new(0.0, 0.0, -1.0), f64::INFINITY).unwrap();
    assert!(close(hit.t, 5.0, 1e-12) && hit.primitive == 0 && hit.normal.abs_diff_eq(DVec3::Z, 1e-12), "{hit:?}");
    // Direction length 2: t is in its units.
    assert!(close(bvh.intersect(DVec3::new(0.5, 0.5, 5.0), DVec3::new(0.0, 0.0, -2.0), 9.0).unwrap().t, 2.5, 1e-12));
    assert_eq!(bvh.intersect(DVec3::new(0.5, 0.5, 5.0), DVec3::new(0.0, 0.0, -1.0), 4.9), None, "beyond t_max");
    assert_eq!(
        bvh.intersect(DVec3::new(2.3, 0.0, 5.0), DVec3::new(0.0, 0.0, -1.0), 99.0),
        None,
        "between quad and cube"
    );

    let cube = bvh.intersect(DVec3::new(3.2, 0.1, 5.0), DVec3::new(0.0, 0.0, -1.0), f64::INFINITY).unwrap();
    assert!(close(cube.t, 4.5, 1e-12) && cube.primitive == 1 && cube.normal.abs_diff_eq(DVec3::Z, 1e-12));
    let side = bvh.intersect(DVec3::new(9.0, 0.2, -0.1), DVec3::new(-1.0, 0.0, 0.0), f64::INFINITY).unwrap();
    assert!(close(side.t, 5.5, 1e-12) && side.normal.abs_diff_eq(DVec3::X, 1e-12));

    // Analytic sphere: off-centre ray at height 0.6 meets it at z = 0.8.
    let sphere = bvh.intersect(DVec3::new(-3.0, 0.6, 5.0), DVec3::new(0.0, 0.0, -1.0), f64::INFINITY).unwrap();
    assert!(close(sphere.t, 4.2, 1e-12) && sphere.primitive == 2, "{sphere:?}");
    assert!(sphere.normal.abs_diff_eq(DVec3::new(0.0, 0.6, 0.8), 1e-12));
}

#[test]
fn tessellated_sphere_is_within_its_tolerance_of_the_analytic_one() {
    let scene = props(1.0);
    let tessellated = Bvh::new(primitive_triangles(&scene, 2, scene.primitives[2].to_world));
    let tolerance = 1.0 - (std::f64::consts::PI / CIRCLE_SEGMENTS as f64).cos();
    for (k, direction) in quintet::geometry::fibonacci_directions(64).into_iter().enumerate() {
        let origin = DVec3::new(-3.0, 0.0, 0.0) - 5.0 * direction;
        let t = tessellated.intersect(origin, direction, f64::INFINITY).unwrap().t;
        assert!(t >= 4.0 && t <= 4.0 + 2.0 * tolerance, "ray {k}: {t}");
    }
}

#[test]
fn segments_are_occluded_only_by_a_wall_they_cross() {
    let bvh = Bvh::for_scene(&props(1.0));
    assert!(bvh.occluded(DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.0, 0.0, -1.0)), "through the quad");
    assert!(!bvh.occluded(DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.0, 0.0, 0.5)), "stops short");
    assert!(!bvh.occluded(DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.0, 0.0, 0.0)), "ends on the quad");
    assert!(!bvh.occluded(DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 3.0)), "starts on the quad");
    assert!(!bvh.occluded(DVec3::new(5.0, 3.0, 1.0), DVec3::new(5.0, -3.0, 1.0)), "passes beside");
    assert!(bvh.occluded(DVec3::new(-3.0, 0.0, 3.0), DVec3::new(-3.0, 0.0, 0.0)), "into the sphere");
    assert!(!bvh.occluded(DVec3::ONE, DVec3::ONE), "zero length");
}

#[test]
fn nearest_distance_is_the_analytic_clearance() {
    let bvh = Bvh::for_scene(&props(1.0));
    for (p, expected) in [
        (DVec3::new(0.0, 0.0, 0.7), 0.7),                   // in front of the quad
        (DVec3::new(0.0, 3.0, 0.0), 1.0),                   // beyond its edge
        (DVec3::new(3.0, 0.0, 1.5), 1.0),                   // above the cube's face
        (DVec3::new(3.0, 0.1, 0.0), 0.4),                   // inside the cube
        (DVec3::new(-3.0, 0.0, -3.0), 2.0),                 // behind the sphere
        (DVec3::new(-3.0, 0.0, 0.25), 0.75),                // inside the sphere
        (DVec3::new(4.5, 1.5, 0.5), (1.0f64 + 1.0).sqrt()), // off the cube's edge
    ] {
        let d = bvh.nearest_distance(p, f64::INFINITY).unwrap();
        assert!(close(d, expected, 1e-12), "{p}: {d} vs {expected}");
    }
    assert_eq!(bvh.nearest_distance(DVec3::new(0.0, 0.0, 0.7), 0.5), None, "nothing within max");
}

/// The cube of `props` moved to `offset` from where it is, as `overlaps` sees it.
fn moved_cube(scene: &Scene, offset: DVec3) -> Vec<quintet::geometry::Triangle> {
    primitive_triangles(scene, 1, DMat4::from_translation(offset) * scene.primitives[1].to_world)
}

#[test]
fn overlaps_tells_interpenetrating_from_separated_and_touching() {
    let scene = props(1.0);
    let bvh = Bvh::for_scene(&scene);
    let is_self = |p: u32| p == 1;
    assert!(!bvh.overlaps(&moved_cube(&scene, DVec3::ZERO), is_self), "where it was");
    assert!(bvh.overlaps(&moved_cube(&scene, DVec3::splat(0.1)), |_| false), "against itself, shifted");
    assert!(bvh.overlaps(&moved_cube(&scene, DVec3::new(-3.0, 0.0, 0.0)), is_self), "through the quad");
    assert!(bvh.overlaps(&moved_cube(&scene, DVec3::new(-6.0, 0.0, 1.2)), is_self), "into the sphere");
    assert!(!bvh.overlaps(&moved_cube(&scene, DVec3::new(-6.0, 0.0, 0.0)), is_self), "wholly inside the sphere");
    assert!(!bvh.overlaps(&moved_cube(&scene, DVec3::new(0.0, 0.0, 2.0)), is_self), "separated");
    assert!(!bvh.overlaps(&moved_cube(&scene, DVec3::new(-2.5, 1.0, 0.5)), is_self), "resting on the quad");

    // Two unit cubes side by side, `gap` apart (negative: into each other).
    let pair = |gap: f64| {
        let scene = load(
            &[shape("cube", DVec3::ZERO, 1.0, [0.0; 3]), shape("cube", DVec3::X * (1.0 + gap), 1.0, [0.0; 3])]
                .join(","),
        );
        let bvh = Bvh::for_scene(&scene);
        (bvh.overlaps(&primitive_triangles(&scene, 1, scene.primitives[1].to_world), |p| p == 1), bvh.epsilon())
    };
    let (flush, epsilon) = pair(0.0);
    assert!(!flush, "flush");
    assert!(!pair(0.5 * epsilon).0, "a hair apart");
    assert!(!pair(-0.5 * epsilon).0, "touching within epsilon");
    assert!(pair(-2.0 * epsilon).0, "just beyond epsilon into each other");
    assert!(pair(-0.01).0, "interpenetrating");
    assert!(!pair(0.01).0, "separated");
}

#[test]
fn enclosure_is_one_inside_a_closed_box_and_less_outside() {
    let bvh = Bvh::for_scene(&room(1.0));
    assert_eq!(bvh.enclosure(DVec3::new(1.0, 2.0, -3.0), 256), 1.0);
    let outside = bvh.enclosure(DVec3::new(0.0, 0.0, 20.0), 256);
    assert!(outside > 0.0 && outside < 0.2, "{outside}");
    assert_eq!(bvh.enclosure(DVec3::ZERO, 0), 0.0);
}

#[test]
fn answers_do_not_depend_on_the_scene_scale() {
    let queries = |s: f64| {
        let bvh = Bvh::for_scene(&props(s));
        let room = Bvh::for_scene(&room(s));
        let scene = props(s);
        let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z) * s;
        (
            [
                bvh.intersect(p(0.5, 0.5, 5.0), p(0.0, 0.0, -1.0), f64::INFINITY).map(|h| h.t),
                bvh.intersect(p(-3.0, 0.6, 5.0), p(0.0, 0.0, -1.0), f64::INFINITY).map(|h| h.t),
                bvh.nearest_distance(p(4.5, 1.5, 0.5), f64::INFINITY).map(|d| d / s),
                bvh.nearest_distance(p(-3.0, 0.0, 0.25), f64::INFINITY).map(|d| d / s),
            ],
            [
                bvh.occluded(p(0.0, 0.0, 1.0), p(0.0, 0.0, -1.0)),
                bvh.occluded(p(0.0, 0.0, 1.0), p(0.0, 0.0, 0.0)),
                bvh.overlaps(&moved_cube(&scene, p(-2.5, 1.0, 0.5)), |i| i == 1),
                bvh.overlaps(&moved_cube(&scene, p(-3.0, 0.0, 0.0)), |i| i == 1),
            ],
            [
                room.enclosure(p(1.0, 2.0, -3.0), 128),
                room.enclosure(p(0.0, 0.0, 20.0), 128),
                bvh.enclosure(p(0.0, 0.0, 1.0), 128),
            ],
            bvh.epsilon() / s,
        )
    };
    let (reals, flags, enclosures, epsilon) = queries(1.0);
    for s in [1e-4, 1e4] {
        let (r, f, e, eps) = queries(s);
        assert_eq!(f, flags, "scale {s}");
        assert_eq!(e, enclosures, "scale {s}");
        assert!(close(eps, epsilon, 1e-9), "scale {s}");
        for (a, b) in r.iter().zip(&reals) {
            assert!(close(a.unwrap(), b.unwrap(), 1e-9), "scale {s}: {a:?} vs {b:?}");
        }
    }
}

#[test]
fn degenerate_input_gives_no_panic_and_no_nan() {
    let empty = Bvh::for_scene(&load(""));
    assert!(empty.bounds().is_empty());
    assert_eq!(empty.intersect(DVec3::ZERO, DVec3::X, f64::INFINITY), None);
    assert_eq!(empty.nearest_distance(DVec3::ZERO, f64::INFINITY), None);
    assert_eq!(empty.enclosure(DVec3::ZERO, 16), 0.0);
    assert!(!empty.occluded(DVec3::ZERO, DVec3::X));

    let bvh = Bvh::for_scene(&props(1.0));
    assert_eq!(bvh.intersect(DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, f64::INFINITY), None, "zero direction");
    assert_eq!(bvh.intersect(DVec3::splat(f64::NAN), DVec3::Z, f64::INFINITY), None, "NaN origin");
    assert_eq!(bvh.nearest_distance(DVec3::splat(f64::NAN), f64::INFINITY), None);
    assert!(!bvh.occluded(DVec3::splat(f64::NAN), DVec3::ZERO));
    assert!(!bvh.overlaps(&[quintet::geometry::Triangle { vertices: [DVec3::ZERO; 3], primitive: 9 }], |_| false));

    // A flattened cube (zero scale along y) is two squares of triangles plus slivers, all fine.
    let flat = load(r#"{"type": "cube", "transform": {"scale": [1, 0, 1]}}"#);
    let bvh = Bvh::for_scene(&flat);
    let hit = bvh.intersect(DVec3::new(0.1, 1.0, 0.1), DVec3::new(0.0, -1.0, 0.0), f64::INFINITY).unwrap();
    assert!(close(hit.t, 1.0, 1e-12) && hit.normal.is_finite());
}

#[test]
fn real_scenes_bound_like_the_scene_and_cornell_box_encloses() {
    if let Some(path) = common::shared_scene("cornell-box/scene.json") {
        let scene = scene::load(&path).unwrap();
        let bvh = Bvh::for_scene(&scene);
        assert_eq!(scene_triangles(&scene).len(), 6 * 2 + 2 * 12);
        assert!(bvh.bounds().min.abs_diff_eq(scene.bounds().min, 1e-9), "{:?} vs {:?}", bvh.bounds(), scene.bounds());
        assert!(bvh.bounds().max.abs_diff_eq(scene.bounds().max, 1e-9));
        // The room is open towards the camera, which stands outside it; deep inside, near the
        // back wall above the boxes, walls fill all but the opening.
        assert!(bvh.enclosure(DVec3::new(0.3, 1.5, -0.8), 512) >= 0.9);
        assert!(bvh.enclosure(scene.camera.position, 512) < 0.1);
        let view = bvh.intersect(scene.camera.position, scene.camera.look_at - scene.camera.position, f64::INFINITY);
        assert_eq!(view.map(|h| h.primitive), Some(6), "the view axis meets the tall box");
    }
    if let Some(path) = common::shared_scene("spaceship/scene.json") {
        let scene = scene::load(&path).unwrap();
        let triangles = scene_triangles(&scene);
        assert!(triangles.len() >= 257_480, "{}", triangles.len());
        let bvh = Bvh::new(triangles);
        let camera = scene.camera;
        assert!(bvh.intersect(camera.position, camera.look_at - camera.position, f64::INFINITY).is_some());
        let clearance = bvh.nearest_distance(camera.position, f64::INFINITY).unwrap();
        assert!(clearance > 0.0 && clearance.is_finite());
    }
}

/// Timings over the spaceship scene; run in release:
/// `cargo test --release --test geometry -- --ignored --nocapture`.
#[test]
#[ignore = "benchmark, release only"]
fn benchmark_spaceship() {
    use std::time::Instant;
    let Some(path) = common::shared_scene("spaceship/scene.json") else { return };
    let scene = scene::load(&path).unwrap();
    let start = Instant::now();
    let triangles = scene_triangles(&scene);
    let centroids: Vec<DVec3> =
        triangles.iter().map(|t| (t.vertices[0] + t.vertices[1] + t.vertices[2]) / 3.0).collect();
    let tessellated = start.elapsed();
    let count = triangles.len();
    let start = Instant::now();
    let bvh = Bvh::new(triangles);
    let built = start.elapsed();
    println!(
        "{count} triangles, diagonal {:.1}: tessellation {tessellated:.2?}, BVH build {built:.2?}",
        bvh.bounds().diagonal()
    );

    // Deterministic pseudo-random points in the bounds and directions (splitmix64).
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / u64::MAX as f64
    };
    let bounds = bvh.bounds();
    let mut point = || bounds.min + (bounds.max - bounds.min) * DVec3::new(uniform(), uniform(), uniform());
    let rays: Vec<(DVec3, DVec3)> = (0..1_000_000).map(|_| (point(), point() - point())).collect();

    let start = Instant::now();
    let hits = rays.iter().filter(|(o, d)| bvh.intersect(*o, *d, f64::INFINITY).is_some()).count();
    println!("1M closest-hit rays: {:.2?} ({hits} hit)", start.elapsed());
    let camera = scene.camera.position;
    let start = Instant::now();
    let from_camera = (0..1_000_000)
        .filter(|&i| bvh.intersect(camera, centroids[i * 7919 % centroids.len()] - camera, f64::INFINITY).is_some())
        .count();
    println!("1M rays from the camera towards triangle centroids: {:.2?} ({from_camera} hit)", start.elapsed());
    let start = Instant::now();
    let blocked = rays.iter().filter(|(o, d)| bvh.occluded(*o, *o + *d)).count();
    println!("1M occlusion segments: {:.2?} ({blocked} occluded)", start.elapsed());
    let start = Instant::now();
    let near: f64 = rays[..100_000].iter().filter_map(|(o, _)| bvh.nearest_distance(*o, f64::INFINITY)).sum();
    println!("100k nearest distances: {:.2?} (mean {:.4})", start.elapsed(), near / 1e5);
    let start = Instant::now();
    let enclosure = bvh.enclosure(scene.camera.position, 1024);
    println!("enclosure at the camera, 1024 directions: {:.2?} ({enclosure})", start.elapsed());
    let object = primitive_triangles(&scene, 1, scene.primitives[1].to_world);
    let object_center = object.iter().flat_map(|t| t.vertices).sum::<DVec3>() / (3 * object.len()) as f64;
    let start = Instant::now();
    let moved = (0..2000).filter(|&i| {
        let offset = centroids[i * 104_729 % centroids.len()] - object_center;
        let pose = DMat4::from_translation(offset) * scene.primitives[1].to_world;
        bvh.overlaps(&primitive_triangles(&scene, 1, pose), |p| p == 1)
    });
    let overlapping = moved.count();
    println!(
        "2000 overlap tests of primitive 1 ({}, {} triangles) centred on random triangles: {:.2?} ({overlapping} overlap)",
        scene.primitives[1].name,
        object.len(),
        start.elapsed()
    );
}
