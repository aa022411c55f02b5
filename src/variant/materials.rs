//! Materials of a variant: each material's albedo and roughness perturbed with the recipe's
//! probability (`materials.perturb_*`), and surfaces given another material of the same kind
//! (`materials.swap_probability`). Recorded under `randomization.materials`.

use serde_json::json;

use super::Drawer;
use crate::scene::{Bsdf, MaterialSlot, PrimitiveKind, Scene, Surface, Texture};
use glam::DVec3;
use rand::RngExt;

impl Drawer<'_> {
    /// A factor in 1 ± `perturb_amount`.
    fn perturb_factor(&mut self) -> f64 {
        let amount = self.recipe.materials.perturb_amount;
        1.0 + self.rng.random_range(-amount..=amount)
    }

    pub(super) fn randomize_materials(&mut self, scene: &mut Scene) {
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
