//! The data contract on disk (`docs/dataset-format.md`): per-sample directories written
//! atomically with their checksums, rejections, and `finalize`, which rebuilds
//! `manifest.jsonl`, `rejected.jsonl` and `dataset.json` from what is on disk — so shards
//! written by many machines into one folder finalize into one dataset.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::Deserialize;
use serde_json::Value;
use sha2::{Digest, Sha256};

use quintet_contract::records::{
    self, Counts, FileEntry, Generator, MessageSummary, RendererInfo, SampleRecord, SelfCheckSummary, Splits,
    SELF_CHECK_REASON,
};
use quintet_contract::{sample_path, DatasetCard, ManifestEntry, RejectionRecord, CONTRACT_VERSION, NO_ID};

use crate::frame::{srgb_preview, FrameBuffers};

/// `samples/` under the output folder.
pub fn samples_dir(out: &Path) -> PathBuf {
    out.join("samples")
}

/// `rejected/` under the output folder: one small JSON file per rejected variant.
pub fn rejected_dir(out: &Path) -> PathBuf {
    out.join("rejected")
}

/// The plan a generate run wrote, which `finalize` reads back.
pub fn plan_file(out: &Path) -> PathBuf {
    out.join("plan.json")
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().context("a file needs a folder")?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// The sha256 of `bytes` as lowercase hex, as `sample.json`'s `files` records it.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// A digest as lowercase hex.
pub fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// Writes one sample: its frames, preview and `sample.json` (with the files' checksums and
/// `stats.clamped_pixels`, counted while writing the frames) go
/// into a temporary folder that is renamed into place only when complete.
pub fn write_sample(out: &Path, id: &str, frames: &[FrameBuffers], meta: SampleRecord) -> Result<u64> {
    let staged = stage_sample(out, id, frames, meta)?;
    let clamped = staged.record.stats.clamped_pixels;
    staged.commit()?;
    Ok(clamped)
}

/// A sample written into its temporary folder (`samples/.tmp-<id>`, which `finalize` and
/// resuming never take for a sample) and not yet in place, so that it can be checked as it
/// is on disk first: [`StagedSample::commit`] moves it into place, [`StagedSample::discard`]
/// removes it.
pub struct StagedSample {
    /// The temporary folder.
    pub dir: PathBuf,
    /// Its `sample.json` as written, `files` and `stats.clamped_pixels` filled in.
    pub record: SampleRecord,
    target: PathBuf,
}

/// Writes sample `id`'s frames, preview and `sample.json` into its temporary folder (see
/// [`write_sample`]).
pub fn stage_sample(out: &Path, id: &str, frames: &[FrameBuffers], mut meta: SampleRecord) -> Result<StagedSample> {
    let samples = samples_dir(out);
    let tmp = samples.join(format!(".tmp-{id}"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)?;
    }
    std::fs::create_dir_all(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let mut files = BTreeMap::new();
    let mut clamped = 0;
    for (k, frame) in frames.iter().enumerate() {
        let name = quintet_contract::frame_file(k);
        clamped += frame.write_exr(&tmp.join(&name))?.clamped_pixels;
        let bytes = std::fs::read(tmp.join(&name))?;
        files.insert(name, FileEntry { bytes: bytes.len() as u64, sha256: sha256_hex(&bytes) });
    }
    let preview = contact_sheet(frames);
    preview.save_with_format(tmp.join("preview.png"), image::ImageFormat::Png)?;
    let bytes = std::fs::read(tmp.join("preview.png"))?;
    files.insert("preview.png".into(), FileEntry { bytes: bytes.len() as u64, sha256: sha256_hex(&bytes) });
    meta.stats.clamped_pixels = clamped;
    meta.files = files;
    std::fs::write(tmp.join("sample.json"), serde_json::to_vec_pretty(&meta)?)?;
    Ok(StagedSample { dir: tmp, record: meta, target: samples.join(id) })
}

impl StagedSample {
    /// Writes `record` as the sample's `sample.json` (its own checksum is in no `files`) and
    /// renames the folder into place, replacing what was there.
    pub fn commit(self) -> Result<()> {
        write_atomic(&self.dir.join("sample.json"), &serde_json::to_vec_pretty(&self.record)?)?;
        if self.target.exists() {
            std::fs::remove_dir_all(&self.target)?;
        }
        std::fs::rename(&self.dir, &self.target)
            .with_context(|| format!("cannot move {} into place", self.dir.display()))?;
        Ok(())
    }

    /// Removes the temporary folder: the sample is not kept.
    pub fn discard(self) -> Result<()> {
        std::fs::remove_dir_all(&self.dir).with_context(|| format!("cannot remove {}", self.dir.display()))
    }
}

/// Reads `DIR/sample.json` through the contract (its version checked: a newer one is a
/// [`records::VersionError`]).
pub fn read_sample(dir: &Path) -> Result<SampleRecord> {
    let path = dir.join("sample.json");
    let bytes = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
    records::parse(&bytes, &path.display().to_string())
}

/// Whether every file `meta` lists in `dir` matches its checksum.
fn files_match(dir: &Path, meta: &SampleRecord) -> bool {
    meta.files
        .iter()
        .all(|(name, info)| std::fs::read(dir.join(name)).is_ok_and(|bytes| info.sha256 == sha256_hex(&bytes)))
}

/// Whether `samples/<id>` is complete: its `sample.json` reads and every file matches its
/// checksum.
pub fn sample_is_complete(dir: &Path) -> bool {
    read_sample(dir).is_ok_and(|meta| files_match(dir, &meta))
}

/// Records that variant `id` was rejected, with a reason code.
pub fn write_rejection(out: &Path, record: &RejectionRecord) -> Result<()> {
    write_atomic(&rejected_dir(out).join(format!("{}.json", record.id)), &serde_json::to_vec(record)?)
}

/// Reads a `rejected/<id>.json` record.
fn read_rejection(path: &Path) -> Result<RejectionRecord> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    records::parse(&bytes, &path.display().to_string()).with_context(|| {
        format!("{} is not a rejection record this quintet reads; remove it to redo that variant", path.display())
    })
}

/// The manifest line of a sample, from its `sample.json`.
fn manifest_entry(meta: &SampleRecord) -> ManifestEntry {
    ManifestEntry {
        camera_path: meta.camera_path.clone(),
        contract_version: CONTRACT_VERSION,
        id: meta.id.clone(),
        path: sample_path(&meta.id),
        scene: meta.scene.clone(),
        split: meta.split.clone(),
        variant: meta.variant,
    }
}

/// Whether variant `id` is already done (kept and verified, or rejected). A sample folder
/// that fails verification is removed so that it is made again.
pub fn is_done(out: &Path, id: &str) -> Result<bool> {
    if rejected_dir(out).join(format!("{id}.json")).is_file() {
        return Ok(true);
    }
    let dir = samples_dir(out).join(id);
    if !dir.exists() {
        return Ok(false);
    }
    match read_sample(&dir) {
        Ok(meta) if files_match(&dir, &meta) => return Ok(true),
        // A sample of a newer contract is not redone over: this quintet does not write it.
        Err(error) if records::is_version_error(&error) => return Err(error),
        _ => {}
    }
    std::fs::remove_dir_all(&dir).with_context(|| format!("cannot remove the incomplete {}", dir.display()))?;
    Ok(false)
}

/// Removes the temporary folder of sample `id` that a killed run left behind. Only the
/// run that owns `id` (its shard) may do this: other shards writing into the same output
/// are using their own temporary folders at the same time.
pub fn remove_leftover(out: &Path, id: &str) -> Result<()> {
    let tmp = samples_dir(out).join(format!(".tmp-{id}"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).with_context(|| format!("cannot remove {}", tmp.display()))?;
    }
    Ok(())
}

/// The reason code of variant `id`'s rejection record, if it was rejected.
pub fn rejection_reason(out: &Path, id: &str) -> Option<String> {
    read_rejection(&rejected_dir(out).join(format!("{id}.json"))).ok().map(|record| record.reason)
}

/// Counts of a finalized dataset.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Summary {
    pub planned: u64,
    pub accepted: u64,
    pub rejected: u64,
    pub rejected_by_reason: BTreeMap<String, u64>,
}

fn sorted_json_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(entries) => {
            entries.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|e| e == "json")).collect()
        }
        Err(_) => Vec::new(),
    };
    files.sort();
    Ok(files)
}

/// What `finalize` takes from `plan.json` (the generator's own, written by `generate`).
#[derive(Deserialize)]
struct Plan {
    planned: u64,
    recipe: Value,
    renderer: RendererInfo,
    scene_warnings: BTreeMap<String, Vec<String>>,
    split: Splits,
}

/// Rebuilds `manifest.jsonl`, `rejected.jsonl` and `dataset.json` from the sample folders,
/// the rejection records and `plan.json`.
pub fn finalize(out: &Path) -> Result<Summary> {
    let plan_path = plan_file(out);
    let plan: Plan = serde_json::from_slice(
        &std::fs::read(&plan_path)
            .with_context(|| format!("{} is missing: is {} a quintet dataset?", plan_path.display(), out.display()))?,
    )
    .with_context(|| {
        format!(
            "{} is not a plan this quintet wrote; run `quintet generate` with the same options again",
            plan_path.display()
        )
    })?;
    let mut ids: Vec<PathBuf> = match std::fs::read_dir(samples_dir(out)) {
        Ok(entries) => entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
            .collect(),
        Err(_) => Vec::new(),
    };
    ids.sort();
    let mut manifest = String::new();
    let mut accepted = 0;
    let mut messages = RendererMessages::default();
    let mut self_check = SelfCheckSummary::default();
    for dir in &ids {
        let redo = || {
            format!(
                "{} is incomplete or corrupt; rerun `quintet generate` with the same options to redo it",
                dir.display()
            )
        };
        let meta = match read_sample(dir) {
            Err(error) if records::is_version_error(&error) => return Err(error),
            Err(error) => return Err(error.context(redo())),
            Ok(meta) if !files_match(dir, &meta) => bail!(redo()),
            Ok(meta) => meta,
        };
        manifest.push_str(&serde_json::to_string(&manifest_entry(&meta))?);
        manifest.push('\n');
        accepted += 1;
        messages.add_sample(&meta);
        add_self_check(&mut self_check, &meta);
    }
    let mut rejected_lines = String::new();
    let mut by_reason: BTreeMap<String, u64> = BTreeMap::new();
    let rejected_files = sorted_json_files(&rejected_dir(out))?;
    for file in &rejected_files {
        // The line is written by this build: a record of version 0 has version 1's shape.
        let record = RejectionRecord { contract_version: CONTRACT_VERSION, ..read_rejection(file)? };
        rejected_lines.push_str(&serde_json::to_string(&record)?);
        *by_reason.entry(record.reason).or_default() += 1;
        rejected_lines.push('\n');
    }
    write_atomic(&out.join("manifest.jsonl"), manifest.as_bytes())?;
    write_atomic(&out.join("rejected.jsonl"), rejected_lines.as_bytes())?;
    let summary = Summary {
        planned: plan.planned,
        accepted,
        rejected: rejected_files.len() as u64,
        rejected_by_reason: by_reason,
    };
    self_check.failed = summary.rejected_by_reason.get(SELF_CHECK_REASON).copied().unwrap_or(0);
    let seed = plan.recipe["seed"]
        .as_u64()
        .with_context(|| format!("{}: the recipe has no whole-number `seed`", plan_path.display()))?;
    let card = DatasetCard {
        contract_version: CONTRACT_VERSION,
        conventions: quintet_contract::CONVENTIONS.iter().map(|&(name, text)| (name.into(), text.into())).collect(),
        counts: Counts {
            accepted: summary.accepted,
            planned: summary.planned,
            rejected: summary.rejected,
            rejected_by_reason: summary.rejected_by_reason.clone(),
        },
        format: quintet_contract::QUINTUPLET_FORMAT.into(),
        generator: Generator { name: "quintet".into(), version: env!("CARGO_PKG_VERSION").into() },
        recipe: plan.recipe,
        renderer: plan.renderer,
        renderer_messages: messages.card(),
        scene_warnings: plan.scene_warnings,
        seed,
        self_check: Some(self_check),
        split: plan.split,
    };
    write_atomic(&out.join("dataset.json"), &serde_json::to_vec_pretty(&card)?)?;
    Ok(summary)
}

/// Adds an accepted sample's self-check (or its lack) to the card's.
fn add_self_check(summary: &mut SelfCheckSummary, meta: &SampleRecord) {
    let Some(check) = &meta.self_check else {
        summary.unchecked += 1;
        return;
    };
    summary.samples += 1;
    summary.depth_max_rel_error = summary.depth_max_rel_error.max(check.depth_max_rel_error);
    summary.flow_max_error_px = summary.flow_max_error_px.max(check.flow_max_error_px);
    summary.header_camera_max_error = summary.header_camera_max_error.max(check.header_camera_max_error);
    summary.id_mismatch_fraction = summary.id_mismatch_fraction.max(check.id_mismatch_fraction);
}

/// The renderer's messages over a dataset, once per distinct message: messages that differ
/// only in their numbers (a count, a time stamp) count as one.
#[derive(Default)]
struct RendererMessages {
    /// By the message with its digits folded: an example, how many samples, the first of them.
    distinct: BTreeMap<String, (String, u64, String)>,
}

impl RendererMessages {
    fn add_sample(&mut self, meta: &SampleRecord) {
        let id = meta.id.as_str();
        let mut seen = std::collections::BTreeSet::new();
        for entry in &meta.render.renderer_messages {
            let message = entry.message.as_str();
            let key: String = message.chars().filter(|c| !c.is_ascii_digit()).collect();
            if !seen.insert(key.clone()) {
                continue;
            }
            let slot = self.distinct.entry(key).or_insert_with(|| (message.to_string(), 0, id.to_string()));
            slot.1 += 1;
        }
    }

    /// Most frequent first.
    fn card(&self) -> Vec<MessageSummary> {
        let mut rows: Vec<&(String, u64, String)> = self.distinct.values().collect();
        rows.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        rows.iter()
            .map(|(message, samples, first)| MessageSummary {
                first_sample: first.clone(),
                message: message.clone(),
                samples: *samples,
            })
            .collect()
    }
}

/// The preview: the colour frames, then the middle frame's albedo, depth and its flow to
/// the last frame, in one strip of tiles at most 256 pixels wide.
pub fn contact_sheet(frames: &[FrameBuffers]) -> image::RgbImage {
    let (w, h) = (frames[0].width, frames[0].height);
    let scale = (256.0 / w as f64).min(1.0);
    let (tw, th) = (((w as f64 * scale) as u32).max(1), ((h as f64 * scale) as u32).max(1));
    let middle = &frames[frames.len() / 2];
    let mut tiles: Vec<Box<dyn Fn(usize) -> [u8; 3] + '_>> = Vec::new();
    for frame in frames {
        if let Some(color) = &frame.color {
            tiles.push(Box::new(move |i| color[i].map(srgb_preview)));
        }
    }
    if let Some(albedo) = &middle.albedo {
        tiles.push(Box::new(move |i| albedo[i].map(srgb_preview)));
    }
    if let (Some(depth), Some(id)) = (&middle.depth, &middle.id) {
        let finite: Vec<f32> = depth.iter().copied().filter(|z| z.is_finite()).collect();
        let far = finite.iter().copied().fold(0.0f32, f32::max).max(f32::MIN_POSITIVE);
        tiles.push(Box::new(move |i| {
            let shade = if id[i] == NO_ID { 0 } else { (255.0 * (1.0 - depth[i] / far).clamp(0.0, 1.0) + 0.5) as u8 };
            [shade; 3]
        }));
    }
    if let Some(flow) = middle.flows.last() {
        let largest = flow.xy.iter().map(|f| f[0].hypot(f[1])).fold(0.0f32, f32::max).max(1e-6);
        tiles.push(Box::new(move |i| flow_colour(flow.xy[i], largest)));
    }
    let columns = 4u32;
    let rows = (tiles.len() as u32).div_ceil(columns);
    let mut sheet = image::RgbImage::new(tw * columns, th * rows);
    for (t, tile) in tiles.iter().enumerate() {
        let (ox, oy) = ((t as u32 % columns) * tw, (t as u32 / columns) * th);
        for y in 0..th {
            for x in 0..tw {
                let sx = ((x as f64 + 0.5) / scale) as u32;
                let sy = ((y as f64 + 0.5) / scale) as u32;
                let i = (sy.min(h - 1) * w + sx.min(w - 1)) as usize;
                sheet.put_pixel(ox + x, oy + y, image::Rgb(tile(i)));
            }
        }
    }
    sheet
}

/// A flow vector as a colour, in the Middlebury colour coding ([`quintet_contract::flow_colour`]):
/// hue from its direction on the 55-colour wheel, white at no motion, fully saturated at length
/// `largest` (darker beyond it).
pub fn flow_colour(flow: [f32; 2], largest: f32) -> [u8; 3] {
    quintet_contract::flow_colour::middlebury(flow, largest)
}

/// A `size` × `size` legend of [`flow_colour`]: each pixel of the disc has the colour of the
/// flow from the centre to it, saturated at the disc's edge; white outside.
pub fn flow_legend(size: u32) -> image::RgbImage {
    image::RgbImage::from_raw(size, size, quintet_contract::flow_colour::legend(size)).expect("size × size RGB")
}
