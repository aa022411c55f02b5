//! The Mitsuba 3 backend's translation: a [`Scene`] becomes a `load_dict` dictionary (plain
//! JSON) plus the mesh and curve files it refers to. Only the plugins the scene uses are
//! emitted: a volumetric integrator only with media, an environment emitter only when the
//! scene has one. The Python worker turns `to_world`/`to_uv` matrices into transforms and
//! otherwise passes the dictionary to Mitsuba as it is.
//!
//! Conversions follow `docs/tungsten-format.md` and the measured notes in
//! `../shared/docs/tungsten-notes.md` (quad = rectangle · Rx(−90°) · S(½), cube · S(½),
//! `nonlinear` plastics, alpha = roughness, two-sided opaque BSDFs, fov along x, …).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{DMat3, DMat4, DVec3};
use serde_json::{json, Map, Value};

pub use crate::render::asset::Asset;
use crate::render::fibres;
use crate::render::placement::{camera_to_world, clip_range, orthonormal_part};
use crate::render::sky::Sky;
use crate::scene::mesh::Mesh;
use crate::scene::surface_class::surface_class;
use crate::scene::{
    Bsdf, Camera, Curves, Distribution, Environment, Lens, Material, MaterialSlot, Medium, Phase, PixelFilter,
    PrimitiveKind, Scene, Shape, Texture,
};

/// A translated scene: the dictionary, the files it refers to, and what had to be approximated.
#[derive(Debug, Clone)]
pub struct Translation {
    pub dict: Value,
    /// Shape keys of `dict` → the primitive index they belong to (the `id` buffer's value).
    pub primitive_of_shape: BTreeMap<String, u32>,
    /// Shape keys of `dict` → the [`surface_class`] code of their material and emission (the
    /// `surface_class` buffer's value): a mesh split by material has one class per part.
    pub class_of_shape: BTreeMap<String, u32>,
    /// Files to write under the asset directory before rendering (content-addressed names).
    pub assets: Vec<Asset>,
    /// Things this backend renders only approximately, one line per object.
    pub approximations: Vec<String>,
}

/// Translates `scene` as seen from its own camera, for a worker running Mitsuba variant
/// `mitsuba_variant`. `asset_dir` is where generated mesh and curve files will be written (see
/// [`Asset::write`]).
pub fn translate(scene: &Scene, asset_dir: &Path, mitsuba_variant: &str) -> Translation {
    let python_bsdfs = !mitsuba_variant.starts_with("scalar");
    let mut t = Translator { scene, asset_dir, assets: BTreeMap::new(), approximations: Vec::new(), python_bsdfs };
    let mut dict = Map::new();
    dict.insert("type".into(), json!("scene"));
    dict.insert("integrator".into(), t.integrator());
    dict.insert("sensor".into(), t.sensor(&scene.camera));
    let mut primitive_of_shape = BTreeMap::new();
    let mut class_of_shape = BTreeMap::new();
    for (index, primitive) in scene.primitives.iter().enumerate() {
        let key = |part: usize| format!("p{index:05}_{part:03}");
        match &primitive.kind {
            PrimitiveKind::Surface(surface) => {
                let parts = t.surface(&primitive.name, primitive.to_world, surface);
                for (part, (shape, material)) in parts.into_iter().enumerate() {
                    let class = surface_class(&scene.materials[material], surface.emission.is_some());
                    primitive_of_shape.insert(key(part), index as u32);
                    class_of_shape.insert(key(part), class.code());
                    dict.insert(key(part), shape);
                }
            }
            PrimitiveKind::Environment(environment) => {
                dict.insert(key(0), t.environment(&primitive.name, primitive.to_world, environment));
            }
            PrimitiveKind::PointLight { intensity } => {
                let position = primitive.to_world.transform_point3(DVec3::ZERO);
                dict.insert(
                    key(0),
                    json!({"type": "point", "position": position.to_array(), "intensity": rgb(*intensity)}),
                );
            }
        }
    }
    let assets = t.assets.into_values().collect();
    Translation {
        dict: Value::Object(dict),
        primitive_of_shape,
        class_of_shape,
        assets,
        approximations: t.approximations,
    }
}

/// Wraps a translated scene's integrator in Mitsuba's `aov` integrator so that the colour
/// pass also returns the denoiser's guides, albedo then shading normal, as the image's last six
/// channels.
///
/// These guides are filtered over each pixel with the same samples and box filter as the colour.
/// The contract's auxiliary buffers are pixel-centre first hits, and those are aliased at every
/// edge; OIDN given them as guides made aliased edges in the denoised colour. On the study frame
/// (living-room at 160×98, against a 2048-spp reference) the filtered guides gave 29.63 → 32.12 dB
/// at 16 spp and 31.68 → 34.84 dB at 64 spp (`docs/benchmarks.md`).
///
/// A denoised frame is also rendered with the box filter, whatever the scene asks: OIDN needs
/// noise uncorrelated between pixels (Intel's documentation asks for a box filter), and a wider
/// filter spreads each sample over neighbours. With the scenes' `tent`, colour warped by the
/// exact flows explained the frames less well (`tests/generate.rs`, `flows_are_exact`).
pub fn add_denoising_guides(dict: &mut Value) {
    dict["sensor"]["film"]["rfilter"] = json!({"type": "box"});
    if let Some(inner) = dict.as_object_mut().and_then(|d| d.remove("integrator")) {
        dict["integrator"] =
            json!({"type": "aov", "aovs": "guide_albedo:albedo,guide_normal:sh_normal", "inner": inner});
    }
}

/// Mitsuba's sampler for `spp` samples per pixel. Tungsten's default (`stratified_sampler`) is
/// a stratified Sobol sampler; Mitsuba's stratified ones take only some counts and round any
/// other up (a warning and more samples than asked: `ldsampler` makes 64 of 32), so
/// `multijitter` where spp is a grid a × b with a = ⌊√spp⌋ (16, 20, 64, 1024, …), else
/// independent samples (32, 128, 512). Without `stratified`, independent samples.
pub fn sampler(stratified: bool, spp: u32) -> &'static str {
    let columns = spp.isqrt().max(1);
    if stratified && columns * spp.div_ceil(columns) == spp {
        "multijitter"
    } else {
        "independent"
    }
}

struct Translator<'a> {
    scene: &'a Scene,
    asset_dir: &'a Path,
    /// Keyed by path so that each file is listed once, in a stable order.
    assets: BTreeMap<PathBuf, Asset>,
    approximations: Vec<String>,
    /// Whether plastics, Oren–Nayar and Phong use the worker's exact Python plugins. A Python
    /// BSDF is traced into the vectorised variants' kernels, but the scalar ones call into
    /// Python at every scattering: the kitchen at 96×60 and 16 spp took 13.1 s against 1.5 s
    /// with its plastics made Lambertian, so there these are Mitsuba's own, approximated. (Coats
    /// have no Mitsuba equivalent and are rare: they stay exact, and slow, in every variant.)
    python_bsdfs: bool,
}

/// The 4×4 as rows, the form the worker turns into a transform.
fn matrix(m: DMat4) -> Value {
    let rows: Vec<[f64; 4]> = (0..4).map(|r| m.row(r).to_array()).collect();
    json!(rows)
}

fn rgb(c: DVec3) -> Value {
    json!({"type": "rgb", "value": c.to_array()})
}

/// Mitsuba's `sky_scale` per unit of Tungsten's skydome `intensity`: the three skies of
/// `../shared/references/skydome/` then have Tungsten's mean radiance within 0.4 % in green
/// (red 9–12 % lower, blue 7–9 % higher: Tungsten's sky is the spectral model's).
const SKY_SCALE: f64 = 0.97;

fn rx_minus_90() -> DMat4 {
    DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2)
}

impl Translator<'_> {
    fn approximate(&mut self, object: &str, message: impl std::fmt::Display) {
        let line = format!("{object}: {message}");
        if !self.approximations.contains(&line) {
            self.approximations.push(line);
        }
    }

    fn integrator(&self) -> Value {
        let uses_media = !self.scene.media.is_empty();
        let kind = if uses_media { "volpath" } else { "path" };
        match self.scene.render.max_bounces {
            // Tungsten's `max_bounces` counts the camera segment, as Mitsuba's depth does: with 1
            // only emitters seen directly, with 2 direct lighting (its PathTracer samples light
            // while bounce < max_bounces − 1; `../shared/references/bounces/`).
            Some(bounces) => json!({"type": kind, "max_depth": bounces}),
            None => json!({"type": kind, "max_depth": -1}),
        }
    }

    fn sensor(&mut self, camera: &Camera) -> Value {
        let (w, h) = camera.resolution;
        let (near_clip, far_clip) = clip_range(self.scene, camera);
        let mut sensor = json!({
            "fov": camera.fov_x_deg,
            "near_clip": near_clip,
            "far_clip": far_clip,
            "fov_axis": "x",
            "to_world": matrix(camera_to_world(camera)),
            "film": {"type": "hdrfilm", "width": w, "height": h, "pixel_format": "rgb", "rfilter": self.rfilter()},
        });
        match camera.lens {
            Lens::Pinhole => sensor["type"] = json!("perspective"),
            Lens::ThinLens { focus_distance, aperture_radius } => {
                sensor["type"] = json!("thinlens");
                sensor["focus_distance"] = json!(focus_distance);
                sensor["aperture_radius"] = json!(aperture_radius);
            }
        }
        if let Some(medium) = self.scene.camera_medium {
            sensor["medium"] = medium_dict(&self.scene.media[medium]);
        }
        sensor
    }

    /// The scene's pixel filter; Mitsuba's equal Tungsten's but for the Dirac.
    fn rfilter(&mut self) -> Value {
        match self.scene.render.filter {
            PixelFilter::Dirac => {
                self.approximate(
                    "camera",
                    "the `dirac` filter (every sample at the pixel centre) is rendered with `box`",
                );
                json!({"type": "box"})
            }
            PixelFilter::Box => json!({"type": "box"}),
            PixelFilter::Tent => json!({"type": "tent"}),
            // Mitsuba's Gaussian is exp(−x²/2σ²) less its value at 4σ: Tungsten's at σ = ½.
            PixelFilter::Gaussian => json!({"type": "gaussian", "stddev": 0.5}),
            PixelFilter::MitchellNetravali => json!({"type": "mitchell", "B": 1.0 / 3.0, "C": 1.0 / 3.0}),
            PixelFilter::CatmullRom => json!({"type": "catmullrom"}),
            PixelFilter::Lanczos => json!({"type": "lanczos", "lobes": 2}),
        }
    }

    /// One or more Mitsuba shapes for a surface (a mesh with per-triangle materials splits),
    /// each with the index of its material.
    fn surface(&mut self, name: &str, to_world: DMat4, surface: &crate::scene::Surface) -> Vec<(Value, usize)> {
        let mut parts: Vec<(Value, usize)> = match (&surface.shape, &surface.material) {
            (Shape::Mesh { mesh, smooth }, MaterialSlot::PerTriangle(list)) => split_by_material(mesh, list)
                .into_iter()
                .map(|(m, material)| (self.mesh(&m, *smooth), material))
                .collect(),
            (shape, slot) => {
                let material = match slot {
                    MaterialSlot::One(m) => *m,
                    MaterialSlot::PerTriangle(list) => list[0],
                };
                vec![(self.shape(name, shape, to_world), material)]
            }
        };
        for (shape, material) in &mut parts {
            if shape.get("to_world").is_none() {
                shape["to_world"] = matrix(to_world);
            }
            let material = &self.scene.materials[*material];
            shape["bsdf"] = self.bsdf(name, material);
            if let Some(emission) = &surface.emission {
                shape["emitter"] = json!({"type": "area", "radiance": self.color_texture(emission)});
            }
            if let Some(medium) = surface.interior {
                shape["interior"] = medium_dict(&self.scene.media[medium]);
            }
            if let Some(medium) = surface.exterior {
                shape["exterior"] = medium_dict(&self.scene.media[medium]);
            }
        }
        parts
    }

    fn shape(&mut self, name: &str, shape: &Shape, m: DMat4) -> Value {
        match shape {
            Shape::Mesh { mesh, smooth } => self.mesh(mesh, *smooth),
            Shape::Quad => {
                json!({"type": "rectangle", "to_world": matrix(m * rx_minus_90() * DMat4::from_scale(DVec3::splat(0.5)))})
            }
            Shape::Cube => json!({"type": "cube", "to_world": matrix(m * DMat4::from_scale(DVec3::splat(0.5)))}),
            Shape::Disk => json!({"type": "disk", "to_world": matrix(m * rx_minus_90())}),
            Shape::Sphere => {
                let linear = DMat3::from_mat4(m);
                let lengths = DVec3::new(linear.x_axis.length(), linear.y_axis.length(), linear.z_axis.length());
                let radius = lengths.max_element();
                if (lengths.min_element() - radius).abs() > 1e-6 * radius {
                    self.approximate(
                        name,
                        "a non-uniformly scaled sphere is rendered as a sphere of the largest radius",
                    );
                }
                json!({"type": "sphere", "center": m.transform_point3(DVec3::ZERO).to_array(), "radius": radius, "to_world": matrix(DMat4::IDENTITY)})
            }
            Shape::Curves(curves) => self.curves(curves, m),
        }
    }

    fn add_asset(&mut self, extension: &str, bytes: Vec<u8>) -> PathBuf {
        let asset = Asset::content_addressed(self.asset_dir, extension, bytes);
        let path = asset.path.clone();
        self.assets.entry(path.clone()).or_insert(asset);
        path
    }

    fn mesh(&mut self, mesh: &Mesh, smooth: bool) -> Value {
        let path = self.add_asset("ply", ply_bytes(mesh, smooth));
        // Without vertex normals Mitsuba computes smooth ones unless told to use face normals.
        json!({"type": "ply", "filename": path, "face_normals": !smooth})
    }

    fn curves(&mut self, curves: &Curves, m: DMat4) -> Value {
        let path = self.add_asset("txt", curve_text(curves));
        json!({"type": "bsplinecurve", "filename": path, "to_world": matrix(m)})
    }

    fn environment(&mut self, name: &str, to_world: DMat4, environment: &Environment) -> Value {
        match environment {
            Environment::Map { radiance: Texture::Constant(c), scale } => {
                json!({"type": "constant", "radiance": rgb(*c * *scale)})
            }
            Environment::Map { radiance: Texture::Bitmap(bitmap), scale } => {
                let rotation = DMat4::from_mat3(orthonormal_part(DMat3::from_mat4(to_world)));
                json!({
                    "type": "envmap",
                    "filename": bitmap.file,
                    "scale": scale,
                    "to_world": matrix(rotation * DMat4::from_rotation_y(std::f64::consts::FRAC_PI_2)),
                })
            }
            Environment::Map { radiance: Texture::Checker { on, off, .. }, scale } => {
                self.approximate(name, "a checkered environment is rendered as its average colour");
                json!({"type": "constant", "radiance": rgb((*on + *off) * 0.5 * *scale)})
            }
            Environment::Cap { radiance, cap_angle_deg } => {
                self.approximate(
                    name,
                    "an `infinite_sphere_cap` is rendered as a directional light of the same irradiance",
                );
                let solid_angle = 2.0 * std::f64::consts::PI * (1.0 - cap_angle_deg.to_radians().cos());
                let towards_light = to_world.transform_vector3(DVec3::Y).normalize();
                json!({"type": "directional", "direction": (-towards_light).to_array(), "irradiance": rgb(*radiance * solid_angle)})
            }
            Environment::Sky { turbidity, intensity, temperature, gamma_scale } => {
                self.approximate(name, "Tungsten's `skydome` is rendered with Mitsuba's Hosek–Wilkie `sunsky`");
                let Sky { sun, turbidity: clamped, changes } =
                    Sky::new(to_world, *turbidity, *temperature, *gamma_scale);
                for change in changes {
                    self.approximate(name, change);
                }
                // Mitsuba's sky is Z-up in its own frame, turned here to the scene's Y-up. No
                // solar disc: Tungsten's sky has none.
                json!({"type": "sunsky", "to_world": matrix(rx_minus_90()), "sun_direction": sun.to_array(),
                       "turbidity": clamped, "albedo": 0.2, "sun_scale": 0.0, "sky_scale": intensity * SKY_SCALE})
            }
        }
    }

    /// A colour-valued texture.
    fn color_texture(&mut self, texture: &Texture) -> Value {
        match texture {
            Texture::Constant(c) => rgb(*c),
            Texture::Bitmap(bitmap) => json!({
                "type": "bitmap",
                "filename": bitmap.file,
                "raw": !bitmap.gamma_correct,
                "filter_type": if bitmap.interpolate { "bilinear" } else { "nearest" },
                "wrap_mode": if bitmap.clamp { "clamp" } else { "repeat" },
            }),
            Texture::Checker { on, off, res_u, res_v } => {
                // Mitsuba's checkerboard is 2×2 cells over uv [0,1]², colour0 at the origin
                // cell, and its uv has v flipped relative to Tungsten's: map v' = (1 − v)·res_v/2.
                json!({
                    "type": "checkerboard",
                    "color0": rgb(*off),
                    "color1": rgb(*on),
                    "to_uv": [[res_u / 2.0, 0.0, 0.0], [0.0, -res_v / 2.0, res_v / 2.0], [0.0, 0.0, 1.0]],
                })
            }
        }
    }

    /// A scalar parameter that Mitsuba takes as a plain number (roughness):
    /// [`Texture::as_constant`], with its warning.
    fn scalar(&mut self, name: &str, what: &str, texture: &Texture) -> f64 {
        let (value, approximation) = texture.as_constant(what);
        if let Some(message) = approximation {
            self.approximate(name, message);
        }
        value
    }

    fn alpha(&mut self, name: &str, roughness: &Texture) -> f64 {
        self.scalar(name, "roughness", roughness).max(1e-3)
    }

    fn distribution(&mut self, name: &str, distribution: Distribution) -> &'static str {
        match distribution {
            Distribution::Ggx => "ggx",
            Distribution::Beckmann => "beckmann",
            Distribution::Phong => {
                self.approximate(
                    name,
                    "the Phong microfacet distribution is rendered as Beckmann of the same roughness",
                );
                "beckmann"
            }
        }
    }

    /// The Mitsuba BSDF of a material, opaque parts wrapped in `twosided` as Tungsten shades
    /// both sides of non-transmissive BSDFs.
    fn bsdf(&mut self, object: &str, material: &Material) -> Value {
        let name =
            if material.name.is_empty() { object.to_string() } else { format!("{object} / bsdf `{}`", material.name) };
        let name = name.as_str();
        let (inner, opaque) = match &material.bsdf {
            Bsdf::Lambert { albedo } => (json!({"type": "diffuse", "reflectance": self.color_texture(albedo)}), true),
            Bsdf::OrenNayar { albedo, roughness } if self.python_bsdfs => {
                let roughness = self.scalar(name, "roughness", roughness);
                (
                    json!({"type": "tungsten_oren_nayar", "albedo": self.color_texture(albedo), "roughness": roughness}),
                    true,
                )
            }
            Bsdf::OrenNayar { albedo, .. } => {
                self.approximate(
                    name,
                    "the scalar variant renders Oren–Nayar as Lambertian, about 5 % brighter; with libLLVM it is exact",
                );
                (json!({"type": "diffuse", "reflectance": self.color_texture(albedo)}), true)
            }
            Bsdf::Absorber => (json!({"type": "diffuse", "reflectance": rgb(DVec3::ZERO)}), true),
            Bsdf::Plastic { albedo, ior, thickness, sigma_a } => {
                (self.plastic(name, albedo, *ior, *thickness, *sigma_a, None), true)
            }
            Bsdf::RoughPlastic { albedo, ior, thickness, sigma_a, distribution, roughness } => {
                let rough = (self.distribution(name, *distribution), self.alpha(name, roughness));
                (self.plastic(name, albedo, *ior, *thickness, *sigma_a, Some(rough)), true)
            }
            Bsdf::Conductor { albedo, metal } => {
                let (eta, k) = metal.ior();
                (
                    json!({"type": "conductor", "eta": rgb(eta), "k": rgb(k), "specular_reflectance": self.color_texture(albedo)}),
                    true,
                )
            }
            Bsdf::RoughConductor { albedo, metal, distribution, roughness } => {
                let (eta, k) = metal.ior();
                let conductor = json!({
                    "type": "roughconductor",
                    "distribution": self.distribution(name, *distribution),
                    "alpha": self.alpha(name, roughness),
                    "eta": rgb(eta), "k": rgb(k),
                    "specular_reflectance": self.color_texture(albedo),
                });
                (conductor, true)
            }
            Bsdf::Mirror { albedo } => (
                json!({"type": "conductor", "material": "none", "specular_reflectance": self.color_texture(albedo)}),
                true,
            ),
            Bsdf::Dielectric { albedo, ior, enable_refraction } => {
                if !enable_refraction {
                    self.approximate(name, "`enable_refraction: false` is ignored: the dielectric refracts");
                }
                let tint = self.color_texture(albedo);
                (
                    json!({"type": "dielectric", "int_ior": ior, "ext_ior": 1.0, "specular_reflectance": tint.clone(), "specular_transmittance": tint}),
                    false,
                )
            }
            Bsdf::RoughDielectric { albedo, ior, distribution, roughness, enable_refraction } => {
                if !enable_refraction {
                    self.approximate(name, "`enable_refraction: false` is ignored: the dielectric refracts");
                }
                let tint = self.color_texture(albedo);
                let dielectric = json!({
                    "type": "roughdielectric",
                    "distribution": self.distribution(name, *distribution),
                    "alpha": self.alpha(name, roughness),
                    "int_ior": ior, "ext_ior": 1.0,
                    "specular_reflectance": tint.clone(), "specular_transmittance": tint,
                });
                (dielectric, false)
            }
            Bsdf::Forward => (json!({"type": "null"}), false),
            Bsdf::Transparency { base, alpha } => {
                let opacity = self.color_texture(alpha);
                (json!({"type": "mask", "opacity": opacity, "bsdf": self.bsdf(object, base)}), false)
            }
            Bsdf::Mixed { bsdf0, bsdf1, ratio } => {
                // blendbsdf gives (1 − weight)·first + weight·second; Tungsten's ratio weights bsdf0.
                let weight = self.color_texture(ratio);
                (
                    json!({"type": "blendbsdf", "weight": weight, "bsdf_0": self.bsdf(object, bsdf1), "bsdf_1": self.bsdf(object, bsdf0)}),
                    false,
                )
            }
            Bsdf::ThinSheet { ior, enable_interference, sigma_a, .. } => {
                if *enable_interference {
                    self.approximate(name, "thin-film interference is not rendered");
                }
                self.coat_absorption(name, *sigma_a);
                (json!({"type": "thindielectric", "int_ior": ior, "ext_ior": 1.0}), false)
            }
            Bsdf::SmoothCoat { substrate, ior, thickness, sigma_a } => {
                (self.coat(object, substrate, *ior, *thickness, *sigma_a), true)
            }
            Bsdf::RoughCoat { substrate, ior, thickness, sigma_a, distribution, roughness } => {
                let mut coat = self.coat(object, substrate, *ior, *thickness, *sigma_a);
                coat["distribution"] = json!(self.distribution(name, *distribution));
                coat["alpha"] = json!(self.alpha(name, roughness));
                (coat, true)
            }
            Bsdf::Phong { albedo, exponent, diffuse_ratio } if self.python_bsdfs => (
                json!({"type": "tungsten_phong", "albedo": self.color_texture(albedo), "exponent": exponent, "diffuse_ratio": diffuse_ratio}),
                true,
            ),
            Bsdf::Phong { albedo, exponent, diffuse_ratio } => {
                self.approximate(
                    name,
                    "the scalar variant renders Phong as a blend of Lambertian and a Beckmann lobe of alpha √(2/(n+2)), about 2 % brighter; with libLLVM it is exact",
                );
                let tint = self.color_texture(albedo);
                let glossy = json!({
                    "type": "roughconductor", "material": "none", "distribution": "beckmann",
                    "alpha": (2.0 / (exponent + 2.0)).sqrt(), "specular_reflectance": tint.clone(),
                });
                let blend = json!({
                    "type": "blendbsdf", "weight": 1.0 - diffuse_ratio,
                    "bsdf_0": {"type": "diffuse", "reflectance": tint}, "bsdf_1": glossy,
                });
                (blend, true)
            }
            Bsdf::LambertianFiber { albedo } => {
                self.approximate(name, fibres::LAMBERTIAN_FIBER_MESSAGE);
                (json!({"type": "diffuse", "reflectance": self.color_texture(albedo)}), true)
            }
            Bsdf::RoughWire { albedo, metal, roughness } => {
                self.approximate(name, fibres::wire_message("Mitsuba's `roughconductor`", *roughness));
                let (eta, k) = metal.ior();
                let conductor = json!({
                    "type": "roughconductor", "distribution": "beckmann", "alpha": fibres::wire_alpha(*roughness),
                    "eta": rgb(eta), "k": rgb(k), "specular_reflectance": self.color_texture(albedo),
                });
                (conductor, true)
            }
            Bsdf::Hair { sigma_a, roughness, scale_angle_deg } => {
                self.approximate(name, fibres::hair_message("Mitsuba's `hair`", *roughness));
                let chiang = fibres::chiang_roughness(*roughness);
                let hair = json!({
                    "type": "hair", "sigma_a": rgb(*sigma_a), "int_ior": fibres::HAIR_IOR, "ext_ior": 1.0,
                    "longitudinal_roughness": chiang.longitudinal, "azimuthal_roughness": chiang.azimuthal,
                    "scale_tilt": scale_angle_deg,
                });
                (hair, false)
            }
            // Exact: the worker's `tungsten_difftrans` plugin (`python/quintet_worker/difftrans.py`).
            Bsdf::DiffuseTransmission { albedo } => {
                (json!({"type": "tungsten_difftrans", "albedo": self.color_texture(albedo)}), false)
            }
        };
        let bumped = match &material.bump {
            Some((height, scale)) => {
                json!({"type": "bumpmap", "scale": scale, "texture": self.height_texture(height), "bsdf": inner})
            }
            None => inner,
        };
        if opaque {
            json!({"type": "twosided", "bsdf": bumped})
        } else {
            bumped
        }
    }

    fn height_texture(&mut self, texture: &Texture) -> Value {
        match texture {
            Texture::Bitmap(bitmap) => json!({"type": "bitmap", "filename": bitmap.file, "raw": true}),
            other => self.color_texture(other),
        }
    }

    fn coat_absorption(&mut self, name: &str, sigma_a: DVec3) {
        if sigma_a != DVec3::ZERO {
            self.approximate(name, "the coating's absorption `sigma_a` is not rendered");
        }
    }

    /// Tungsten's plastic, exactly: the worker's `tungsten_plastic` plugin
    /// (`python/quintet_worker/tungsten_bsdfs.py`); Mitsuba's own `roughplastic` weights the
    /// diffuse base by the rough interface's transmittance, which Tungsten does not, and
    /// neither of Mitsuba's plastics absorbs. `rough` is the interface's distribution and alpha.
    fn plastic(
        &mut self,
        name: &str,
        albedo: &Texture,
        ior: f64,
        thickness: f64,
        sigma_a: DVec3,
        rough: Option<(&str, f64)>,
    ) -> Value {
        let albedo = self.color_texture(albedo);
        if self.python_bsdfs {
            let mut plastic = json!({"type": "tungsten_plastic", "albedo": albedo, "ior": ior, "sigma_a": (sigma_a * thickness).to_array()});
            if let Some((distribution, alpha)) = rough {
                plastic["distribution"] = json!(distribution);
                plastic["alpha"] = json!(alpha);
            }
            return plastic;
        }
        self.coat_absorption(name, sigma_a);
        let mut plastic = json!({"diffuse_reflectance": albedo, "int_ior": ior, "ext_ior": 1.0, "nonlinear": true});
        match rough {
            Some((distribution, alpha)) => {
                self.approximate(
                    name,
                    "the scalar variant renders rough plastic as Mitsuba's `roughplastic`, up to 6.5 % darker than Tungsten's (albedo 0.8); with libLLVM it is exact",
                );
                plastic["type"] = json!("roughplastic");
                plastic["distribution"] = json!(distribution);
                plastic["alpha"] = json!(alpha);
            }
            None => plastic["type"] = json!("plastic"),
        }
        plastic
    }

    /// Tungsten's own layering, exactly: the `tungsten_coat` plugin of the worker
    /// (`python/quintet_worker/tungsten_bsdfs.py`) over the substrate's own Mitsuba BSDF.
    fn coat(&mut self, object: &str, substrate: &Material, ior: f64, thickness: f64, sigma_a: DVec3) -> Value {
        json!({
            "type": "tungsten_coat",
            "substrate": self.bsdf(object, substrate),
            "ior": ior,
            "sigma_a": (sigma_a * thickness).to_array(),
        })
    }
}

fn medium_dict(medium: &Medium) -> Value {
    let sigma_t = medium.sigma_a + medium.sigma_s;
    let albedo = DVec3::select(sigma_t.cmpgt(DVec3::ZERO), medium.sigma_s / sigma_t, DVec3::ZERO);
    json!({
        "type": "homogeneous",
        "sigma_t": rgb(sigma_t),
        "albedo": rgb(albedo),
        "phase": match medium.phase {
            Phase::HenyeyGreenstein { g } => json!({"type": "hg", "g": g}),
            Phase::Rayleigh => json!({"type": "rayleigh"}),
        },
    })
}

/// Splits a mesh into one sub-mesh per distinct material, in the order of `materials`' indices.
fn split_by_material(mesh: &Mesh, materials: &[usize]) -> Vec<(Mesh, usize)> {
    let Some(per_triangle) = &mesh.materials else {
        return vec![(mesh.clone(), materials[0])];
    };
    let slot_of = |m: i32| (m.max(0) as usize).min(materials.len() - 1);
    let mut groups: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for (triangle, &m) in per_triangle.iter().enumerate() {
        groups.entry(slot_of(m)).or_default().push(triangle);
    }
    groups
        .into_iter()
        .map(|(slot, triangles)| {
            let sub = Mesh {
                triangles: triangles.iter().map(|&t| mesh.triangles[t]).collect(),
                materials: None,
                ..mesh.clone()
            };
            (sub, materials[slot])
        })
        .collect()
}

/// A binary little-endian PLY of the mesh. Vertex normals only for smooth meshes.
pub fn ply_bytes(mesh: &Mesh, smooth: bool) -> Vec<u8> {
    let normals = mesh.normals.as_ref().filter(|_| smooth);
    let mut header = format!("ply\nformat binary_little_endian 1.0\nelement vertex {}\n", mesh.positions.len());
    header.push_str("property float x\nproperty float y\nproperty float z\n");
    if normals.is_some() {
        header.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    if mesh.uvs.is_some() {
        header.push_str("property float u\nproperty float v\n");
    }
    header.push_str(&format!(
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.triangles.len()
    ));
    let mut out = header.into_bytes();
    let floats_per_vertex = 3 + normals.map_or(0, |_| 3) + mesh.uvs.as_ref().map_or(0, |_| 2);
    out.reserve(mesh.positions.len() * floats_per_vertex * 4 + mesh.triangles.len() * 13);
    for (i, p) in mesh.positions.iter().enumerate() {
        let mut push = |v: f32| out.extend_from_slice(&v.to_le_bytes());
        p.iter().copied().for_each(&mut push);
        if let Some(normals) = normals {
            normals[i].iter().copied().for_each(&mut push);
        }
        if let Some(uvs) = &mesh.uvs {
            // Tungsten reads texture row (1 − v)·height from the top; Mitsuba reads row v·height
            // and, unlike its OBJ loader, does not flip PLY coordinates: flip here.
            push(uvs[i][0]);
            push(1.0 - uvs[i][1]);
        }
    }
    for triangle in &mesh.triangles {
        out.push(3);
        for &v in triangle {
            out.extend_from_slice(&(v as i32).to_le_bytes());
        }
    }
    out
}

/// Mitsuba's curve text format: `x y z radius` per line, curves separated by blank lines.
fn curve_text(curves: &Curves) -> Vec<u8> {
    let mut out = String::new();
    let mut start = 0usize;
    for &end in &curves.curve_ends {
        for p in &curves.points[start..end as usize] {
            out.push_str(&format!("{} {} {} {}\n", p[0], p[1], p[2], p[3]));
        }
        out.push('\n');
        start = end as usize;
    }
    out.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mitsuba's stratified samplers round a count they cannot take up (32 became 64 with
    /// `ldsampler`); only exact grids are stratified.
    #[test]
    fn samplers_take_exactly_the_samples_asked_for() {
        for (spp, kind) in
            [(1, "multijitter"), (16, "multijitter"), (20, "multijitter"), (64, "multijitter"), (1024, "multijitter")]
        {
            assert_eq!(sampler(true, spp), kind, "{spp} spp");
        }
        for spp in [32, 128, 512, 17] {
            assert_eq!(sampler(true, spp), "independent", "{spp} spp");
        }
        assert_eq!(sampler(false, 64), "independent");
    }

    /// Plastics are Tungsten's own (the worker's plugin) where the variant traces Python, and
    /// Mitsuba's, with a warning saying so, in the scalar variants.
    #[test]
    fn plastics_are_exact_unless_the_variant_is_scalar() {
        let file = std::env::temp_dir().join(format!("quintet-plastic-{}.json", std::process::id()));
        std::fs::write(
            &file,
            r#"{"bsdfs": [{"name": "wall", "type": "rough_plastic", "albedo": 0.8, "roughness": 0.2}],
                "primitives": [{"type": "quad", "bsdf": "wall"},
                               {"type": "infinite_sphere", "emission": 1.0}],
                "camera": {"resolution": [4, 4], "transform": {"position": [0, 2, 0], "look_at": [0, 0, 0], "up": [0, 0, 1]}}}"#,
        )
        .unwrap();
        let scene = crate::scene::load(&file).unwrap();
        std::fs::remove_file(&file).unwrap();
        let plastic = |mitsuba_variant: &str| {
            let translation = translate(&scene, Path::new(""), mitsuba_variant);
            let bsdf = translation.dict["p00000_000"]["bsdf"]["bsdf"].clone();
            (bsdf["type"].as_str().unwrap().to_string(), translation.approximations)
        };
        let (exact, none) = plastic("llvm_ad_rgb");
        assert_eq!(exact, "tungsten_plastic");
        assert!(none.is_empty(), "{none:?}");
        let (native, warned) = plastic("scalar_rgb");
        assert_eq!(native, "roughplastic");
        assert!(warned.iter().any(|w| w.contains("scalar variant")), "{warned:?}");
    }

    #[test]
    fn camera_matrix_is_mitsubas_look_at() {
        let camera = Camera {
            position: DVec3::new(0.0, 0.0, 5.0),
            look_at: DVec3::ZERO,
            up: DVec3::Y,
            fov_x_deg: 60.0,
            resolution: (8, 6),
            lens: Lens::Pinhole,
        };
        // Mitsuba's own look_at for this camera: [[-1,0,0,0],[0,1,0,0],[0,0,-1,5],[0,0,0,1]].
        let expected = DMat4::from_cols_array_2d(&[
            [-1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 0.0],
            [0.0, 0.0, 5.0, 1.0],
        ]);
        assert!(camera_to_world(&camera).abs_diff_eq(expected, 1e-12));
    }

    #[test]
    fn quad_becomes_half_size_rectangle_facing_plus_y() {
        let m = rx_minus_90() * DMat4::from_scale(DVec3::splat(0.5));
        assert!(m.transform_vector3(DVec3::Z).abs_diff_eq(DVec3::new(0.0, 0.5, 0.0), 1e-12));
        assert!(m.transform_point3(DVec3::new(1.0, 1.0, 0.0)).abs_diff_eq(DVec3::new(0.5, 0.0, -0.5), 1e-12));
    }

    #[test]
    fn ply_has_header_and_faces() {
        let mesh = Mesh {
            positions: vec![[0.0; 3]; 3],
            triangles: vec![[0, 1, 2]],
            uvs: Some(vec![[0.0; 2]; 3]),
            ..Mesh::default()
        };
        let bytes = ply_bytes(&mesh, true);
        let text = String::from_utf8_lossy(&bytes);
        assert!(text.starts_with("ply\nformat binary_little_endian 1.0\nelement vertex 3\n"));
        assert!(text.contains("property float u\n") && !text.contains("nx"));
        let header_len = text.find("end_header\n").unwrap() + "end_header\n".len();
        assert_eq!(bytes.len() - header_len, 3 * 5 * 4 + 13);
    }

    /// Each shape's class is its own material's: a mesh with per-triangle materials gets one
    /// per part, an emitter is emissive, and the environment has none (no shape is hit).
    #[test]
    fn every_shape_has_the_class_of_its_material() {
        let translation = translate(&crate::scene::surface_class::test_scene(), Path::new(""), "llvm_ad_rgb");
        let classes: Vec<(&str, u32)> = translation.class_of_shape.iter().map(|(k, &c)| (k.as_str(), c)).collect();
        assert_eq!(classes, [("p00000_000", 1), ("p00000_001", 3), ("p00000_002", 2), ("p00001_000", 4)]);
        assert!(translation.class_of_shape.keys().eq(translation.primitive_of_shape.keys()));
    }

    #[test]
    fn split_groups_triangles_by_clamped_material() {
        let mesh = Mesh {
            positions: vec![[0.0; 3]; 3],
            triangles: vec![[0, 1, 2]; 4],
            materials: Some(vec![0, 1, -1, 9]),
            ..Mesh::default()
        };
        let parts = split_by_material(&mesh, &[10, 11]);
        let summary: Vec<(usize, usize)> = parts.iter().map(|(m, mat)| (m.triangles.len(), *mat)).collect();
        assert_eq!(summary, vec![(2, 10), (2, 11)]);
    }
}
