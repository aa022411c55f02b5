//! One test per type Tungsten registers that quintet reads since issue 21 (the BSDFs
//! `lambertian_fiber`, `rough_wire`, `hair`, `diffuse_transmission`, the `cylinder` primitive,
//! the curves' default BSDF) and for the refusals of the rest; media, cameras and `instances`
//! are tested beside their readers.

use glam::{DMat4, DVec3};

use super::super::model::*;
use super::load_str;

fn only_bsdf(json: &str) -> Bsdf {
    let scene = load_str(&format!(r#"{{"bsdfs": [{json}]}}"#)).unwrap();
    scene.materials[0].bsdf.clone()
}

#[test]
fn fibre_and_translucent_bsdfs_hold_tungstens_parameters() {
    assert_eq!(
        only_bsdf(r#"{"type": "lambertian_fiber", "albedo": 0.3}"#),
        Bsdf::LambertianFiber { albedo: Texture::Constant(DVec3::splat(0.3)) }
    );
    assert_eq!(
        only_bsdf(r#"{"type": "diffuse_transmission", "albedo": [0.1, 0.2, 0.3]}"#),
        Bsdf::DiffuseTransmission { albedo: Texture::Constant(DVec3::new(0.1, 0.2, 0.3)) }
    );
    assert_eq!(
        only_bsdf(r#"{"type": "rough_wire", "material": "Au", "roughness": 0.2}"#),
        Bsdf::RoughWire { albedo: Texture::Constant(DVec3::ONE), metal: Metal::Named("Au".into()), roughness: 0.2 }
    );
    let Bsdf::RoughWire { metal: Metal::Named(cu), roughness, .. } = only_bsdf(r#"{"type": "rough_wire"}"#) else {
        panic!("rough_wire")
    };
    assert_eq!((cu.as_str(), roughness), ("Cu", 0.1), "Tungsten's defaults");
}

#[test]
fn hair_absorbs_by_melanin_unless_sigma_a_is_given() {
    // The hair example scene of Tungsten's repository.
    let Bsdf::Hair { sigma_a, roughness, scale_angle_deg } = only_bsdf(
        r#"{"type": "hair", "albedo": 1, "scale_angle": 2.5, "melanin_ratio": 1, "melanin_concentration": 1.3,
            "roughness": 0.3}"#,
    ) else {
        panic!("hair")
    };
    assert!(sigma_a.abs_diff_eq(1.3 * DVec3::new(0.187, 0.4, 1.05), 1e-12), "all pheomelanin: {sigma_a}");
    assert_eq!((roughness, scale_angle_deg), (0.3, 2.5));
    let Bsdf::Hair { sigma_a, .. } = only_bsdf(r#"{"type": "hair", "sigma_a": [1, 2, 3], "melanin_ratio": 0}"#) else {
        panic!("hair")
    };
    assert_eq!(sigma_a, DVec3::new(1.0, 2.0, 3.0));
    let Bsdf::Hair { sigma_a, roughness, scale_angle_deg } = only_bsdf(r#"{"type": "hair"}"#) else { panic!() };
    let defaults = 0.25 * (DVec3::new(0.419, 0.697, 1.37) + DVec3::new(0.187, 0.4, 1.05)) * 0.5;
    assert!(sigma_a.abs_diff_eq(defaults, 1e-12));
    assert_eq!((roughness, scale_angle_deg), (0.1, 2.0));
}

#[test]
fn curves_without_a_bsdf_get_tungstens_hair() {
    let dir = tempfile::tempdir().unwrap();
    let nodes: Vec<[f32; 4]> = (0..4).map(|i| [0.0, i as f32, 0.0, 0.01]).collect();
    std::fs::write(dir.path().join("c.fiber"), super::super::fiber::tests::fiber_file(&[nodes])).unwrap();
    let file = dir.path().join("scene.json");
    std::fs::write(&file, r#"{"primitives": [{"type": "curves", "file": "c.fiber"}, {"type": "quad"}]}"#).unwrap();
    let scene = super::load(&file).unwrap();
    let material = |i: usize| match &scene.primitives[i].kind {
        PrimitiveKind::Surface(Surface { material: MaterialSlot::One(m), .. }) => scene.materials[*m].bsdf.clone(),
        _ => panic!("surface"),
    };
    assert!(matches!(material(0), Bsdf::Hair { roughness, .. } if roughness == 0.1), "{:?}", material(0));
    assert!(matches!(material(1), Bsdf::Lambert { .. }));
}

#[test]
fn a_cylinder_is_tungstens_round_cylinder_as_a_mesh() {
    let scene = load_str(
        r#"{"primitives": [
            {"type": "cylinder", "power": 10, "transform": {"position": [0, 1, 0], "scale": [1, 4, 3]}},
            {"type": "cylinder", "capped": false}]}"#,
    )
    .unwrap();
    let PrimitiveKind::Surface(surface) = &scene.primitives[0].kind else { panic!() };
    let Shape::Mesh { mesh, smooth: true } = &surface.shape else { panic!("a smooth mesh") };
    assert!(mesh.normals.is_some() && mesh.uvs.is_some());
    // Radius ½ · max(1, 3) = 1.5 whatever the x scale, half-height 2, about (0, 1, 0).
    let m = scene.primitives[0].to_world;
    assert!(m.abs_diff_eq(DMat4::from_translation(DVec3::Y) * DMat4::from_scale(DVec3::new(3.0, 4.0, 3.0)), 1e-12));
    // power / (π · (2πr² + 2πr · 2h)) with r = 1.5, h = 2.
    let area = std::f64::consts::TAU * (1.5 * 1.5 + 1.5 * 4.0);
    let Some(Texture::Constant(radiance)) = surface.emission else { panic!("emits") };
    assert!((radiance.x - 10.0 / (std::f64::consts::PI * area)).abs() < 1e-12);
    let PrimitiveKind::Surface(open) = &scene.primitives[1].kind else { panic!() };
    let Shape::Mesh { mesh: open, .. } = &open.shape else { panic!() };
    assert!(open.triangles.len() < mesh.triangles.len(), "no caps");
}

#[test]
fn refused_primitives_and_textures_say_why_and_what_to_do() {
    for (json, path, says) in [
        (r#"{"primitives": [{"type": "minecraft_map"}]}"#, "primitives[0].type", "Export the map to a mesh"),
        (
            r#"{"primitives": [{"type": "quad", "emission": {"type": "ies", "file": "a.ies"}}]}"#,
            "primitives[0].emission.type",
            "texture type `ies` is not supported by quintet: it is an IES photometric profile",
        ),
        (
            r#"{"bsdfs": [{"type": "lambert", "albedo": {"type": "disk"}}]}"#,
            "bsdfs[0].albedo.type",
            "texture type `disk` is not supported by quintet",
        ),
        (
            r#"{"bsdfs": [{"type": "lambert", "albedo": {"type": "blade"}}]}"#,
            "bsdfs[0].albedo.type",
            "Bake it into a bitmap",
        ),
        (r#"{"integrator": {"type": "metropolis"}}"#, "integrator.type", "unknown integrator type `metropolis`"),
    ] {
        let err = load_str(json).unwrap_err().to_string();
        assert!(err.contains("scene.json") && err.contains(path) && err.contains(says), "{says} at {path} in {err}");
    }
}

#[test]
fn every_integrator_tungsten_registers_is_rendered_with_a_path_tracer() {
    for kind in ["path_tracer", "path_trace", "bidirectional_path_tracer", "reversible_jump_mlt"] {
        let scene = load_str(&format!(r#"{{"integrator": {{"type": "{kind}", "max_bounces": 5}}}}"#)).unwrap();
        assert_eq!(scene.render.max_bounces, Some(5));
        let said = scene.approximations.iter().any(|a| a.message.contains("rendered with a path tracer"));
        assert_eq!(said, !kind.starts_with("path_trace"), "{kind}");
    }
}
