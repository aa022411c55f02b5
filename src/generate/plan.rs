//! What a `generate` run makes: the recipe with the command line's overrides, its scenes, the
//! variants in their global order and the shard that owns each (`--shard I/N`), and the
//! queue of this shard's variants that are not on disk yet.
//!
//! The order and the shard rule are shared with `quintet cluster` (which only reads them), so
//! every view of a dataset agrees on which shard makes which variant.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use serde_json::{json, Value};

use crate::package;
use crate::recipe::{LoadedRecipe, Split};
use crate::render::Backend;
use crate::variant::{self, BaseScene};

/// One variant to make.
#[derive(Debug, Clone)]
pub struct Planned {
    /// Index of its scene in the recipe's scenes ([`load_scenes`]).
    pub scene: usize,
    pub variant: u32,
    /// The sample id, `<scene>-<vvvv>`.
    pub id: String,
    /// Its seed, from the recipe's master seed, the scene's name and the variant.
    pub seed: u64,
}

impl Planned {
    /// Variant `variant` of scene `scene` (index and name) under the master seed `master_seed`.
    pub fn new(scene: usize, name: &str, master_seed: u64, variant: u32) -> Planned {
        let seed = variant::variant_seed(master_seed, name, variant);
        Planned { scene, variant, id: format!("{name}-{variant:04}"), seed }
    }
}

/// The sample ids of a recipe in their global order (scene by scene, variant by variant):
/// `<scene>-<vvvv>`. Variant `global` belongs to shard `global mod N`.
pub fn variant_ids(scene_names: &[String], variants_per_scene: u32) -> Vec<String> {
    scene_names.iter().flat_map(|name| (0..variants_per_scene).map(move |v| format!("{name}-{v:04}"))).collect()
}

/// Whether the variant with global index `global` belongs to `shard` = (index, count).
pub fn in_shard(global: u64, (index, count): (u32, u32)) -> bool {
    global % u64::from(count) == u64::from(index)
}

/// Applies `--shard I/N` text.
pub fn parse_shard(text: &str) -> Result<(u32, u32), String> {
    let (i, n) = text.split_once('/').ok_or_else(|| format!("`{text}` is not I/N, e.g. 0/4"))?;
    match (i.trim().parse::<u32>(), n.trim().parse::<u32>()) {
        (Ok(i), Ok(n)) if n > 0 && i < n => Ok((i, n)),
        _ => Err(format!("`{text}`: I and N must be whole numbers with I < N, e.g. 0/4")),
    }
}

/// The recipe's scenes, loaded at its resolution and prepared for drawing; their names must
/// be unique (they prefix the sample ids).
pub fn load_scenes(recipe: &LoadedRecipe) -> Result<Vec<(BaseScene, Split)>> {
    let mut scenes = Vec::new();
    for (path, split) in recipe.scenes()? {
        let mut scene = crate::scene::load(&path)?;
        scene.camera.resolution = (recipe.recipe.resolution[0], recipe.recipe.resolution[1]);
        scenes.push((BaseScene::new(scene), split));
    }
    if scenes.is_empty() {
        bail!("the recipe names no scenes (`train_scenes`, `eval_scenes`, or --scene)");
    }
    let mut names: Vec<&str> = scenes.iter().map(|(s, _)| s.scene.name.as_str()).collect();
    names.sort();
    if let Some(pair) = names.windows(2).find(|w| w[0] == w[1]) {
        bail!("two scenes are both named `{}`; sample ids must be unique (rename a folder)", pair[0]);
    }
    Ok(scenes)
}

/// Writes `plan.json`: the recipe, the number of variants planned in all shards, the
/// renderer, the split and what each scene asks for that quintet or the backend ignores or
/// approximates. Returns the number planned.
pub(super) fn write_plan_file(
    out: &Path,
    recipe: &LoadedRecipe,
    scenes: &[(BaseScene, Split)],
    renderer: &Value,
    backend: Backend,
) -> Result<u64> {
    let split = json!({
        "train": scenes.iter().filter(|(_, s)| *s == Split::Train).map(|(b, _)| b.scene.name.clone()).collect::<Vec<_>>(),
        "eval": scenes.iter().filter(|(_, s)| *s == Split::Eval).map(|(b, _)| b.scene.name.clone()).collect::<Vec<_>>(),
    });
    let planned_total = scenes.len() as u64 * u64::from(recipe.recipe.variants_per_scene);
    // What each scene asks for that quintet or the backend ignores or approximates.
    let scene_warnings: serde_json::Map<String, Value> = scenes
        .iter()
        .map(|(base, _)| {
            let scene = &base.scene;
            let loader = scene.approximations.iter().map(|a| format!("{}: {}", a.object, a.message));
            let lines: Vec<String> = loader.chain(backend.approximations(scene)).collect();
            (scene.name.clone(), json!(lines))
        })
        .collect();
    let plan = json!({"recipe": recipe.recipe, "planned": planned_total, "renderer": renderer, "split": split,
                      "scene_warnings": scene_warnings});
    package::write_atomic(&package::plan_file(out), &serde_json::to_vec_pretty(&plan)?)?;

    Ok(planned_total)
}

/// This shard's variants in global order: the queue of those still to make (leftover
/// temporary folders removed; finished and rejected ones skipped) and every id in the shard.
pub(super) fn shard_queue(
    scenes: &[(BaseScene, Split)],
    recipe: &LoadedRecipe,
    out: &Path,
    shard: (u32, u32),
) -> Result<(VecDeque<Planned>, Vec<String>)> {
    let mut queue = VecDeque::new();
    let mut global = 0u64;
    let mut in_this_shard = Vec::new();
    for (index, (base, _)) in scenes.iter().enumerate() {
        for v in 0..recipe.recipe.variants_per_scene {
            if in_shard(global, shard) {
                let planned = Planned::new(index, &base.scene.name, recipe.recipe.seed, v);
                // Only this shard's leftovers: other shards may be writing theirs right now.
                package::remove_leftover(out, &planned.id)?;
                in_this_shard.push(planned.id.clone());
                if !package::is_done(out, &planned.id)? {
                    queue.push_back(planned);
                }
            }
            global += 1;
        }
    }
    Ok((queue, in_this_shard))
}

/// The recipe with the command line's overrides applied.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    pub scenes: Vec<PathBuf>,
    pub variants: Option<u32>,
    pub resolution: Option<(u32, u32)>,
    pub spp: Option<u32>,
    pub seed: Option<u64>,
    pub target_error: Option<f64>,
    pub max_spp: Option<u32>,
}

impl Overrides {
    pub fn apply(&self, recipe: &mut LoadedRecipe, cwd: &Path) -> Result<()> {
        if !self.scenes.is_empty() {
            let r = &mut recipe.recipe;
            r.train_scenes = self.scenes.iter().map(|p| cwd.join(p)).collect();
            r.eval_scenes.clear();
            r.scenes_dir = None;
        }
        let r = &mut recipe.recipe;
        if let Some(v) = self.variants {
            r.variants_per_scene = v;
        }
        if let Some((w, h)) = self.resolution {
            r.resolution = [w, h];
        }
        if let Some(spp) = self.spp {
            r.spp = spp;
        }
        if let Some(seed) = self.seed {
            r.seed = seed;
        }
        if let Some(error) = self.target_error {
            r.target_error = Some(error);
        }
        if let Some(max_spp) = self.max_spp {
            r.max_spp = max_spp;
        }
        r.validate()
    }
}
