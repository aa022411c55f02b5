//! More than one machine: the deterministic shards of `generate --shard I/N` as a Slurm array
//! job ([`slurm`]) or a Kubernetes Indexed Job ([`k8s`]), all writing into one output folder on
//! shared storage, and what such a run costs ([`plan`]). quintet schedules nothing itself: a
//! shard's progress is read from the output folder (`plan.json`, `samples/<id>/`,
//! `rejected/<id>.json`, and the small `shards/<I>-of-<N>.json` status that `generate` writes),
//! so every view of it agrees with what a rerun would do. `docs/cluster.md` describes it.

pub mod k8s;
pub mod plan;
pub mod slurm;

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::generate::plan::{in_shard, variant_ids};
pub use crate::generate::status::{read_shard_status, shard_status_file, shards_dir, ShardStatus};
use crate::package;
use crate::recipe::LoadedRecipe;

/// The variants of a dataset in their global order, split into `tasks` shards the way
/// `generate --shard I/N` splits them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Layout {
    pub scenes: Vec<String>,
    pub variants_per_scene: u32,
    pub tasks: u32,
}

impl Layout {
    /// From a recipe: its scenes' names as `generate` names them (the scene files must exist).
    pub fn from_recipe(recipe: &LoadedRecipe, tasks: u32) -> Result<Layout> {
        let scenes =
            recipe.scenes()?.iter().map(|(path, _)| crate::scene::tungsten::scene_name(path)).collect::<Vec<_>>();
        Layout::new(scenes, recipe.recipe.variants_per_scene, tasks)
    }

    /// From a dataset's `plan.json` (written by the first shard that started).
    pub fn from_plan(out: &Path, tasks: u32) -> Result<Layout> {
        let path = package::plan_file(out);
        let plan: serde_json::Value = serde_json::from_slice(
            &std::fs::read(&path)
                .with_context(|| format!("{} is missing: no shard has started yet", path.display()))?,
        )
        .with_context(|| format!("{} is not valid JSON", path.display()))?;
        let names = |split: &str| -> Vec<String> {
            plan["split"][split].as_array().into_iter().flatten().filter_map(|n| n.as_str().map(String::from)).collect()
        };
        let mut scenes = names("train");
        scenes.extend(names("eval"));
        let variants = plan["recipe"]["variants_per_scene"].as_u64().context("plan.json has no variants_per_scene")?;
        Layout::new(scenes, variants as u32, tasks)
    }

    fn new(scenes: Vec<String>, variants_per_scene: u32, tasks: u32) -> Result<Layout> {
        if tasks == 0 {
            bail!("the number of tasks must be at least 1");
        }
        Ok(Layout { scenes, variants_per_scene, tasks })
    }

    /// Every sample id, in global order.
    pub fn ids(&self) -> Vec<String> {
        variant_ids(&self.scenes, self.variants_per_scene)
    }

    /// The ids of shard `index`.
    pub fn shard_ids(&self, index: u32) -> Vec<String> {
        self.ids()
            .into_iter()
            .enumerate()
            .filter(|(global, _)| in_shard(*global as u64, (index, self.tasks)))
            .map(|(_, id)| id)
            .collect()
    }
}

/// Where one variant stands on disk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VariantState {
    /// `samples/<id>/sample.json` is there (samples are renamed into place only when whole).
    Accepted,
    /// `rejected/<id>.json`, with its reason code.
    Rejected(String),
    /// Not made yet (perhaps being written: `samples/.tmp-<id>`).
    Remaining,
}

/// A variant's state. With `verify`, an accepted sample's files are checked against their
/// checksums too (slow on a large dataset: it reads everything).
pub fn variant_state(out: &Path, id: &str, verify: bool) -> VariantState {
    if let Some(reason) = package::rejection_reason(out, id) {
        return VariantState::Rejected(reason);
    }
    let dir = package::samples_dir(out).join(id);
    let present = if verify { package::sample_is_complete(&dir) } else { dir.join("sample.json").is_file() };
    if present {
        VariantState::Accepted
    } else {
        VariantState::Remaining
    }
}

/// One shard's progress, read from the output folder.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShardProgress {
    pub shard: u32,
    pub planned: u64,
    pub accepted: u64,
    pub rejected: u64,
    pub remaining: u64,
    /// Remaining variants with a temporary folder: being written now, or left by a killed run.
    pub writing: u64,
    pub rejected_by_reason: BTreeMap<String, u64>,
    /// The first few remaining ids.
    pub remaining_ids: Vec<String>,
    /// What the shard's last `generate` run recorded.
    pub status: Option<ShardStatus>,
}

impl ShardProgress {
    /// Every variant of the shard is accepted or rejected.
    pub fn complete(&self) -> bool {
        self.remaining == 0
    }
}

/// Every shard's progress.
pub fn progress(out: &Path, layout: &Layout, verify: bool) -> Vec<ShardProgress> {
    let ids = layout.ids();
    (0..layout.tasks)
        .map(|shard| {
            let mut p = ShardProgress {
                shard,
                planned: 0,
                accepted: 0,
                rejected: 0,
                remaining: 0,
                writing: 0,
                rejected_by_reason: BTreeMap::new(),
                remaining_ids: Vec::new(),
                status: read_shard_status(out, (shard, layout.tasks)),
            };
            let mine = ids.iter().enumerate().filter(|(g, _)| in_shard(*g as u64, (shard, layout.tasks)));
            for (_, id) in mine {
                p.planned += 1;
                match variant_state(out, id, verify) {
                    VariantState::Accepted => p.accepted += 1,
                    VariantState::Rejected(reason) => {
                        p.rejected += 1;
                        *p.rejected_by_reason.entry(reason).or_default() += 1;
                    }
                    VariantState::Remaining => {
                        p.remaining += 1;
                        if package::samples_dir(out).join(format!(".tmp-{id}")).exists() {
                            p.writing += 1;
                        }
                        if p.remaining_ids.len() < 5 {
                            p.remaining_ids.push(id.clone());
                        }
                    }
                }
            }
            p
        })
        .collect()
}

/// Slurm-style index list: `0-3,7,9-10`.
pub fn index_list(indices: &[u32]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let start = indices[i];
        let mut end = start;
        while i + 1 < indices.len() && indices[i + 1] == end + 1 {
            i += 1;
            end = indices[i];
        }
        parts.push(if start == end { start.to_string() } else { format!("{start}-{end}") });
        i += 1;
    }
    parts.join(",")
}

/// Parses [`index_list`]'s form back (also Slurm's `%4` step suffix is ignored).
pub fn parse_index_list(text: &str) -> Option<Vec<u32>> {
    let text = text.split('%').next()?.trim_matches(|c| c == '[' || c == ']');
    let mut out = Vec::new();
    for part in text.split(',').filter(|p| !p.is_empty()) {
        match part.split_once('-') {
            Some((a, b)) => out.extend(a.parse::<u32>().ok()?..=b.parse::<u32>().ok()?),
            None => out.push(part.parse().ok()?),
        }
    }
    Some(out)
}

/// Quotes `text` for a POSIX shell.
pub fn shell_quote(text: &str) -> String {
    if !text.is_empty() && text.chars().all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c)) {
        text.to_string()
    } else {
        format!("'{}'", text.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_lists_round_trip() {
        assert_eq!(index_list(&[0, 1, 2, 3]), "0-3");
        assert_eq!(index_list(&[1, 3, 4, 5, 9]), "1,3-5,9");
        assert_eq!(index_list(&[]), "");
        assert_eq!(parse_index_list("1,3-5,9"), Some(vec![1, 3, 4, 5, 9]));
        assert_eq!(parse_index_list("[2-3]"), Some(vec![2, 3]));
        assert_eq!(parse_index_list("0-3%2"), Some(vec![0, 1, 2, 3]));
    }

    #[test]
    fn layout_splits_like_generate() {
        let layout = Layout::new(vec!["a".into(), "b".into()], 3, 4).unwrap();
        assert_eq!(layout.ids(), ["a-0000", "a-0001", "a-0002", "b-0000", "b-0001", "b-0002"]);
        assert_eq!(layout.shard_ids(0), ["a-0000", "b-0001"]);
        assert_eq!(layout.shard_ids(3), ["b-0000"]);
        let all: usize = (0..4).map(|i| layout.shard_ids(i).len()).sum();
        assert_eq!(all, 6);
    }

    #[test]
    fn quoting() {
        assert_eq!(shell_quote("/a/b-c.json"), "/a/b-c.json");
        assert_eq!(shell_quote("a b'c"), r"'a b'\''c'");
    }
}
