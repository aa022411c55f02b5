//! Recipes: what a dataset is made of (scenes, variants, resolution, sampling, randomization,
//! motion, filters), read from JSON with every field optional and every default written out
//! again in the dataset card. `templates/quick.json` is the embedded default.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

/// The embedded default recipe (the shipped scenes, small and fast).
pub const QUICK: &str = include_str!("../templates/quick.json");

/// Where the embedded recipe's relative paths resolve: the source tree's `templates/`.
pub const QUICK_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/templates");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Recipe {
    /// A name for the dataset card.
    pub name: String,
    /// Folder that relative scene paths start from (default: the recipe's own folder).
    pub scenes_dir: Option<PathBuf>,
    /// Training scenes: scene files, or folders holding one (`scene.json` or a single `.json`).
    pub train_scenes: Vec<PathBuf>,
    /// Evaluation scenes (the split is by scene).
    pub eval_scenes: Vec<PathBuf>,
    /// Static variants drawn per scene.
    pub variants_per_scene: u32,
    /// Frames per sample, interpolated between the variant and its transformed copy; the
    /// contract's [`quintet_contract::FRAME_COUNT`], the only count a recipe accepts.
    pub frames: u32,
    /// Width and height in pixels.
    pub resolution: [u32; 2],
    /// Samples per pixel of the colour pass.
    pub spp: u32,
    /// Denoise the colour with Intel Open Image Denoise (albedo and normal as guides).
    pub denoise: bool,
    /// OIDN quality: "fast", "balanced" or "high".
    pub denoise_quality: String,
    /// Keep the raw colour as `noisy.R/G/B` when denoising.
    pub keep_noisy: bool,
    /// Render each frame's colour in rounds until the estimated error of what is written
    /// (denoised when `denoise`) is at most this, or `max_spp` is reached; `spp` is then unused.
    /// A display-referred RMS error (ACES and sRGB, values 0–1: 0.01 is 40 dB PSNR); see
    /// [`crate::render::targeted`]. `null`: every frame at `spp`.
    pub target_error: Option<f64>,
    /// The most samples per pixel a frame takes with `target_error`.
    pub max_spp: u32,
    /// Master seed; a variant's seed derives from (seed, scene, variant index).
    pub seed: u64,
    pub camera: CameraRecipe,
    pub materials: MaterialRecipe,
    pub lights: LightRecipe,
    pub environment: EnvironmentRecipe,
    pub objects: ObjectRecipe,
    pub motion: MotionRecipe,
    pub filters: FilterRecipe,
    pub worker: WorkerRecipe,
}

/// Camera placement. Lengths are fractions of the scene's bounding-box diagonal, so recipes
/// work for scenes modelled at any scale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraRecipe {
    /// Horizontal field of view range in degrees.
    pub fov_deg: [f64; 2],
    /// Minimum distance from the camera to any surface.
    pub clearance: f64,
    /// Distance range from the camera to the look-at point.
    pub look_distance: [f64; 2],
    /// Attempts at a valid camera before the variant is rejected.
    pub attempts: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MaterialRecipe {
    /// Probability that a material's parameters (colour, roughness) are perturbed.
    pub perturb_probability: f64,
    /// Largest relative change of a colour channel or roughness when perturbed.
    pub perturb_amount: f64,
    /// Probability that a surface's material is swapped for another of the same BSDF kind.
    pub swap_probability: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightRecipe {
    /// Range of the factor applied to each existing emitter.
    pub emission_scale: [f64; 2],
    /// Range of the number of point lights added.
    pub added: [u32; 2],
    /// Range of an added light's intensity, in units of (scene diagonal / 4)² W/sr.
    pub added_intensity: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvironmentRecipe {
    /// Rotate environment maps about the vertical axis by a uniform angle.
    pub rotate: bool,
    /// Range of the factor applied to the environment's radiance.
    pub intensity: [f64; 2],
    /// Lat-long HDR maps to swap in (relative to the recipe); empty keeps the scene's.
    pub maps: Vec<PathBuf>,
    /// Probability of swapping in one of `maps`.
    pub swap_probability: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectRecipe {
    /// Range of the number of objects added on upward-facing surfaces.
    pub added: [u32; 2],
    /// Procedural objects to choose from: sphere, table, chair, pillow, plate, vase, teapot.
    pub library: Vec<String>,
    /// Attempts at placing one object without interpenetration.
    pub attempts: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionRecipe {
    /// Camera-path choices, drawn uniformly: move_camera, move_look_at, move_both.
    pub camera_paths: Vec<String>,
    /// Range of the camera's (or look-at point's) displacement, as a fraction of the distance
    /// from the camera to the look-at point.
    pub camera_displacement: [f64; 2],
    /// Range of an added object's translation, as a fraction of the scene diagonal.
    pub object_translation: [f64; 2],
    /// Standard deviation of an added object's rotation about the vertical, in degrees.
    pub object_rotation_deg: f64,
    /// Redraws of a drawn motion that fails a pre-render filter: an added object's motion
    /// through other geometry (after the last, the object stays still), the camera's path
    /// (after the last, the variant is rejected with the last failure's reason).
    pub redraws: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilterRecipe {
    /// Reject a sample whose frames see the environment in more than this fraction of pixels.
    pub max_environment_fraction: f64,
    /// Reject a sample whose largest flow between the first and last frame is below this (px).
    pub min_motion_px: f64,
    /// Camera positions along the path checked for clearance.
    pub path_checks: u32,
    /// Reject a sample with a frame whose mean luminance (Rec. 709, linear) is below this.
    pub min_mean_luminance: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkerRecipe {
    /// Seconds one frame may take before its worker is stopped and restarted.
    pub timeout_s: f64,
    /// Retries of a variant whose worker crashed or hung, before it is rejected.
    pub retries: u32,
}

impl Default for Recipe {
    fn default() -> Self {
        Recipe {
            name: "quintet".into(),
            scenes_dir: None,
            train_scenes: Vec::new(),
            eval_scenes: Vec::new(),
            variants_per_scene: 4,
            frames: quintet_contract::FRAME_COUNT as u32,
            resolution: [320, 195],
            spp: 64,
            denoise: true,
            denoise_quality: "high".into(),
            keep_noisy: false,
            target_error: None,
            max_spp: 1024,
            seed: 1,
            camera: CameraRecipe::default(),
            materials: MaterialRecipe::default(),
            lights: LightRecipe::default(),
            environment: EnvironmentRecipe::default(),
            objects: ObjectRecipe::default(),
            motion: MotionRecipe::default(),
            filters: FilterRecipe::default(),
            worker: WorkerRecipe::default(),
        }
    }
}

impl Default for CameraRecipe {
    fn default() -> Self {
        CameraRecipe { fov_deg: [40.0, 75.0], clearance: 0.02, look_distance: [0.08, 0.5], attempts: 200 }
    }
}

impl Default for MaterialRecipe {
    fn default() -> Self {
        MaterialRecipe { perturb_probability: 0.5, perturb_amount: 0.3, swap_probability: 0.15 }
    }
}

impl Default for LightRecipe {
    fn default() -> Self {
        LightRecipe { emission_scale: [0.5, 2.0], added: [0, 2], added_intensity: [0.5, 3.0] }
    }
}

impl Default for EnvironmentRecipe {
    fn default() -> Self {
        EnvironmentRecipe { rotate: true, intensity: [0.5, 2.0], maps: Vec::new(), swap_probability: 0.5 }
    }
}

impl Default for ObjectRecipe {
    fn default() -> Self {
        ObjectRecipe {
            added: [1, 3],
            library: ["sphere", "table", "chair", "pillow", "plate", "vase", "teapot"].map(String::from).to_vec(),
            attempts: 40,
        }
    }
}

impl Default for MotionRecipe {
    fn default() -> Self {
        MotionRecipe {
            camera_paths: ["move_camera", "move_look_at", "move_both"].map(String::from).to_vec(),
            camera_displacement: [0.01, 0.06],
            object_translation: [0.0, 0.03],
            object_rotation_deg: 10.0,
            redraws: 20,
        }
    }
}

impl Default for FilterRecipe {
    fn default() -> Self {
        FilterRecipe { max_environment_fraction: 0.9, min_motion_px: 0.5, path_checks: 8, min_mean_luminance: 1e-3 }
    }
}

impl Default for WorkerRecipe {
    fn default() -> Self {
        WorkerRecipe { timeout_s: 1800.0, retries: 2 }
    }
}

/// A recipe with the folder its relative paths start from.
#[derive(Debug, Clone)]
pub struct LoadedRecipe {
    pub recipe: Recipe,
    pub base_dir: PathBuf,
}

impl LoadedRecipe {
    /// Reads a recipe file, or the embedded quick recipe when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<LoadedRecipe> {
        let (text, base_dir) = match path {
            Some(path) => (
                std::fs::read_to_string(path).with_context(|| format!("cannot read recipe {}", path.display()))?,
                path.parent().map(Path::to_path_buf).unwrap_or_default(),
            ),
            None => (QUICK.to_string(), PathBuf::from(QUICK_DIR)),
        };
        let name = path.map_or("the embedded quick recipe".to_string(), |p| p.display().to_string());
        let recipe: Recipe = serde_json::from_str(&text).with_context(|| format!("{name} is not a valid recipe"))?;
        recipe.validate().with_context(|| format!("{name} is not a valid recipe"))?;
        Ok(LoadedRecipe { recipe, base_dir })
    }

    /// Every scene with its split, paths resolved and folders turned into their scene file.
    pub fn scenes(&self) -> Result<Vec<(PathBuf, Split)>> {
        let base = match &self.recipe.scenes_dir {
            Some(dir) => self.base_dir.join(dir),
            None => self.base_dir.clone(),
        };
        let train = self.recipe.train_scenes.iter().map(|p| (p, Split::Train));
        let eval = self.recipe.eval_scenes.iter().map(|p| (p, Split::Eval));
        train.chain(eval).map(|(path, split)| Ok((scene_file(&base.join(path))?, split))).collect()
    }
}

/// Which part of the dataset a scene's samples go to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Eval,
}

impl Split {
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Eval => "eval",
        }
    }
}

/// A scene file, or the scene file inside a folder (`scene.json`, else the folder's only
/// `.json` file).
pub fn scene_file(path: &Path) -> Result<PathBuf> {
    if path.is_file() {
        return Ok(path.to_path_buf());
    }
    if !path.is_dir() {
        bail!("scene {} does not exist (give a scene file or a folder holding one)", path.display());
    }
    let named = path.join("scene.json");
    if named.is_file() {
        return Ok(named);
    }
    let mut candidates: Vec<PathBuf> = std::fs::read_dir(path)?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    candidates.sort();
    match candidates.as_slice() {
        [one] => Ok(one.clone()),
        [] => bail!("{} holds no scene file (.json)", path.display()),
        _ => bail!("{} holds several .json files; name the scene file itself", path.display()),
    }
}

impl Recipe {
    /// Checks ranges and names, so that a bad recipe fails before anything renders.
    pub fn validate(&self) -> Result<()> {
        let range = |name: &str, [lo, hi]: [f64; 2], min: f64, max: f64| -> Result<()> {
            if !(lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max) {
                bail!("`{name}` = [{lo}, {hi}] must be an increasing range inside [{min}, {max}]");
            }
            Ok(())
        };
        let probability = |name: &str, p: f64| -> Result<()> {
            if !(0.0..=1.0).contains(&p) {
                bail!("`{name}` = {p} must be a probability in [0, 1]");
            }
            Ok(())
        };
        if self.frames as usize != quintet_contract::FRAME_COUNT {
            bail!(
                "`frames` = {}: a sample has exactly {} frames (the data contract's quintuplets, which \
                 the interpolation crate and the Python loader read); set `frames` to {} or leave it out",
                self.frames,
                quintet_contract::FRAME_COUNT,
                quintet_contract::FRAME_COUNT
            );
        }
        if self.resolution[0] == 0 || self.resolution[1] == 0 {
            bail!("`resolution` = {:?} must be at least 1×1", self.resolution);
        }
        if self.spp == 0 {
            bail!("`spp` must be at least 1");
        }
        if let Some(error) = self.target_error {
            if !(error > 0.0 && error < 1.0) {
                bail!(
                    "`target_error` = {error} must be above 0 and below 1: a display-referred RMS error \
                     (0.01 is 40 dB PSNR, 0.02 is 34 dB); leave it out for a fixed `spp`"
                );
            }
        }
        if self.max_spp < 2 {
            bail!("`max_spp` = {} must be at least 2 (a targeted frame is rendered as two halves)", self.max_spp);
        }
        if !["fast", "balanced", "high"].contains(&self.denoise_quality.as_str()) {
            bail!("`denoise_quality` = {:?} must be fast, balanced or high", self.denoise_quality);
        }
        range("camera.fov_deg", self.camera.fov_deg, 1e-3, 179.0)?;
        range("camera.look_distance", self.camera.look_distance, 0.0, 10.0)?;
        range("lights.emission_scale", self.lights.emission_scale, 0.0, 1e6)?;
        range("lights.added_intensity", self.lights.added_intensity, 0.0, 1e6)?;
        range("environment.intensity", self.environment.intensity, 0.0, 1e6)?;
        range("motion.camera_displacement", self.motion.camera_displacement, 0.0, 10.0)?;
        range("motion.object_translation", self.motion.object_translation, 0.0, 10.0)?;
        probability("materials.perturb_probability", self.materials.perturb_probability)?;
        probability("materials.swap_probability", self.materials.swap_probability)?;
        probability("environment.swap_probability", self.environment.swap_probability)?;
        probability("filters.max_environment_fraction", self.filters.max_environment_fraction)?;
        for path in &self.motion.camera_paths {
            if !["move_camera", "move_look_at", "move_both"].contains(&path.as_str()) {
                bail!("`motion.camera_paths` has {path:?}: use move_camera, move_look_at or move_both");
            }
        }
        if self.motion.camera_paths.is_empty() {
            bail!("`motion.camera_paths` is empty");
        }
        for object in &self.objects.library {
            if !crate::objects::NAMES.contains(&object.as_str()) {
                bail!("`objects.library` has {object:?}: known objects are {}", crate::objects::NAMES.join(", "));
            }
        }
        if self.lights.added[0] > self.lights.added[1] || self.objects.added[0] > self.objects.added[1] {
            bail!("`lights.added` and `objects.added` must be increasing ranges");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_any_frame_count_but_the_contracts() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("three.json");
        let mut recipe: serde_json::Value = serde_json::from_str(QUICK).unwrap();
        recipe["frames"] = 3.into();
        std::fs::write(&path, recipe.to_string()).unwrap();
        let error = format!("{:#}", LoadedRecipe::load(Some(&path)).unwrap_err());
        assert!(
            error.contains("three.json") && error.contains("`frames` = 3: a sample has exactly 5 frames"),
            "{error}"
        );
        assert!(LoadedRecipe::load(None).is_ok());
    }

    #[test]
    fn a_target_error_is_a_display_rms_error_and_the_cap_at_least_two() {
        let check = |target_error, max_spp| Recipe { target_error, max_spp, ..Recipe::default() }.validate();
        assert!(check(None, 2).is_ok() && check(Some(0.01), 1024).is_ok());
        for bad in [0.0, -0.1, 1.0, f64::NAN, f64::INFINITY] {
            let error = check(Some(bad), 1024).unwrap_err().to_string();
            assert!(error.contains("`target_error`") && error.contains("40 dB"), "{bad}: {error}");
        }
        assert!(check(Some(0.01), 1).unwrap_err().to_string().contains("`max_spp` = 1"));
    }
}
