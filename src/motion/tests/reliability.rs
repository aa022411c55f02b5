//! `flow_to_J.reliable` on small scenes rendered here by ray casting the scene's own BVH: a floor
//! lit by a small area light (or a point light, or only the environment) with a box that moves
//! between the frames, and a brute-force reference that traces every shadow ray against one BVH
//! over each frame's whole scene.

use glam::{DAffine3, DMat4, DVec3};
use quintet_contract::{SurfaceClass, NO_ID};

use super::super::camera::try_inverse;
use super::super::lighting::{light_samples, lighting, Source};
use super::super::{CameraModel, FrameGeometry, ShadedFrame, VariantLight, LIGHTING_CHANGE};
use crate::geometry::{Bvh, RELATIVE_EPSILON};
use crate::scene::{tungsten::load_str, Scene};

const FLOOR: usize = 0;
const BOX: usize = 1;
const LIGHT: usize = 2;

/// A 20 × 20 floor (id 0), a unit box resting on it at the origin (id 1) and `light` (id 2).
fn scene(light: &str) -> Scene {
    load_str(&format!(
        r#"{{"primitives": [
            {{"type": "quad", "transform": {{"scale": [20, 1, 20]}}}},
            {{"type": "cube", "transform": {{"position": [0, 0.5, 0]}}}},
            {light}]}}"#
    ))
    .unwrap()
}

/// A 0.5 × 0.5 light 3 above the floor at x = −3, facing down: the box's shadow falls towards +x.
const AREA_LIGHT: &str = r#"{"type": "quad", "emission": [40, 40, 40], "transform": {"position": [-3, 3, 0], "scale": [0.5, 1, 0.5], "rotation": [180, 0, 0]}}"#;
const POINT_LIGHT: &str = r#"{"type": "point", "power": [300, 300, 300], "transform": {"position": [-3, 3, 0]}}"#;
const SKY: &str = r#"{"type": "infinite_sphere", "emission": [1, 1, 1]}"#;

/// The scene with primitive `index` moved to `position` (a frame of the variant).
fn moved(scene: &Scene, index: usize, position: DVec3) -> Scene {
    let mut scene = scene.clone();
    scene.primitives[index].to_world = DMat4::from_translation(position);
    scene
}

/// Above and in front of the box, seeing the floor around it, the light and the sky beyond.
fn camera(width: u32, height: u32) -> CameraModel {
    CameraModel::look_at(DVec3::new(0.0, 8.0, -6.0), DVec3::new(0.0, 0.0, 0.5), DVec3::Y, 70.0, width, height).unwrap()
}

/// One frame's buffers, from the pixel-centre rays.
struct Rendered {
    camera: CameraModel,
    depth: Vec<f32>,
    id: Vec<u32>,
    normal: Vec<[f32; 3]>,
    class: Vec<u32>,
    poses: Vec<DMat4>,
}

impl Rendered {
    /// `classes` gives each primitive's class; the environment where nothing is hit.
    fn new(scene: &Scene, camera: CameraModel, classes: &[SurfaceClass]) -> Rendered {
        let bvh = Bvh::for_scene(scene);
        let origin = camera.unproject(camera.cx, camera.cy, 0.0);
        let mut rendered = Rendered {
            camera,
            depth: Vec::new(),
            id: Vec::new(),
            normal: Vec::new(),
            class: Vec::new(),
            poses: scene.primitives.iter().map(|p| p.to_world).collect(),
        };
        for y in 0..camera.height {
            for x in 0..camera.width {
                let direction = camera.ray_direction(f64::from(x) + 0.5, f64::from(y) + 0.5);
                match bvh.intersect(origin, direction, f64::INFINITY) {
                    Some(hit) => {
                        let point = origin + hit.t * direction;
                        rendered.depth.push(camera.world_to_camera.transform_point3(point).z as f32);
                        rendered.id.push(hit.primitive);
                        rendered.normal.push(hit.normal.as_vec3().to_array());
                        rendered.class.push(classes[hit.primitive as usize].code());
                    }
                    None => {
                        rendered.depth.push(f32::INFINITY);
                        rendered.id.push(NO_ID);
                        rendered.normal.push([0.0; 3]);
                        rendered.class.push(SurfaceClass::Environment.code());
                    }
                }
            }
        }
        rendered
    }

    fn shaded(&self) -> ShadedFrame<'_> {
        ShadedFrame {
            geometry: FrameGeometry {
                camera: self.camera,
                depth: &self.depth,
                id: &self.id,
                object_to_world: &self.poses,
            },
            normal: &self.normal,
            surface_class: &self.class,
        }
    }

    /// The pixel that sees the world point `p`.
    fn pixel_of(&self, p: DVec3) -> usize {
        let (u, v, _) = self.camera.project(p).expect("in front");
        assert!(
            u >= 0.0 && v >= 0.0 && u < f64::from(self.camera.width) && v < f64::from(self.camera.height),
            "{p} is in view"
        );
        v as usize * self.camera.width as usize + u as usize
    }
}

const OPAQUE: [SurfaceClass; 3] = [SurfaceClass::Opaque, SurfaceClass::Opaque, SurfaceClass::Emissive];

/// The masks of frame 0 towards frame 1 and back, for two frames of `scenes`.
fn both_ways(scenes: &[Scene], frames: &[Rendered]) -> [Vec<f32>; 2] {
    let light = VariantLight::new(scenes).unwrap();
    let forward = light.reliable(0, &frames[0].shaded(), &[1]).unwrap().remove(0);
    let backward = light.reliable(1, &frames[1].shaded(), &[0]).unwrap().remove(0);
    [forward, backward]
}

/// The box moves from the origin to z = 3: its shadow leaves (1, 0, 0) and falls on (1, 0, 3).
fn box_moves(light: &str, classes: &[SurfaceClass]) -> (Vec<Scene>, Vec<Rendered>) {
    let k = scene(light);
    let j = moved(&k, BOX, DVec3::new(0.0, 0.5, 3.0));
    let frames = [&k, &j].map(|s| Rendered::new(s, camera(64, 48), classes)).into();
    (vec![k, j], frames)
}

fn assert_shadow_moves(light: &str) {
    let (scenes, frames) = box_moves(light, &OPAQUE);
    let [forward, backward] = both_ways(&scenes, &frames);
    for (mask, from) in [(&forward, &frames[0]), (&backward, &frames[1])] {
        assert_eq!(mask[from.pixel_of(DVec3::new(1.0, 0.0, 0.0))], 0.0, "leaves the shadow");
        assert_eq!(mask[from.pixel_of(DVec3::new(1.2, 0.0, 3.0))], 0.0, "enters the shadow");
        assert_eq!(mask[from.pixel_of(DVec3::new(-2.0, 0.0, -3.0))], 1.0, "far from the shadows");
        assert_eq!(mask[from.pixel_of(DVec3::new(6.0, 0.0, 6.0))], 1.0, "far from the shadows");
        // Every class other than opaque is decided by the class alone.
        for (p, &class) in from.class.iter().enumerate() {
            if class != SurfaceClass::Opaque.code() {
                assert_eq!(mask[p], 1.0, "environment and emitter pixels are reliable");
            }
        }
    }
    let floor = |frame: &Rendered, mask: &[f32]| {
        let pixels: Vec<f32> = (0..mask.len()).filter(|&p| frame.id[p] == FLOOR as u32).map(|p| mask[p]).collect();
        pixels.iter().filter(|&&r| r == 0.0).count() as f64 / pixels.len() as f64
    };
    let unreliable = floor(&frames[0], &forward);
    println!("{light}: unreliable floor fraction {unreliable:.3}");
    assert!(unreliable > 0.0 && unreliable < 0.2, "{unreliable}");
    assert!(frames.iter().all(|f| f.class.contains(&SurfaceClass::Environment.code())), "the sky is in view");
}

#[test]
fn a_moving_shadow_is_unreliable_under_an_area_light() {
    let (_, frames) = box_moves(AREA_LIGHT, &OPAQUE);
    assert!(frames[0].id.contains(&(LIGHT as u32)), "the light is in view");
    assert_shadow_moves(AREA_LIGHT);
}

#[test]
fn a_moving_shadow_is_unreliable_under_a_point_light() {
    assert_shadow_moves(POINT_LIGHT);
}

/// Only the environment lights the floor: beside the box it sees less of the sky (ambient
/// occlusion), which changes when the box leaves.
#[test]
fn a_moving_occluder_under_the_sky_alone_is_unreliable_beside_it() {
    let (scenes, frames) = box_moves(SKY, &OPAQUE);
    let [forward, _] = both_ways(&scenes, &frames);
    assert_eq!(forward[frames[0].pixel_of(DVec3::new(0.8, 0.0, 0.0))], 0.0, "beside the box in K");
    assert_eq!(forward[frames[0].pixel_of(DVec3::new(0.8, 0.0, 3.0))], 0.0, "beside the box in J");
    assert_eq!(forward[frames[0].pixel_of(DVec3::new(-5.0, 0.0, -3.0))], 1.0, "in the open");
}

#[test]
fn specular_and_transmissive_pixels_are_unreliable_whatever_the_light() {
    for class in [SurfaceClass::Specular, SurfaceClass::Transmissive] {
        let classes = [class, SurfaceClass::Opaque, SurfaceClass::Emissive];
        let k = scene(AREA_LIGHT);
        // Nothing moves at all: zero motion, and still the floor's colour is not its own.
        let frames = [Rendered::new(&k, camera(16, 12), &classes), Rendered::new(&k, camera(16, 12), &classes)];
        let [forward, _] = both_ways(&[k.clone(), k], &frames);
        for (p, &id) in frames[0].id.iter().enumerate() {
            let expected = if id == FLOOR as u32 { 0.0 } else { 1.0 };
            assert_eq!(forward[p], expected, "{class:?} pixel {p} (id {id})");
        }
    }
}

/// The camera moves and nothing else: every point keeps its light, whatever the round-off of
/// moving it into the other camera would be.
#[test]
fn camera_motion_alone_leaves_every_opaque_pixel_reliable() {
    let k = scene(AREA_LIGHT);
    let other =
        CameraModel::look_at(DVec3::new(1.0, 7.0, -6.5), DVec3::new(0.5, 0.0, 0.0), DVec3::Y, 65.0, 64, 48).unwrap();
    let frames = [Rendered::new(&k, camera(64, 48), &OPAQUE), Rendered::new(&k, other, &OPAQUE)];
    let [forward, backward] = both_ways(&[k.clone(), k], &frames);
    assert!(forward.iter().chain(&backward).all(|&r| r == 1.0));
}

/// An object that moves where it shadows nothing (under the floor) makes every pair go through
/// the shadow rays, and still no light changes: the still points' sums are exactly equal.
#[test]
fn a_motion_that_shadows_nothing_changes_no_light() {
    let k = moved(&scene(AREA_LIGHT), BOX, DVec3::new(0.0, -5.0, 0.0));
    let j = moved(&k, BOX, DVec3::new(2.0, -5.0, 1.0));
    let frames = [&k, &j].map(|s| Rendered::new(s, camera(48, 32), &OPAQUE));
    let [forward, backward] = both_ways(&[k, j], &frames);
    assert!(forward.iter().chain(&backward).all(|&r| r == 1.0));
}

#[test]
fn a_one_pixel_frame_sees_the_shadow_leave() {
    let look = |target: DVec3| CameraModel::look_at(DVec3::new(0.0, 8.0, -6.0), target, DVec3::Y, 10.0, 1, 1).unwrap();
    let k = scene(AREA_LIGHT);
    let j = moved(&k, BOX, DVec3::new(0.0, 0.5, 3.0));
    for (target, expected) in [(DVec3::new(1.0, 0.0, 0.0), 0.0), (DVec3::new(-2.0, 0.0, -3.0), 1.0)] {
        let frames = [&k, &j].map(|s| Rendered::new(s, look(target), &OPAQUE));
        assert_eq!(frames[0].id, [FLOOR as u32]);
        assert_eq!(both_ways(&[k.clone(), j.clone()], &frames), [vec![expected], vec![expected]], "at {target}");
    }
}

/// A point light exactly at the seen point and an emitter lying in the floor's plane send it
/// no light (no direction, no cosine): finite sums, no NaN, and the pixel stays 0 or 1.
#[test]
fn lights_at_the_point_and_in_its_plane_give_finite_answers() {
    let target = DVec3::new(1.0, 0.0, 0.0);
    let camera = CameraModel::look_at(DVec3::new(0.0, 8.0, -6.0), target, DVec3::Y, 10.0, 1, 1).unwrap();
    let flat_light = r#"{"type": "quad", "emission": [5, 5, 5], "transform": {"position": [3, 0, 0]}}"#;
    for light in [
        r#"{"type": "point", "power": [100, 100, 100], "transform": {"position": [1, 0, 0]}}"#.to_string(),
        flat_light.into(),
    ] {
        let k = scene(&light);
        let j = moved(&k, BOX, DVec3::new(0.0, 0.5, 3.0));
        let frames = [&k, &j].map(|s| Rendered::new(s, camera, &OPAQUE));
        let [forward, backward] = both_ways(&[k, j], &frames);
        assert!(forward.iter().chain(&backward).all(|&r| r == 0.0 || r == 1.0), "{light}: {forward:?} {backward:?}");
    }
}

/// Every pair of three frames against shadow rays traced through one BVH over each frame's whole
/// scene, pixel for pixel; and the same answer on one thread.
#[test]
fn matches_brute_force_over_each_frames_whole_scene_on_any_thread_count() {
    let k = scene(AREA_LIGHT);
    let mut scenes =
        vec![k.clone(), moved(&k, BOX, DVec3::new(0.4, 0.5, 1.0)), moved(&k, BOX, DVec3::new(0.9, 0.5, 2.5))];
    // The light moves too in the last frame: its samples are traced again in full.
    scenes[2].primitives[LIGHT].to_world =
        DMat4::from_translation(DVec3::new(0.2, 0.1, 0.2)) * scenes[2].primitives[LIGHT].to_world;
    let frames: Vec<Rendered> = scenes.iter().map(|s| Rendered::new(s, camera(40, 30), &OPAQUE)).collect();
    let light = VariantLight::new(&scenes).unwrap();
    let mut unreliable = 0;
    for (from, frame) in frames.iter().enumerate() {
        let to: Vec<usize> = (0..3).filter(|&j| j != from).collect();
        let masks = light.reliable(from, &frame.shaded(), &to).unwrap();
        let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        assert_eq!(one_thread.install(|| light.reliable(from, &frame.shaded(), &to).unwrap()), masks);
        for (&j, mask) in to.iter().zip(&masks) {
            assert_eq!(*mask, brute_force(&scenes, frame, from, j), "{from} → {j}");
            unreliable += mask.iter().filter(|&&r| r == 0.0).count();
        }
    }
    assert!(unreliable > 0);
}

/// The definition, traced through `Bvh::for_scene` of each frame with the variant's tolerance.
fn brute_force(scenes: &[Scene], frame: &Rendered, k: usize, j: usize) -> Vec<f32> {
    let epsilon = RELATIVE_EPSILON * scenes.iter().map(|s| s.bounds().diagonal()).fold(0.0, f64::max);
    let bvhs = [Bvh::for_scene(&scenes[k]), Bvh::for_scene(&scenes[j])];
    let samples = [light_samples(&scenes[k]), light_samples(&scenes[j])];
    let light = |f: usize, point: DVec3, normal: DVec3| {
        let origin = point + epsilon * normal;
        lighting(&samples[f], point, normal, epsilon).fold((0.0, 0.0), |(e0, e), (_, s, w)| {
            let blocked = match s.source {
                Source::Point { position, .. } => bvhs[f].occluded_beyond(origin, position, epsilon),
                Source::Direction(d) => bvhs[f].hits_anything(origin, d),
            };
            (e0 + w, if blocked { e } else { e + w })
        })
    };
    let width = frame.camera.width as usize;
    let eye = frame.camera.unproject(0.0, 0.0, 0.0);
    (0..frame.depth.len())
        .map(|p| {
            if frame.class[p] != SurfaceClass::Opaque.code() {
                return 1.0;
            }
            let point =
                frame.camera.unproject((p % width) as f64 + 0.5, (p / width) as f64 + 0.5, f64::from(frame.depth[p]));
            let normal = DVec3::from(frame.normal[p].map(f64::from)).normalize();
            let normal = if normal.dot(eye - point) < 0.0 { -normal } else { normal };
            let id = frame.id[p] as usize;
            let (pose_k, pose_j) = (scenes[k].primitives[id].to_world, scenes[j].primitives[id].to_world);
            let (moved_point, moved_normal) = if pose_k == pose_j {
                (point, normal)
            } else {
                let m = DAffine3::from_mat4(pose_j) * try_inverse(&DAffine3::from_mat4(pose_k)).unwrap();
                (m.transform_point3(point), (m.matrix3.inverse().transpose() * normal).normalize())
            };
            let (before, after) = (light(0, point, normal), light(1, moved_point, moved_normal));
            let changed = (before.1 - after.1).abs() > LIGHTING_CHANGE * f64::max(before.0, after.0);
            if changed {
                0.0
            } else {
                1.0
            }
        })
        .collect()
}

#[test]
fn bad_input_is_refused() {
    let k = scene(AREA_LIGHT);
    let frame = Rendered::new(&k, camera(8, 6), &OPAQUE);
    let light = VariantLight::new(&[k.clone(), k.clone()]).unwrap();
    let err = |frame: ShadedFrame, to: &[usize]| light.reliable(0, &frame, to).unwrap_err().to_string();
    assert!(err(frame.shaded(), &[2]).contains("2-frame variant"));
    let mut bad = frame.shaded();
    let classes = vec![7; frame.class.len()];
    bad.surface_class = &classes;
    assert!(err(bad, &[1]).contains("surface class 7"), "{}", err(bad, &[1]));
    let mut short = frame.shaded();
    short.normal = &frame.normal[1..];
    assert!(err(short, &[1]).contains("normals"));
    let moved_poses: Vec<DMat4> = frame.poses.iter().map(|p| DMat4::from_translation(DVec3::X) * *p).collect();
    let mut other = frame.shaded();
    other.geometry.object_to_world = &moved_poses;
    assert!(err(other, &[1]).contains("poses"));
    assert!(VariantLight::new(&[]).is_err());
}
