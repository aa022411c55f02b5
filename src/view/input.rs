//! What the gallery is made from: a finalized dataset's card (`dataset.json`, the contract's
//! [`DatasetCard`], so that a card of a newer contract version is refused rather than shown
//! wrongly), its `manifest.jsonl` (the contract's [`ManifestEntry`]), and the `quintet eval`
//! report beside it when there is one (`report.json` and `pictures/<id>.png`, see
//! `crates/interp/src/eval.rs`). Each sample's `sample.json` is read as it is shown, as the
//! contract's [`SampleRecord`](quintet_contract::SampleRecord) (`super::run`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde_json::Value;

use quintet_contract::{records, DatasetCard, ManifestEntry};

/// A dataset as the gallery reads it.
pub struct Dataset {
    pub dir: PathBuf,
    /// `dataset.json`.
    pub card: DatasetCard,
    /// `manifest.jsonl`, in its order.
    pub manifest: Vec<ManifestEntry>,
    pub eval: Option<EvalReport>,
}

/// A `quintet eval` report.
pub struct EvalReport {
    pub dir: PathBuf,
    /// `report.json`.
    pub report: Value,
    /// `report.json`'s `per_sample`, by sample id.
    pub per_sample: BTreeMap<String, Value>,
}

impl EvalReport {
    /// `pictures/<id>.png`, where it exists.
    pub fn picture(&self, id: &str) -> Option<PathBuf> {
        Some(self.dir.join("pictures").join(format!("{id}.png"))).filter(|p| p.is_file())
    }
}

fn read_json(path: &Path) -> Result<Value> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_slice(&bytes).with_context(|| format!("{} is not valid JSON", path.display()))
}

/// The card and manifest of `dir`, and the eval report: `eval` when given (it must hold a
/// `report.json`), else `dir/eval` when it holds one.
pub fn load(dir: &Path, eval: Option<&Path>) -> Result<Dataset> {
    let card_path = dir.join("dataset.json");
    if !card_path.is_file() {
        bail!(
            "{} is missing: is {} a finalized quintet dataset? (`quintet finalize` writes it)",
            card_path.display(),
            dir.display()
        );
    }
    let bytes = std::fs::read(&card_path).with_context(|| format!("cannot read {}", card_path.display()))?;
    let card: DatasetCard = records::parse(&bytes, &card_path.display().to_string())?;
    let manifest = quintet_interp::eval::read_manifest(dir)?;
    let eval_dir = match eval {
        Some(eval) => {
            if !eval.join("report.json").is_file() {
                bail!("--eval {}: no report.json there (`quintet eval DATASET --out DIR` writes it)", eval.display());
            }
            Some(eval.to_path_buf())
        }
        None => Some(dir.join("eval")).filter(|d| d.join("report.json").is_file()),
    };
    let eval = eval_dir
        .map(|dir| -> Result<EvalReport> {
            let report = read_json(&dir.join("report.json"))?;
            let per_sample = report["per_sample"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|s| Some((s["id"].as_str()?.to_owned(), s.clone())))
                .collect();
            Ok(EvalReport { dir, report, per_sample })
        })
        .transpose()?;
    Ok(Dataset { dir: dir.to_path_buf(), card, manifest, eval })
}
