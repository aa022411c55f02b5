//! `GALLERY/state.json`: what the last `quintet view` wrote, so that a rerun redoes only the
//! samples whose inputs changed. A sample is kept when its `sample.json` has the size and
//! modification time recorded (or, when those moved, the same sha256), its eval entry and
//! picture have the same digest, its page exists, and the gallery code is the same
//! [`VIEW_VERSION`]. The summary kept per sample (render times, size, largest flow) lets the
//! overview be rebuilt without reading the kept samples again.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

/// Bumped whenever the pages or pictures change, so that every sample is redone.
pub const VIEW_VERSION: u32 = 1;

/// The state file's format name.
pub const STATE_FORMAT: &str = "quintet-gallery-state/1";

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub format: String,
    pub view_version: u32,
    /// By sample id.
    pub samples: BTreeMap<String, SampleState>,
    /// What the last run did.
    pub last_run: LastRun,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleState {
    pub sample_json: FileStamp,
    /// sha256 of the sample's eval entry and picture, or none without an eval report.
    pub eval_sha256: Option<String>,
    pub summary: SampleSummary,
}

/// Size, modification time and sha256 of a file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileStamp {
    pub bytes: u64,
    /// Nanoseconds since the Unix epoch.
    pub mtime_ns: u64,
    pub sha256: String,
}

/// What the overview needs of a sample: all finite.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SampleSummary {
    /// `render.seconds_per_frame` (finite values only).
    pub seconds_per_frame: Vec<f64>,
    pub resolution: [u32; 2],
    /// `stats.max_flow_px`, 0 where missing.
    pub max_flow_px: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LastRun {
    /// Samples whose page and pictures were written.
    pub written: Vec<String>,
    /// How many were kept as they were.
    pub kept: usize,
    /// Sample folders removed because the manifest no longer lists them.
    pub removed: Vec<String>,
}

impl State {
    /// The state in `path`, or an empty one where there is none, it does not parse, or an
    /// other version of the gallery wrote it (then everything is redone).
    pub fn load(path: &Path) -> State {
        let state = std::fs::read(path).ok().and_then(|bytes| serde_json::from_slice::<State>(&bytes).ok());
        match state {
            Some(state) if state.format == STATE_FORMAT && state.view_version == VIEW_VERSION => state,
            _ => State { format: STATE_FORMAT.to_owned(), view_version: VIEW_VERSION, ..State::default() },
        }
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        crate::package::write_atomic(path, &serde_json::to_vec_pretty(self)?)
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

/// Size and modification time of `path` (the cheap half of a [`FileStamp`]).
pub fn stat(path: &Path) -> Result<(u64, u64)> {
    let meta = std::fs::metadata(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mtime = meta
        .modified()
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
    Ok((meta.len(), mtime))
}
