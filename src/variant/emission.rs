//! Light emission of a variant: every emitting surface and point light of the scene scaled
//! by one factor drawn from `lights.emission_scale`. Recorded under `randomization.emission`.

use serde_json::json;

use super::Drawer;
use crate::scene::{PrimitiveKind, Scene, Surface, Texture};

impl Drawer<'_> {
    pub(super) fn randomize_emission(&mut self, scene: &mut Scene) {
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
}
