//! `quintet view DATASET [--out DIR] [--eval DIR]`: a static, self-contained HTML gallery of a
//! finalized dataset, for looking at what was generated without any tool but a browser (it
//! opens from `file://`: no server, no CDN, nothing outside the gallery folder).
//!
//! ```text
//! GALLERY/                     default DATASET/gallery
//!   index.html                 the overview: card, charts, splits, eval summary, sample grid
//!   style.css                  shared stylesheet
//!   flow-wheel.png             flow legend: colour of each direction and length
//!   flow-scale.png             flow legend: colour by length (pointing right)
//!   samples/<id>/index.html    one sample: frames, buffers, flows, visibility, eval
//!   samples/<id>/*.png         its pictures and grid thumbnail
//!   state.json                 what was written, for the next run ([`state`])
//! ```
//!
//! Reruns are incremental: a sample whose `sample.json` (size and mtime, else sha256) and eval
//! entry did not change keeps its page and pictures; the overview is always rewritten (it reads
//! only the card, the manifest and the state). Output is a function of the inputs: the same
//! dataset gives the same files.

pub mod html;
pub mod images;
pub mod input;
pub mod overview;
pub mod sample;
pub mod state;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use quintet_contract::{records, SampleRecord};
use rayon::prelude::*;
use serde_json::Value;
use sha2::{Digest, Sha256};

use state::{FileStamp, SampleState, SampleSummary, State};

/// What to show and where.
#[derive(Debug, Clone)]
pub struct ViewOptions {
    /// The finalized dataset.
    pub dataset: PathBuf,
    /// The gallery folder [default: DATASET/gallery].
    pub out: Option<PathBuf>,
    /// An eval report folder [default: DATASET/eval when it holds report.json].
    pub eval: Option<PathBuf>,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ViewReport {
    /// The overview page.
    pub index: PathBuf,
    pub written: usize,
    pub kept: usize,
    pub removed: usize,
    /// Bytes of `index.html`.
    pub index_bytes: usize,
    /// Whether an eval report was shown.
    pub eval: Option<PathBuf>,
}

/// The gallery folder of `options`.
pub fn gallery_dir(options: &ViewOptions) -> PathBuf {
    options.out.clone().unwrap_or_else(|| options.dataset.join("gallery"))
}

/// sha256 of a sample's eval inputs: its `per_sample` entry and its picture.
fn eval_digest(entry: &Value, picture: Option<&Path>) -> Result<String> {
    let mut hasher = Sha256::new();
    hasher.update(serde_json::to_vec(entry)?);
    if let Some(picture) = picture {
        hasher.update(std::fs::read(picture).with_context(|| format!("cannot read {}", picture.display()))?);
    }
    Ok(crate::package::hex(&hasher.finalize()))
}

/// Writes (or brings up to date) the gallery of `options.dataset`.
pub fn run(options: &ViewOptions, progress: impl Fn(&str) + Sync) -> Result<ViewReport> {
    let dataset = input::load(&options.dataset, options.eval.as_deref())?;
    let gallery = gallery_dir(options);
    let samples_out = gallery.join("samples");
    std::fs::create_dir_all(&samples_out).with_context(|| format!("cannot create {}", samples_out.display()))?;
    crate::package::write_atomic(&gallery.join("style.css"), html::STYLE.as_bytes())?;
    images::save(&images::wheel(), &gallery.join("flow-wheel.png"))?;
    images::save(&images::magnitude_scale(), &gallery.join("flow-scale.png"))?;

    let state_path = gallery.join("state.json");
    let old = State::load(&state_path);
    let total = dataset.manifest.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    // Per sample: its new state, and whether it was written.
    let results: Vec<(String, SampleState, bool)> = dataset
        .manifest
        .par_iter()
        .map(|entry| -> Result<(String, SampleState, bool)> {
            let dir = dataset.dir.join(&entry.path);
            let meta_path = dir.join("sample.json");
            let out = samples_out.join(&entry.id);
            let eval_entry = dataset.eval.as_ref().and_then(|e| e.per_sample.get(&entry.id));
            let eval_picture = dataset.eval.as_ref().and_then(|e| e.picture(&entry.id));
            let eval_sha256 = eval_entry.map(|e| eval_digest(e, eval_picture.as_deref())).transpose()?;
            let (bytes, mtime_ns) = state::stat(&meta_path)?;
            let previous = old.samples.get(&entry.id).filter(|s| {
                s.eval_sha256 == eval_sha256 && out.join("index.html").is_file() && s.sample_json.bytes == bytes
            });
            if let Some(previous) = previous.filter(|s| s.sample_json.mtime_ns == mtime_ns) {
                return Ok((entry.id.clone(), previous.clone(), false));
            }
            let text = std::fs::read(&meta_path).with_context(|| format!("cannot read {}", meta_path.display()))?;
            let stamp = FileStamp { bytes, mtime_ns, sha256: crate::package::sha256_hex(&text) };
            if let Some(previous) = previous.filter(|s| s.sample_json.sha256 == stamp.sha256) {
                let kept = SampleState { sample_json: stamp, ..previous.clone() };
                return Ok((entry.id.clone(), kept, false));
            }
            let meta: SampleRecord = records::parse(&text, &meta_path.display().to_string())?;
            let input = sample::SampleInput {
                entry,
                meta: &meta,
                dir: &dir,
                eval: eval_entry.map(|e| (e, eval_picture.as_deref())),
            };
            sample::write(&input, &out)?;
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(&format!("view: wrote {} ({n} written of {total})", entry.id));
            Ok((
                entry.id.clone(),
                SampleState { sample_json: stamp, eval_sha256, summary: sample::summary(&meta) },
                true,
            ))
        })
        .collect::<Result<_>>()?;

    let listed: std::collections::BTreeSet<&str> = dataset.manifest.iter().map(|e| e.id.as_str()).collect();
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(&samples_out)?.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !listed.contains(name.as_str()) && entry.path().is_dir() {
            std::fs::remove_dir_all(entry.path())
                .with_context(|| format!("cannot remove {}", entry.path().display()))?;
            removed.push(name);
        }
    }
    removed.sort();

    let summaries: BTreeMap<String, SampleSummary> =
        results.iter().map(|(id, s, _)| (id.clone(), s.summary.clone())).collect();
    let index_html = overview::page(&dataset, &summaries);
    let index = gallery.join("index.html");
    crate::package::write_atomic(&index, index_html.as_bytes())?;

    let written: Vec<String> = results.iter().filter(|(_, _, w)| *w).map(|(id, _, _)| id.clone()).collect();
    let kept = results.len() - written.len();
    let report = ViewReport {
        index,
        written: written.len(),
        kept,
        removed: removed.len(),
        index_bytes: index_html.len(),
        eval: dataset.eval.as_ref().map(|e| e.dir.clone()),
    };
    let state = State {
        format: state::STATE_FORMAT.to_owned(),
        view_version: state::VIEW_VERSION,
        samples: results.into_iter().map(|(id, s, _)| (id, s)).collect(),
        last_run: state::LastRun { written, kept, removed },
    };
    state.save(&state_path)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use quintet_contract::CONTRACT_VERSION;
    use serde_json::json;

    /// A sample.json of a newer contract version makes `quintet view` fail with the contract's
    /// message (which file, which version, what to do), rather than show it wrongly.
    #[test]
    fn a_newer_sample_json_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let dataset = dir.path().join("data");
        let card = json!({
            "contract_version": CONTRACT_VERSION,
            "conventions": {},
            "counts": {"accepted": 1, "planned": 1, "rejected": 0, "rejected_by_reason": {}},
            "format": quintet_contract::QUINTUPLET_FORMAT,
            "generator": {"name": "quintet", "version": env!("CARGO_PKG_VERSION")},
            "recipe": {"name": "newer"},
            "renderer": {"backend": "mitsuba", "backend_version": "3.9.1", "variant": "llvm_ad_rgb"},
            "renderer_messages": [],
            "scene_warnings": {},
            "seed": 7,
            "split": {"eval": [], "train": ["kitchen"]},
        });
        let entry = quintet_contract::ManifestEntry {
            camera_path: "move_camera".into(),
            contract_version: CONTRACT_VERSION,
            id: "kitchen-0000".into(),
            path: quintet_contract::sample_path("kitchen-0000"),
            scene: "kitchen".into(),
            split: "train".into(),
            variant: 0,
        };
        std::fs::create_dir_all(dataset.join(&entry.path)).unwrap();
        std::fs::write(dataset.join("dataset.json"), serde_json::to_vec_pretty(&card).unwrap()).unwrap();
        std::fs::write(dataset.join("manifest.jsonl"), format!("{}\n", serde_json::to_string(&entry).unwrap()))
            .unwrap();
        let newer = CONTRACT_VERSION + 1;
        assert_eq!(newer, 2);
        let sample_json = dataset.join(&entry.path).join("sample.json");
        std::fs::write(&sample_json, format!(r#"{{"contract_version": {newer}, "id": "kitchen-0000"}}"#)).unwrap();

        let options = ViewOptions { dataset: dataset.clone(), out: None, eval: None };
        let error = run(&options, |_| {}).unwrap_err();
        assert!(quintet_contract::records::is_version_error(&error), "{error:#}");
        let message = format!("{error:#}");
        let expected =
            quintet_contract::records::VersionError { file: sample_json.display().to_string(), found: newer };
        assert!(message.contains(&expected.to_string()), "{message}");
        assert!(message.contains("contract version 2") && message.contains("a quintet that knows"), "{message}");
    }
}
