//! The `surface_class` of a surface: what kind of first hit it is, by how its colour moves
//! (`docs/dataset-format.md`, "Surface classes and reliable motion"). Geometric motion carries
//! the colour of an opaque surface and of an emitter, not a reflection in metal nor what is
//! seen through glass; the class says which a pixel shows, so that training and evaluation can
//! tell the pixels where the exact flow explains the colour from those where it cannot.
//!
//! One renderer-neutral rule over the scene's BSDFs, so that both backends write the same class
//! for the same surface whatever each renders approximately: each backend only looks up, per
//! shape, the class computed here.

use glam::DVec3;
use quintet_contract::SurfaceClass;

use super::{Bsdf, Material, Texture};

/// The microfacet roughness (α) from which a rough metal counts as opaque rather than as a
/// specular reflector. A GGX lobe is half its peak at tan θ_h ≈ 0.64 α from the mirror
/// direction's half vector, so at α = 0.5 the reflection is blurred over about ±35°: little of
/// the surroundings is recognisable in it, and its colour varies slowly over the surface as a
/// glossy plastic's does. Below it (the kitchen's steel 0.22, aluminium 0.35) the surroundings
/// are seen in the metal and move with the view, not with the surface.
pub const SPECULAR_ROUGHNESS: f64 = 0.5;

/// The class of a surface with `material`: [`SurfaceClass::Emissive`] if it `emits`, else
/// opaque, specular or transmissive by its BSDF.
pub fn surface_class(material: &Material, emits: bool) -> SurfaceClass {
    if emits {
        return SurfaceClass::Emissive;
    }
    match bsdf_kind(&material.bsdf) {
        Kind::Opaque => SurfaceClass::Opaque,
        Kind::Specular => SurfaceClass::Specular,
        Kind::Transmissive => SurfaceClass::Transmissive,
    }
}

/// What a BSDF does to the colour, declared from most to least reliable: a combination of
/// BSDFs takes the greatest (least reliable) of its parts. (The contract's codes are not this
/// order's: emissive, code 4, is decided by the surface, not its BSDF.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Opaque,
    Specular,
    Transmissive,
}

fn bsdf_kind(bsdf: &Bsdf) -> Kind {
    let reflector = |roughness: f64| if roughness < SPECULAR_ROUGHNESS { Kind::Specular } else { Kind::Opaque };
    // As the backends render a textured roughness: a checker's average, a bitmap's 0.5.
    let roughness = |texture: &Texture| texture.as_constant("roughness").0;
    match bsdf {
        Bsdf::Lambert { .. }
        | Bsdf::OrenNayar { .. }
        | Bsdf::Plastic { .. }
        | Bsdf::RoughPlastic { .. }
        | Bsdf::Phong { .. }
        | Bsdf::LambertianFiber { .. }
        | Bsdf::Absorber => Kind::Opaque,
        Bsdf::Conductor { .. } | Bsdf::Mirror { .. } => Kind::Specular,
        Bsdf::RoughConductor { roughness: r, .. } => reflector(roughness(r)),
        Bsdf::RoughWire { roughness: r, .. } => reflector(*r),
        Bsdf::Dielectric { enable_refraction, .. } => {
            if *enable_refraction {
                Kind::Transmissive
            } else {
                Kind::Specular
            }
        }
        Bsdf::RoughDielectric { enable_refraction, roughness: r, .. } => {
            if *enable_refraction {
                Kind::Transmissive
            } else {
                reflector(roughness(r))
            }
        }
        Bsdf::Forward | Bsdf::ThinSheet { .. } | Bsdf::DiffuseTransmission { .. } | Bsdf::Hair { .. } => {
            Kind::Transmissive
        }
        // Where alpha is below 1 the surface lets through what lies behind it.
        Bsdf::Transparency { base, alpha } => {
            let base = bsdf_kind(&base.bsdf);
            if is_everywhere(alpha, 1.0) {
                base
            } else {
                base.max(Kind::Transmissive)
            }
        }
        Bsdf::Mixed { bsdf0, bsdf1, ratio } => {
            let parts = [(bsdf0, !is_everywhere(ratio, 0.0)), (bsdf1, !is_everywhere(ratio, 1.0))];
            parts
                .iter()
                .filter(|(_, weighted)| *weighted)
                .map(|(m, _)| bsdf_kind(&m.bsdf))
                .max()
                .unwrap_or(Kind::Opaque)
        }
        // The clear coat reflects a few per cent, as a plastic's does: the substrate decides.
        Bsdf::SmoothCoat { substrate, .. } | Bsdf::RoughCoat { substrate, .. } => bsdf_kind(&substrate.bsdf),
    }
}

/// Whether `texture` is `value` in every channel everywhere.
fn is_everywhere(texture: &Texture, value: f64) -> bool {
    texture.constant() == Some(DVec3::splat(value))
}

/// A scene for the backends' tests of the classes they pass on: its first surface is a mesh of
/// three triangles with per-triangle materials `[2, 0, 1]` over the slots `[paint, glass,
/// steel]` (classes 1, 3, 2 by slot), its second an emitting glass quad (4), its third the
/// environment.
#[cfg(test)]
pub fn test_scene() -> super::Scene {
    use super::{MaterialSlot, PrimitiveKind, Shape};
    let file = std::env::temp_dir().join(format!("quintet-classes-{}.json", std::process::id()));
    std::fs::write(
        &file,
        r#"{"bsdfs": [{"name": "paint", "type": "lambert"}, {"name": "glass", "type": "dielectric"},
                      {"name": "steel", "type": "rough_conductor", "roughness": 0.2}],
            "primitives": [{"type": "quad", "bsdf": "paint"},
                           {"type": "quad", "bsdf": "glass", "emission": 1.0},
                           {"type": "infinite_sphere", "emission": 1.0}],
            "camera": {"resolution": [4, 4], "transform": {"position": [0, 2, 0], "look_at": [0, 0, 0], "up": [0, 0, 1]}}}"#,
    )
    .unwrap();
    let mut scene = super::load(&file).unwrap();
    std::fs::remove_file(&file).unwrap();
    let mesh = super::mesh::Mesh {
        positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        triangles: vec![[0, 1, 2]; 3],
        materials: Some(vec![2, 0, 1]),
        ..Default::default()
    };
    let PrimitiveKind::Surface(surface) = &mut scene.primitives[0].kind else { panic!("a surface") };
    surface.shape = Shape::Mesh { mesh: std::sync::Arc::new(mesh), smooth: false };
    surface.material = MaterialSlot::PerTriangle(vec![0, 1, 2]);
    scene
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Bitmap, Distribution, Metal};

    fn material(bsdf: Bsdf) -> Material {
        Material { name: String::new(), bsdf, bump: None }
    }

    fn class(bsdf: Bsdf) -> SurfaceClass {
        surface_class(&material(bsdf), false)
    }

    fn grey() -> Texture {
        Texture::Constant(DVec3::splat(0.5))
    }

    fn scalar(v: f64) -> Texture {
        Texture::Constant(DVec3::splat(v))
    }

    fn lambert() -> Bsdf {
        Bsdf::Lambert { albedo: grey() }
    }

    fn metal() -> Metal {
        Metal::Named("Cu".into())
    }

    fn rough_conductor(roughness: Texture) -> Bsdf {
        Bsdf::RoughConductor { albedo: grey(), metal: metal(), distribution: Distribution::Ggx, roughness }
    }

    fn glass() -> Bsdf {
        Bsdf::Dielectric { albedo: grey(), ior: 1.5, enable_refraction: true }
    }

    fn mirror() -> Bsdf {
        Bsdf::Mirror { albedo: grey() }
    }

    fn mixed(bsdf0: Bsdf, bsdf1: Bsdf, ratio: Texture) -> Bsdf {
        Bsdf::Mixed { bsdf0: Box::new(material(bsdf0)), bsdf1: Box::new(material(bsdf1)), ratio }
    }

    fn bitmap() -> Texture {
        Texture::Bitmap(Bitmap { file: "mask.png".into(), clamp: false, gamma_correct: false, interpolate: true })
    }

    #[test]
    fn diffuse_and_glossy_bsdfs_are_opaque() {
        let rough = Bsdf::RoughPlastic {
            albedo: grey(),
            ior: 1.5,
            distribution: Distribution::Ggx,
            roughness: scalar(0.03),
            thickness: 1.0,
            sigma_a: DVec3::ZERO,
        };
        for bsdf in [
            lambert(),
            Bsdf::OrenNayar { albedo: grey(), roughness: scalar(1.0) },
            Bsdf::Plastic { albedo: grey(), ior: 1.5, thickness: 1.0, sigma_a: DVec3::ZERO },
            rough,
            Bsdf::Phong { albedo: grey(), exponent: 64.0, diffuse_ratio: 0.2 },
            Bsdf::LambertianFiber { albedo: grey() },
            Bsdf::Absorber,
        ] {
            assert_eq!(class(bsdf.clone()), SurfaceClass::Opaque, "{bsdf:?}");
        }
    }

    #[test]
    fn metals_are_specular_below_the_roughness_threshold() {
        assert_eq!(class(Bsdf::Conductor { albedo: grey(), metal: metal() }), SurfaceClass::Specular);
        assert_eq!(class(mirror()), SurfaceClass::Specular);
        assert_eq!(class(rough_conductor(scalar(0.22))), SurfaceClass::Specular);
        assert_eq!(class(rough_conductor(scalar(0.49))), SurfaceClass::Specular);
        assert_eq!(class(rough_conductor(scalar(SPECULAR_ROUGHNESS))), SurfaceClass::Opaque);
        // A textured roughness counts as the backends render it: a checker's average, a bitmap 0.5.
        let checker = |on: f64, off: f64| Texture::Checker {
            on: DVec3::splat(on),
            off: DVec3::splat(off),
            res_u: 4.0,
            res_v: 4.0,
        };
        assert_eq!(class(rough_conductor(checker(0.1, 0.3))), SurfaceClass::Specular);
        assert_eq!(class(rough_conductor(checker(0.1, 0.9))), SurfaceClass::Opaque);
        assert_eq!(class(rough_conductor(bitmap())), SurfaceClass::Opaque);
        let wire = |roughness| Bsdf::RoughWire { albedo: grey(), metal: metal(), roughness };
        assert_eq!(class(wire(0.1)), SurfaceClass::Specular);
        assert_eq!(class(wire(0.8)), SurfaceClass::Opaque);
    }

    #[test]
    fn dielectrics_transmit_unless_they_only_reflect() {
        assert_eq!(class(glass()), SurfaceClass::Transmissive);
        assert_eq!(
            class(Bsdf::Dielectric { albedo: grey(), ior: 1.5, enable_refraction: false }),
            SurfaceClass::Specular
        );
        let rough = |roughness: f64, enable_refraction| Bsdf::RoughDielectric {
            albedo: grey(),
            ior: 1.5,
            distribution: Distribution::Beckmann,
            roughness: scalar(roughness),
            enable_refraction,
        };
        assert_eq!(class(rough(0.8, true)), SurfaceClass::Transmissive);
        assert_eq!(class(rough(0.1, false)), SurfaceClass::Specular);
        assert_eq!(class(rough(0.8, false)), SurfaceClass::Opaque);
    }

    #[test]
    fn pass_through_sheets_and_fibres_are_transmissive() {
        for bsdf in [
            Bsdf::Forward,
            Bsdf::ThinSheet {
                albedo: grey(),
                ior: 1.5,
                thickness: 0.5,
                sigma_a: DVec3::ZERO,
                enable_interference: false,
            },
            Bsdf::DiffuseTransmission { albedo: grey() },
            Bsdf::Hair { sigma_a: DVec3::splat(0.5), roughness: 0.1, scale_angle_deg: 2.0 },
        ] {
            assert_eq!(class(bsdf.clone()), SurfaceClass::Transmissive, "{bsdf:?}");
        }
    }

    #[test]
    fn transparency_is_transmissive_unless_its_alpha_is_one_everywhere() {
        let cut_out = |base: Bsdf, alpha| Bsdf::Transparency { base: Box::new(material(base)), alpha };
        assert_eq!(class(cut_out(lambert(), bitmap())), SurfaceClass::Transmissive);
        assert_eq!(class(cut_out(lambert(), scalar(0.5))), SurfaceClass::Transmissive);
        assert_eq!(class(cut_out(mirror(), scalar(0.0))), SurfaceClass::Transmissive);
        assert_eq!(class(cut_out(lambert(), scalar(1.0))), SurfaceClass::Opaque);
        assert_eq!(class(cut_out(mirror(), scalar(1.0))), SurfaceClass::Specular);
    }

    #[test]
    fn mixtures_take_their_least_reliable_weighted_part() {
        assert_eq!(class(mixed(lambert(), mirror(), scalar(0.5))), SurfaceClass::Specular);
        assert_eq!(class(mixed(glass(), mirror(), bitmap())), SurfaceClass::Transmissive);
        assert_eq!(class(mixed(lambert(), lambert(), scalar(0.3))), SurfaceClass::Opaque);
        // A part of weight 0 everywhere is left out: ratio weights bsdf0.
        assert_eq!(class(mixed(lambert(), mirror(), scalar(1.0))), SurfaceClass::Opaque);
        assert_eq!(class(mixed(mirror(), lambert(), scalar(0.0))), SurfaceClass::Opaque);
        assert_eq!(class(mixed(glass(), mirror(), scalar(0.0))), SurfaceClass::Specular);
    }

    #[test]
    fn coats_take_their_substrates_class() {
        let smooth = |substrate: Bsdf| Bsdf::SmoothCoat {
            substrate: Box::new(material(substrate)),
            ior: 1.5,
            thickness: 1.0,
            sigma_a: DVec3::ZERO,
        };
        let rough = |substrate: Bsdf| Bsdf::RoughCoat {
            substrate: Box::new(material(substrate)),
            ior: 1.5,
            thickness: 1.0,
            sigma_a: DVec3::ZERO,
            distribution: Distribution::Ggx,
            roughness: scalar(0.1),
        };
        assert_eq!(class(smooth(lambert())), SurfaceClass::Opaque);
        assert_eq!(class(rough(lambert())), SurfaceClass::Opaque);
        assert_eq!(class(smooth(Bsdf::Conductor { albedo: grey(), metal: metal() })), SurfaceClass::Specular);
        assert_eq!(class(rough(glass())), SurfaceClass::Transmissive);
    }

    #[test]
    fn an_emitter_is_emissive_whatever_its_bsdf() {
        for bsdf in [lambert(), glass(), mirror(), Bsdf::Absorber] {
            assert_eq!(surface_class(&material(bsdf.clone()), true), SurfaceClass::Emissive, "{bsdf:?}");
        }
    }
}
