//! The dataset's JSON records, written and read through these types: `sample.json` (a
//! [`SampleRecord`]), `dataset.json` (a [`DatasetCard`]), `manifest.jsonl` (a [`ManifestEntry`]
//! a line) and `rejected.jsonl` (a [`RejectionRecord`] a line, also each `rejected/<id>.json`).
//!
//! Fields are in alphabetical order at every level, the order the files had when they were
//! assembled as JSON maps (serde_json sorts a map's keys), so that the files keep their bytes;
//! the only field these types added is `contract_version` ([`CONTRACT_VERSION`]).
//!
//! Readers go through [`parse`]: the version first — a record newer than this build is refused
//! with a [`VersionError`], one without the field is version 0 (older than the field, the same
//! shape) and read — then the record's shape.

use std::collections::BTreeMap;
use std::fmt;

use anyhow::Context;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::CONTRACT_VERSION;

/// A record of the contract: what it is called in errors, and its version.
pub trait Record: DeserializeOwned {
    /// What the record is, in words, e.g. `a manifest entry`.
    const WHAT: &'static str;
    /// Its `contract_version` (0: written before the field).
    fn contract_version(&self) -> u32;
}

/// A record of a newer contract version than this build reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VersionError {
    /// The file (and line), as the error names it.
    pub file: String,
    /// The record's `contract_version`.
    pub found: u32,
}

impl fmt::Display for VersionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: contract version {}, but this quintet ({}) reads contract versions up to {CONTRACT_VERSION} \
             (docs/dataset-format.md, \"Versions\"); read it with a quintet that knows version {}, or \
             generate the dataset again with this one",
            self.file,
            self.found,
            env!("CARGO_PKG_VERSION"),
            self.found
        )
    }
}

impl std::error::Error for VersionError {}

/// Fails with a [`VersionError`] when `found` is newer than [`CONTRACT_VERSION`].
pub fn check_version(found: u32, file: &str) -> Result<(), VersionError> {
    if found > CONTRACT_VERSION {
        return Err(VersionError { file: file.to_string(), found });
    }
    Ok(())
}

/// Only the version of a record, read before its shape (a newer shape may not parse).
#[derive(Deserialize)]
struct VersionOnly {
    #[serde(default)]
    contract_version: u32,
}

/// A record from its JSON text; `file` names it in errors (with a line number for a line).
/// A newer version is refused with a [`VersionError`] (`downcast_ref` finds it), before
/// the shape is checked.
pub fn parse<T: Record>(text: &[u8], file: &str) -> anyhow::Result<T> {
    let version: VersionOnly = serde_json::from_slice(text)
        .with_context(|| format!("{file} is not {} (docs/dataset-format.md): not a JSON object", T::WHAT))?;
    check_version(version.contract_version, file)?;
    serde_json::from_slice(text).with_context(|| {
        format!(
            "{file} is not {} of contract version {} (docs/dataset-format.md); generate it again",
            T::WHAT,
            version.contract_version
        )
    })
}

/// Whether `error` (or what it wraps) is a [`VersionError`].
pub fn is_version_error(error: &anyhow::Error) -> bool {
    error.chain().any(|e| e.downcast_ref::<VersionError>().is_some())
}

/// One accepted quintuplet: a line of `manifest.jsonl`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// `move_camera`, `move_look_at` or `move_both`.
    pub camera_path: String,
    /// [`CONTRACT_VERSION`] of the line; 0 when it has none (written before the field).
    #[serde(default)]
    pub contract_version: u32,
    /// Sample id, e.g. `kitchen-0042`.
    pub id: String,
    /// Sample folder relative to the dataset, e.g. `samples/kitchen-0042` ([`sample_path`]).
    pub path: String,
    /// Scene name.
    pub scene: String,
    /// `train` or `eval`.
    pub split: String,
    /// Variant index within the scene.
    pub variant: u32,
}

impl Record for ManifestEntry {
    const WHAT: &'static str = "a manifest entry";
    fn contract_version(&self) -> u32 {
        self.contract_version
    }
}

/// One rejected variant: a line of `rejected.jsonl`, and the file `rejected/<id>.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RejectionRecord {
    /// [`CONTRACT_VERSION`] of the record; 0 when it has none (written before the field).
    #[serde(default)]
    pub contract_version: u32,
    /// What the filter that refused it found, in words.
    pub details: String,
    /// The variant's sample id, e.g. `kitchen-0042`.
    pub id: String,
    /// A stable reason code, e.g. `camera_path_crosses_surface`.
    pub reason: String,
    /// Scene name.
    pub scene: String,
    /// The variant's seed.
    pub seed: u64,
    /// Variant index within the scene.
    pub variant: u32,
}

impl Record for RejectionRecord {
    const WHAT: &'static str = "a rejection record";
    fn contract_version(&self) -> u32 {
        self.contract_version
    }
}

/// A 4×4 matrix as rows.
pub type Matrix4 = [[f64; 4]; 4];

/// A sample's `sample.json`: everything needed to interpret its frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    /// `move_camera`, `move_look_at` or `move_both`.
    pub camera_path: String,
    /// [`CONTRACT_VERSION`] of the file; 0 when it has none (written before the field).
    #[serde(default)]
    pub contract_version: u32,
    /// Every other file of the sample folder by name (`frame_K.exr`, `preview.png`).
    pub files: BTreeMap<String, FileEntry>,
    /// [`crate::QUINTUPLET_FORMAT`].
    pub format: String,
    /// The frames' cameras and object poses, frame 0 first.
    pub frames: Vec<FrameRecord>,
    /// Sample id, e.g. `kitchen-0042`.
    pub id: String,
    /// Every primitive of the variant's scene, in id order (the frames' `id` channel indexes it).
    pub objects: Vec<ObjectRecord>,
    /// Every value drawn for the variant (camera, materials, environment, lights, objects,
    /// motion), so that it can be drawn again from the sample alone. Left as JSON: its shape is
    /// the variant drawer's (src/variant.rs) and readers take nothing from it.
    pub randomization: Value,
    /// How the frames were rendered.
    pub render: RenderRecord,
    /// `[width, height]` in pixels.
    pub resolution: [u32; 2],
    /// Scene name.
    pub scene: String,
    /// The variant's seed.
    pub seed: u64,
    /// What the generator's self-check found when it re-read the sample; absent in samples
    /// written before the check existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_check: Option<SelfCheck>,
    /// `train` or `eval`.
    pub split: String,
    /// Measures of the sample.
    pub stats: SampleStats,
    /// Variant index within the scene.
    pub variant: u32,
}

impl Record for SampleRecord {
    const WHAT: &'static str = "a sample.json";
    fn contract_version(&self) -> u32 {
        self.contract_version
    }
}

/// A file of a sample folder as `sample.json`'s `files` records it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    /// Its size.
    pub bytes: u64,
    /// Its sha256, lowercase hex.
    pub sha256: String,
}

/// One frame of `sample.json`'s `frames`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// The frame's camera.
    pub camera: CameraRecord,
    /// The frame's index, 0 … 4.
    pub index: usize,
    /// Each object's transform at this frame, by name.
    pub object_to_world: BTreeMap<String, Matrix4>,
    /// The frame's time, 0 at the first frame and 1 at the last.
    pub time: f64,
}

/// A frame's camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraRecord {
    /// Horizontal field of view in degrees.
    pub fov_x_deg: f64,
    /// The 3×3 intrinsics, rows first (pixels; centre convention of the doc).
    pub intrinsics: [[f64; 3]; 3],
    /// The point looked at, world coordinates.
    pub look_at: [f64; 3],
    /// The camera's position, world coordinates.
    pub position: [f64; 3],
    /// The up vector, world coordinates.
    pub up: [f64; 3],
    /// World to camera (x right, y down, z forward), rows first.
    pub world_to_camera: Matrix4,
}

/// An entry of `sample.json`'s `objects`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObjectRecord {
    /// Whether it moves over the frames.
    pub moving: bool,
    /// Its name, the key of `object_to_world`.
    pub name: String,
    /// `scene` or `added`.
    pub source: String,
}

/// `sample.json`'s `render`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RenderRecord {
    /// The renderer, e.g. `mitsuba`.
    pub backend: String,
    /// Its version, e.g. `3.9.1`.
    pub backend_version: String,
    /// The denoiser and its quality, or `null` when not denoised.
    pub denoiser: Option<String>,
    /// What the renderer printed, a line each.
    pub renderer_messages: Vec<RendererMessage>,
    /// Wall seconds per frame (not deterministic).
    pub seconds_per_frame: Vec<f64>,
    /// Samples per pixel of the colour pass; with `targeted`, the most that a frame took.
    pub spp: u32,
    /// How each frame's colour was rendered to a target error; absent for a fixed `spp`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub targeted: Option<TargetedSampling>,
    /// The backend's variant or configuration, e.g. `llvm_ad_rgb`.
    pub variant: String,
}

/// `sample.json`'s `render.targeted`: the colour rendered in rounds until the estimated error
/// of each frame (from two independent halves of its samples, after denoising) was at most
/// `target_error`, or `max_spp` was reached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetedSampling {
    /// The target: a display-referred RMS error (ACES and sRGB, values 0–1).
    pub target_error: f64,
    /// The most samples per pixel a frame could take.
    pub max_spp: u32,
    /// Per frame, frame 0 first.
    pub frames: Vec<FrameSampling>,
}

/// How one frame was sampled to its target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameSampling {
    /// Samples per pixel it took.
    pub spp: u32,
    /// The estimate of its remaining error when it stopped (the same units as the target).
    pub estimated_error: f64,
    /// Rounds rendered.
    pub rounds: u32,
}

/// A line the renderer printed while rendering a frame.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RendererMessage {
    /// The frame it came with.
    pub frame: usize,
    /// The line, terminal colour codes removed.
    pub message: String,
}

/// `sample.json`'s `stats`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleStats {
    /// Colour pixels clamped to the half range, over all frames.
    pub clamped_pixels: u64,
    /// The mean fraction of pixels that see the environment.
    pub environment_fraction: f64,
    /// The largest flow over all frame pairs, pixels.
    pub max_flow_px: f64,
}

/// `sample.json`'s `self_check`: the sample's files re-read after writing (sizes, sha256,
/// channels, the header's camera) and its depth, ids and flows recomputed at a seeded subset of
/// pixels by ray casts against the scene's geometry, independently of the renderer's buffers.
/// Errors are the largest over the pixels compared; a sample that fails is rejected
/// (`self_check`), so a kept sample has `passed` true.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SelfCheck {
    /// The largest relative difference between a frame's written depth and the ray cast's
    /// camera z, where both see the same primitive.
    pub depth_max_rel_error: f64,
    /// What failed, in words; empty when it passed.
    pub failures: Vec<String>,
    /// The frame pairs × pixels whose flow was compared.
    pub flow_comparisons: u64,
    /// The largest distance in pixels between a written flow and the ray-cast point moved with
    /// its primitive and projected by the other frame's camera.
    pub flow_max_error_px: f64,
    /// The largest relative difference between a frame header's camera and sample.json's.
    pub header_camera_max_error: f64,
    /// The fraction of cast pixels whose written `id` is not the primitive the ray cast hits
    /// (the environment counting as one).
    pub id_mismatch_fraction: f64,
    /// Whether every measure is within its limit and every file matched.
    pub passed: bool,
    /// Pixels cast, over all frames (fibre pixels left out).
    pub pixels: u64,
}

/// The rejection reason of a variant whose sample failed its self-check.
pub const SELF_CHECK_REASON: &str = "self_check";

/// The card's `self_check`: the samples' self-checks over the dataset.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SelfCheckSummary {
    /// The largest `depth_max_rel_error` of an accepted sample.
    pub depth_max_rel_error: f64,
    /// Variants rejected by their self-check (reason [`SELF_CHECK_REASON`]).
    pub failed: u64,
    /// The largest `flow_max_error_px` of an accepted sample.
    pub flow_max_error_px: f64,
    /// The largest `header_camera_max_error` of an accepted sample.
    pub header_camera_max_error: f64,
    /// The largest `id_mismatch_fraction` of an accepted sample.
    pub id_mismatch_fraction: f64,
    /// Accepted samples that carry a self-check.
    pub samples: u64,
    /// Accepted samples without one (written before the check existed).
    pub unchecked: u64,
}

/// A dataset's card, `dataset.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetCard {
    /// [`CONTRACT_VERSION`] of the file; 0 when it has none (written before the field).
    #[serde(default)]
    pub contract_version: u32,
    /// The conventions by name ([`crate::CONVENTIONS`]).
    pub conventions: BTreeMap<String, String>,
    /// How many variants were planned, accepted and rejected.
    pub counts: Counts,
    /// [`crate::QUINTUPLET_FORMAT`].
    pub format: String,
    /// The program that wrote the dataset.
    pub generator: Generator,
    /// The recipe as resolved, every default written out. Left as JSON: its shape is the
    /// recipe's (docs/recipes.md, src/recipe.rs).
    pub recipe: Value,
    /// The renderer.
    pub renderer: RendererInfo,
    /// The renderer's messages once per distinct message, most frequent first.
    pub renderer_messages: Vec<MessageSummary>,
    /// Per scene, what its file asks for that quintet or the backend ignores or approximates.
    pub scene_warnings: BTreeMap<String, Vec<String>>,
    /// The master seed (the recipe's).
    pub seed: u64,
    /// The samples' self-checks over the dataset; absent in cards written before the check.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_check: Option<SelfCheckSummary>,
    /// Which scenes are train and which are eval.
    pub split: Splits,
}

impl Record for DatasetCard {
    const WHAT: &'static str = "a dataset card";
    fn contract_version(&self) -> u32 {
        self.contract_version
    }
}

/// The card's `counts`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    /// Samples in `manifest.jsonl`.
    pub accepted: u64,
    /// Variants planned.
    pub planned: u64,
    /// Variants in `rejected.jsonl`.
    pub rejected: u64,
    /// Rejections by reason code.
    pub rejected_by_reason: BTreeMap<String, u64>,
}

/// The card's `generator`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Generator {
    /// `quintet`.
    pub name: String,
    /// Its version.
    pub version: String,
}

/// The card's `renderer`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RendererInfo {
    /// The renderer, e.g. `mitsuba`.
    pub backend: String,
    /// Its version.
    pub backend_version: String,
    /// The backend's variant or configuration.
    pub variant: String,
}

/// An entry of the card's `renderer_messages`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MessageSummary {
    /// The first sample that had it.
    pub first_sample: String,
    /// The message (one example of those that differ only in their digits).
    pub message: String,
    /// How many samples had it.
    pub samples: u64,
}

/// The card's `split`: scene names by split.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Splits {
    /// The eval scenes.
    pub eval: Vec<String>,
    /// The train scenes.
    pub train: Vec<String>,
}

/// The folder of sample `id` relative to the dataset: `samples/<id>`.
pub fn sample_path(id: &str) -> String {
    format!("samples/{id}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `sample.json` and a `dataset.json` as quintet wrote them before `contract_version`
    /// (a generated dataset's, with fewer objects and a renderer message and a rejection added).
    const OLD_SAMPLE: &str = include_str!("../tests/fixtures/sample-v0.json");
    const OLD_CARD: &str = include_str!("../tests/fixtures/dataset-v0.json");

    /// `old` as the generator wrote it (a JSON map, pretty), and `new` must be the same bytes
    /// but for one line `"contract_version": 1,` where the key's order puts it.
    fn differs_by_the_version_only(old: &str, new: &str) {
        let old: Vec<&str> = old.lines().collect();
        let new: Vec<&str> = new.lines().collect();
        let added: Vec<(usize, &str)> = new
            .iter()
            .enumerate()
            .filter(|(i, line)| old.get(*i) != Some(line))
            .map(|(i, line)| (i, *line))
            .take(1)
            .collect();
        let [(at, line)] = added[..] else { panic!("no line added") };
        assert_eq!(line, format!("  \"contract_version\": {CONTRACT_VERSION},"));
        let mut without = new.clone();
        without.remove(at);
        assert_eq!(without, old);
    }

    /// The pretty JSON of `text` as a map: the bytes the writers made with `json!`.
    fn as_map(text: &str) -> String {
        serde_json::to_string_pretty(&serde_json::from_str::<Value>(text).unwrap()).unwrap()
    }

    #[test]
    fn sample_json_keeps_its_bytes_but_the_version() {
        let mut sample: SampleRecord = parse(OLD_SAMPLE.as_bytes(), "sample.json").unwrap();
        assert_eq!(sample.contract_version, 0, "no field: version 0");
        assert_eq!(sample.frames.len(), crate::FRAME_COUNT);
        sample.contract_version = CONTRACT_VERSION;
        let written = serde_json::to_string_pretty(&sample).unwrap();
        differs_by_the_version_only(&as_map(OLD_SAMPLE), &written);
        let again: SampleRecord = parse(written.as_bytes(), "sample.json").unwrap();
        assert_eq!(again, sample);
    }

    #[test]
    fn dataset_card_keeps_its_bytes_but_the_version() {
        let mut card: DatasetCard = parse(OLD_CARD.as_bytes(), "dataset.json").unwrap();
        assert_eq!(card.contract_version, 0);
        card.contract_version = CONTRACT_VERSION;
        let written = serde_json::to_string_pretty(&card).unwrap();
        differs_by_the_version_only(&as_map(OLD_CARD), &written);
    }

    /// Lines as the generator wrote them before `contract_version` still read (version 0);
    /// written again, they are the same bytes with the version added.
    #[test]
    fn lines_keep_their_bytes_but_the_version() {
        let old = r#"{"camera_path":"move_camera","id":"kitchen-0000","path":"samples/kitchen-0000","scene":"kitchen","split":"train","variant":0}"#;
        let mut entry: ManifestEntry = parse(old.as_bytes(), "manifest.jsonl line 1").unwrap();
        assert_eq!((entry.contract_version, entry.path.as_str()), (0, sample_path(&entry.id).as_str()));
        entry.contract_version = CONTRACT_VERSION;
        let new = old.replace(r#""id""#, &format!(r#""contract_version":{CONTRACT_VERSION},"id""#));
        assert_eq!(serde_json::to_string(&entry).unwrap(), new);
        assert_eq!(parse::<ManifestEntry>(new.as_bytes(), "manifest.jsonl line 1").unwrap(), entry);

        let old = r#"{"details":"the camera path crosses a surface","id":"study-0003","reason":"camera_path_crosses_surface","scene":"study","seed":12,"variant":3}"#;
        let mut record: RejectionRecord = parse(old.as_bytes(), "rejected.jsonl line 1").unwrap();
        assert_eq!(record.contract_version, 0);
        record.contract_version = CONTRACT_VERSION;
        let new = format!(r#"{{"contract_version":{CONTRACT_VERSION},{}"#, &old[1..]);
        assert_eq!(serde_json::to_string(&record).unwrap(), new);
    }

    /// A record of a newer version is refused by its version, whatever its shape, and the
    /// message says which file, which version, which this build reads and what to do.
    #[test]
    fn a_newer_version_is_refused() {
        let newer = CONTRACT_VERSION + 1;
        let text = format!(r#"{{"contract_version":{newer},"renamed":"everything"}}"#);
        let check = |error: anyhow::Error| {
            assert!(is_version_error(&error), "{error:#}");
            let message = format!("{error:#}");
            for part in [
                "data/manifest.jsonl line 3".to_string(),
                format!("contract version {newer}"),
                format!("up to {CONTRACT_VERSION}"),
                "a quintet that knows".into(),
            ] {
                assert!(message.contains(&part), "{message} lacks {part}");
            }
        };
        check(parse::<ManifestEntry>(text.as_bytes(), "data/manifest.jsonl line 3").unwrap_err());
        check(parse::<SampleRecord>(text.as_bytes(), "data/manifest.jsonl line 3").unwrap_err());
        check(parse::<DatasetCard>(text.as_bytes(), "data/manifest.jsonl line 3").unwrap_err());
        check(parse::<RejectionRecord>(text.as_bytes(), "data/manifest.jsonl line 3").unwrap_err());
        // The current version with a wrong shape is a shape error, not a version error.
        let error = parse::<ManifestEntry>(br#"{"contract_version":1,"id":3}"#, "m").unwrap_err();
        assert!(!is_version_error(&error) && format!("{error:#}").contains("not a manifest entry"), "{error:#}");
    }

    /// docs/dataset-format.md names every field of every record (the top level of each, and the
    /// typed objects inside sample.json and dataset.json).
    #[test]
    fn the_doc_names_every_field() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/dataset-format.md");
        let doc = std::fs::read_to_string(path).expect("docs/dataset-format.md");
        let sample: SampleRecord = parse(OLD_SAMPLE.as_bytes(), "sample.json").unwrap();
        let card: DatasetCard = parse(OLD_CARD.as_bytes(), "dataset.json").unwrap();
        let entry: ManifestEntry =
            parse(br#"{"camera_path":"c","id":"i","path":"p","scene":"s","split":"t","variant":0}"#, "m").unwrap();
        let rejection: RejectionRecord =
            parse(br#"{"details":"d","id":"i","reason":"r","scene":"s","seed":1,"variant":0}"#, "r").unwrap();
        let objects = [
            serde_json::to_value(&sample).unwrap(),
            serde_json::to_value(&sample.frames[0]).unwrap(),
            serde_json::to_value(&sample.frames[0].camera).unwrap(),
            serde_json::to_value(&sample.objects[0]).unwrap(),
            serde_json::to_value(&sample.render).unwrap(),
            serde_json::to_value(&sample.render.renderer_messages[0]).unwrap(),
            serde_json::to_value(&sample.stats).unwrap(),
            serde_json::to_value(sample.files.values().next().unwrap()).unwrap(),
            serde_json::to_value(&card).unwrap(),
            serde_json::to_value(&card.counts).unwrap(),
            serde_json::to_value(&card.generator).unwrap(),
            serde_json::to_value(&card.renderer).unwrap(),
            serde_json::to_value(&card.renderer_messages[0]).unwrap(),
            serde_json::to_value(&card.split).unwrap(),
            serde_json::to_value(&entry).unwrap(),
            serde_json::to_value(&rejection).unwrap(),
            serde_json::to_value(SelfCheck::default()).unwrap(),
            serde_json::to_value(SelfCheckSummary::default()).unwrap(),
            serde_json::to_value(SampleRecord { self_check: Some(SelfCheck::default()), ..sample.clone() }).unwrap(),
            serde_json::to_value(DatasetCard { self_check: Some(SelfCheckSummary::default()), ..card.clone() })
                .unwrap(),
        ];
        let missing: Vec<&String> = objects
            .iter()
            .flat_map(|object| object.as_object().unwrap().keys())
            .filter(|key| !doc.contains(&format!("`{key}`")))
            .collect();
        assert!(missing.is_empty(), "docs/dataset-format.md does not name {missing:?}");
    }
}
