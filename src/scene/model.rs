//! The renderer-neutral scene: what a Tungsten file describes, resolved (meshes loaded, names
//! bound, units converted) and independent of any renderer. Backends translate it; variants
//! modify it; nothing here knows about either.

use std::path::PathBuf;
use std::sync::Arc;

use glam::{DMat4, DVec3};

use super::mesh::Mesh;

/// A loaded scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Short name, from the scene's folder or file stem (e.g. `cornell-box`).
    pub name: String,
    /// The scene file it was loaded from.
    pub file: PathBuf,
    pub camera: Camera,
    /// In file order; a primitive's index here is its id in the `id` buffer.
    pub primitives: Vec<Primitive>,
    /// Resolved BSDFs, referenced by index from surfaces.
    pub materials: Vec<Material>,
    pub render: RenderSettings,
    /// Everything that the scene asks for and a renderer can only approximate.
    pub approximations: Vec<Approximation>,
    /// Participating media that surfaces or the camera refer to (unreferenced ones are dropped).
    pub media: Vec<Medium>,
    /// The medium the camera sits in, as an index into `media`.
    pub camera_medium: Option<usize>,
}

/// A homogeneous participating medium (Tungsten's `homogeneous`).
#[derive(Debug, Clone, PartialEq)]
pub struct Medium {
    pub name: String,
    /// Absorption and scattering coefficients per unit length, density already applied.
    pub sigma_a: DVec3,
    pub sigma_s: DVec3,
    pub phase: Phase,
}

/// A medium's phase function (Tungsten's `isotropic`, `henyey_greenstein`, `rayleigh`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Henyey–Greenstein with asymmetry `g`; 0 is isotropic.
    HenyeyGreenstein { g: f64 },
    /// 3/(16π) · (1 + cos²θ).
    Rayleigh,
}

/// Something converted to its closest equivalent rather than exactly, said once per object.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Approximation {
    /// The object it concerns: a JSON path plus a readable name.
    pub object: String,
    pub message: String,
}

/// Settings the scene file carries for rendering it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    pub spp: u32,
    /// Longest light path as Tungsten counts it: segments from the camera, so 1 shows only
    /// emitters seen directly and 2 is direct lighting; `None` means unlimited.
    pub max_bounces: Option<u32>,
    /// The pixel filter (`camera.reconstruction_filter`).
    pub filter: PixelFilter,
    /// Stratified (low-discrepancy) samples rather than independent ones
    /// (`renderer.stratified_sampler`, Tungsten's Sobol sampler).
    pub stratified: bool,
}

/// Tungsten's reconstruction filters (`ReconstructionFilter.hpp`); its default is `Tent`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelFilter {
    /// Every sample at the pixel centre.
    Dirac,
    /// Radius ½.
    Box,
    /// 1 − |x|, radius 1.
    Tent,
    /// exp(−2x²) − exp(−8), radius 2.
    Gaussian,
    /// B = C = ⅓, radius 2.
    MitchellNetravali,
    /// B = 0, C = ½, radius 2.
    CatmullRom,
    /// sinc(x)·sinc(x/2), radius 2.
    Lanczos,
}

impl PixelFilter {
    /// Tungsten's name for it.
    pub fn name(self) -> &'static str {
        match self {
            PixelFilter::Dirac => "dirac",
            PixelFilter::Box => "box",
            PixelFilter::Tent => "tent",
            PixelFilter::Gaussian => "gaussian",
            PixelFilter::MitchellNetravali => "mitchell_netravali",
            PixelFilter::CatmullRom => "catmull_rom",
            PixelFilter::Lanczos => "lanczos",
        }
    }

    /// Every filter, for reading a name.
    pub const ALL: [PixelFilter; 7] = [
        PixelFilter::Dirac,
        PixelFilter::Box,
        PixelFilter::Tent,
        PixelFilter::Gaussian,
        PixelFilter::MitchellNetravali,
        PixelFilter::CatmullRom,
        PixelFilter::Lanczos,
    ];
}

/// A pinhole or thin-lens camera, aimed by position, look-at point and up vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    pub look_at: DVec3,
    /// A unit up vector, guaranteed not parallel to the view direction.
    pub up: DVec3,
    /// Horizontal field of view in degrees, in (0, 180).
    pub fov_x_deg: f64,
    /// Width and height in pixels, each at least 1.
    pub resolution: (u32, u32),
    pub lens: Lens,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lens {
    Pinhole,
    /// `aperture_radius` in scene units; `focus_distance` along the view direction.
    ThinLens {
        focus_distance: f64,
        aperture_radius: f64,
    },
}

/// One entry of the file's `primitives` list.
#[derive(Debug, Clone)]
pub struct Primitive {
    /// A readable name: the file's `name` when it has one, else type and index.
    pub name: String,
    /// Object to world.
    pub to_world: DMat4,
    pub kind: PrimitiveKind,
}

#[derive(Debug, Clone)]
pub enum PrimitiveKind {
    /// Geometry that rays hit; it emits where `emission` is set.
    Surface(Surface),
    /// Light from infinitely far away.
    Environment(Environment),
    /// An isotropic point light at the origin of `to_world`; intensity in W/sr.
    PointLight { intensity: DVec3 },
}

#[derive(Debug, Clone)]
pub struct Surface {
    pub shape: Shape,
    pub material: MaterialSlot,
    /// Emitted radiance on the front side, if the surface is a light.
    pub emission: Option<Texture>,
    /// Media inside and outside the surface, as indices into `Scene::media`.
    pub interior: Option<usize>,
    pub exterior: Option<usize>,
}

/// Local geometry, in Tungsten's own object space.
#[derive(Debug, Clone)]
pub enum Shape {
    /// Triangles. `smooth` interpolates vertex normals; otherwise face normals.
    Mesh { mesh: Arc<Mesh>, smooth: bool },
    /// The unit square [−½, ½]² in XZ, normal +Y.
    Quad,
    /// The cube [−½, ½]³.
    Cube,
    /// The unit sphere about the origin.
    Sphere,
    /// The unit disk in XZ, normal +Y.
    Disk,
    /// Hair or fur fibres.
    Curves(Arc<Curves>),
}

/// Which material a surface uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MaterialSlot {
    One(usize),
    /// A mesh whose triangles carry a material index into this list (`.wo3` meshes with a
    /// `bsdf` array); an index past the end uses the last entry, as Tungsten does.
    PerTriangle(Vec<usize>),
}

/// Fibres as control points with a radius each; consecutive runs form one curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Curves {
    pub source: PathBuf,
    /// Control points with their radius: x, y, z, r.
    pub points: Vec<[f32; 4]>,
    /// One past the last point of each curve.
    pub curve_ends: Vec<u32>,
}

/// Light from infinity.
#[derive(Debug, Clone)]
pub enum Environment {
    /// Tungsten's `infinite_sphere`: radiance from a constant or a lat-long map, times `scale`
    /// (1 as loaded; variants change it).
    Map { radiance: Texture, scale: f64 },
    /// Tungsten's `infinite_sphere_cap`: a uniform cone of directions about the local +Y axis.
    Cap { radiance: DVec3, cap_angle_deg: f64 },
    /// Tungsten's `skydome`: an analytic sky (Hosek–Wilkie).
    Sky { turbidity: f64, intensity: f64, temperature: f64, gamma_scale: f64 },
}

/// A named BSDF with an optional bump map.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    pub bsdf: Bsdf,
    /// A height texture and its strength.
    pub bump: Option<(Texture, f64)>,
}

/// Microfacet distributions Tungsten knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Distribution {
    Ggx,
    Beckmann,
    Phong,
}

/// Tungsten's BSDFs with their parameters, defaults already applied.
#[derive(Debug, Clone, PartialEq)]
pub enum Bsdf {
    Lambert {
        albedo: Texture,
    },
    OrenNayar {
        albedo: Texture,
        roughness: Texture,
    },
    Plastic {
        albedo: Texture,
        ior: f64,
        thickness: f64,
        sigma_a: DVec3,
    },
    RoughPlastic {
        albedo: Texture,
        ior: f64,
        distribution: Distribution,
        roughness: Texture,
        thickness: f64,
        sigma_a: DVec3,
    },
    Conductor {
        albedo: Texture,
        metal: Metal,
    },
    RoughConductor {
        albedo: Texture,
        metal: Metal,
        distribution: Distribution,
        roughness: Texture,
    },
    Dielectric {
        albedo: Texture,
        ior: f64,
        enable_refraction: bool,
    },
    RoughDielectric {
        albedo: Texture,
        ior: f64,
        distribution: Distribution,
        roughness: Texture,
        enable_refraction: bool,
    },
    Mirror {
        albedo: Texture,
    },
    /// Lets light pass unchanged (Tungsten's `forward`).
    Forward,
    /// Tungsten's `null`: no lobes, so a path that hits it ends; a black absorber that
    /// occludes (an emitter with it still emits).
    Absorber,
    /// `base` where `alpha` is 1, nothing where it is 0.
    Transparency {
        base: Box<Material>,
        alpha: Texture,
    },
    /// `bsdf0` with weight `ratio`, `bsdf1` with 1 − `ratio`.
    Mixed {
        bsdf0: Box<Material>,
        bsdf1: Box<Material>,
        ratio: Texture,
    },
    ThinSheet {
        albedo: Texture,
        ior: f64,
        thickness: f64,
        sigma_a: DVec3,
        enable_interference: bool,
    },
    SmoothCoat {
        substrate: Box<Material>,
        ior: f64,
        thickness: f64,
        sigma_a: DVec3,
    },
    RoughCoat {
        substrate: Box<Material>,
        ior: f64,
        thickness: f64,
        sigma_a: DVec3,
        distribution: Distribution,
        roughness: Texture,
    },
    Phong {
        albedo: Texture,
        exponent: f64,
        diffuse_ratio: f64,
    },
    /// Tungsten's `lambertian_fiber`: a fibre that scatters, seen from afar, as a Lambertian
    /// cylinder of this albedo would.
    LambertianFiber {
        albedo: Texture,
    },
    /// Tungsten's `rough_wire`: a metal fibre that reflects like a smooth cylinder across its
    /// width and with a Gaussian lobe of width β = π/2 · `roughness` along its length.
    RoughWire {
        albedo: Texture,
        metal: Metal,
        roughness: f64,
    },
    /// Tungsten's `hair` (d'Eon et al. 2011): the R, TT and TRT lobes of a dielectric fibre of
    /// IOR 1.55 that absorbs `sigma_a` per unit of fibre radius. The longitudinal widths are
    /// β_R = max(π/2 · `roughness`, 0.04), β_R/2 and 2β_R; the lobes are tilted by −2α, α and 4α
    /// with α = `scale_angle_deg`. Tungsten ignores the albedo.
    Hair {
        sigma_a: DVec3,
        roughness: f64,
        scale_angle_deg: f64,
    },
    /// Tungsten's `diffuse_transmission`: Lambertian reflection and Lambertian transmission,
    /// each with half the albedo, on both sides.
    DiffuseTransmission {
        albedo: Texture,
    },
}

/// A conductor's complex index of refraction: a named metal or explicit values.
#[derive(Debug, Clone, PartialEq)]
pub enum Metal {
    Named(String),
    Explicit { eta: DVec3, k: DVec3 },
}

/// A colour or scalar that may vary over the surface.
#[derive(Debug, Clone, PartialEq)]
pub enum Texture {
    Constant(DVec3),
    Bitmap(Bitmap),
    /// `on` where ⌊u·res_u⌋ + ⌊v·res_v⌋ is even … as Tungsten defines it (see `scene::tungsten`).
    Checker {
        on: DVec3,
        off: DVec3,
        res_u: f64,
        res_v: f64,
    },
}

impl Texture {
    /// The texture as one number (its first channel), for a parameter that a backend takes
    /// only as a constant: a checker gives its average, a bitmap 0.5. `what` names the
    /// parameter in the approximation message, which is `None` for a constant.
    pub fn as_constant(&self, what: &str) -> (f64, Option<String>) {
        match self {
            Texture::Constant(c) => (c.x, None),
            Texture::Checker { on, off, .. } => {
                ((on.x + off.x) * 0.5, Some(format!("a checkered {what} is rendered as its average")))
            }
            Texture::Bitmap(_) => (0.5, Some(format!("a bitmap {what} is rendered as 0.5"))),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Bitmap {
    pub file: PathBuf,
    /// Clamp to the edge (true) or repeat (false) outside [0, 1].
    pub clamp: bool,
    /// Whether 8-bit values are sRGB-encoded and decoded to linear (HDR/EXR are linear anyway).
    pub gamma_correct: bool,
    /// Bilinear (true) or nearest lookups.
    pub interpolate: bool,
}

impl Texture {
    /// The value when constant.
    pub fn constant(&self) -> Option<DVec3> {
        match self {
            Texture::Constant(c) => Some(*c),
            _ => None,
        }
    }
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: DVec3,
    pub max: DVec3,
}

impl Bounds {
    pub const EMPTY: Bounds = Bounds { min: DVec3::INFINITY, max: DVec3::NEG_INFINITY };

    pub fn include(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub fn is_empty(&self) -> bool {
        !(self.min.cmple(self.max).all())
    }

    pub fn diagonal(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            (self.max - self.min).length()
        }
    }
}

impl Surface {
    /// Corners that bound the local geometry (for meshes and curves, their points).
    fn local_points(&self) -> Vec<DVec3> {
        let corners = |h: f64, y: (f64, f64)| -> Vec<DVec3> {
            let mut out = Vec::with_capacity(8);
            for x in [-h, h] {
                for yy in [y.0, y.1] {
                    for z in [-h, h] {
                        out.push(DVec3::new(x, yy, z));
                    }
                }
            }
            out
        };
        match &self.shape {
            Shape::Mesh { mesh, .. } => {
                mesh.positions.iter().map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect()
            }
            Shape::Quad => corners(0.5, (0.0, 0.0)),
            Shape::Cube => corners(0.5, (-0.5, 0.5)),
            Shape::Sphere => corners(1.0, (-1.0, 1.0)),
            Shape::Disk => corners(1.0, (0.0, 0.0)),
            Shape::Curves(curves) => curves
                .points
                .iter()
                .flat_map(|p| {
                    let c = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                    [c - DVec3::splat(p[3] as f64), c + DVec3::splat(p[3] as f64)]
                })
                .collect(),
        }
    }
}

impl Primitive {
    /// Whether it gives light: an emitting surface, a point light, or an environment.
    pub fn emits(&self) -> bool {
        match &self.kind {
            PrimitiveKind::Surface(surface) => surface.emission.is_some(),
            PrimitiveKind::Environment(_) | PrimitiveKind::PointLight { .. } => true,
        }
    }
}

impl Scene {
    /// World-space bounds of every surface.
    pub fn bounds(&self) -> Bounds {
        let mut bounds = Bounds::EMPTY;
        for (_, primitive, surface) in self.surfaces() {
            for p in surface.local_points() {
                bounds.include(primitive.to_world.transform_point3(p));
            }
        }
        bounds
    }

    /// The surfaces with their primitive index.
    pub fn surfaces(&self) -> impl Iterator<Item = (usize, &Primitive, &Surface)> {
        self.primitives.iter().enumerate().filter_map(|(i, p)| match &p.kind {
            PrimitiveKind::Surface(s) => Some((i, p, s)),
            _ => None,
        })
    }
}
