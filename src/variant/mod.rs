//! Drawing a variant: a static randomization of a scene (camera, field of view, materials,
//! environment, light emission, added lights and objects) plus its motion (one of three
//! camera paths and displaced added objects), and the frames interpolated between the two.
//! A variant is a pure function of (recipe, scene, variant index, seed); the cheap
//! renderer-independent filters run here, before anything renders.
//!
//! One file per thing drawn, each a part of the one `Drawer`: `materials`, `emission`,
//! `environment`, `objects` (added objects and their motion), `lights` (added lights) and
//! `camera` (the camera and its path). This file holds the variant's types, the seed and the
//! draw itself, whose order of calls fixes the random numbers and so every variant.

mod camera;
mod emission;
mod environment;
mod lights;
mod materials;
mod objects;

use std::sync::Arc;

use glam::{DMat4, DVec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use sha2::{Digest, Sha256};

use self::camera::camera_up;
use self::objects::pose_at;
use crate::geometry::{self, Bvh};
use crate::recipe::Recipe;
use crate::scene::{Camera, Scene};

/// Why a variant was not kept, as written to `rejected.jsonl`.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    /// A stable reason code, e.g. `camera_path_crosses_surface`.
    pub reason: &'static str,
    pub details: String,
}

/// Which of the three camera paths a variant follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraPath {
    /// The camera moves; the look-at point stays.
    MoveCamera,
    /// Only the look-at point moves.
    MoveLookAt,
    /// Both move by the same offset.
    MoveBoth,
}

impl CameraPath {
    pub fn name(self) -> &'static str {
        match self {
            CameraPath::MoveCamera => "move_camera",
            CameraPath::MoveLookAt => "move_look_at",
            CameraPath::MoveBoth => "move_both",
        }
    }

    /// The camera's last position and look-at point after `displacement`.
    fn end(self, camera: &Camera, displacement: DVec3) -> (DVec3, DVec3) {
        match self {
            CameraPath::MoveCamera => (camera.position + displacement, camera.look_at),
            CameraPath::MoveLookAt => (camera.position, camera.look_at + displacement),
            CameraPath::MoveBoth => (camera.position + displacement, camera.look_at + displacement),
        }
    }

    fn parse(name: &str) -> CameraPath {
        match name {
            "move_camera" => CameraPath::MoveCamera,
            "move_look_at" => CameraPath::MoveLookAt,
            _ => CameraPath::MoveBoth,
        }
    }
}

/// One frame's poses.
#[derive(Debug, Clone)]
pub struct FramePose {
    /// In [0, 1]: 0 is the static variant, 1 the transformed one.
    pub time: f64,
    pub camera: Camera,
    /// Object to world of every primitive in this frame.
    pub object_to_world: Vec<DMat4>,
}

/// Where a primitive of the variant's scene came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObjectInfo {
    pub name: String,
    /// `scene` or `added`.
    pub source: &'static str,
    pub moving: bool,
}

/// A drawn variant, ready to render.
#[derive(Debug, Clone)]
pub struct Variant {
    /// The randomized scene with added lights and objects, posed as in frame 0.
    pub scene: Scene,
    pub camera_path: CameraPath,
    pub frames: Vec<FramePose>,
    pub objects: Vec<ObjectInfo>,
    /// Everything that was drawn, so the variant can be rebuilt from the sample alone.
    pub randomization: Value,
}

impl Variant {
    /// The scene as frame `k` sees it.
    pub fn frame_scene(&self, k: usize) -> Scene {
        let mut scene = self.scene.clone();
        let pose = &self.frames[k];
        scene.camera = pose.camera;
        for (primitive, to_world) in scene.primitives.iter_mut().zip(&pose.object_to_world) {
            primitive.to_world = *to_world;
        }
        scene
    }
}

/// A scene prepared once for drawing many variants: its BVH and reference values.
pub struct BaseScene {
    pub scene: Scene,
    pub bvh: Arc<Bvh>,
    /// Bounding-box diagonal: the unit of every length in the recipe.
    pub size: f64,
    /// How enclosed the scene's own camera is (a room: 1), the reference for new cameras.
    pub camera_enclosure: f64,
}

/// Directions used to measure how enclosed a point is.
const ENCLOSURE_DIRECTIONS: usize = 64;

impl BaseScene {
    pub fn new(scene: Scene) -> BaseScene {
        let bvh = Bvh::for_scene(&scene);
        let size = scene.bounds().diagonal().max(f64::MIN_POSITIVE);
        let camera_enclosure = bvh.enclosure(scene.camera.position, ENCLOSURE_DIRECTIONS);
        BaseScene { scene, bvh: Arc::new(bvh), size, camera_enclosure }
    }
}

/// The seed of a variant: a hash of (master seed, scene name, variant index), so that every
/// variant can be drawn alone, on any machine, in any order.
pub fn variant_seed(master: u64, scene: &str, index: u32) -> u64 {
    let digest = Sha256::new()
        .chain_update(master.to_le_bytes())
        .chain_update(scene.as_bytes())
        .chain_update(index.to_le_bytes())
        .finalize();
    u64::from_le_bytes(digest[..8].try_into().expect("8 bytes"))
}

/// Draws variant `seed` of `base` under `recipe`, or says why it is rejected.
pub fn draw(base: &BaseScene, recipe: &Recipe, seed: u64) -> Result<Variant, Rejection> {
    Drawer { base, recipe, rng: ChaCha8Rng::seed_from_u64(seed), record: serde_json::Map::new() }.draw()
}

struct Drawer<'a> {
    base: &'a BaseScene,
    recipe: &'a Recipe,
    rng: ChaCha8Rng,
    record: serde_json::Map<String, Value>,
}

fn reject(reason: &'static str, details: impl Into<String>) -> Rejection {
    Rejection { reason, details: details.into() }
}

impl Drawer<'_> {
    fn uniform(&mut self, [lo, hi]: [f64; 2]) -> f64 {
        if lo == hi {
            lo
        } else {
            self.rng.random_range(lo..hi)
        }
    }

    fn count(&mut self, [lo, hi]: [u32; 2]) -> u32 {
        self.rng.random_range(lo..=hi)
    }

    fn normal(&mut self) -> f64 {
        // Box–Muller: two uniforms, one standard normal.
        let u1: f64 = self.rng.random_range(f64::MIN_POSITIVE..1.0);
        let u2: f64 = self.rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    fn unit_vector(&mut self) -> DVec3 {
        let z: f64 = self.rng.random_range(-1.0..1.0);
        let phi: f64 = self.rng.random_range(0.0..std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    fn point_in_bounds(&mut self, margin: f64) -> DVec3 {
        let bounds = self.base.scene.bounds();
        let pick = |rng: &mut ChaCha8Rng, lo: f64, hi: f64| {
            let (lo, hi) = (lo + margin, hi - margin);
            if lo < hi {
                rng.random_range(lo..hi)
            } else {
                (lo + hi) * 0.5
            }
        };
        DVec3::new(
            pick(&mut self.rng, bounds.min.x, bounds.max.x),
            pick(&mut self.rng, bounds.min.y, bounds.max.y),
            pick(&mut self.rng, bounds.min.z, bounds.max.z),
        )
    }

    fn draw(mut self) -> Result<Variant, Rejection> {
        let mut scene = self.base.scene.clone();
        self.randomize_materials(&mut scene);
        self.randomize_emission(&mut scene);
        self.randomize_environment(&mut scene);
        let mut objects: Vec<ObjectInfo> = scene
            .primitives
            .iter()
            .map(|p| ObjectInfo { name: p.name.clone(), source: "scene", moving: false })
            .collect();
        let added = self.add_objects(&mut scene);
        self.add_lights(&mut scene);
        for primitive in &scene.primitives[objects.len()..] {
            objects.push(ObjectInfo { name: primitive.name.clone(), source: "added", moving: false });
        }
        make_names_unique(&mut objects);

        let triangles = geometry::scene_triangles(&scene);
        let bvh = Bvh::for_scene(&scene);
        let (camera, target) = self.camera(&scene, &triangles, &bvh)?;
        let (moves, object_redraws) = self.move_objects(&scene, &added, &bvh);
        for object in &moves {
            objects[object.primitive].moving =
                object.start.translation != object.end.translation || object.start.angle_deg != object.end.angle_deg;
        }
        let (path, displacement, camera_redraws) = self.camera_motion(&scene, &bvh, &camera, target, &moves)?;
        let (end_position, end_look_at) = path.end(&camera, displacement);
        self.record.insert(
            "motion".into(),
            json!({
                "camera_path": path.name(),
                "camera_displacement": displacement.to_array(),
                "end_position": end_position.to_array(),
                "end_look_at": end_look_at.to_array(),
                "objects": moves.iter().map(|m| json!({
                    "name": scene.primitives[m.primitive].name,
                    "translation": (m.end.translation - m.start.translation).to_array(),
                    "rotation_deg": m.end.angle_deg - m.start.angle_deg,
                })).collect::<Vec<_>>(),
            }),
        );
        self.record.insert("redraws".into(), json!({"object_motion": object_redraws, "camera_motion": camera_redraws}));

        let frame_count = self.recipe.frames as usize;
        let frames: Vec<FramePose> = (0..frame_count)
            .map(|k| {
                let t = k as f64 / (frame_count - 1) as f64;
                let position = camera.position.lerp(end_position, t);
                let look_at = camera.look_at.lerp(end_look_at, t);
                let object_to_world = (0..scene.primitives.len()).map(|i| pose_at(&scene, &moves, i, t)).collect();
                FramePose {
                    time: t,
                    camera: Camera { position, look_at, up: camera_up(position, look_at), ..camera },
                    object_to_world,
                }
            })
            .collect();
        Ok(Variant {
            scene: Scene { camera, ..scene },
            camera_path: path,
            frames,
            objects,
            randomization: Value::Object(self.record),
        })
    }

    fn pick(&mut self, options: &[String]) -> String {
        options[self.rng.random_range(0..options.len())].clone()
    }
}

/// Suffixes `#index` to names that occur more than once, so that `object_to_world` can be
/// keyed by name.
fn make_names_unique(objects: &mut [ObjectInfo]) {
    let mut counts = std::collections::BTreeMap::new();
    for object in objects.iter() {
        *counts.entry(object.name.clone()).or_insert(0) += 1;
    }
    for (index, object) in objects.iter_mut().enumerate() {
        if counts[&object.name] > 1 {
            object.name = format!("{}#{index}", object.name);
        }
    }
}
