//! Added objects of a variant: procedural meshes (`objects.library`) placed on upward-facing
//! surfaces without interpenetration, each with a random material, and their motion — a
//! displacement and turn per object, redrawn while it would pass through other geometry.
//! Recorded under `randomization.added_objects` and `randomization.motion.objects`.

use std::sync::Arc;

use glam::{DMat4, DVec3};
use rand::RngExt;
use serde_json::json;

use super::Drawer;
use crate::geometry::{self, Bvh, Triangle};
use crate::scene::{
    Bsdf, Distribution, Material, MaterialSlot, Metal, Primitive, PrimitiveKind, Scene, Shape, Surface, Texture,
};

/// An added object's pose parameters, interpolated per frame.
#[derive(Debug, Clone, Copy)]
pub(super) struct ObjectPose {
    pub(super) translation: DVec3,
    pub(super) angle_deg: f64,
    pub(super) scale: f64,
}

impl ObjectPose {
    pub(super) fn matrix(&self) -> DMat4 {
        DMat4::from_translation(self.translation)
            * DMat4::from_rotation_y(self.angle_deg.to_radians())
            * DMat4::from_scale(DVec3::splat(self.scale))
    }

    pub(super) fn lerp(&self, other: &ObjectPose, t: f64) -> ObjectPose {
        ObjectPose {
            translation: self.translation.lerp(other.translation, t),
            angle_deg: self.angle_deg + (other.angle_deg - self.angle_deg) * t,
            scale: self.scale,
        }
    }
}

pub(super) struct AddedObject {
    pub(super) primitive: usize,
    pub(super) start: ObjectPose,
    pub(super) end: ObjectPose,
}

impl Drawer<'_> {
    /// Places procedural objects on upward-facing surfaces without interpenetration.
    pub(super) fn add_objects(&mut self, scene: &mut Scene) -> Vec<(usize, ObjectPose)> {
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

    /// Draws each added object's motion; a motion that takes the object through other
    /// geometry (the scene, or another added object where it stands) is drawn again, up to
    /// `motion.redraws` times, and after that the object stays still: the generator does not
    /// reject a variant for its own dice. Returns the motions and the number of redraws.
    pub(super) fn move_objects(
        &mut self,
        scene: &Scene,
        added: &[(usize, ObjectPose)],
        bvh: &Bvh,
    ) -> (Vec<AddedObject>, u32) {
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
}

/// Primitive `index`'s object to world at time `t` of the motion.
pub(super) fn pose_at(scene: &Scene, moves: &[AddedObject], index: usize, t: f64) -> DMat4 {
    match moves.iter().find(|m| m.primitive == index) {
        Some(m) => m.start.lerp(&m.end, t).matrix(),
        None => scene.primitives[index].to_world,
    }
}

/// A mesh's triangles under `to_world`, for testing a placement before the object exists.
fn mesh_triangles(mesh: &crate::scene::mesh::Mesh, to_world: DMat4, primitive: u32) -> Vec<Triangle> {
    let world: Vec<DVec3> =
        mesh.positions.iter().map(|p| to_world.transform_point3(DVec3::from(p.map(f64::from)))).collect();
    mesh.triangles.iter().map(|t| Triangle { vertices: t.map(|v| world[v as usize]), primitive }).collect()
}
