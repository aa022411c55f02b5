//! The recipe: every tunable number of Algorithm 1, with the paper's values as defaults.
//!
//! A sample is a pure function of (recipe, seed, index), so the recipe is written into
//! `flowset.json` exactly as resolved and read back with `--recipe`.

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Parameters of a gamma distribution (shape k, scale θ; mean kθ).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GammaParams {
    pub shape: f64,
    pub scale: f64,
}

/// An inclusive integer range `min..=max`, drawn uniformly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntRange {
    pub min: u32,
    pub max: u32,
}

/// The zoom term of SampleRandomFlow: flow `s · (p − c)` with `s ~ N(0, factor_std²)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoomParams {
    pub probability: f64,
    pub factor_std: f64,
}

/// The rotation term of SampleRandomFlow: rotation about a random centre by `θ ~ N(0, angle_std_deg²)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationParams {
    pub probability: f64,
    pub angle_std_deg: f64,
}

/// The local deformation term: a k×k grid of random vectors, bilinearly upscaled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalParams {
    pub probability: f64,
    pub grid: IntRange,
    pub magnitude: GammaParams,
}

/// The Gaussian used by ProjectFlow's hole filling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoleFillParams {
    pub kernel_size: u32,
    pub sigma: f64,
}

/// Every parameter of the generator. Field names are the JSON keys of `--recipe` files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Recipe {
    /// Number of layers added on top of the first one, drawn uniformly (inclusive).
    pub added_layers: IntRange,
    /// Magnitude of the uniform flow in pixels (Euclidean length of the vector).
    pub uniform_magnitude: GammaParams,
    pub zoom: ZoomParams,
    pub rotation: RotationParams,
    pub local: LocalParams,
    pub hole_fill: HoleFillParams,
    /// Depth offset added when a layer is merged, drawn uniformly from the integers `0..=max`.
    pub depth_offset_max: u32,
    /// Distinct texture (static image) draws per sample, reused by all its layers.
    pub textures_per_sample: u32,
    /// Distinct outline draws per sample, reused by all its layers.
    pub outlines_per_sample: u32,
    /// Size of a placed outline: its bounding box's longer side as a fraction of
    /// `min(width, height)`, drawn uniformly from `[min, max]`.
    pub outline_size: [f64; 2],
    /// Depth that replaces `+inf` (environment) and anything farther in source images.
    pub environment_depth: f32,
}

impl Default for Recipe {
    fn default() -> Self {
        Recipe {
            added_layers: IntRange { min: 5, max: 15 },
            uniform_magnitude: GammaParams { shape: 1.2, scale: 25.0 },
            zoom: ZoomParams { probability: 0.25, factor_std: 0.2 },
            rotation: RotationParams { probability: 0.125, angle_std_deg: 30f64.sqrt() },
            local: LocalParams {
                probability: 0.5,
                grid: IntRange { min: 2, max: 5 },
                magnitude: GammaParams { shape: 1.1, scale: 15.0 },
            },
            hole_fill: HoleFillParams { kernel_size: 11, sigma: 11.0 },
            depth_offset_max: 20,
            textures_per_sample: 3,
            outlines_per_sample: 3,
            outline_size: [0.2, 0.8],
            environment_depth: 1000.0,
        }
    }
}

impl Recipe {
    /// Reads a recipe JSON file, or the `recipe` of a `flowset.json` card; missing fields take
    /// their defaults, unknown fields are errors.
    pub fn from_file(path: &Path) -> anyhow::Result<Recipe> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("cannot read recipe file {}", path.display()))?;
        let mut value: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("recipe file {} is not JSON", path.display()))?;
        if value.get("format").and_then(|f| f.as_str()) == Some(quintet_contract::FLOWSET_FORMAT) {
            value = value["recipe"].take();
        }
        let recipe: Recipe = serde_json::from_value(value).with_context(|| {
            format!("recipe file {} is not a valid recipe (see docs/flowgen.md for the fields)", path.display())
        })?;
        recipe.validate().with_context(|| format!("in recipe file {}", path.display()))?;
        Ok(recipe)
    }

    /// Checks every value's range, naming the field and the allowed values on failure.
    pub fn validate(&self) -> anyhow::Result<()> {
        let probability = |name: &str, p: f64| check(name, p, (0.0..=1.0).contains(&p), "a probability in [0, 1]");
        let positive = |name: &str, v: f64| check(name, v, v.is_finite() && v > 0.0, "finite and > 0");
        let range = |name: &str, r: IntRange, lo: u32| {
            if r.min < lo || r.min > r.max {
                bail!("recipe field `{name}` = {}..={}: needs {lo} <= min <= max", r.min, r.max)
            }
            Ok(())
        };
        range("added_layers", self.added_layers, 0)?;
        check("added_layers.max", self.added_layers.max as f64, self.added_layers.max < 65000, "below 65000")?;
        positive("uniform_magnitude.shape", self.uniform_magnitude.shape)?;
        positive("uniform_magnitude.scale", self.uniform_magnitude.scale)?;
        probability("zoom.probability", self.zoom.probability)?;
        check("zoom.factor_std", self.zoom.factor_std, self.zoom.factor_std >= 0.0, ">= 0")?;
        probability("rotation.probability", self.rotation.probability)?;
        let angle = self.rotation.angle_std_deg;
        check("rotation.angle_std_deg", angle, angle >= 0.0, ">= 0")?;
        probability("local.probability", self.local.probability)?;
        range("local.grid", self.local.grid, 2)?;
        positive("local.magnitude.shape", self.local.magnitude.shape)?;
        positive("local.magnitude.scale", self.local.magnitude.scale)?;
        let k = self.hole_fill.kernel_size;
        check("hole_fill.kernel_size", k as f64, k % 2 == 1 && k >= 3, "odd and >= 3")?;
        positive("hole_fill.sigma", self.hole_fill.sigma)?;
        check("textures_per_sample", self.textures_per_sample as f64, self.textures_per_sample >= 1, ">= 1")?;
        check("outlines_per_sample", self.outlines_per_sample as f64, self.outlines_per_sample >= 1, ">= 1")?;
        let [lo, hi] = self.outline_size;
        if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
            bail!("recipe field `outline_size` = [{lo}, {hi}]: needs 0 < min <= max")
        }
        let env = self.environment_depth as f64;
        positive("environment_depth", env)
    }
}

fn check(name: &str, value: f64, ok: bool, what: &str) -> anyhow::Result<()> {
    if !ok || value.is_nan() {
        bail!("recipe field `{name}` = {value}: must be {what}");
    }
    Ok(())
}
