//! `quintet export --format webdataset`: tar shards, one set per split, that the `webdataset`
//! package and `quintet.shards` read sequentially — from a disk, a pipe or object storage
//! (docs/dataset-format.md, "Shards"; docs/training.md).
//!
//! ```text
//! OUT/
//!   index.json               splits, their shards, samples and sha256 per shard
//!   dataset.json             the dataset's card, unchanged
//!   train/shard-000000.tar …  the split's samples in manifest order
//!   eval/shard-000000.tar …
//! ```
//!
//! A sample is one webdataset key: the members `<key>.sample.json` (unchanged, so it keeps every
//! frame's sha256) and `<key>.frame_0.exr` … `<key>.frame_4.exr` (the files' bytes), consecutive
//! in the tar. The preview PNG is left out. webdataset cuts a member name at its first dot, so
//! the key is the sample id with `%` written `%25` and `.` written `%2E` ([`key`]).
//!
//! Deterministic: where shards end follows from the manifest, the sizes sample.json records and
//! the limits; tar headers carry mtime 0, uid and gid 0, mode 0644 and no owner names; so the
//! same dataset and options give byte-identical shards and index.json, on any machine.
//!
//! Resumable: a shard is written as `shard-N.tar.partial` and renamed when complete, then
//! index.json is rewritten with its size and sha256 (`"complete": false` until the last). A
//! rerun keeps each shard whose file still has the recorded sha256 and whose samples are the
//! same (`contents_sha256`: the sha256 of their sample.json files, which hold every frame's
//! sha256), and writes the others.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::source::{self, Sample};
use crate::package::{hex, write_atomic};

/// `index.json`'s `format`: the layout this module writes.
pub const FORMAT: &str = "quintet-webdataset/1";
/// The export's index, at the top of the output folder.
pub const INDEX: &str = "index.json";
/// `--shard-size`'s default: 1 GiB, within webdataset's advice of shards from 100 MB to a few GB.
pub const DEFAULT_SHARD_BYTES: u64 = 1 << 30;

/// Where a shard ends. A shard takes samples in order while both limits hold; a sample larger
/// than `bytes` makes a shard of its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardLimits {
    /// The most bytes of sample files (sample.json and frames, as sample.json records them) in
    /// one shard; the tar adds 512 bytes of header per member and pads each to 512 bytes.
    pub bytes: u64,
    /// The most samples in one shard, when limited.
    pub samples: Option<u64>,
}

/// `index.json`: what an export holds, for a training job to list its shards and check them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Index {
    /// [`FORMAT`].
    pub format: String,
    /// The samples' contract, `quintuplet/1`.
    pub contract: String,
    /// How a webdataset key is made from a sample id.
    pub key: String,
    /// The members of each key, in their order.
    pub members: String,
    /// The limits the shards were cut with.
    pub shard_limits: ShardLimits,
    /// The sha256 of the dataset's manifest.jsonl.
    pub manifest_sha256: String,
    /// False while the export runs (or after it stopped): shards without `sha256` are not
    /// written yet.
    pub complete: bool,
    /// By split name.
    pub splits: BTreeMap<String, SplitIndex>,
}

/// One split's shard set.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitIndex {
    /// Samples in the split.
    pub samples: u64,
    /// The shards as one webdataset URL pattern relative to the output folder, e.g.
    /// `train/shard-{000000..000009}.tar` (brace expansion).
    pub urls: String,
    /// In order.
    pub shards: Vec<ShardRecord>,
}

/// One shard.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardRecord {
    /// Relative to the output folder, e.g. `train/shard-000000.tar`.
    pub path: String,
    /// Samples (keys) in it.
    pub samples: u64,
    /// The sha256 of its samples' sample.json sha256s (hex, one line each): what it was made of.
    pub contents_sha256: String,
    /// The tar's size, once written.
    pub bytes: Option<u64>,
    /// The tar's sha256, once written.
    pub sha256: Option<String>,
}

/// A `--shard-size` value: bytes, or a number with `K`, `M`, `G` or `T` (powers of 1024;
/// `KiB`, `MB`… are read the same way), e.g. `512M`.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let trimmed = text.trim();
    let digits = trimmed.find(|c: char| !c.is_ascii_digit()).unwrap_or(trimmed.len());
    let (number, unit) = trimmed.split_at(digits);
    let unit = unit.trim().to_ascii_uppercase();
    let unit = unit.strip_suffix('B').unwrap_or(&unit);
    let shift = match unit.strip_suffix('I').unwrap_or(unit) {
        "" => 0,
        "K" => 10,
        "M" => 20,
        "G" => 30,
        "T" => 40,
        _ => return Err(format!("`{text}`: the unit must be K, M, G or T (powers of 1024), e.g. 512M")),
    };
    number
        .parse::<u64>()
        .ok()
        .filter(|&n| n > 0)
        .and_then(|n| n.checked_mul(1 << shift))
        .ok_or_else(|| format!("`{text}` is not a size in bytes above 0, e.g. 1G or 268435456"))
}

/// The webdataset key of a sample id: `%` becomes `%25` and `.` becomes `%2E`, so the key has no
/// dot (webdataset takes everything after a member name's first dot as the extension) and the id
/// can be read back (`%2E` to `.`, then `%25` to `%`). An id that cannot name a tar member is an error.
pub fn key(id: &str) -> Result<String> {
    if id.is_empty() || id.contains(['/', '\\']) || id.chars().any(char::is_control) {
        bail!("sample id {id:?} cannot be a webdataset key (empty, a slash or a control character)");
    }
    Ok(id.replace('%', "%25").replace('.', "%2E"))
}

/// A shard of the plan: its record (not yet written) and its samples.
struct Planned<'a> {
    record: ShardRecord,
    samples: Vec<&'a Sample>,
}

/// Exports `dataset` into `out` (see the module's documentation); `progress` gets a line per
/// shard. Returns the summary to print.
pub fn export(dataset: &Path, out: &Path, limits: ShardLimits, progress: &mut dyn FnMut(&str)) -> Result<String> {
    if limits.samples == Some(0) {
        bail!("--shard-samples must be at least 1");
    }
    let samples = source::read_samples(dataset)?;
    if samples.is_empty() {
        bail!("{} lists no samples: nothing to export", dataset.join("manifest.jsonl").display());
    }
    let card_path = dataset.join("dataset.json");
    let card = std::fs::read(&card_path)
        .with_context(|| format!("cannot read {}; run `quintet finalize` on the dataset first", card_path.display()))?;
    let manifest = std::fs::read(dataset.join("manifest.jsonl"))?;
    let plan = plan(&samples, limits)?;
    let earlier = earlier_index(out)?;
    let mut index = Index {
        format: FORMAT.into(),
        contract: quintet_contract::QUINTUPLET_FORMAT.into(),
        key: "the sample id with % written %25 and . written %2E".into(),
        members: "<key>.sample.json, then <key>.frame_0.exr … <key>.frame_4.exr".into(),
        shard_limits: limits,
        manifest_sha256: crate::package::sha256_hex(&manifest),
        complete: false,
        splits: plan
            .iter()
            .map(|(split, shards)| {
                let records = shards.iter().map(|s| carried(earlier.as_ref(), &s.record)).collect();
                (split.clone(), SplitIndex { samples: count(shards), urls: urls(split, shards.len()), shards: records })
            })
            .collect(),
    };
    remove_leftovers(out, earlier.as_ref(), &index)?;
    // Before any shard, so that a stopped run leaves a folder its rerun recognises.
    write_index(out, &index)?;
    write_atomic(&out.join("dataset.json"), &card)?;
    let mut kept = 0u64;
    for (split, shards) in &plan {
        for (n, shard) in shards.iter().enumerate() {
            let slot = &mut index.splits.get_mut(split).expect("a planned split").shards[n];
            if intact(slot, out) {
                kept += 1;
                progress(&format!("kept        {} ({}, written before)", slot.path, plural(slot.samples, "sample")));
                continue;
            }
            *slot = write_shard(out, shard)?;
            let written = format!("{}, {}", plural(slot.samples, "sample"), human(slot.bytes.unwrap_or(0)));
            progress(&format!("wrote       {} ({written})", slot.path));
            write_index(out, &index)?;
        }
    }
    index.complete = true;
    write_index(out, &index)?;
    Ok(summary(out, &index, kept))
}

/// The shards of each split: the split's samples in manifest order, cut where a limit would be
/// passed.
fn plan(samples: &[Sample], limits: ShardLimits) -> Result<BTreeMap<String, Vec<Planned<'_>>>> {
    let mut by_split: BTreeMap<&str, Vec<&Sample>> = BTreeMap::new();
    for sample in samples {
        by_split.entry(&sample.split).or_default().push(sample);
    }
    let mut plan = BTreeMap::new();
    for (split, samples) in by_split {
        if split.is_empty() || !split.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
            bail!("split {split:?} (in manifest.jsonl) cannot name a shard folder: use letters, digits, - and _");
        }
        let mut groups: Vec<Vec<&Sample>> = Vec::new();
        let mut bytes = 0;
        for sample in samples {
            let full = groups.last().is_none_or(|group| {
                bytes + sample.payload_bytes() > limits.bytes
                    || limits.samples.is_some_and(|most| group.len() as u64 >= most)
            });
            if full {
                groups.push(Vec::new());
                bytes = 0;
            }
            groups.last_mut().expect("a group").push(sample);
            bytes += sample.payload_bytes();
        }
        let shards = groups
            .into_iter()
            .enumerate()
            .map(|(n, samples)| Planned { record: planned_record(&shard_path(split, n), &samples), samples })
            .collect();
        plan.insert(split.to_string(), shards);
    }
    Ok(plan)
}

fn shard_path(split: &str, n: usize) -> String {
    format!("{split}/shard-{n:06}.tar")
}

/// The webdataset URL pattern of a split's `count` shards.
fn urls(split: &str, count: usize) -> String {
    match count {
        1 => shard_path(split, 0),
        _ => format!("{split}/shard-{{{:06}..{:06}}}.tar", 0, count - 1),
    }
}

fn count(shards: &[Planned]) -> u64 {
    shards.iter().map(|s| s.record.samples).sum()
}

fn planned_record(path: &str, samples: &[&Sample]) -> ShardRecord {
    let mut contents = Sha256::new();
    for sample in samples {
        contents.update(format!("{}\n", sample.meta.sha256));
    }
    ShardRecord {
        path: path.into(),
        samples: samples.len() as u64,
        contents_sha256: hex(&contents.finalize()),
        bytes: None,
        sha256: None,
    }
}

/// The index of an earlier export into `out`, if any. A folder that is not empty and holds no
/// index is refused: the export would mix its files with someone else's.
fn earlier_index(out: &Path) -> Result<Option<Index>> {
    let path = out.join(INDEX);
    if !path.is_file() {
        let occupied = std::fs::read_dir(out).map(|mut entries| entries.next().is_some()).unwrap_or(false);
        if occupied {
            bail!(
                "{} is not empty and holds no {INDEX} of an earlier export; choose a new or empty --out",
                out.display()
            );
        }
        return Ok(None);
    }
    let index: serde_json::Value = serde_json::from_slice(&std::fs::read(&path)?)
        .with_context(|| format!("{} is not valid JSON; remove it to export afresh", path.display()))?;
    if index["format"] != FORMAT {
        bail!(
            "{} is a {} export, this quintet writes {FORMAT}; remove {} or choose another --out",
            path.display(),
            index["format"],
            out.display()
        );
    }
    Ok(Some(serde_json::from_value(index).with_context(|| format!("{} is not a {FORMAT} index", path.display()))?))
}

/// `planned` with the size and sha256 the earlier export recorded for a shard of the same path
/// and samples, if any: the file the rerun keeps when it still has them ([`intact`]).
fn carried(earlier: Option<&Index>, planned: &ShardRecord) -> ShardRecord {
    let old = earlier.into_iter().flat_map(|e| e.splits.values()).flat_map(|s| &s.shards).find(|old| {
        old.path == planned.path && old.samples == planned.samples && old.contents_sha256 == planned.contents_sha256
    });
    ShardRecord { bytes: old.and_then(|o| o.bytes), sha256: old.and_then(|o| o.sha256.clone()), ..planned.clone() }
}

/// Whether the shard file of `record` has the size and sha256 the record carries.
fn intact(record: &ShardRecord, out: &Path) -> bool {
    let Some(expected) = &record.sha256 else { return false };
    file_sha256(&out.join(&record.path)).is_ok_and(|(bytes, sha256)| Some(bytes) == record.bytes && sha256 == *expected)
}

/// A file's size and sha256, read in 1 MiB blocks.
fn file_sha256(path: &Path) -> std::io::Result<(u64, String)> {
    let mut file = File::open(path)?;
    let mut hasher = Hashing { inner: std::io::sink(), digest: Sha256::new(), bytes: 0 };
    std::io::copy(&mut file, &mut hasher)?;
    Ok((hasher.bytes, hex(&hasher.digest.finalize())))
}

/// Writes one shard as `<path>.partial`, then renames it into place.
fn write_shard(out: &Path, shard: &Planned) -> Result<ShardRecord> {
    let path = out.join(&shard.record.path);
    let partial = path.with_extension("tar.partial");
    std::fs::create_dir_all(path.parent().expect("a split folder"))
        .with_context(|| format!("cannot create the folder of {}", path.display()))?;
    let file = File::create(&partial).with_context(|| format!("cannot create {}", partial.display()))?;
    let mut tar = tar::Builder::new(Hashing { inner: BufWriter::new(file), digest: Sha256::new(), bytes: 0 });
    for sample in &shard.samples {
        let key = key(&sample.id)?;
        for record in std::iter::once(&sample.meta).chain(&sample.frames) {
            let data = sample.read(record)?;
            let name = format!("{key}.{}", record.name);
            tar.append_data(&mut header(data.len() as u64), &name, data.as_slice())
                .with_context(|| format!("cannot write {name} into {}", partial.display()))?;
        }
    }
    let hashing = tar.into_inner().with_context(|| format!("cannot finish {}", partial.display()))?;
    let (bytes, sha256) = (hashing.bytes, hex(&hashing.digest.finalize()));
    let file = hashing.inner.into_inner().map_err(|e| e.into_error())?;
    file.sync_all().with_context(|| format!("cannot write {}", partial.display()))?;
    std::fs::rename(&partial, &path).with_context(|| format!("cannot move {} into place", partial.display()))?;
    Ok(ShardRecord { bytes: Some(bytes), sha256: Some(sha256), ..shard.record.clone() })
}

/// A tar header that depends on nothing but the size: a regular file, mode 0644, owner and
/// group 0 without names, mtime 0 (the path and checksum are set by `append_data`).
fn header(size: u64) -> tar::Header {
    let mut header = tar::Header::new_gnu();
    header.set_entry_type(tar::EntryType::Regular);
    header.set_size(size);
    header.set_mode(0o644);
    header.set_uid(0);
    header.set_gid(0);
    header.set_mtime(0);
    header
}

/// A writer that passes bytes on and keeps their count and sha256.
struct Hashing<W> {
    inner: W,
    digest: Sha256,
    bytes: u64,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let written = self.inner.write(buf)?;
        self.digest.update(&buf[..written]);
        self.bytes += written as u64;
        Ok(written)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

fn write_index(out: &Path, index: &Index) -> Result<()> {
    let mut text = serde_json::to_vec_pretty(index)?;
    text.push(b'\n');
    write_atomic(&out.join(INDEX), &text)
}

/// Removes what an earlier or stopped export left that this one does not hold, before this one
/// writes its index (which then no longer lists them): shards of the earlier index that are not
/// in this plan, split folders left empty, and `.partial` files.
fn remove_leftovers(out: &Path, earlier: Option<&Index>, index: &Index) -> Result<()> {
    let current: Vec<&str> = index.splits.values().flat_map(|s| &s.shards).map(|s| s.path.as_str()).collect();
    let stale = earlier.into_iter().flat_map(|e| e.splits.values()).flat_map(|s| &s.shards).map(|s| s.path.as_str());
    for path in stale.filter(|path| !current.contains(path)) {
        remove_file(&out.join(path))?;
    }
    let splits = earlier.into_iter().flat_map(|e| e.splits.keys()).chain(index.splits.keys());
    for split in splits {
        let Ok(entries) = std::fs::read_dir(out.join(split)) else { continue };
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().ends_with(".tar.partial") {
                remove_file(&entry.path())?;
            }
        }
        if !index.splits.contains_key(split) {
            let _ = std::fs::remove_dir(out.join(split)); // only when empty
        }
    }
    Ok(())
}

fn remove_file(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Err(error) if error.kind() != std::io::ErrorKind::NotFound => {
            Err(error).with_context(|| format!("cannot remove {}", path.display()))
        }
        _ => Ok(()),
    }
}

/// `1 shard`, `2 shards`.
fn plural(n: u64, what: &str) -> String {
    format!("{n} {what}{}", if n == 1 { "" } else { "s" })
}

/// A size in the largest binary unit that leaves at least 1 of it, e.g. `3.2 MiB`.
fn human(bytes: u64) -> String {
    let units = ["bytes", "KiB", "MiB", "GiB", "TiB"];
    let step = (0..units.len()).rev().find(|&n| bytes >= 1 << (10 * n)).unwrap_or(0);
    match step {
        0 => format!("{bytes} bytes"),
        _ => format!("{:.1} {}", bytes as f64 / (1u64 << (10 * step)) as f64, units[step]),
    }
}

/// What the export holds, a line per split.
fn summary(out: &Path, index: &Index, kept: u64) -> String {
    let mut text = String::new();
    for (split, set) in &index.splits {
        let bytes = set.shards.iter().filter_map(|s| s.bytes).sum();
        text.push_str(&format!(
            "{split:<11} {}, {}, {}: {}\n",
            plural(set.shards.len() as u64, "shard"),
            plural(set.samples, "sample"),
            human(bytes),
            out.join(&set.urls).display()
        ));
    }
    let kept = plural(kept, "shard");
    text.push_str(&format!("index       {} ({kept} kept from an earlier run)\n", out.join(INDEX).display()));
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_with_binary_units() {
        assert_eq!(parse_size("4096"), Ok(4096));
        assert_eq!(parse_size("512M"), Ok(512 << 20));
        assert_eq!(parse_size("1G"), Ok(1 << 30));
        assert_eq!(parse_size("2 GiB"), Ok(2 << 30));
        assert_eq!(parse_size("3kb"), Ok(3 << 10));
        for bad in ["", "0", "1.5G", "12X", "G", "99999999999T"] {
            assert!(parse_size(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn keys_have_no_dots_and_keep_the_id() {
        assert_eq!(key("kitchen-0042").unwrap(), "kitchen-0042");
        assert_eq!(key("loft.v2%x-0001").unwrap(), "loft%2Ev2%25x-0001");
        assert_eq!(key("a%2E.b").unwrap(), "a%252E%2Eb"); // read back: %2E -> ., then %25 -> %
        for bad in ["", "a/b", "a\\b", "a\nb"] {
            assert!(key(bad).is_err(), "{bad:?}");
        }
    }
}
