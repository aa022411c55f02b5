//! `quintet inspect`: a summary of a loaded scene — what it contains and what is approximated.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::scene::surface_class::surface_class;
use crate::scene::{Bsdf, Environment, Lens, PrimitiveKind, Scene, Shape};

/// A readable, multi-line summary of `scene`.
pub fn summary(scene: &Scene) -> String {
    let mut primitives: BTreeMap<&str, usize> = BTreeMap::new();
    let mut emitters: BTreeMap<&str, usize> = BTreeMap::new();
    let mut triangles = 0usize;
    let mut curve_count = 0usize;
    for primitive in &scene.primitives {
        let (kind, emits) = match &primitive.kind {
            PrimitiveKind::Surface(surface) => {
                let kind = match &surface.shape {
                    Shape::Mesh { mesh, .. } => {
                        triangles += mesh.triangles.len();
                        "mesh"
                    }
                    Shape::Quad => "quad",
                    Shape::Cube => "cube",
                    Shape::Sphere => "sphere",
                    Shape::Disk => "disk",
                    Shape::Curves(curves) => {
                        curve_count += curves.curve_ends.len();
                        "curves"
                    }
                };
                (kind, surface.emission.is_some().then_some("area"))
            }
            PrimitiveKind::Environment(env) => {
                let kind = match env {
                    Environment::Map { .. } => "infinite_sphere",
                    Environment::Cap { .. } => "infinite_sphere_cap",
                    Environment::Sky { .. } => "skydome",
                };
                (kind, Some(kind))
            }
            PrimitiveKind::PointLight { .. } => ("point", Some("point")),
        };
        *primitives.entry(kind).or_default() += 1;
        if let Some(emitter) = emits {
            *emitters.entry(emitter).or_default() += 1;
        }
    }
    let mut bsdfs: BTreeMap<&str, usize> = BTreeMap::new();
    let mut classes: BTreeMap<&str, usize> = BTreeMap::new();
    for material in &scene.materials {
        *bsdfs.entry(bsdf_type(&material.bsdf)).or_default() += 1;
        *classes.entry(surface_class(material, false).name()).or_default() += 1;
    }

    let mut out = String::new();
    let c = &scene.camera;
    let _ = writeln!(out, "scene       {} ({})", scene.name, scene.file.display());
    let _ = writeln!(out, "primitives  {} total: {}", scene.primitives.len(), counts(&primitives));
    let _ = writeln!(out, "triangles   {triangles}");
    if curve_count > 0 {
        let _ = writeln!(out, "curves      {curve_count}");
    }
    let _ = writeln!(out, "bsdfs       {} total: {}", scene.materials.len(), counts(&bsdfs));
    let _ = writeln!(out, "classes     {} (the bsdfs' surface_class; an emitter is emissive)", counts(&classes));
    let _ = writeln!(out, "emitters    {} total: {}", emitters.values().sum::<usize>(), counts(&emitters));
    if !scene.media.is_empty() {
        let _ = writeln!(out, "media       {} homogeneous", scene.media.len());
    }
    let lens = match c.lens {
        Lens::Pinhole => "pinhole".to_string(),
        Lens::ThinLens { focus_distance, aperture_radius } => {
            format!("thinlens (focus {focus_distance}, aperture radius {aperture_radius})")
        }
    };
    let _ = writeln!(
        out,
        "camera      {lens}, {}×{}, fov_x {}°, position {:?}, look_at {:?}, up {:?}",
        c.resolution.0,
        c.resolution.1,
        c.fov_x_deg,
        c.position.to_array(),
        c.look_at.to_array(),
        c.up.to_array()
    );
    let max_bounces = scene.render.max_bounces.map_or("unlimited".to_string(), |b| b.to_string());
    let _ = writeln!(out, "render      {} spp, max_bounces {max_bounces}", scene.render.spp);
    let _ = writeln!(out, "approximations {}", scene.approximations.len());
    for a in &scene.approximations {
        let _ = writeln!(out, "  - {}: {}", a.object, a.message);
    }
    out
}

fn counts(map: &BTreeMap<&str, usize>) -> String {
    if map.is_empty() {
        return "none".into();
    }
    map.iter().map(|(k, v)| format!("{v} {k}")).collect::<Vec<_>>().join(", ")
}

/// Tungsten's name for a BSDF's type.
pub fn bsdf_type(bsdf: &Bsdf) -> &'static str {
    match bsdf {
        Bsdf::Lambert { .. } => "lambert",
        Bsdf::OrenNayar { .. } => "oren_nayar",
        Bsdf::Plastic { .. } => "plastic",
        Bsdf::RoughPlastic { .. } => "rough_plastic",
        Bsdf::Conductor { .. } => "conductor",
        Bsdf::RoughConductor { .. } => "rough_conductor",
        Bsdf::Dielectric { .. } => "dielectric",
        Bsdf::RoughDielectric { .. } => "rough_dielectric",
        Bsdf::Mirror { .. } => "mirror",
        Bsdf::Forward => "forward",
        Bsdf::Absorber => "null (absorber)",
        Bsdf::Transparency { .. } => "transparency",
        Bsdf::Mixed { .. } => "mixed",
        Bsdf::ThinSheet { .. } => "thinsheet",
        Bsdf::SmoothCoat { .. } => "smooth_coat",
        Bsdf::RoughCoat { .. } => "rough_coat",
        Bsdf::Phong { .. } => "phong",
        Bsdf::LambertianFiber { .. } => "lambertian_fiber",
        Bsdf::RoughWire { .. } => "rough_wire",
        Bsdf::Hair { .. } => "hair",
        Bsdf::DiffuseTransmission { .. } => "diffuse_transmission",
    }
}

#[cfg(test)]
mod tests {
    /// Counted as the primitives they are (the cylinders become meshes when loaded).
    #[test]
    fn a_summary_counts_every_primitive() {
        let scene = crate::scene::tungsten::load_str(
            r#"{"primitives": [
                {"type": "cylinder", "power": 10, "transform": {"position": [0, 1, 0], "scale": [1, 4, 3]}},
                {"type": "cylinder", "capped": false}]}"#,
        )
        .unwrap();
        let summary = super::summary(&scene);
        assert!(summary.contains("primitives  2 total"), "{summary}");
    }

    #[test]
    fn a_summary_counts_the_bsdfs_by_surface_class() {
        let scene = crate::scene::tungsten::load_str(
            r#"{"bsdfs": [{"name": "glass", "type": "dielectric"}, {"name": "paint", "type": "lambert"},
                          {"name": "chalk", "type": "lambert"}],
                "primitives": [{"type": "quad", "bsdf": "glass"}, {"type": "quad", "bsdf": "paint"},
                               {"type": "quad", "bsdf": "chalk"}]}"#,
        )
        .unwrap();
        let summary = super::summary(&scene);
        assert!(summary.contains("classes     2 opaque, 1 transmissive"), "{summary}");
    }
}
