//! Drawing a variant: a static randomization of a scene (camera, field of view, materials,
//! environment, light emission, added lights and objects) plus its motion (one of three
//! camera paths and displaced added objects), and the frames interpolated between the two.
//! A variant is a pure function of (recipe, scene, variant index, seed); the cheap
//! renderer-independent filters run here, before anything renders.

use std::sync::Arc;

use glam::{DMat4, DVec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use sha2::{Digest, Sha256};

use crate::geometry::{self, Bvh, Triangle};
use crate::recipe::Recipe;
use crate::scene::{
    Bsdf, Camera, Distribution, Environment, Lens, Material, MaterialSlot, Metal, Primitive, PrimitiveKind, Scene,
    Shape, Surface, Texture,
};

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

/// An added object's pose parameters, interpolated per frame.
#[derive(Debug, Clone, Copy)]
struct ObjectPose {
    translation: DVec3,
    angle_deg: f64,
    scale: f64,
}

impl ObjectPose {
    fn matrix(&self) -> DMat4 {
        DMat4::from_translation(self.translation)
            * DMat4::from_rotation_y(self.angle_deg.to_radians())
            * DMat4::from_scale(DVec3::splat(self.scale))
    }

    fn lerp(&self, other: &ObjectPose, t: f64) -> ObjectPose {
        ObjectPose {
            translation: self.translation.lerp(other.translation, t),
            angle_deg: self.angle_deg + (other.angle_deg - self.angle_deg) * t,
            scale: self.scale,
        }
    }
}

struct AddedObject {
    primitive: usize,
    start: ObjectPose,
    end: ObjectPose,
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

    /// A factor in 1 ± `perturb_amount`.
    fn perturb_factor(&mut self) -> f64 {
        let amount = self.recipe.materials.perturb_amount;
        1.0 + self.rng.random_range(-amount..=amount)
    }

    fn randomize_materials(&mut self, scene: &mut Scene) {
        let mut record = Vec::new();
        for index in 0..scene.materials.len() {
            if !self.rng.random_bool(self.recipe.materials.perturb_probability) {
                continue;
            }
            let mut changes = serde_json::Map::new();
            let (albedo, roughness) = material_parameters(&mut scene.materials[index].bsdf);
            if let Some(Texture::Constant(c)) = albedo {
                let factors = DVec3::from_array(std::array::from_fn(|_| self.perturb_factor()));
                *c = (*c * factors).clamp(DVec3::ZERO, DVec3::splat(0.95));
                changes.insert("albedo".into(), json!(c.to_array()));
            }
            if let Some(Texture::Constant(r)) = roughness {
                let new = (r.x * self.perturb_factor()).clamp(1e-3, 1.0);
                *r = DVec3::splat(new);
                changes.insert("roughness".into(), json!(new));
            }
            if !changes.is_empty() {
                record.push(json!({"material": scene.materials[index].name, "index": index, "changes": changes}));
            }
        }
        let mut swaps = Vec::new();
        let kinds: Vec<&'static str> = scene.materials.iter().map(|m| crate::inspect::bsdf_type(&m.bsdf)).collect();
        for (index, primitive) in scene.primitives.iter_mut().enumerate() {
            let PrimitiveKind::Surface(Surface { material: MaterialSlot::One(material), emission: None, .. }) =
                &mut primitive.kind
            else {
                continue;
            };
            if !self.rng.random_bool(self.recipe.materials.swap_probability) {
                continue;
            }
            let same_kind: Vec<usize> =
                (0..kinds.len()).filter(|&m| m != *material && kinds[m] == kinds[*material]).collect();
            if same_kind.is_empty() {
                continue;
            }
            let new = same_kind[self.rng.random_range(0..same_kind.len())];
            swaps.push(json!({"primitive": index, "from": *material, "to": new}));
            *material = new;
        }
        self.record.insert("materials".into(), json!({"perturbed": record, "swapped": swaps}));
    }

    fn randomize_emission(&mut self, scene: &mut Scene) {
        let mut record = Vec::new();
        let range = self.recipe.lights.emission_scale;
        for (index, primitive) in scene.primitives.iter_mut().enumerate() {
            let factor = match &mut primitive.kind {
                PrimitiveKind::Surface(Surface { emission: Some(Texture::Constant(c)), .. }) => {
                    let f = self.uniform(range);
                    *c *= f;
                    f
                }
                PrimitiveKind::PointLight { intensity } => {
                    let f = self.uniform(range);
                    *intensity *= f;
                    f
                }
                _ => continue,
            };
            record.push(json!({"primitive": index, "factor": factor}));
        }
        self.record.insert("emission".into(), json!(record));
    }

    fn randomize_environment(&mut self, scene: &mut Scene) {
        let mut record = Vec::new();
        let recipe = self.recipe.environment.clone();
        for (index, primitive) in scene.primitives.iter_mut().enumerate() {
            let PrimitiveKind::Environment(Environment::Map { radiance, scale }) = &mut primitive.kind else {
                continue;
            };
            let angle = if recipe.rotate { self.rng.random_range(0.0..360.0) } else { 0.0 };
            primitive.to_world = DMat4::from_rotation_y(f64::to_radians(angle)) * primitive.to_world;
            let intensity = self.uniform(recipe.intensity);
            *scale *= intensity;
            let mut swapped = Value::Null;
            if !recipe.maps.is_empty() && self.rng.random_bool(recipe.swap_probability) {
                let map = recipe.maps[self.rng.random_range(0..recipe.maps.len())].clone();
                swapped = json!(map);
                *radiance = Texture::Bitmap(crate::scene::Bitmap {
                    file: map,
                    clamp: false,
                    gamma_correct: false,
                    interpolate: true,
                });
            }
            record.push(json!({"primitive": index, "rotation_deg": angle, "intensity": intensity, "map": swapped}));
        }
        self.record.insert("environment".into(), json!(record));
    }

    /// Places procedural objects on upward-facing surfaces without interpenetration.
    fn add_objects(&mut self, scene: &mut Scene) -> Vec<(usize, ObjectPose)> {
        let count = self.count(self.recipe.objects.added);
        let size = self.base.size;
        let mut placed: Vec<(usize, ObjectPose)> = Vec::new();
        let mut placed_triangles: Vec<Triangle> = Vec::new();
        let mut record = Vec::new();
        for k in 0..count {
            let name = self.pick(&self.recipe.objects.library.clone());
            let mesh = Arc::new(crate::objects::mesh(&name).expect("recipe validation checks names"));
            let primitive = scene.primitives.len();
            for _ in 0..self.recipe.objects.attempts {
                let Some(support) = self.surface_point_facing_up() else { continue };
                let pose = ObjectPose {
                    translation: support + DVec3::Y * (1e-4 * size),
                    angle_deg: self.rng.random_range(0.0..360.0),
                    scale: self.rng.random_range(0.5..1.0) * size / 7.0,
                };
                let triangles = mesh_triangles(&mesh, pose.matrix(), primitive as u32);
                let others = Bvh::new(placed_triangles.clone());
                if self.base.bvh.overlaps(&triangles, |_| false) || others.overlaps(&triangles, |_| false) {
                    continue;
                }
                let material = self.random_material(scene);
                scene.primitives.push(Primitive {
                    name: format!("{name}-{k}"),
                    to_world: pose.matrix(),
                    kind: PrimitiveKind::Surface(Surface {
                        shape: Shape::Mesh { mesh: mesh.clone(), smooth: true },
                        material: MaterialSlot::One(material),
                        emission: None,
                        interior: None,
                        exterior: None,
                    }),
                });
                record.push(json!({
                    "name": format!("{name}-{k}"), "object": name, "position": pose.translation.to_array(),
                    "rotation_deg": pose.angle_deg, "scale": pose.scale, "material": material,
                }));
                placed_triangles.extend(triangles);
                placed.push((primitive, pose));
                break;
            }
        }
        self.record.insert("added_objects".into(), json!(record));
        placed
    }

    /// A random point on an upward-facing surface, found by dropping a ray from a random
    /// point in the scene's bounds.
    fn surface_point_facing_up(&mut self) -> Option<DVec3> {
        let start = self.point_in_bounds(0.0);
        let hit = self.base.bvh.intersect(start, DVec3::NEG_Y, f64::INFINITY)?;
        (hit.normal.y.abs() > 0.9).then(|| start + DVec3::NEG_Y * hit.t)
    }

    fn random_material(&mut self, scene: &mut Scene) -> usize {
        let albedo = Texture::Constant(DVec3::new(
            self.rng.random_range(0.05..0.9),
            self.rng.random_range(0.05..0.9),
            self.rng.random_range(0.05..0.9),
        ));
        let roughness = Texture::Constant(DVec3::splat(self.rng.random_range(0.02..0.5)));
        let bsdf = match self.rng.random_range(0..3) {
            0 => Bsdf::Lambert { albedo },
            1 => Bsdf::RoughPlastic {
                albedo,
                ior: 1.5,
                distribution: Distribution::Ggx,
                roughness,
                thickness: 1.0,
                sigma_a: DVec3::ZERO,
            },
            _ => {
                let metals = ["Au", "Cu", "Al", "Cr", "Ag"];
                let metal = Metal::Named(metals[self.rng.random_range(0..metals.len())].into());
                Bsdf::RoughConductor {
                    albedo: Texture::Constant(DVec3::ONE),
                    metal,
                    distribution: Distribution::Ggx,
                    roughness,
                }
            }
        };
        scene.materials.push(Material { name: format!("added-{}", scene.materials.len()), bsdf, bump: None });
        scene.materials.len() - 1
    }

    fn add_lights(&mut self, scene: &mut Scene) {
        let count = self.count(self.recipe.lights.added);
        let size = self.base.size;
        let mut record = Vec::new();
        for k in 0..count {
            for _ in 0..self.recipe.camera.attempts {
                let p = self.point_in_bounds(self.recipe.camera.clearance * size);
                if self.base.bvh.nearest_distance(p, self.recipe.camera.clearance * size).is_some() {
                    continue;
                }
                let intensity = self.uniform(self.recipe.lights.added_intensity) * (size / 4.0).powi(2);
                let tint = DVec3::new(
                    self.rng.random_range(0.8..1.0),
                    self.rng.random_range(0.8..1.0),
                    self.rng.random_range(0.8..1.0),
                );
                scene.primitives.push(Primitive {
                    name: format!("light-{k}"),
                    to_world: DMat4::from_translation(p),
                    kind: PrimitiveKind::PointLight { intensity: tint * intensity },
                });
                record.push(json!({"name": format!("light-{k}"), "position": p.to_array(), "intensity": (tint * intensity).to_array()}));
                break;
            }
        }
        self.record.insert("added_lights".into(), json!(record));
    }

    /// A camera in free space aimed at a visible point on a random object. Returns the
    /// camera and the aimed-at surface point.
    fn camera(
        &mut self,
        scene: &Scene,
        triangles: &[Triangle],
        bvh: &Bvh,
    ) -> Result<(Camera, (usize, DVec3)), Rejection> {
        let size = self.base.size;
        let clearance = self.recipe.camera.clearance * size;
        let surfaces: Vec<usize> = scene.surfaces().map(|(i, _, _)| i).collect();
        if surfaces.is_empty() {
            return Err(reject("no_camera", "the scene has no surfaces to look at"));
        }
        for _ in 0..self.recipe.camera.attempts {
            let position = self.point_in_bounds(clearance);
            if bvh.nearest_distance(position, clearance).is_some() {
                continue;
            }
            if bvh.enclosure(position, ENCLOSURE_DIRECTIONS) < self.base.camera_enclosure - 0.1 {
                continue;
            }
            let object = surfaces[self.rng.random_range(0..surfaces.len())];
            let own: Vec<&Triangle> = triangles.iter().filter(|t| t.primitive as usize == object).collect();
            if own.is_empty() {
                continue;
            }
            let triangle = own[self.rng.random_range(0..own.len())];
            let (mut u, mut v): (f64, f64) = (self.rng.random(), self.rng.random());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let [a, b, c] = triangle.vertices;
            let target = a + (b - a) * u + (c - a) * v;
            let distance = (target - position).length();
            let [lo, hi] = self.recipe.camera.look_distance;
            if distance < lo * size || distance > hi * size || bvh.occluded(position, target) {
                continue;
            }
            let fov_x_deg = self.uniform(self.recipe.camera.fov_deg);
            let camera = Camera {
                position,
                look_at: target,
                up: camera_up(position, target),
                fov_x_deg,
                resolution: (self.recipe.resolution[0], self.recipe.resolution[1]),
                lens: Lens::Pinhole,
            };
            self.record.insert(
                "camera".into(),
                json!({
                    "position": position.to_array(), "look_at": target.to_array(), "fov_x_deg": fov_x_deg,
                    "look_at_object": scene.primitives[object].name, "look_at_primitive": object,
                }),
            );
            return Ok((camera, (object, target)));
        }
        Err(reject(
            "no_camera",
            format!("no free camera position with a visible object in {} attempts", self.recipe.camera.attempts),
        ))
    }

    /// Draws each added object's motion; a motion that takes the object through other
    /// geometry (the scene, or another added object where it stands) is drawn again, up to
    /// `motion.redraws` times, and after that the object stays still: the generator does not
    /// reject a variant for its own dice. Returns the motions and the number of redraws.
    fn move_objects(&mut self, scene: &Scene, added: &[(usize, ObjectPose)], bvh: &Bvh) -> (Vec<AddedObject>, u32) {
        let mut redraws = 0;
        let mut moves = Vec::with_capacity(added.len());
        for &(primitive, start) in added {
            let mut chosen = AddedObject { primitive, start, end: start };
            for attempt in 0..=self.recipe.motion.redraws {
                let candidate = AddedObject { primitive, start, end: self.object_end_pose(start) };
                if !self.interpenetrates(scene, bvh, &candidate) {
                    chosen = candidate;
                    break;
                }
                redraws += u32::from(attempt < self.recipe.motion.redraws);
            }
            moves.push(chosen);
        }
        (moves, redraws)
    }

    fn object_end_pose(&mut self, start: ObjectPose) -> ObjectPose {
        let heading = self.rng.random_range(0.0..std::f64::consts::TAU);
        let distance = self.uniform(self.recipe.motion.object_translation) * self.base.size;
        let turn = self.normal() * self.recipe.motion.object_rotation_deg;
        ObjectPose {
            translation: start.translation + DVec3::new(heading.cos(), 0.0, heading.sin()) * distance,
            angle_deg: start.angle_deg + turn,
            ..start
        }
    }

    /// Whether the object passes through other geometry at any frame of its motion.
    fn interpenetrates(&self, scene: &Scene, bvh: &Bvh, object: &AddedObject) -> bool {
        let frames = self.recipe.frames.max(2);
        let own = object.primitive as u32;
        (0..frames).any(|k| {
            let t = f64::from(k) / f64::from(frames - 1);
            let to_world = object.start.lerp(&object.end, t).matrix();
            bvh.overlaps(&geometry::primitive_triangles(scene, object.primitive, to_world), |p| p == own)
        })
    }

    /// Draws the camera path and its displacement; one that fails a pre-render filter is drawn
    /// again, up to `motion.redraws` times, before the variant is rejected with the last
    /// failure. Returns the path, the displacement and the number of redraws.
    fn camera_motion(
        &mut self,
        scene: &Scene,
        bvh: &Bvh,
        camera: &Camera,
        target: (usize, DVec3),
        moves: &[AddedObject],
    ) -> Result<(CameraPath, DVec3, u32), Rejection> {
        let look_distance = (camera.look_at - camera.position).length();
        let mut failure = None;
        for redraws in 0..=self.recipe.motion.redraws {
            let path = CameraPath::parse(&self.pick(&self.recipe.motion.camera_paths.clone()));
            let displacement =
                self.unit_vector() * self.uniform(self.recipe.motion.camera_displacement) * look_distance;
            match self.check_camera_motion(scene, bvh, camera, path.end(camera, displacement).0, target, moves) {
                Ok(()) => return Ok((path, displacement, redraws)),
                Err(rejection) => failure = Some(rejection),
            }
        }
        Err(failure.expect("at least one draw"))
    }

    /// The pre-render filters of a camera motion: the path, its clearance, and the look-at
    /// point's visibility at the first and last frame.
    fn check_camera_motion(
        &self,
        scene: &Scene,
        bvh: &Bvh,
        camera: &Camera,
        end_position: DVec3,
        (object, point): (usize, DVec3),
        moves: &[AddedObject],
    ) -> Result<(), Rejection> {
        let start = camera.position;
        if start != end_position && bvh.occluded(start, end_position) {
            return Err(reject("camera_path_crosses_surface", "the camera's path passes through a surface"));
        }
        let clearance = self.recipe.camera.clearance * self.base.size;
        let checks = self.recipe.filters.path_checks.max(1);
        for i in 0..=checks {
            let p = start.lerp(end_position, f64::from(i) / f64::from(checks));
            if let Some(d) = bvh.nearest_distance(p, clearance) {
                return Err(reject(
                    "camera_clearance",
                    format!("the camera comes within {d:.4} of a surface (clearance {clearance:.4})"),
                ));
            }
        }
        let local = scene.primitives[object].to_world.inverse().transform_point3(point);
        for (t, position) in [(0.0, start), (1.0, end_position)] {
            let seen = pose_at(scene, moves, object, t).transform_point3(local);
            if bvh.occluded(position, seen) {
                return Err(reject(
                    "look_at_hidden",
                    format!("the look-at object `{}` is hidden at t = {t}", scene.primitives[object].name),
                ));
            }
        }
        Ok(())
    }
}

/// Primitive `index`'s object to world at time `t` of the motion.
fn pose_at(scene: &Scene, moves: &[AddedObject], index: usize, t: f64) -> DMat4 {
    match moves.iter().find(|m| m.primitive == index) {
        Some(m) => m.start.lerp(&m.end, t).matrix(),
        None => scene.primitives[index].to_world,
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

/// A mesh's triangles under `to_world`, for testing a placement before the object exists.
fn mesh_triangles(mesh: &crate::scene::mesh::Mesh, to_world: DMat4, primitive: u32) -> Vec<Triangle> {
    let world: Vec<DVec3> =
        mesh.positions.iter().map(|p| to_world.transform_point3(DVec3::from(p.map(f64::from)))).collect();
    mesh.triangles.iter().map(|t| Triangle { vertices: t.map(|v| world[v as usize]), primitive }).collect()
}

/// World up, unless the view is (nearly) vertical, where world z serves instead.
fn camera_up(position: DVec3, look_at: DVec3) -> DVec3 {
    let forward = (look_at - position).normalize_or_zero();
    let up = if forward.y.abs() > 0.999 { DVec3::Z } else { DVec3::Y };
    (up - forward * forward.dot(up)).normalize()
}

/// The albedo and roughness of a BSDF that variants perturb, where it has them.
fn material_parameters(bsdf: &mut Bsdf) -> (Option<&mut Texture>, Option<&mut Texture>) {
    match bsdf {
        Bsdf::Lambert { albedo }
        | Bsdf::Plastic { albedo, .. }
        | Bsdf::Phong { albedo, .. }
        | Bsdf::LambertianFiber { albedo }
        | Bsdf::DiffuseTransmission { albedo } => (Some(albedo), None),
        Bsdf::OrenNayar { albedo, roughness }
        | Bsdf::RoughPlastic { albedo, roughness, .. }
        | Bsdf::RoughConductor { albedo, roughness, .. } => (Some(albedo), Some(roughness)),
        Bsdf::RoughDielectric { roughness, .. } | Bsdf::RoughCoat { roughness, .. } => (None, Some(roughness)),
        _ => (None, None),
    }
}
