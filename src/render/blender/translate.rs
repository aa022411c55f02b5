//! The Blender backend's translation: a [`Scene`] becomes a plain JSON description (objects
//! with their meshes, node set-ups for the BSDFs, lights, world, camera) plus raw mesh files,
//! which `python/quintet_worker/blender_worker.py` builds in Blender and renders with Cycles.
//!
//! Conventions (see `docs/blender.md`): the scene keeps its own y-up world axes inside
//! Blender (only the environment lookup is rotated into Blender's z-up equirectangular
//! frame), so the auxiliary buffers need no conversion. Shapes Blender has no primitive for
//! are meshed here: quads, cubes and disks exactly (the disk as a 256-gon), spheres as
//! 256 × 128 latitude–longitude meshes with exact vertex normals, with the Mitsuba backend's
//! centre and largest-axis radius.

use std::collections::BTreeMap;
use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use glam::{DMat3, DMat4, DVec3};
use serde_json::{json, Value};

use crate::render::asset::Asset;
use crate::render::fibres;
use crate::render::placement::{camera_to_world, clip_range, orthonormal_part};
use crate::render::sky::Sky;
use crate::scene::mesh::Mesh;
use crate::scene::surface_class::surface_class;
use crate::scene::{
    Bsdf, Camera, Distribution, Environment, Lens, Material, MaterialSlot, PixelFilter, PrimitiveKind, Scene, Shape,
    Texture,
};

/// Segments of a disk's rim and around a sphere (twice the sphere's rings): a 256-gon's radius
/// is within 1 − cos(π/256) ≈ 7.5·10⁻⁵ of the circle's, well inside the cross-check's 0.1 %.
pub const SEGMENTS: usize = 256;

/// Cycles' Sky Texture strength per unit of Tungsten's skydome `intensity`, measured on the
/// three skies of `../shared/references/skydome/` (green mean radiance).
const CYCLES_SKY_SCALE: f64 = 0.985;

/// A translated scene: the description, the mesh files it refers to, and the approximations.
#[derive(Debug, Clone)]
pub struct Translation {
    pub description: Value,
    pub assets: Vec<Asset>,
    pub approximations: Vec<String>,
}

/// Translates `scene` as seen from its own camera; meshes go under `asset_dir`.
pub fn translate(scene: &Scene, asset_dir: &Path) -> Translation {
    let mut t = Translator {
        scene,
        asset_dir,
        assets: BTreeMap::new(),
        approximations: Vec::new(),
        materials: Vec::new(),
        material_index: BTreeMap::new(),
    };
    let mut objects = Vec::new();
    let mut lights = Vec::new();
    let mut world = Value::Null;
    for (index, primitive) in scene.primitives.iter().enumerate() {
        match &primitive.kind {
            PrimitiveKind::Surface(surface) => {
                if surface.interior.is_some() || surface.exterior.is_some() {
                    t.approximate(&primitive.name, "participating media are not rendered by the Blender backend yet");
                }
                let slots: Vec<usize> = match &surface.material {
                    MaterialSlot::One(m) => vec![*m],
                    MaterialSlot::PerTriangle(list) => list.clone(),
                };
                let (mesh, to_world) = match t.shape(&primitive.name, &surface.shape, primitive.to_world, slots.len()) {
                    Some(found) => found,
                    None => continue,
                };
                let materials: Vec<usize> = slots.iter().map(|&m| t.material(&primitive.name, m)).collect();
                // Each slot's surface class (the `surface_class` buffer's value where it is hit).
                let classes: Vec<u32> = slots
                    .iter()
                    .map(|&m| surface_class(&scene.materials[m], surface.emission.is_some()).code())
                    .collect();
                let emission = surface.emission.as_ref().map(|e| t.texture(e));
                objects.push(json!({
                    "id": index,
                    "name": primitive.name,
                    "mesh": mesh.0,
                    "smooth": mesh.1,
                    "matrix": matrix(to_world),
                    "materials": materials,
                    "classes": classes,
                    "emission": emission,
                }));
            }
            PrimitiveKind::Environment(environment) => {
                if let Some(light) = t.environment(&primitive.name, primitive.to_world, environment, &mut world) {
                    lights.push(light);
                }
            }
            PrimitiveKind::PointLight { intensity } => {
                let position = primitive.to_world.transform_point3(DVec3::ZERO);
                lights.push(json!({"type": "point", "position": position.to_array(), "power": point_power(*intensity).to_array()}));
            }
        }
    }
    // Tungsten's `max_bounces` counts the camera segment (2 is direct lighting); Cycles counts
    // bounces after the first hit (0 is direct lighting).
    let max_bounces = match scene.render.max_bounces {
        Some(bounces @ (0 | 1)) => {
            t.approximate(
                "renderer",
                format!("max_bounces {bounces} (Tungsten: emitters seen directly only) is rendered with direct lighting: Cycles' minimum"),
            );
            json!(0)
        }
        Some(bounces) => json!(bounces - 2),
        None => Value::Null,
    };
    let description = json!({
        "camera": t.camera(&scene.camera),
        "pixel_filter": t.pixel_filter(),
        "max_bounces": max_bounces,
        "world": world,
        "materials": t.materials,
        "objects": objects,
        "lights": lights,
    });
    Translation { description, assets: t.assets.into_values().collect(), approximations: t.approximations }
}

/// A point light's power in Blender's watts for a radiant intensity in W/sr: Cycles spreads a
/// point light's power over the sphere of directions, I = P / 4π (measured against Mitsuba
/// and the analytic answer in `tests/render_blender.rs`).
pub fn point_power(intensity: DVec3) -> DVec3 {
    intensity * 4.0 * PI
}

/// Blender's camera-to-world: columns right, up, backward, origin (Blender cameras look
/// down their local −z); the Mitsuba matrix's left and forward columns negated.
pub fn blender_camera_to_world(camera: &Camera) -> DMat4 {
    camera_to_world(camera) * DMat4::from_scale(DVec3::new(-1.0, 1.0, -1.0))
}

/// The Blender object's matrix for primitive `index` of `scene` under the pose `to_world`
/// (a sphere's is its centre and largest-axis radius, as in the Mitsuba backend).
pub fn object_matrix(scene: &Scene, index: usize, to_world: DMat4) -> DMat4 {
    match &scene.primitives[index].kind {
        PrimitiveKind::Surface(surface) if matches!(surface.shape, Shape::Sphere) => sphere_matrix(to_world),
        _ => to_world,
    }
}

fn sphere_matrix(to_world: DMat4) -> DMat4 {
    let (center, radius) = crate::geometry::sphere_center_radius(to_world);
    DMat4::from_translation(center) * DMat4::from_scale(DVec3::splat(radius))
}

struct Translator<'a> {
    scene: &'a Scene,
    asset_dir: &'a Path,
    assets: BTreeMap<PathBuf, Asset>,
    approximations: Vec<String>,
    /// Node set-up descriptions, one per scene material used.
    materials: Vec<Value>,
    material_index: BTreeMap<usize, usize>,
}

fn matrix(m: DMat4) -> Value {
    let rows: Vec<[f64; 4]> = (0..4).map(|r| m.row(r).to_array()).collect();
    json!(rows)
}

/// A local mesh for the raw format the worker reads: five u32 (vertices, triangles, has
/// normals, has uvs, has materials), then positions, normals, uvs (f32), indices, materials (u32).
#[derive(Default)]
struct RawMesh {
    positions: Vec<[f32; 3]>,
    normals: Option<Vec<[f32; 3]>>,
    uvs: Option<Vec<[f32; 2]>>,
    triangles: Vec<[u32; 3]>,
    materials: Option<Vec<u32>>,
}

impl RawMesh {
    fn bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let u32s = |v: u32, out: &mut Vec<u8>| out.extend_from_slice(&v.to_le_bytes());
        for v in [
            self.positions.len() as u32,
            self.triangles.len() as u32,
            u32::from(self.normals.is_some()),
            u32::from(self.uvs.is_some()),
            u32::from(self.materials.is_some()),
        ] {
            u32s(v, &mut out);
        }
        let floats = |values: &mut dyn Iterator<Item = f32>, out: &mut Vec<u8>| {
            for v in values {
                out.extend_from_slice(&v.to_le_bytes());
            }
        };
        floats(&mut self.positions.iter().flatten().copied(), &mut out);
        if let Some(normals) = &self.normals {
            floats(&mut normals.iter().flatten().copied(), &mut out);
        }
        if let Some(uvs) = &self.uvs {
            floats(&mut uvs.iter().flatten().copied(), &mut out);
        }
        for v in self.triangles.iter().flatten() {
            out.extend_from_slice(&v.to_le_bytes());
        }
        if let Some(materials) = &self.materials {
            for v in materials {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }
}

fn from_mesh(mesh: &Mesh, smooth: bool, slots: usize) -> RawMesh {
    RawMesh {
        positions: mesh.positions.clone(),
        normals: mesh.normals.clone().filter(|_| smooth),
        // Blender's uv origin is the image's bottom-left, as Tungsten's: v as in the file.
        uvs: mesh.uvs.clone(),
        triangles: mesh.triangles.clone(),
        // An index past the end uses the last entry, as Tungsten does.
        materials: mesh
            .materials
            .as_ref()
            .filter(|_| slots > 1)
            .map(|m| m.iter().map(|&i| (i.max(0) as usize).min(slots - 1) as u32).collect()),
    }
}

/// Tungsten's quad: [−½, ½]² in XZ, front +Y, uv = (x + ½, z + ½).
fn quad() -> RawMesh {
    let corners = [(-0.5, -0.5), (-0.5, 0.5), (0.5, 0.5), (0.5, -0.5)];
    RawMesh {
        positions: corners.map(|(x, z)| [x, 0.0, z]).to_vec(),
        normals: None,
        uvs: Some(corners.map(|(x, z)| [x + 0.5, z + 0.5]).to_vec()),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        materials: None,
    }
}

/// The cube [−½, ½]³, fronts outward, each face's uv over [0, 1]².
fn cube() -> RawMesh {
    let mut mesh = RawMesh { uvs: Some(Vec::new()), ..RawMesh::default() };
    let faces = [(DVec3::X, DVec3::Y, DVec3::Z), (DVec3::Y, DVec3::Z, DVec3::X), (DVec3::Z, DVec3::X, DVec3::Y)];
    for (n, u, v) in faces.into_iter().flat_map(|(n, u, v)| [(n, u, v), (-n, v, u)]) {
        let base = mesh.positions.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            mesh.positions.push((0.5 * (n + su * u + sv * v)).as_vec3().to_array());
            mesh.uvs.as_mut().expect("set").push([(0.5 * su + 0.5) as f32, (0.5 * sv + 0.5) as f32]);
        }
        mesh.triangles.push([base, base + 1, base + 2]);
        mesh.triangles.push([base, base + 2, base + 3]);
    }
    mesh
}

/// The unit disk in XZ, front +Y, as a fan of [`SEGMENTS`].
fn disk() -> RawMesh {
    let mut mesh = RawMesh { positions: vec![[0.0; 3]], uvs: Some(vec![[0.5, 0.5]]), ..RawMesh::default() };
    for i in 0..SEGMENTS {
        let angle = TAU * i as f64 / SEGMENTS as f64;
        let (x, z) = (angle.cos() as f32, angle.sin() as f32);
        mesh.positions.push([x, 0.0, z]);
        mesh.uvs.as_mut().expect("set").push([0.5 + 0.5 * x, 0.5 + 0.5 * z]);
        let next = 1 + ((i + 1) % SEGMENTS) as u32;
        mesh.triangles.push([0, next, 1 + i as u32]);
    }
    mesh
}

/// The unit sphere, smooth, normals = positions, fronts outward.
fn sphere() -> RawMesh {
    let rings = SEGMENTS / 2;
    let mut mesh = RawMesh { normals: Some(Vec::new()), uvs: Some(Vec::new()), ..RawMesh::default() };
    for ring in 0..=rings {
        for segment in 0..=SEGMENTS {
            let polar = PI * ring as f64 / rings as f64;
            let azimuth = TAU * segment as f64 / SEGMENTS as f64;
            let p = DVec3::new(polar.sin() * azimuth.cos(), polar.cos(), polar.sin() * azimuth.sin());
            mesh.positions.push(p.as_vec3().to_array());
            mesh.normals.as_mut().expect("set").push(p.as_vec3().to_array());
            mesh.uvs
                .as_mut()
                .expect("set")
                .push([(segment as f64 / SEGMENTS as f64) as f32, (1.0 - ring as f64 / rings as f64) as f32]);
        }
    }
    let at = |ring: usize, segment: usize| (ring * (SEGMENTS + 1) + segment) as u32;
    for ring in 0..rings {
        for segment in 0..SEGMENTS {
            let [a, b, c, d] =
                [at(ring, segment), at(ring, segment + 1), at(ring + 1, segment + 1), at(ring + 1, segment)];
            if ring > 0 {
                mesh.triangles.push([a, b, d]);
            }
            if ring + 1 < rings {
                mesh.triangles.push([b, c, d]);
            }
        }
    }
    mesh
}

impl Translator<'_> {
    /// Cycles' pixel filter for the scene's: its Gaussian over a width w is exp(−72x²/w²), so
    /// Tungsten's exp(−2x²) is a width of 6; Cycles has no tent or negative-lobed filters.
    fn pixel_filter(&mut self) -> Value {
        let (kind, width) = match self.scene.render.filter {
            PixelFilter::Box => ("BOX", 1.0),
            PixelFilter::Gaussian => ("GAUSSIAN", 6.0),
            PixelFilter::Dirac => {
                self.approximate(
                    "camera",
                    "the `dirac` filter is rendered with a box 0.01 pixel wide: Cycles' narrowest",
                );
                ("BOX", 0.01)
            }
            PixelFilter::Tent => {
                self.approximate(
                    "camera",
                    "the `tent` filter is rendered with Cycles' Gaussian of the same variance (⅙ px²)",
                );
                ("GAUSSIAN", 12.0 / 6f64.sqrt())
            }
            other => {
                self.approximate(
                    "camera",
                    format!(
                        "the `{}` filter is rendered with Cycles' Blackman–Harris of the same width (4 px)",
                        other.name()
                    ),
                );
                ("BLACKMAN_HARRIS", 4.0)
            }
        };
        if !self.scene.render.stratified {
            self.approximate(
                "renderer",
                "`stratified_sampler: false` is rendered with Cycles' own stratified (Sobol) samples",
            );
        }
        json!({"type": kind, "width": width})
    }

    fn approximate(&mut self, object: &str, message: impl std::fmt::Display) {
        let line = format!("{object}: {message}");
        if !self.approximations.contains(&line) {
            self.approximations.push(line);
        }
    }

    fn add_mesh(&mut self, mesh: &RawMesh) -> PathBuf {
        let asset = Asset::content_addressed(self.asset_dir, "qmesh", mesh.bytes());
        let path = asset.path.clone();
        self.assets.entry(path.clone()).or_insert(asset);
        path
    }

    /// The mesh file, whether it is smooth, and the object's matrix.
    fn shape(&mut self, name: &str, shape: &Shape, to_world: DMat4, slots: usize) -> Option<((PathBuf, bool), DMat4)> {
        let (raw, smooth, m) = match shape {
            Shape::Mesh { mesh, smooth } => (from_mesh(mesh, *smooth, slots), *smooth, to_world),
            Shape::Quad => (quad(), false, to_world),
            Shape::Cube => (cube(), false, to_world),
            Shape::Disk => (disk(), false, to_world),
            Shape::Sphere => {
                let linear = DMat3::from_mat4(to_world);
                let lengths = DVec3::new(linear.x_axis.length(), linear.y_axis.length(), linear.z_axis.length());
                if (lengths.min_element() - lengths.max_element()).abs() > 1e-6 * lengths.max_element() {
                    self.approximate(
                        name,
                        "a non-uniformly scaled sphere is rendered as a sphere of the largest radius",
                    );
                }
                (sphere(), true, sphere_matrix(to_world))
            }
            Shape::Curves(_) => {
                self.approximate(name, "fibres (curves) are not rendered by the Blender backend yet");
                return None;
            }
        };
        Some(((self.add_mesh(&raw), smooth), m))
    }

    fn camera(&mut self, camera: &Camera) -> Value {
        let (near, far) = clip_range(self.scene, camera);
        let thin_lens = match camera.lens {
            Lens::Pinhole => Value::Null,
            Lens::ThinLens { focus_distance, aperture_radius } => {
                json!({"focus_distance": focus_distance, "aperture_radius": aperture_radius})
            }
        };
        if self.scene.camera_medium.is_some() {
            self.approximate("camera", "the camera's medium is not rendered by the Blender backend yet");
        }
        json!({
            "matrix": matrix(blender_camera_to_world(camera)),
            "fov_x_deg": camera.fov_x_deg,
            "width": camera.resolution.0,
            "height": camera.resolution.1,
            "clip_start": near,
            "clip_end": far,
            "thin_lens": thin_lens,
        })
    }

    /// Sets `world` for maps; returns a light for a cap (Blender's sun lamp with an angle).
    fn environment(
        &mut self,
        name: &str,
        to_world: DMat4,
        environment: &Environment,
        world: &mut Value,
    ) -> Option<Value> {
        match environment {
            Environment::Map { radiance: Texture::Constant(c), scale } => {
                *world = json!({"type": "constant", "radiance": (*c * *scale).to_array()});
            }
            Environment::Map { radiance: Texture::Bitmap(bitmap), scale } => {
                // Mitsuba's lookup frame (the primitive's rotation · Ry(90°), as the Mitsuba
                // backend builds it) maps direction d to u = atan2(x, −z)/2π, v = acos(y)/π from
                // the top; Blender's equirectangular lookup of (z, x, y) gives the same texel.
                let frame = orthonormal_part(DMat3::from_mat4(to_world)) * DMat3::from_rotation_y(PI / 2.0);
                let swap = DMat3::from_cols(DVec3::Y, DVec3::Z, DVec3::X);
                let rotation = swap * frame.transpose();
                let rows: Vec<[f64; 3]> = (0..3).map(|r| rotation.row(r).to_array()).collect();
                let file = std::path::absolute(&bitmap.file).unwrap_or_else(|_| bitmap.file.clone());
                *world = json!({"type": "envmap", "file": file, "scale": scale, "rotation": rows});
            }
            Environment::Map { radiance: Texture::Checker { on, off, .. }, scale } => {
                self.approximate(name, "a checkered environment is rendered as its average colour");
                *world = json!({"type": "constant", "radiance": ((*on + *off) * 0.5 * *scale).to_array()});
            }
            Environment::Cap { radiance, cap_angle_deg } => {
                self.approximate(
                    name,
                    "an `infinite_sphere_cap` is rendered as a sun lamp of the same irradiance and angle",
                );
                let solid_angle = TAU * (1.0 - cap_angle_deg.to_radians().cos());
                let towards_light = to_world.transform_vector3(DVec3::Y).normalize();
                return Some(json!({
                    "type": "sun", "direction": towards_light.to_array(),
                    "angle_deg": 2.0 * cap_angle_deg, "irradiance": (*radiance * solid_angle).to_array(),
                }));
            }
            Environment::Sky { turbidity, intensity, temperature, gamma_scale } => {
                self.approximate(name, "Tungsten's `skydome` is rendered with Cycles' Hosek–Wilkie Sky Texture");
                let Sky { sun, turbidity, changes } = Sky::new(to_world, *turbidity, *temperature, *gamma_scale);
                for change in changes {
                    self.approximate(name, change);
                }
                // Cycles' sky is Z-up: the scene's (x, y, z) is the sky's (x, −z, y).
                let to_sky = DMat3::from_cols(DVec3::X, DVec3::Z, -DVec3::Y);
                let rows: Vec<[f64; 3]> = (0..3).map(|r| to_sky.row(r).to_array()).collect();
                *world = json!({
                    "type": "sky", "rotation": rows, "sun_direction": (to_sky * sun).to_array(),
                    "turbidity": turbidity, "ground_albedo": 0.2, "strength": intensity * CYCLES_SKY_SCALE,
                });
            }
        }
        None
    }

    fn texture(&mut self, texture: &Texture) -> Value {
        match texture {
            Texture::Constant(c) => json!({"type": "constant", "value": c.to_array()}),
            Texture::Bitmap(bitmap) => {
                let ext = bitmap.file.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
                let hdr = matches!(ext.as_str(), "exr" | "hdr" | "pfm");
                json!({
                    "type": "bitmap",
                    // Absolute, so that the worker's working directory does not matter.
                    "file": std::path::absolute(&bitmap.file).unwrap_or_else(|_| bitmap.file.clone()),
                    "color_space": if bitmap.gamma_correct && !hdr { "sRGB" } else { "Non-Color" },
                    "interpolation": if bitmap.interpolate { "Linear" } else { "Closest" },
                    "extension": if bitmap.clamp { "EXTEND" } else { "REPEAT" },
                })
            }
            Texture::Checker { on, off, res_u, res_v } => {
                json!({"type": "checker", "on": on.to_array(), "off": off.to_array(), "res_u": res_u, "res_v": res_v})
            }
        }
    }

    /// A scalar parameter as a number ([`Texture::as_constant`], with its warning).
    fn scalar(&mut self, name: &str, what: &str, texture: &Texture) -> f64 {
        let (value, approximation) = texture.as_constant(what);
        if let Some(message) = approximation {
            self.approximate(name, message);
        }
        value
    }

    /// Blender's roughness for a Tungsten roughness (= microfacet α): α = roughness².
    fn roughness(&mut self, name: &str, texture: &Texture) -> f64 {
        self.scalar(name, "roughness", texture).max(0.0).sqrt()
    }

    fn distribution(&mut self, name: &str, distribution: Distribution, allow_beckmann: bool) -> &'static str {
        match distribution {
            Distribution::Ggx => "GGX",
            Distribution::Beckmann if allow_beckmann => "BECKMANN",
            Distribution::Beckmann => {
                self.approximate(
                    name,
                    "Beckmann is rendered as GGX of the same roughness (the Principled BSDF has no Beckmann)",
                );
                "GGX"
            }
            Distribution::Phong => {
                self.approximate(name, "the Phong microfacet distribution is rendered as GGX of the same roughness");
                "GGX"
            }
        }
    }

    /// The index of a scene material's description, translating it on first use.
    fn material(&mut self, object: &str, index: usize) -> usize {
        if let Some(&found) = self.material_index.get(&index) {
            return found;
        }
        let material = self.scene.materials[index].clone();
        let bsdf = self.bsdf(object, &material);
        self.materials.push(json!({"bsdf": bsdf}));
        let slot = self.materials.len() - 1;
        self.material_index.insert(index, slot);
        slot
    }

    fn bsdf(&mut self, object: &str, material: &Material) -> Value {
        let name =
            if material.name.is_empty() { object.to_string() } else { format!("{object} / bsdf `{}`", material.name) };
        let name = name.as_str();
        if material.bump.is_some() {
            self.approximate(name, "bump maps are not rendered by the Blender backend yet");
        }
        // Tungsten's plastic (the worker's `plastic`): the interface's reflection and a
        // Lambertian base through it, exact but for the base's exit Fresnel term.
        let plastic = |t: &mut Self, albedo: &Texture, ior: f64, roughness: f64, distribution: &str, sigma_a: DVec3| {
            if sigma_a != DVec3::ZERO {
                t.approximate(name, "the coating's absorption `sigma_a` is not rendered");
            }
            t.approximate(
                name,
                "a plastic's diffuse base is rendered with its exit Fresnel term (1 − Fo) replaced by its cosine-weighted mean (a Cycles shader does not see the light's direction): each view direction gets Tungsten's reflected total, but light arriving along the normal is reflected 5 % less (IOR 1.5), grazing light more",
            );
            json!({
                "type": "plastic", "albedo": t.texture(albedo), "ior": ior, "roughness": roughness,
                "distribution": distribution, "internal_reflectance": diffuse_fresnel(ior),
            })
        };
        match &material.bsdf {
            Bsdf::Lambert { albedo } => json!({"type": "diffuse", "color": self.texture(albedo)}),
            Bsdf::OrenNayar { albedo, roughness } => {
                self.approximate(
                    name,
                    "Oren–Nayar is rendered with Cycles' Oren–Nayar of roughness σ = Tungsten's roughness",
                );
                let sigma = self.scalar(name, "roughness", roughness);
                json!({"type": "diffuse", "color": self.texture(albedo), "roughness": sigma})
            }
            Bsdf::Absorber => json!({"type": "black"}),
            Bsdf::Plastic { albedo, ior, sigma_a, .. } => plastic(self, albedo, *ior, 0.0, "GGX", *sigma_a),
            Bsdf::RoughPlastic { albedo, ior, distribution, roughness, sigma_a, .. } => {
                let d = self.distribution(name, *distribution, true);
                let r = self.roughness(name, roughness);
                plastic(self, albedo, *ior, r, d, *sigma_a)
            }
            Bsdf::Conductor { albedo, metal } => self.conductor(name, albedo, metal, 0.0, "GGX"),
            Bsdf::RoughConductor { albedo, metal, distribution, roughness } => {
                let d = self.distribution(name, *distribution, true);
                let r = self.roughness(name, roughness);
                self.conductor(name, albedo, metal, r, d)
            }
            Bsdf::Mirror { albedo } => {
                self.approximate(name, "a mirror is rendered as a smooth Principled metal of base colour = albedo (Fresnel-tinted towards white at grazing angles)");
                json!({"type": "principled", "base_color": self.texture(albedo), "metallic": 1.0, "roughness": 0.0})
            }
            Bsdf::Dielectric { albedo, ior, enable_refraction } => {
                if !enable_refraction {
                    self.approximate(name, "`enable_refraction: false` is ignored: the dielectric refracts");
                }
                json!({"type": "glass", "color": self.texture(albedo), "ior": ior, "roughness": 0.0, "distribution": "GGX"})
            }
            Bsdf::RoughDielectric { albedo, ior, distribution, roughness, enable_refraction } => {
                if !enable_refraction {
                    self.approximate(name, "`enable_refraction: false` is ignored: the dielectric refracts");
                }
                let d = self.distribution(name, *distribution, true);
                let r = self.roughness(name, roughness);
                json!({"type": "glass", "color": self.texture(albedo), "ior": ior, "roughness": r, "distribution": d})
            }
            Bsdf::Forward => json!({"type": "transparent"}),
            Bsdf::Transparency { base, alpha } => {
                // Mix Shader: (1 − fac)·first + fac·second; alpha 1 is the base.
                json!({"type": "mix", "factor": self.texture(alpha), "first": {"type": "transparent"}, "second": self.bsdf(object, base)})
            }
            Bsdf::Mixed { bsdf0, bsdf1, ratio } => {
                // Tungsten's ratio weights bsdf0.
                json!({"type": "mix", "factor": self.texture(ratio), "first": self.bsdf(object, bsdf1), "second": self.bsdf(object, bsdf0)})
            }
            Bsdf::ThinSheet { .. } => {
                self.approximate(name, "a thin sheet is rendered as fully transparent (Cycles has no thin dielectric)");
                json!({"type": "transparent"})
            }
            Bsdf::SmoothCoat { substrate, ior, thickness, sigma_a } => {
                self.coat(name, substrate, *ior, *thickness, *sigma_a, None)
            }
            Bsdf::RoughCoat { substrate, ior, thickness, sigma_a, roughness, .. } => {
                let r = self.roughness(name, roughness);
                self.coat(name, substrate, *ior, *thickness, *sigma_a, Some(r))
            }
            Bsdf::Phong { albedo, exponent, diffuse_ratio } => {
                self.approximate(
                    name,
                    "Phong is rendered as a mix of Lambertian and a GGX metal lobe of α = √(2/(n+2))",
                );
                let tint = self.texture(albedo);
                let alpha = (2.0 / (exponent + 2.0)).sqrt();
                let glossy_weight = [1.0 - diffuse_ratio; 3];
                json!({
                    "type": "mix", "factor": {"type": "constant", "value": glossy_weight},
                    "first": {"type": "diffuse", "color": tint.clone()},
                    "second": {"type": "principled", "base_color": tint, "metallic": 1.0, "roughness": alpha.sqrt()},
                })
            }
            Bsdf::LambertianFiber { albedo } => {
                self.approximate(name, fibres::LAMBERTIAN_FIBER_MESSAGE);
                json!({"type": "diffuse", "color": self.texture(albedo)})
            }
            Bsdf::RoughWire { albedo, metal, roughness } => {
                self.approximate(name, fibres::wire_message("Cycles' Metallic BSDF", *roughness));
                self.conductor(name, albedo, metal, fibres::wire_alpha(*roughness).sqrt(), "BECKMANN")
            }
            Bsdf::Hair { sigma_a, roughness, scale_angle_deg } => {
                self.approximate(name, fibres::hair_message("Cycles' Principled Hair BSDF", *roughness));
                let chiang = fibres::chiang_roughness(*roughness);
                json!({
                    "type": "hair", "absorption": sigma_a.to_array(), "ior": fibres::HAIR_IOR,
                    "roughness": chiang.longitudinal, "radial_roughness": chiang.azimuthal,
                    "offset": scale_angle_deg.to_radians(),
                })
            }
            // Exact: Cycles' Translucent BSDF is Lambertian transmission; half of each.
            Bsdf::DiffuseTransmission { albedo } => {
                let color = self.texture(albedo);
                json!({
                    "type": "mix", "factor": {"type": "constant", "value": [0.5, 0.5, 0.5]},
                    "first": {"type": "diffuse", "color": color.clone()}, "second": {"type": "translucent", "color": color},
                })
            }
        }
    }

    fn conductor(
        &mut self,
        name: &str,
        albedo: &Texture,
        metal: &crate::scene::Metal,
        roughness: f64,
        distribution: &str,
    ) -> Value {
        let (eta, k) = metal.ior();
        if albedo.constant() == Some(DVec3::ONE) {
            return json!({"type": "conductor", "eta": eta.to_array(), "k": k.to_array(), "roughness": roughness, "distribution": distribution});
        }
        self.approximate(name, "a tinted conductor is rendered as a Principled metal of base colour = its normal-incidence reflectance × albedo");
        let f0 = metal.normal_reflectance() * albedo.constant().unwrap_or(DVec3::ONE);
        json!({"type": "principled", "base_color": {"type": "constant", "value": f0.to_array()}, "metallic": 1.0, "roughness": roughness})
    }

    fn coat(
        &mut self,
        name: &str,
        substrate: &Material,
        ior: f64,
        thickness: f64,
        sigma_a: DVec3,
        roughness: Option<f64>,
    ) -> Value {
        let tint = (-2.0 * thickness * sigma_a).exp();
        let CoatSubstrate { base, metallic, surface } = coat_substrate(&substrate.bsdf);
        let base_roughness = match surface {
            SubstrateSurface::Smooth => 0.0,
            SubstrateSurface::Diffuse => 1.0,
            SubstrateSurface::Rough(roughness) => self.roughness(name, roughness),
            SubstrateSurface::Other => 0.7,
        };
        self.approximate(
            name,
            format!("a coated BSDF (ior {ior}) is rendered as a Principled BSDF with a coat over the substrate"),
        );
        json!({
            "type": "principled",
            "base_color": {"type": "constant", "value": base.to_array()},
            "metallic": metallic,
            "roughness": base_roughness,
            "coat_weight": 1.0,
            "coat_ior": ior,
            "coat_roughness": roughness.unwrap_or(0.0),
            "coat_tint": tint.to_array(),
        })
    }
}

/// Tungsten's `_diffuseFresnel` (`Fresnel::computeDiffuseFresnel`): the Fresnel reflectance
/// met from inside a dielectric of index `ior`, averaged over the cosine-weighted hemisphere,
/// by Tungsten's trapezoids uniform in cos²θ. Light that enters a plastic's base bounces off the
/// interface from inside with this probability, hence its albedo / (1 − albedo·F_dr).
fn diffuse_fresnel(ior: f64) -> f64 {
    cosine_weighted_mean(|cos| dielectric_reflectance(ior, cos))
}

/// Tungsten's `Fresnel::dielectricReflectance`: the reflectance from a medium into one of
/// index 1/`eta` relative to it (total internal reflection past the critical angle).
fn dielectric_reflectance(eta: f64, cos: f64) -> f64 {
    let sin_t2 = eta * eta * (1.0 - cos * cos);
    if sin_t2 >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    let rs = (eta * cos - cos_t) / (eta * cos + cos_t);
    let rp = (eta * cos_t - cos) / (eta * cos_t + cos);
    0.5 * (rs * rs + rp * rp)
}

/// ∫ f(cos θ) 2 cos θ dcos θ over the hemisphere, by trapezoids uniform in cos²θ.
fn cosine_weighted_mean(f: impl Fn(f64) -> f64) -> f64 {
    let steps = 100_000;
    let at = |i: usize| f((i as f64 / steps as f64).sqrt());
    (0..steps).map(|i| 0.5 * (at(i) + at(i + 1))).sum::<f64>() / steps as f64
}

/// A coat's substrate reduced to the base of a Principled-style BSDF, as Cycles renders
/// a coat: base colour, metallic, and how rough the surface is (each backend turns that into
/// its own roughness parameter). Textured colours count as their constant or 0.5 grey; BSDFs
/// without an obvious base are grey, non-metallic and [`SubstrateSurface::Other`].
struct CoatSubstrate<'a> {
    base: DVec3,
    metallic: f64,
    surface: SubstrateSurface<'a>,
}

enum SubstrateSurface<'a> {
    Smooth,
    Diffuse,
    Rough(&'a Texture),
    Other,
}

fn coat_substrate(bsdf: &Bsdf) -> CoatSubstrate<'_> {
    let constant = |t: &Texture| t.constant().unwrap_or(DVec3::splat(0.5));
    let (base, metallic, surface) = match bsdf {
        Bsdf::Conductor { albedo, metal } => {
            (metal.normal_reflectance() * constant(albedo), 1.0, SubstrateSurface::Smooth)
        }
        Bsdf::RoughConductor { albedo, metal, roughness, .. } => {
            (metal.normal_reflectance() * constant(albedo), 1.0, SubstrateSurface::Rough(roughness))
        }
        Bsdf::Lambert { albedo } | Bsdf::OrenNayar { albedo, .. } => (constant(albedo), 0.0, SubstrateSurface::Diffuse),
        Bsdf::Plastic { albedo, .. } => (constant(albedo), 0.0, SubstrateSurface::Smooth),
        Bsdf::RoughPlastic { albedo, roughness, .. } => (constant(albedo), 0.0, SubstrateSurface::Rough(roughness)),
        _ => (DVec3::splat(0.5), 0.0, SubstrateSurface::Other),
    };
    CoatSubstrate { base, metallic, surface }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn front(m: &RawMesh, t: usize) -> DVec3 {
        let p = |i: u32| DVec3::from(m.positions[i as usize].map(f64::from));
        let [a, b, c] = m.triangles[t];
        (p(b) - p(a)).cross(p(c) - p(a))
    }

    #[test]
    fn local_shapes_face_outward() {
        let q = quad();
        assert!(front(&q, 0).y > 0.0 && front(&q, 1).y > 0.0);
        let d = disk();
        assert!((0..d.triangles.len()).all(|t| front(&d, t).y > 0.0));
        let c = cube();
        for t in 0..c.triangles.len() {
            let [a, ..] = c.triangles[t];
            let centre = DVec3::from(c.positions[a as usize].map(f64::from));
            assert!(front(&c, t).dot(centre) > 0.0, "cube triangle {t}");
        }
        let s = sphere();
        for t in (0..s.triangles.len()).step_by(97) {
            let [a, ..] = s.triangles[t];
            let p = DVec3::from(s.positions[a as usize].map(f64::from));
            assert!(front(&s, t).dot(p) > 0.0, "sphere triangle {t}");
        }
    }

    #[test]
    fn camera_looks_down_minus_z() {
        let camera = Camera {
            position: DVec3::new(0.0, 0.0, 5.0),
            look_at: DVec3::ZERO,
            up: DVec3::Y,
            fov_x_deg: 60.0,
            resolution: (8, 6),
            lens: Lens::Pinhole,
        };
        let m = blender_camera_to_world(&camera);
        assert!(m.transform_vector3(-DVec3::Z).abs_diff_eq(DVec3::new(0.0, 0.0, -1.0), 1e-12));
        assert!(m.transform_vector3(DVec3::X).abs_diff_eq(DVec3::X, 1e-12), "image right is world +x");
        assert!(m.transform_vector3(DVec3::Y).abs_diff_eq(DVec3::Y, 1e-12));
    }

    /// 0.5963 for ior 1.5, and 1 − F_dr = (1 − F̄)/ior² with F̄ the mean reflectance from
    /// outside (the worker's plastic relies on it).
    #[test]
    fn diffuse_fresnel_is_tungstens() {
        assert!((diffuse_fresnel(1.5) - 0.5963).abs() < 1e-4, "{}", diffuse_fresnel(1.5));
        for ior in [1.33, 1.5, 2.4] {
            let outside = cosine_weighted_mean(|cos| dielectric_reflectance(1.0 / ior, cos));
            assert!(((1.0 - diffuse_fresnel(ior)) * ior * ior - (1.0 - outside)).abs() < 1e-4, "ior {ior}");
        }
    }

    /// Each material slot of an object carries its class: a mesh with per-triangle materials
    /// one per slot, an emitter emissive whatever its BSDF.
    #[test]
    fn every_slot_has_the_class_of_its_material() {
        let description = translate(&crate::scene::surface_class::test_scene(), Path::new("")).description;
        let objects = description["objects"].as_array().unwrap();
        let classes: Vec<&Value> = objects.iter().map(|o| &o["classes"]).collect();
        assert_eq!(classes, [&json!([1, 3, 2]), &json!([4])]);
    }

    #[test]
    fn mesh_file_layout() {
        let bytes = quad().bytes();
        assert_eq!(&bytes[..20], [4u32, 2, 0, 1, 0].map(u32::to_le_bytes).concat().as_slice());
        assert_eq!(bytes.len(), 20 + 4 * 3 * 4 + 4 * 2 * 4 + 2 * 3 * 4);
    }
}
