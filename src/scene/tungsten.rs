//! Reading a Tungsten scene file into a [`Scene`], the way Tungsten reads it.
//!
//! Field names, defaults and conversions follow Tungsten's own source, summarised in
//! `docs/tungsten-format.md`. Parsing only reads: it never renders and never writes.
//! Every missing mesh or texture is collected and reported at once, before anything loads
//! further downstream.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use glam::{DMat3, DMat4, DVec3};

use super::json::{self, Value};
use super::mesh::Mesh;
use super::model::*;
use super::node::{Error, Node, ReadKeys};
use super::{cylinder, fiber, refused, transform};

mod camera;
mod instances;
mod media;
mod settings;
#[cfg(test)]
mod tests;

/// Loads a Tungsten scene file and everything it references.
pub fn load(file: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(file).with_context(|| format!("cannot read scene file {}", file.display()))?;
    let value = json::parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let mut loader = Loader::new(file);
    let read = ReadKeys::default();
    let mut scene = loader.scene(Node::root(&value, file, &read))?;
    scene.approximations.extend(unread_keys(read.unread(&value)));
    if !scene.primitives.iter().any(|p| p.emits()) {
        scene.approximations.push(Approximation {
            object: "scene".into(),
            message: "no emitter and no environment: every frame renders black".into(),
        });
    }
    if !loader.missing.is_empty() {
        let list: Vec<String> =
            loader.missing.iter().map(|(path, at)| format!("  {} (at `{at}`)", path.display())).collect();
        bail!(
            "{}: {} referenced file(s) are missing:\n{}\nPut them next to the scene (paths are relative to its folder) or fix the paths.",
            file.display(),
            list.len(),
            list.join("\n")
        );
    }
    Ok(scene)
}

/// Loads a scene from JSON text written to a temporary `scene.json` (for tests of the reader).
#[cfg(test)]
pub(crate) fn load_str(json: &str) -> Result<Scene> {
    let dir = tempfile::tempdir()?;
    let file = dir.path().join("scene.json");
    std::fs::write(&file, json)?;
    load(&file)
}

/// The scene's short name: its folder's name for `scene.json`-style files, else the stem.
pub fn scene_name(file: &Path) -> String {
    let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
    let folder = file.parent().and_then(|p| p.file_name()).and_then(|s| s.to_str());
    match folder {
        Some(folder) if stem == "scene" || stem == folder => folder.to_string(),
        _ => stem.to_string(),
    }
}

struct Loader {
    file: PathBuf,
    dir: PathBuf,
    materials: Vec<Material>,
    /// Named top-level BSDFs, name → index into `materials`.
    named_bsdfs: BTreeMap<String, usize>,
    /// Named top-level media, name → index into `media`.
    named_media: BTreeMap<String, usize>,
    media: Vec<Medium>,
    approximations: Vec<Approximation>,
    /// Referenced files that do not exist, with the JSON path that names them.
    missing: Vec<(PathBuf, String)>,
    meshes: BTreeMap<PathBuf, Arc<Mesh>>,
    /// The tessellated cylinder, open (false) and capped (true), made once.
    cylinders: BTreeMap<bool, Arc<Mesh>>,
    default_material: Option<usize>,
}

impl Loader {
    fn new(file: &Path) -> Self {
        Loader {
            file: file.to_path_buf(),
            dir: file.parent().map(Path::to_path_buf).unwrap_or_default(),
            materials: Vec::new(),
            named_bsdfs: BTreeMap::new(),
            named_media: BTreeMap::new(),
            media: Vec::new(),
            approximations: Vec::new(),
            missing: Vec::new(),
            meshes: BTreeMap::new(),
            cylinders: BTreeMap::new(),
            default_material: None,
        }
    }

    fn approximate(&mut self, node: &Node<'_>, object: &str, message: impl Into<String>) {
        let approximation = Approximation { object: format!("{object} (`{}`)", node.path()), message: message.into() };
        if !self.approximations.contains(&approximation) {
            self.approximations.push(approximation);
        }
    }

    /// Resolves a path relative to the scene's folder and checks that it exists.
    fn referenced_file(&mut self, node: &Node<'_>) -> Result<PathBuf, Error> {
        let path = self.dir.join(node.as_str()?);
        if !path.is_file() {
            self.missing.push((path.clone(), node.path()));
        }
        Ok(path)
    }

    fn scene(&mut self, root: Node<'_>) -> Result<Scene, Error> {
        root.with("media", |media| {
            media.each(|m| {
                let medium = self.medium(m)?;
                if medium.name.is_empty() {
                    return Err(m.error("a medium needs a `name` to be referred to"));
                }
                self.named_media.insert(medium.name.clone(), self.media.len());
                self.media.push(medium);
                Ok(())
            })
        })?;
        root.with("bsdfs", |bsdfs| {
            bsdfs.each(|b| {
                let material = self.bsdf(b)?;
                let index = self.push_material(material.clone());
                if !material.name.is_empty() {
                    self.named_bsdfs.insert(material.name, index);
                }
                Ok(())
            })
        })?;
        let primitives = root
            .with("primitives", |p| p.each(|prim| self.primitives(prim)))?
            .unwrap_or_default()
            .into_iter()
            .flatten()
            .collect();
        let camera_medium = root.with("camera", |c| c.with("medium", |m| self.medium_ref(m)))?.flatten();
        let camera = root.with("camera", |c| self.camera(c))?.map_or_else(default_camera, Ok)?;
        self.audit_settings(&root)?;
        let render = RenderSettings {
            spp: root.with("renderer", |r| r.get_or("spp", 32, |n| whole_number(n, 1)))?.unwrap_or(32),
            max_bounces: root.with("integrator", |i| self.integrator(i))?.unwrap_or(Some(64)),
            filter: root
                .with("camera", |c| c.get_or("reconstruction_filter", PixelFilter::Tent, pixel_filter))?
                .unwrap_or(PixelFilter::Tent),
            stratified: root.with("renderer", |r| r.bool_or("stratified_sampler", true))?.unwrap_or(true),
        };
        let media = std::mem::take(&mut self.media);
        Ok(Scene {
            name: scene_name(&self.file),
            file: self.file.clone(),
            camera,
            primitives,
            materials: std::mem::take(&mut self.materials),
            render,
            approximations: std::mem::take(&mut self.approximations),
            media,
            camera_medium,
        })
    }

    /// `max_bounces`; every integrator Tungsten registers is rendered with a path tracer, which
    /// converges to the same image (the photon maps to it in the limit of their radius).
    fn integrator(&mut self, node: Node<'_>) -> Result<Option<u32>, Error> {
        const OTHERS: [&str; 7] = [
            "light_tracer",
            "photon_map",
            "progressive_photon_map",
            "bidirectional_path_tracer",
            "kelemen_mlt",
            "multiplexed_mlt",
            "reversible_jump_mlt",
        ];
        let kind = node.get_or("type", "path_tracer".to_string(), |n| n.as_str().map(str::to_owned))?;
        match kind.as_str() {
            // `path_trace` is the name of older versions.
            "path_tracer" | "path_trace" => {}
            other if OTHERS.contains(&other) => {
                self.approximate(&node, "integrator", format!("`{kind}` is rendered with a path tracer"))
            }
            other => {
                return Err(unsupported_type(
                    &node,
                    "integrator",
                    other,
                    &format!("path_tracer, {}", OTHERS.join(", ")),
                ))
            }
        }
        Ok(Some(node.get_or("max_bounces", 64, |n| whole_number(n, 0))?))
    }

    fn push_material(&mut self, material: Material) -> usize {
        self.materials.push(material);
        self.materials.len() - 1
    }

    /// A BSDF field: a name from `bsdfs`, or an inline object.
    fn bsdf_ref(&mut self, node: Node<'_>, object: &str) -> Result<usize, Error> {
        match node.value {
            Value::String(name) => match self.named_bsdfs.get(name) {
                Some(&index) => Ok(index),
                None => {
                    self.approximate(
                        &node,
                        object,
                        format!(
                            "bsdf `{name}` names no entry of `bsdfs`: Tungsten refuses such a file (\"Unable to find an \
                             object with name '{name}'\"); quintet renders it as Tungsten's `null` type, a black absorber"
                        ),
                    );
                    Ok(self.push_material(Material { name: name.clone(), bsdf: Bsdf::Absorber, bump: None }))
                }
            },
            Value::Object(_) => {
                let material = self.bsdf(node)?;
                Ok(self.push_material(material))
            }
            _ => Err(node.error("expected a BSDF: the name of an entry of `bsdfs`, or an object with a `type`")),
        }
    }

    /// A nested BSDF (substrate, mixed components, transparency base), by value.
    fn nested_bsdf(
        &mut self,
        node: Node<'_>,
        key: &str,
        default: impl FnOnce() -> Material,
    ) -> Result<Box<Material>, Error> {
        let index = match node.with(key, |n| self.bsdf_ref(n, key))? {
            Some(index) => index,
            None => return Ok(Box::new(default())),
        };
        Ok(Box::new(self.materials[index].clone()))
    }

    fn bsdf(&mut self, node: Node<'_>) -> Result<Material, Error> {
        let kind = node.str_required("type")?;
        let name = node.get_or("name", String::new(), |n| n.as_str().map(str::to_owned))?;
        let albedo = self.texture_or(node, "albedo", 1.0)?;
        let ior = |default| node.f64_or("ior", default);
        let distribution = || distribution(node);
        let thickness = node.f64_or("thickness", 1.0)?;
        let sigma_a = node.vec3_or("sigma_a", DVec3::ZERO)?;
        let bsdf = match kind.as_str() {
            "lambert" => Bsdf::Lambert { albedo },
            "oren_nayar" => Bsdf::OrenNayar { albedo, roughness: self.texture_or(node, "roughness", 1.0)? },
            "plastic" => Bsdf::Plastic { albedo, ior: ior(1.5)?, thickness, sigma_a },
            "rough_plastic" => Bsdf::RoughPlastic {
                albedo,
                ior: ior(1.5)?,
                distribution: distribution()?,
                roughness: self.texture_or(node, "roughness", 0.02)?,
                thickness,
                sigma_a,
            },
            "conductor" => Bsdf::Conductor { albedo, metal: metal(node)? },
            "rough_conductor" => Bsdf::RoughConductor {
                albedo,
                metal: metal(node)?,
                distribution: distribution()?,
                roughness: self.texture_or(node, "roughness", 0.1)?,
            },
            "dielectric" => {
                Bsdf::Dielectric { albedo, ior: ior(1.5)?, enable_refraction: node.bool_or("enable_refraction", true)? }
            }
            "rough_dielectric" => Bsdf::RoughDielectric {
                albedo,
                ior: ior(1.5)?,
                distribution: distribution()?,
                roughness: self.texture_or(node, "roughness", 0.1)?,
                enable_refraction: node.bool_or("enable_refraction", true)?,
            },
            "mirror" => Bsdf::Mirror { albedo },
            "null" => Bsdf::Absorber,
            "forward" => Bsdf::Forward,
            "transparency" => Bsdf::Transparency {
                base: self.nested_bsdf(node, "base", default_lambert)?,
                alpha: self.texture_or(node, "alpha", 1.0)?,
            },
            "mixed" => {
                for key in ["bsdf0", "bsdf1"] {
                    if !node.has(key) {
                        return Err(node.missing(key, "a `mixed` BSDF needs both `bsdf0` and `bsdf1`"));
                    }
                }
                Bsdf::Mixed {
                    bsdf0: self.nested_bsdf(node, "bsdf0", default_lambert)?,
                    bsdf1: self.nested_bsdf(node, "bsdf1", default_lambert)?,
                    ratio: self.texture_or(node, "ratio", 0.5)?,
                }
            }
            "thinsheet" => Bsdf::ThinSheet {
                albedo,
                ior: ior(1.5)?,
                thickness: node.f64_or("thickness", 0.5)?,
                sigma_a,
                enable_interference: node.bool_or("enable_interference", false)?,
            },
            "smooth_coat" => Bsdf::SmoothCoat {
                substrate: self.nested_bsdf(node, "substrate", default_substrate)?,
                ior: ior(1.3)?,
                thickness,
                sigma_a,
            },
            "rough_coat" => Bsdf::RoughCoat {
                substrate: self.nested_bsdf(node, "substrate", default_substrate)?,
                ior: ior(1.3)?,
                thickness,
                sigma_a,
                distribution: distribution()?,
                roughness: self.texture_or(node, "roughness", 0.02)?,
            },
            "phong" => Bsdf::Phong {
                albedo,
                exponent: node.f64_or("exponent", 64.0)?,
                diffuse_ratio: node.f64_or("diffuse_ratio", 0.2)?,
            },
            "lambertian_fiber" => Bsdf::LambertianFiber { albedo },
            "rough_wire" => Bsdf::RoughWire { albedo, metal: metal(node)?, roughness: node.f64_or("roughness", 0.1)? },
            "hair" => hair(node)?,
            "diffuse_transmission" => Bsdf::DiffuseTransmission { albedo },
            other => {
                return Err(unsupported_type(
                    &node,
                    "BSDF",
                    other,
                    "lambert, oren_nayar, plastic, rough_plastic, conductor, rough_conductor, dielectric, \
                     rough_dielectric, mirror, null, forward, transparency, mixed, thinsheet, smooth_coat, rough_coat, \
                     phong, lambertian_fiber, rough_wire, hair, diffuse_transmission",
                ))
            }
        };
        let bump = node.with("bump", |n| self.texture(n))?.map(|t| (t, 1.0));
        if let Some(rate) = ior_out_of_range(&bsdf) {
            return Err(node.error(format!("`ior` {rate} must be positive and finite")));
        }
        Ok(Material { name, bsdf, bump })
    }

    fn texture_or(&mut self, node: Node<'_>, key: &str, default: f64) -> Result<Texture, Error> {
        Ok(node.with(key, |n| self.texture(n))?.unwrap_or(Texture::Constant(DVec3::splat(default))))
    }

    /// A texture: a number, an RGB triple, a bitmap file name, or an object with a `type`.
    fn texture(&mut self, node: Node<'_>) -> Result<Texture, Error> {
        match node.value {
            Value::Number(_) | Value::Array(_) => Ok(Texture::Constant(node.as_vec3()?)),
            Value::String(_) => {
                let file = self.referenced_file(&node)?;
                Ok(Texture::Bitmap(Bitmap { file, clamp: false, gamma_correct: true, interpolate: true }))
            }
            Value::Object(_) => {
                let kind = node.str_required("type")?;
                match kind.as_str() {
                    "constant" => Ok(Texture::Constant(node.vec3_or("value", DVec3::ZERO)?)),
                    "checker" => Ok(Texture::Checker {
                        on: node.vec3_or("on_color", DVec3::splat(0.8))?,
                        off: node.vec3_or("off_color", DVec3::splat(0.2))?,
                        res_u: node.f64_or("res_u", 20.0)?,
                        res_v: node.f64_or("res_v", 20.0)?,
                    }),
                    "bitmap" => {
                        let file = node
                            .with("file", |f| self.referenced_file(&f))?
                            .ok_or_else(|| node.missing("file", "a bitmap texture needs a file"))?;
                        let scale = node.f64_or("scale", 1.0)?;
                        if scale != 1.0 {
                            self.approximate(&node, "bitmap texture", format!("`scale` {scale} is ignored"));
                        }
                        Ok(Texture::Bitmap(Bitmap {
                            file,
                            clamp: node.bool_or("clamp", false)?,
                            gamma_correct: node.bool_or("gamma_correct", true)?,
                            interpolate: node.bool_or("interpolate", true)?,
                        }))
                    }
                    other => Err(unsupported_type(&node, "texture", other, "constant, checker, bitmap")),
                }
            }
            _ => Err(node.error("expected a texture: a number, [r, g, b], a file name or an object with a `type`")),
        }
    }

    fn medium_ref(&mut self, node: Node<'_>) -> Result<usize, Error> {
        match node.value {
            Value::String(name) => self
                .named_media
                .get(name)
                .copied()
                .ok_or_else(|| node.error(format!("no medium named `{name}` in `media`"))),
            Value::Object(_) => {
                let medium = self.medium(node)?;
                self.media.push(medium);
                Ok(self.media.len() - 1)
            }
            _ => Err(node.error("expected a medium: the name of an entry of `media`, or an object")),
        }
    }

    /// One entry of `primitives`: one primitive, or the copies of an `instances` entry.
    fn primitives(&mut self, node: Node<'_>) -> Result<Vec<Primitive>, Error> {
        if node.str_required("type")? != "instances" {
            return Ok(vec![self.primitive(node)?]);
        }
        let name = node.get_or("name", format!("instances {}", node.path()), |n| n.as_str().map(str::to_owned))?;
        self.instances(node, &name)
    }

    fn primitive(&mut self, node: Node<'_>) -> Result<Primitive, Error> {
        let kind = node.str_required("type")?;
        let index = node.path();
        let mut to_world = node.with("transform", transform::parse)?.unwrap_or(DMat4::IDENTITY);
        let file_label = node.with("file", |f| f.as_str().map(|s| s.to_string()))?;
        let name = match node.with("name", |n| n.as_str().map(str::to_owned))? {
            Some(name) if !name.is_empty() => name,
            _ => match &file_label {
                Some(file) => format!("{kind} {file}"),
                None => format!("{kind} {index}"),
            },
        };
        let emission = self.emission(node, &name, &kind, to_world)?;
        if kind == "cylinder" {
            to_world = cylinder::to_world(to_world);
        }
        let kind = match kind.as_str() {
            "mesh" | "quad" | "cube" | "sphere" | "disk" | "curves" | "cylinder" => {
                PrimitiveKind::Surface(self.surface(node, &name, &kind, emission)?)
            }
            "infinite_sphere" => PrimitiveKind::Environment(Environment::Map {
                radiance: emission.unwrap_or(Texture::Constant(DVec3::ZERO)),
                scale: 1.0,
            }),
            "infinite_sphere_cap" => {
                let radiance = match emission {
                    None => DVec3::ZERO,
                    Some(Texture::Constant(c)) => c,
                    Some(_) => return Err(node.error("`infinite_sphere_cap` needs a constant `emission` or `power`")),
                };
                PrimitiveKind::Environment(Environment::Cap {
                    radiance,
                    cap_angle_deg: node.f64_or("cap_angle", 10.0)?,
                })
            }
            "skydome" => {
                // `sample` (importance sampling of the sky, on by default) changes only the
                // noise: both renderers sample their skies.
                node.bool_or("sample", true)?;
                PrimitiveKind::Environment(Environment::Sky {
                    turbidity: node.f64_or("turbidity", 3.0)?,
                    intensity: node.f64_or("intensity", 2.0)?,
                    temperature: node.f64_or("temperature", 5777.0)?,
                    gamma_scale: node.f64_or("gamma_scale", 1.0)?,
                })
            }
            "point" => match emission {
                None => PrimitiveKind::PointLight { intensity: DVec3::ZERO },
                Some(Texture::Constant(intensity)) => PrimitiveKind::PointLight { intensity },
                Some(_) => return Err(node.error("a `point` light needs a constant `emission` or `power`")),
            },
            other => {
                return Err(unsupported_type(
                    &node,
                    "primitive",
                    other,
                    "mesh, quad, cube, sphere, disk, cylinder, curves, instances, infinite_sphere, \
                     infinite_sphere_cap, skydome, point",
                ))
            }
        };
        Ok(Primitive { name, to_world, kind })
    }

    /// `emission` (radiance), or `power` converted to radiance as Tungsten does.
    fn emission(&mut self, node: Node<'_>, name: &str, kind: &str, to_world: DMat4) -> Result<Option<Texture>, Error> {
        let Some(power) = node.with("power", |n| self.texture(n))? else {
            return node.with("emission", |n| self.texture(n));
        };
        let Texture::Constant(power) = power else {
            return Err(node.error("`power` must be a constant (a number or [r, g, b]); use `emission` for textures"));
        };
        let factor = match kind {
            "infinite_sphere" | "point" | "skydome" => 1.0 / (4.0 * std::f64::consts::PI),
            "infinite_sphere_cap" => {
                let cap = node.f64_or("cap_angle", 10.0)?.to_radians();
                1.0 / (2.0 * std::f64::consts::PI * (1.0 - cap.cos()))
            }
            _ => {
                let area = self.world_area(node, kind, to_world)?;
                if area.is_nan() || area <= 0.0 {
                    return Err(node.error(format!("`{name}` has zero area, so its `power` has no radiance")));
                }
                1.0 / (std::f64::consts::PI * area)
            }
        };
        Ok(Some(Texture::Constant(power * factor)))
    }

    /// World-space surface area, for converting power to radiance.
    fn world_area(&mut self, node: Node<'_>, kind: &str, m: DMat4) -> Result<f64, Error> {
        let col = |i: usize| DMat3::from_mat4(m).col(i);
        Ok(match kind {
            "quad" => col(2).cross(col(0)).length(),
            "cube" => {
                let h = DVec3::new(col(0).length(), col(1).length(), col(2).length()) * 0.5;
                8.0 * (h.y * h.z + h.z * h.x + h.x * h.y)
            }
            "sphere" => {
                let r = col(0).length().max(col(1).length()).max(col(2).length());
                4.0 * std::f64::consts::PI * r * r
            }
            "disk" => {
                let r = col(0).length().max(col(2).length());
                std::f64::consts::PI * r * r
            }
            "cylinder" => cylinder::power_area(m),
            "mesh" => {
                let mesh =
                    node.with("file", |f| self.mesh(f))?.ok_or_else(|| node.missing("file", "a mesh needs a file"))?;
                mesh.area(|p| m.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)))
            }
            _ => return Err(node.error(format!("`power` is not supported on `{kind}`; use `emission`"))),
        })
    }

    /// Loads a mesh once per file.
    fn mesh(&mut self, node: Node<'_>) -> Result<Arc<Mesh>, Error> {
        let path = self.referenced_file(&node)?;
        if let Some(mesh) = self.meshes.get(&path) {
            return Ok(mesh.clone());
        }
        let mesh = if path.is_file() {
            Arc::new(Mesh::load(&path).map_err(|e| node.error(format!("{e:#}")))?)
        } else {
            Arc::new(Mesh { source: path.clone(), ..Mesh::default() })
        };
        self.meshes.insert(path, mesh.clone());
        Ok(mesh)
    }

    fn surface(&mut self, node: Node<'_>, name: &str, kind: &str, emission: Option<Texture>) -> Result<Surface, Error> {
        let shape = match kind {
            "mesh" => {
                let mesh =
                    node.with("file", |f| self.mesh(f))?.ok_or_else(|| node.missing("file", "a mesh needs a file"))?;
                let smooth = node.bool_or("smooth", false)?;
                if smooth && mesh.normals.is_none() && !mesh.positions.is_empty() {
                    self.approximate(
                        &node,
                        name,
                        "smooth mesh without vertex normals: Tungsten would shade it with constant (0, 1, 0) normals; \
                         quintet uses smooth normals computed from the triangles",
                    );
                }
                if node.bool_or("recompute_normals", false)? {
                    self.approximate(
                        &node,
                        name,
                        "`recompute_normals` (27° crease split) is replaced by smooth normals",
                    );
                }
                Shape::Mesh { mesh, smooth }
            }
            "quad" => Shape::Quad,
            "cube" => Shape::Cube,
            "sphere" => Shape::Sphere,
            "disk" => {
                if node.f64_or("cone_angle", 90.0)? != 90.0 {
                    self.approximate(
                        &node,
                        name,
                        "a disk's `cone_angle` is ignored: it emits over the whole hemisphere",
                    );
                }
                Shape::Disk
            }
            "curves" => Shape::Curves(Arc::new(self.curves(node, name)?)),
            "cylinder" => {
                let capped = node.bool_or("capped", true)?;
                let mesh = self.cylinders.entry(capped).or_insert_with(|| Arc::new(cylinder::mesh(capped))).clone();
                Shape::Mesh { mesh, smooth: true }
            }
            _ => unreachable!("surface kinds are matched by the caller"),
        };
        let material = match node.with("bsdf", |b| match b.value {
            Value::Array(_) => b.each(|entry| self.bsdf_ref(entry, name)).map(MaterialSlot::PerTriangle),
            _ => self.bsdf_ref(b, name).map(MaterialSlot::One),
        })? {
            Some(MaterialSlot::PerTriangle(list)) if list.is_empty() => {
                return Err(node.error("`bsdf` is an empty array: give at least one BSDF"));
            }
            Some(slot) => slot,
            // Tungsten's curves default to its hair BCSDF, everything else to white Lambert.
            None if kind == "curves" => MaterialSlot::One(self.push_material(default_hair())),
            None => MaterialSlot::One(self.default_material()),
        };
        Ok(Surface {
            shape,
            material,
            emission,
            interior: node.with("int_medium", |m| self.medium_ref(m))?,
            exterior: node.with("ext_medium", |m| self.medium_ref(m))?,
        })
    }

    fn default_material(&mut self) -> usize {
        if let Some(index) = self.default_material {
            return index;
        }
        let index = self.push_material(default_lambert());
        self.default_material = Some(index);
        index
    }

    fn curves(&mut self, node: Node<'_>, name: &str) -> Result<Curves, Error> {
        let file = node
            .with("file", |f| self.referenced_file(&f))?
            .ok_or_else(|| node.missing("file", "curves need a file"))?;
        if file.extension().and_then(|e| e.to_str()) != Some("fiber") {
            return Err(node.error("quintet reads curves from Tungsten's `.fiber` files only"));
        }
        self.approximate(
            &node,
            name,
            "Tungsten's quadratic B-spline fibres are rendered as cubic B-spline curves through the same control points",
        );
        let mode = node.get_or("mode", "half_cylinder".to_string(), |n| n.as_str().map(str::to_owned))?;
        if mode != "cylinder" {
            self.approximate(&node, name, format!("curve mode `{mode}` is rendered as round cylinders"));
        }
        if node.f64_or("subsample", 0.0)? != 0.0 {
            self.approximate(&node, name, "`subsample` is ignored: every curve is kept");
        }
        if !file.is_file() {
            return Ok(Curves { source: file, points: Vec::new(), curve_ends: Vec::new() });
        }
        let mut curves = fiber::load(&file).map_err(|e| node.error(format!("{e:#}")))?;
        if let Some(thickness) = node.with("curve_thickness", |n| n.as_finite())? {
            curves.points.iter_mut().for_each(|p| p[3] = thickness as f32);
        }
        if node.bool_or("curve_taper", false)? {
            fiber::taper(&mut curves);
        }
        Ok(curves)
    }
}

fn default_lambert() -> Material {
    Material { name: String::new(), bsdf: Bsdf::Lambert { albedo: Texture::Constant(DVec3::ONE) }, bump: None }
}

/// Tungsten's `hair` BCSDF with its defaults: the default of `curves`.
fn default_hair() -> Material {
    let bsdf = Bsdf::Hair {
        sigma_a: melanin_sigma_a(HAIR_MELANIN_CONCENTRATION, HAIR_MELANIN_RATIO),
        roughness: HAIR_ROUGHNESS,
        scale_angle_deg: HAIR_SCALE_ANGLE,
    };
    Material { name: String::new(), bsdf, bump: None }
}

const HAIR_MELANIN_CONCENTRATION: f64 = 0.25;
const HAIR_MELANIN_RATIO: f64 = 0.5;
const HAIR_ROUGHNESS: f64 = 0.1;
const HAIR_SCALE_ANGLE: f64 = 2.0;

/// Tungsten's `hair`: its absorption is `sigma_a` if given, else `melanin_concentration` times
/// the mix of eumelanin and pheomelanin given by `melanin_ratio` (both are read either way).
fn hair(node: Node<'_>) -> Result<Bsdf, Error> {
    let melanin = melanin_sigma_a(
        node.f64_or("melanin_concentration", HAIR_MELANIN_CONCENTRATION)?,
        node.f64_or("melanin_ratio", HAIR_MELANIN_RATIO)?,
    );
    Ok(Bsdf::Hair {
        sigma_a: if node.has("sigma_a") { node.vec3_or("sigma_a", DVec3::ZERO)? } else { melanin },
        roughness: node.f64_or("roughness", HAIR_ROUGHNESS)?,
        scale_angle_deg: node.f64_or("scale_angle", HAIR_SCALE_ANGLE)?,
    })
}

/// Absorption per unit fibre radius of `concentration` melanin, `ratio` of it pheomelanin
/// (d'Eon et al.'s RGB coefficients, as Tungsten's `HairBcsdf` uses them).
fn melanin_sigma_a(concentration: f64, ratio: f64) -> DVec3 {
    let eumelanin = DVec3::new(0.419, 0.697, 1.37);
    let pheomelanin = DVec3::new(0.187, 0.4, 1.05);
    concentration * eumelanin.lerp(pheomelanin, ratio)
}

/// The error for a `type` quintet does not read: one of Tungsten's refused types says why
/// ([`refused`]), any other name is unknown and the error lists what quintet reads.
fn unsupported_type(node: &Node<'_>, factory: &str, name: &str, reads: &str) -> Error {
    match refused::find(factory, name) {
        Some(refusal) => node.error_at("type", refusal.message()),
        None => node.error_at("type", format!("unknown {factory} type `{name}` (quintet reads {reads})")),
    }
}

fn default_substrate() -> Material {
    Material {
        name: String::new(),
        bsdf: Bsdf::RoughConductor {
            albedo: Texture::Constant(DVec3::ONE),
            metal: Metal::Named("Cu".into()),
            distribution: Distribution::Ggx,
            roughness: Texture::Constant(DVec3::splat(0.1)),
        },
        bump: None,
    }
}

fn ior_out_of_range(bsdf: &Bsdf) -> Option<f64> {
    let ior = match bsdf {
        Bsdf::Plastic { ior, .. }
        | Bsdf::RoughPlastic { ior, .. }
        | Bsdf::Dielectric { ior, .. }
        | Bsdf::RoughDielectric { ior, .. }
        | Bsdf::ThinSheet { ior, .. }
        | Bsdf::SmoothCoat { ior, .. }
        | Bsdf::RoughCoat { ior, .. } => *ior,
        _ => return None,
    };
    (ior <= 0.0).then_some(ior)
}

fn distribution(node: Node<'_>) -> Result<Distribution, Error> {
    node.get_or("distribution", Distribution::Ggx, |n| match n.as_str()? {
        "ggx" => Ok(Distribution::Ggx),
        "beckmann" => Ok(Distribution::Beckmann),
        "phong" => Ok(Distribution::Phong),
        other => Err(n.error(format!("unknown microfacet distribution `{other}` (ggx, beckmann or phong)"))),
    })
}

fn metal(node: Node<'_>) -> Result<Metal, Error> {
    if let Some(name) = node.with("material", |n| n.as_str().map(str::to_owned))? {
        if super::metals::lookup(&name).is_none() {
            return Err(
                node.error_at("material", "unknown metal (Tungsten's names, e.g. Cu, Au, Ag, Al, Cr, W, Ni_palik)")
            );
        }
        return Ok(Metal::Named(name));
    }
    if node.has("eta") || node.has("k") {
        let (eta, k) = super::metals::lookup("Cu").expect("copper is in the table");
        return Ok(Metal::Explicit { eta: node.vec3_or("eta", eta)?, k: node.vec3_or("k", k)? });
    }
    Ok(Metal::Named("Cu".into()))
}

/// A whole number of at least `min` that fits a u32.
fn whole_number(node: Node<'_>, min: u32) -> Result<u32, Error> {
    let n = node.as_finite()?;
    if n >= f64::from(min) && n <= f64::from(u32::MAX) && n.fract() == 0.0 {
        Ok(n as u32)
    } else {
        Err(node.error(format!("expected a whole number of at least {min}")))
    }
}

fn default_camera() -> Result<Camera, Error> {
    Ok(Camera {
        position: DVec3::ZERO,
        look_at: DVec3::Z,
        up: DVec3::Y,
        fov_x_deg: 60.0,
        resolution: (1000, 563),
        lens: Lens::Pinhole,
    })
}

/// One warning per key the loader did not read; the same key in many elements of an array
/// (`primitives[0].backface_culling`, `primitives[1].…`) is one warning with its count.
fn unread_keys(paths: Vec<String>) -> Vec<Approximation> {
    let mut groups: Vec<(String, String, usize)> = Vec::new();
    let mut group_of: HashMap<String, usize> = HashMap::new();
    for path in paths {
        let pattern: String = path
            .split('[')
            .enumerate()
            .map(|(i, part)| match i {
                0 => part.to_string(),
                _ => format!("[…{}", part.trim_start_matches(|c: char| c.is_ascii_digit())),
            })
            .collect();
        match group_of.get(&pattern) {
            Some(&g) => groups[g].2 += 1,
            None => {
                group_of.insert(pattern.clone(), groups.len());
                groups.push((pattern, path, 1));
            }
        }
    }
    let object = |(pattern, first, count): (String, String, usize)| match count {
        1 => format!("`{first}`"),
        _ => format!("`{pattern}` ({count} places, first `{first}`)"),
    };
    groups
        .into_iter()
        .map(|group| Approximation {
            object: object(group),
            message: "quintet does not read this key: it is ignored".into(),
        })
        .collect()
}

/// `camera.reconstruction_filter`, by Tungsten's names.
fn pixel_filter(node: Node<'_>) -> Result<PixelFilter, Error> {
    let name = node.as_str()?;
    PixelFilter::ALL.into_iter().find(|f| f.name() == name).ok_or_else(|| {
        node.error(
            "unknown reconstruction filter (Tungsten's are dirac, box, tent, gaussian, mitchell_netravali, \
             catmull_rom, lanczos)",
        )
    })
}
