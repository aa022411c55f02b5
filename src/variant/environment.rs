//! The environment of a variant: each environment map rotated about the vertical, scaled in
//! intensity and perhaps swapped for another map of the recipe (`environment`). Recorded under
//! `randomization.environment`.

use glam::DMat4;
use rand::RngExt;
use serde_json::{json, Value};

use super::Drawer;
use crate::scene::{Environment, PrimitiveKind, Scene, Texture};

impl Drawer<'_> {
    pub(super) fn randomize_environment(&mut self, scene: &mut Scene) {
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
}
