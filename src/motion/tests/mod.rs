//! Flow and visibility checked against an independent computation on analytic scenes: the scene
//! is ray-cast here, and the reference flow moves the exact hit point in object coordinates and
//! projects it with the test camera's own basis (not from the depth buffer, not through the
//! matrices the code under test composes).

mod reliability;
mod scene;

use glam::{DMat4, DVec2, DVec3};

use self::scene::{pose, reference, Hit, Pinhole, Rendered, Scene};
use super::{flow, CameraModel, Flow, FrameGeometry, MAX_FLOW_PX};

const FLOOR: u32 = 0;
const CUBE: u32 = 1;
const BALL: u32 = 2;

/// Frame K: camera 1.5 above the floor tilted down 15° (the environment shows above the horizon),
/// the cube resting on the floor 4 ahead, a ball of radius 0.6 beside it.
fn frame_k(scene: &Scene, width: u32, height: u32) -> Rendered {
    let camera = Pinhole::new(DVec3::new(0.0, 1.5, 0.0), 0.0, 15.0, 60.0, width, height);
    let cube = pose(DVec3::new(0.0, 0.5, 4.0), 10.0, 1.0);
    let ball = pose(DVec3::new(1.3, 0.6, 5.0), 0.0, 1.2);
    Rendered::new(scene, camera, vec![DMat4::IDENTITY, cube, ball])
}

/// Frame J: the camera moved and turned, the cube moved and turned, the ball rolled a little.
fn frame_j(scene: &Scene, width: u32, height: u32) -> Rendered {
    let camera = Pinhole::new(DVec3::new(0.3, 1.6, 0.4), 5.0, 12.0, 60.0, width, height);
    let cube = pose(DVec3::new(0.4, 0.5, 4.2), 25.0, 1.0);
    let ball = pose(DVec3::new(1.1, 0.6, 5.1), -30.0, 1.2);
    Rendered::new(scene, camera, vec![DMat4::IDENTITY, cube, ball])
}

fn compute(k: &Rendered, j: &Rendered) -> Flow {
    flow(&k.geometry(), &j.geometry()).unwrap()
}

fn flow_at(flow: &Flow, p: usize) -> DVec2 {
    DVec2::new(f64::from(flow.xy[p][0]), f64::from(flow.xy[p][1]))
}

/// |computed − reference| of every pixel that sees `id` (`None`: the environment).
fn errors(scene: &Scene, k: &Rendered, j: &Rendered, flow: &Flow, id: Option<u32>) -> Vec<f64> {
    (0..k.depth.len())
        .filter(|&p| k.hits[p].map(|hit| hit.id) == id)
        .map(|p| (flow_at(flow, p) - reference(scene, k, j, p).flow).length())
        .collect()
}

/// (median, max) of a non-empty list.
fn median_max(mut values: Vec<f64>) -> (f64, f64) {
    assert!(!values.is_empty());
    values.sort_by(f64::total_cmp);
    (values[values.len() / 2], values[values.len() - 1])
}

fn assert_all_finite(flow: &Flow) {
    assert!(flow.xy.iter().flatten().all(|c| c.is_finite()));
    assert!(flow.visible.iter().all(|v| *v == 0.0 || *v == 1.0));
}

#[test]
fn flow_matches_independent_reprojection_for_static_and_moving_geometry() {
    let scene = Scene::standard();
    let (k, j) = (frame_k(&scene, 96, 64), frame_j(&scene, 96, 64));
    let flow = compute(&k, &j);
    assert_all_finite(&flow);
    for (what, id) in [("floor", Some(FLOOR)), ("cube", Some(CUBE)), ("ball", Some(BALL)), ("environment", None)] {
        let (median, max) = median_max(errors(&scene, &k, &j, &flow, id));
        println!("{what}: median {median:.2e} px, max {max:.2e} px");
        assert!(median < 1e-5 && max < 1e-4, "{what}: median {median}, max {max}");
    }
}

/// Frame J's ray cast through the landing point decides visibility exactly; the buffer test may
/// only differ from it within a pixel of an edge in frame J, where depth is sampled too coarsely.
#[test]
fn visibility_matches_ray_casting_frame_j_away_from_edges() {
    let scene = Scene::standard();
    let (k, j) = (frame_k(&scene, 96, 64), frame_j(&scene, 96, 64));
    let flow = compute(&k, &j);
    let (w, h) = (96i64, 64i64);
    let near_edge = |pixel: DVec2| {
        let (cx, cy) = ((pixel.x - 0.5).floor() as i64, (pixel.y - 0.5).floor() as i64);
        let ids: Vec<u32> = (cy - 1..=cy + 2)
            .flat_map(|y| (cx - 1..=cx + 2).map(move |x| (x, y)))
            .filter(|&(x, y)| (0..w).contains(&x) && (0..h).contains(&y))
            .map(|(x, y)| j.id[(y * w + x) as usize])
            .collect();
        ids.iter().any(|id| *id != ids[0]) || cx < 0 || cy < 0 || cx + 1 >= w || cy + 1 >= h
    };
    let (mut visible, mut hidden, mut at_edges) = (0, 0, 0);
    for p in 0..k.depth.len() {
        let exact = reference(&scene, &k, &j, p);
        let computed = flow.visible[p] == 1.0;
        match (exact.visible == computed, near_edge(k.centre(p) + exact.flow)) {
            (true, _) if computed => visible += 1,
            (true, _) => hidden += 1,
            (false, true) => at_edges += 1,
            (false, false) => panic!("pixel {p}: V = {computed}, ray cast says {}", exact.visible),
        }
    }
    println!("visible {visible}, hidden {hidden}, disagreeing next to edges {at_edges}");
    assert!(hidden > 1000 && visible > 3000 && at_edges < 40, "{visible} {hidden} {at_edges}");
}

/// Where V = 1 from K to J, the J → K flow at the landing point (bilinear) undoes the K → J flow.
/// Checked away from edges, where bilinear sampling is accurate: the 4×4 pixels around the landing
/// point see the same smooth piece of surface as p, see it back in K, and the J → K flow's second
/// differences there are under 0.1 px (bilinear error ≲ 0.1 / 8 per axis; near the ball's
/// silhouette they are larger, and so is the sampling error).
#[test]
fn forward_and_backward_flows_cancel() {
    let scene = Scene::standard();
    let (k, j) = (frame_k(&scene, 96, 64), frame_j(&scene, 96, 64));
    let (forward, backward) = (compute(&k, &j), compute(&j, &k));
    let (w, h) = (96i64, 64i64);
    let at = |x: i64, y: i64| (y * w + x) as usize;
    let face = |hit: Option<Hit>| hit.map(|hit| (hit.id, hit.face));
    let (mut checked, mut worst) = (0, 0.0f64);
    for p in (0..k.depth.len()).filter(|&p| forward.visible[p] == 1.0) {
        let landing = k.centre(p) + flow_at(&forward, p) - 0.5;
        let (x0, y0) = (landing.x.floor() as i64, landing.y.floor() as i64);
        if x0 < 1 || y0 < 1 || x0 + 2 >= w || y0 + 2 >= h {
            continue;
        }
        let window = (y0 - 1..=y0 + 2).flat_map(|y| (x0 - 1..=x0 + 2).map(move |x| at(x, y)));
        if window.clone().any(|c| face(j.hits[c]) != face(k.hits[p]) || backward.visible[c] != 1.0) {
            continue;
        }
        let second_difference = |x: i64, y: i64, dx: i64, dy: i64| {
            let f = |x, y| flow_at(&backward, at(x, y));
            (f(x - dx, y - dy) - 2.0 * f(x, y) + f(x + dx, y + dy)).length()
        };
        let corners = [(x0, y0), (x0 + 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1)];
        if corners.iter().any(|&(x, y)| second_difference(x, y, 1, 0).max(second_difference(x, y, 0, 1)) > 0.1) {
            continue;
        }
        let (fx, fy) = (landing.x - x0 as f64, landing.y - y0 as f64);
        let weights = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
        let back: DVec2 = corners.iter().zip(weights).map(|(&(x, y), wt)| flow_at(&backward, at(x, y)) * wt).sum();
        worst = worst.max((back + flow_at(&forward, p)).length());
        checked += 1;
    }
    println!("{checked} pixels, worst |forward + backward| {worst:.2e} px");
    assert!(checked > 2000 && worst < 0.05, "{checked} {worst}");
}

#[test]
fn zero_motion_gives_exactly_zero_flow_and_full_visibility() {
    let scene = Scene::standard();
    for (w, h) in [(96, 64), (7, 3), (1, 1)] {
        let k = frame_k(&scene, w, h);
        let flow = compute(&k, &k);
        assert!(flow.xy.iter().all(|xy| *xy == [0.0, 0.0]));
        assert!(flow.visible.iter().all(|v| *v == 1.0));
    }
}

#[test]
fn motion_past_the_frame_edge_is_invisible_with_the_exact_finite_flow() {
    let scene = Scene::standard();
    let k = frame_k(&scene, 96, 64);
    let mut poses = k.poses.clone();
    poses[CUBE as usize] = pose(DVec3::new(-9.0, 0.5, 4.0), 10.0, 1.0);
    let j = Rendered::new(&scene, k.pinhole, poses);
    let flow = compute(&k, &j);
    assert_all_finite(&flow);
    let cube: Vec<usize> = (0..k.id.len()).filter(|&p| k.id[p] == CUBE).collect();
    assert!(cube.len() > 100);
    for p in cube {
        assert_eq!(flow.visible[p], 0.0, "pixel {p}");
        assert!(k.centre(p).x + f64::from(flow.xy[p][0]) >= 96.0);
        assert!((flow_at(&flow, p) - reference(&scene, &k, &j, p).flow).length() < 1e-4);
    }
}

#[test]
fn points_behind_the_camera_are_invisible_and_finite() {
    let scene = Scene::standard();
    let k = frame_k(&scene, 96, 64);
    // J's camera has passed the cube, which is behind it; the near floor is too.
    let camera = Pinhole::new(DVec3::new(0.0, 1.5, 6.0), 0.0, 15.0, 60.0, 96, 64);
    let j = Rendered::new(&scene, camera, k.poses.clone());
    let flow = compute(&k, &j);
    assert_all_finite(&flow);
    // The floor's pose is the identity, so its object coordinates are world coordinates.
    let behind: Vec<usize> =
        (0..k.id.len()).filter(|&p| k.hits[p].is_some_and(|hit| hit.id == CUBE || hit.object_point.z < 6.0)).collect();
    assert!(behind.len() > 1000, "{}", behind.len());
    assert!(behind.iter().all(|&p| flow.visible[p] == 0.0));
    assert!(flow.xy.iter().flatten().all(|c| f64::from(c.abs()) <= MAX_FLOW_PX));
}

/// A point at frame J's camera centre has no direction: flow 0, V = 0.
#[test]
fn a_point_at_the_other_cameras_centre_gets_zero_flow() {
    let camera_k = CameraModel::look_at(DVec3::ZERO, DVec3::Z, DVec3::Y, 60.0, 1, 1).unwrap();
    let camera_j = CameraModel::look_at(DVec3::ZERO, DVec3::X, DVec3::Y, 60.0, 1, 1).unwrap();
    let poses = [DMat4::IDENTITY];
    let k = FrameGeometry { camera: camera_k, depth: &[0.0], id: &[0], object_to_world: &poses };
    let j = FrameGeometry { camera: camera_j, depth: &[f32::INFINITY], id: &[u32::MAX], object_to_world: &poses };
    assert_eq!(flow(&k, &j).unwrap(), Flow { xy: vec![[0.0, 0.0]], visible: vec![0.0] });
}

#[test]
fn environment_moves_by_camera_rotation_only() {
    let scene = Scene { shapes: vec![] };
    let yaw = 7.0f64;
    // An odd size puts the centre pixel's centre on the optical axis.
    let k = Rendered::new(&scene, Pinhole::new(DVec3::ZERO, 0.0, 0.0, 60.0, 65, 33), vec![]);
    let centre = 16 * 65 + 32;
    for position in [DVec3::ZERO, DVec3::new(3.0, -2.0, 50.0)] {
        let j = Rendered::new(&scene, Pinhole::new(position, yaw, 0.0, 60.0, 65, 33), vec![]);
        let flow = compute(&k, &j);
        // Turning towards +x, the image's left, moves the world right in the image.
        let expected = k.pinhole.focal() * yaw.to_radians().tan();
        assert!((f64::from(flow.xy[centre][0]) - expected).abs() < 1e-4, "{:?} vs {expected}", flow.xy[centre]);
        assert_eq!(flow.xy[centre][1], 0.0);
        let (median, max) = median_max(errors(&scene, &k, &j, &flow, None));
        assert!(median < 1e-5 && max < 1e-4, "median {median}, max {max}");
        // The columns that turn out of view are the only invisible ones.
        for p in 0..k.depth.len() {
            assert_eq!(flow.visible[p] == 1.0, reference(&scene, &k, &j, p).visible, "pixel {p}");
        }
    }
}

/// The environment behind a surface in J is not visible.
#[test]
fn environment_hidden_by_a_surface_is_invisible() {
    let scene = Scene::standard();
    let k = frame_k(&scene, 96, 64);
    let j = Rendered::new(&scene, Pinhole::new(DVec3::new(0.0, 1.5, 0.0), 0.0, -20.0, 60.0, 96, 64), k.poses.clone());
    let flow = compute(&k, &j);
    let (mut hidden, mut seen) = (0, 0);
    for p in (0..k.depth.len()).filter(|&p| k.hits[p].is_none()) {
        let exact = reference(&scene, &k, &j, p);
        assert_eq!(flow.visible[p] == 1.0, exact.visible, "pixel {p}");
        if exact.visible {
            seen += 1
        } else {
            hidden += 1
        }
    }
    assert!(hidden > 0 && seen > 0, "{hidden} {seen}");
}

#[test]
fn floor_covered_by_the_moved_cube_is_occluded() {
    let scene = Scene::standard();
    let k = frame_k(&scene, 96, 64);
    let mut poses = k.poses.clone();
    poses[CUBE as usize] = pose(DVec3::new(-1.2, 0.5, 3.0), 40.0, 1.0);
    let j = Rendered::new(&scene, Pinhole::new(DVec3::new(0.1, 1.5, 0.0), 2.0, 15.0, 60.0, 96, 64), poses);
    let flow = compute(&k, &j);
    let covered: Vec<usize> = (0..k.id.len())
        .filter(|&p| k.id[p] == FLOOR)
        .filter(|&p| {
            let exact = reference(&scene, &k, &j, p);
            let landing = k.centre(p) + exact.flow;
            let cast = scene.cast(&j.poses, j.pinhole.position, j.pinhole.ray(landing));
            cast.is_some_and(|hit| hit.id == CUBE)
        })
        .collect();
    assert!(covered.len() > 300, "{}", covered.len());
    let seen = covered.iter().filter(|&&p| flow.visible[p] == 1.0).count();
    println!("{seen} of {} covered floor pixels visible", covered.len());
    assert!(seen * 20 < covered.len(), "{seen} of {} covered floor pixels visible", covered.len());
}

#[test]
fn flows_do_not_depend_on_the_scale_of_the_scene() {
    let scene = Scene::standard();
    let scaled = |frame: &Rendered, s: f64| {
        let mut camera = frame.pinhole;
        camera.position *= s;
        let poses = frame.poses.iter().map(|pose| DMat4::from_scale(DVec3::splat(s)) * *pose).collect();
        Rendered::new(&scene, camera, poses)
    };
    let (k, j) = (frame_k(&scene, 96, 64), frame_j(&scene, 96, 64));
    let unit = compute(&k, &j);
    for s in [1e-4, 1e4] {
        let flow = compute(&scaled(&k, s), &scaled(&j, s));
        let worst = (0..unit.xy.len()).map(|p| (flow_at(&flow, p) - flow_at(&unit, p)).length()).fold(0.0, f64::max);
        assert!(worst < 1e-4, "scale {s}: {worst} px");
        let differing = (0..unit.xy.len()).filter(|&p| flow.visible[p] != unit.visible[p]).count();
        println!("scale {s}: worst {worst:.2e} px, {differing} visibility changes");
        assert!(differing <= 2, "scale {s}: {differing} visibility changes");
    }
}

#[test]
fn tiny_and_odd_resolutions() {
    let scene = Scene::standard();
    for (w, h) in [(1, 1), (7, 3), (3, 7)] {
        let (k, j) = (frame_k(&scene, w, h), frame_j(&scene, w, h));
        let flow = compute(&k, &j);
        assert_eq!((flow.xy.len(), flow.visible.len()), ((w * h) as usize, (w * h) as usize));
        for p in 0..k.depth.len() {
            let exact = reference(&scene, &k, &j, p);
            assert!((flow_at(&flow, p) - exact.flow).length() < 1e-4, "{w}×{h} pixel {p}");
        }
    }
}

#[test]
fn extreme_motion_and_degenerate_poses_stay_finite() {
    let scene = Scene::standard();
    let k = frame_k(&scene, 32, 24);
    for cube_in_j in [
        pose(DVec3::new(1e30, -1e30, 1e30), 0.0, 1.0),
        pose(DVec3::new(0.0, 0.5, 4.0), 0.0, 0.0),
        pose(DVec3::new(0.0, 0.5, 4.0), 0.0, 1e300),
        pose(k.pinhole.position, 0.0, 1e-300),
    ] {
        let mut poses = k.poses.clone();
        poses[CUBE as usize] = cube_in_j;
        let j = Rendered::new(&scene, k.pinhole, poses.clone());
        assert_all_finite(&compute(&k, &j));
        // And with a camera inside the cube's old place.
        let inside = Pinhole::new(DVec3::new(0.0, 0.5, 4.0), 180.0, 0.0, 60.0, 32, 24);
        assert_all_finite(&compute(&k, &Rendered::new(&scene, inside, poses)));
    }
}

#[test]
fn result_does_not_depend_on_the_number_of_threads() {
    let scene = Scene::standard();
    let (k, j) = (frame_k(&scene, 96, 64), frame_j(&scene, 96, 64));
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| compute(&k, &j));
    let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap().install(|| compute(&k, &j));
    assert_eq!(one, three);
}

#[test]
fn malformed_input_is_an_error() {
    let scene = Scene::standard();
    let k = frame_k(&scene, 8, 6);
    let error = |k: FrameGeometry, j: FrameGeometry| flow(&k, &j).unwrap_err().to_string();
    assert!(error(k.geometry(), frame_k(&scene, 6, 8).geometry()).contains("one resolution"));
    let short = &k.depth[1..];
    assert!(error(FrameGeometry { depth: short, ..k.geometry() }, k.geometry()).contains("depth"));
    let mut bad = k.clone();
    bad.depth[5] = f32::NAN;
    assert!(error(bad.geometry(), k.geometry()).contains("pixel (5, 0)"));
    let mut bad = k.clone();
    bad.id[47] = 3;
    assert!(error(k.geometry(), bad.geometry()).contains("pixel (7, 5)"));
    let one_pose = &k.poses[..1];
    assert!(error(k.geometry(), FrameGeometry { object_to_world: one_pose, ..k.geometry() }).contains("poses"));
    let mut singular = k.clone();
    singular.poses[CUBE as usize] = DMat4::from_scale(DVec3::new(1.0, 0.0, 1.0));
    assert!(error(singular.geometry(), k.geometry()).contains("singular"));
    let mut projective = k.clone();
    projective.poses[FLOOR as usize].x_axis.w = 0.5;
    assert!(error(projective.geometry(), k.geometry()).contains("affine"));
}
