//! The samples of a generated dataset as every export format reads them: the manifest's
//! entries in its order, each with its `sample.json` and the frame files that file lists, and
//! every byte checked against the size and sha256 `sample.json` records, so that a corrupt
//! dataset is refused rather than exported.
//!
//! Only sizes and digests stay in memory (a dataset can hold a hundred thousand samples);
//! a format reads each file when it writes it.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use quintet_contract::{records, SampleRecord, QUINTUPLET_FORMAT};

use crate::package::sha256_hex;

/// A file of a sample as its `sample.json` records it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileRecord {
    /// The file's name in the sample folder, e.g. `frame_0.exr`.
    pub name: String,
    /// Its size in bytes.
    pub bytes: u64,
    /// Its sha256, lowercase hex.
    pub sha256: String,
}

/// One accepted sample of the dataset.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The sample id, e.g. `kitchen-0042` (`sample.json`'s `id`, the same as the manifest's).
    pub id: String,
    /// The manifest's split, e.g. `train`.
    pub split: String,
    /// The sample folder.
    pub dir: PathBuf,
    /// `sample.json` itself: its size and sha256 when it was listed.
    pub meta: FileRecord,
    /// `frame_0.exr` … in frame order, as `sample.json`'s `files` records them.
    pub frames: Vec<FileRecord>,
}

impl Sample {
    /// The bytes of `sample.json` and every frame together.
    pub fn payload_bytes(&self) -> u64 {
        self.meta.bytes + self.frames.iter().map(|f| f.bytes).sum::<u64>()
    }

    /// Reads one of this sample's files and checks it against its record (for `sample.json`:
    /// that it did not change since [`read_samples`] listed it).
    pub fn read(&self, file: &FileRecord) -> Result<Vec<u8>> {
        let path = self.dir.join(&file.name);
        let bytes = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let recorded = |value: &dyn std::fmt::Display| match file.name.as_str() {
            META => format!("{value} when the export began"),
            _ => format!("sample.json records {value}"),
        };
        if bytes.len() as u64 != file.bytes {
            bail!("{}: {} bytes, {}; {REDO}", path.display(), bytes.len(), recorded(&file.bytes));
        }
        let sha256 = sha256_hex(&bytes);
        if sha256 != file.sha256 {
            bail!("{}: sha256 {sha256}, {}; {REDO}", path.display(), recorded(&file.sha256));
        }
        Ok(bytes)
    }
}

/// The file every sample folder holds.
pub const META: &str = "sample.json";
/// What to do about a sample that is not as its sample.json says.
const REDO: &str = "the dataset is corrupt or changing: rerun `quintet generate` with the same options (it redoes \
                    samples that fail their checksums), then `quintet finalize`, and export again";

/// Every sample of `DATASET/manifest.jsonl`, in the manifest's order, with its `sample.json`
/// read and checked: the contract's format, the manifest's id, and a size and sha256 for each
/// frame. The frames themselves are read later, by [`Sample::read`].
pub fn read_samples(dataset: &Path) -> Result<Vec<Sample>> {
    let entries = quintet_interp::eval::read_manifest(dataset)?;
    entries
        .into_iter()
        .map(|entry| {
            let dir = dataset.join(&entry.path);
            let path = dir.join(META);
            let bytes = std::fs::read(&path).with_context(|| {
                format!("cannot read {} (listed in manifest.jsonl as {})", path.display(), entry.id)
            })?;
            let meta: SampleRecord = records::parse(&bytes, &path.display().to_string())?;
            if meta.format != QUINTUPLET_FORMAT {
                bail!("{}: format {:?}, this quintet exports {QUINTUPLET_FORMAT:?}", path.display(), meta.format);
            }
            if meta.id != entry.id {
                bail!("{}: id {:?}, manifest.jsonl says {:?}", path.display(), meta.id, entry.id);
            }
            let frames = frame_records(&meta, &path)?;
            let record = FileRecord { name: META.into(), bytes: bytes.len() as u64, sha256: sha256_hex(&bytes) };
            Ok(Sample { id: entry.id, split: entry.split, dir, meta: record, frames })
        })
        .collect()
}

/// `frame_K.exr` for every entry of `frames`, with the size and sha256 `files` records.
fn frame_records(meta: &SampleRecord, path: &Path) -> Result<Vec<FileRecord>> {
    let count = meta.frames.len();
    if count == 0 {
        bail!("{}: no `frames`", path.display());
    }
    (0..count)
        .map(|k| {
            let name = quintet_contract::frame_file(k);
            match meta.files.get(&name) {
                Some(entry) => Ok(FileRecord { bytes: entry.bytes, sha256: entry.sha256.clone(), name }),
                None => bail!("{}: `files` has no bytes and sha256 for {name}", path.display()),
            }
        })
        .collect()
}
