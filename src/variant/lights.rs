//! Added lights of a variant: point lights (`lights.added`) in free space inside the scene's
//! bounds, with an intensity scaled to the scene's size and a slight tint. Recorded under
//! `randomization.added_lights`.

use glam::{DMat4, DVec3};
use rand::RngExt;
use serde_json::json;

use super::Drawer;
use crate::scene::{Primitive, PrimitiveKind, Scene};

impl Drawer<'_> {
    pub(super) fn add_lights(&mut self, scene: &mut Scene) {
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
}
