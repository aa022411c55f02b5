//! `quintet export --format webdataset` end to end on a dataset folder the tests write
//! themselves (the exporter copies files and checks checksums, it never decodes a frame, so
//! the frames here are arbitrary bytes): members and tar headers, byte-identical reruns, shard
//! limits, resuming a stopped export, refusing a corrupt dataset or a foreign folder. That the
//! `webdataset` package and `quintet.shards` read a real generated dataset's export back as
//! the folder's items is python/quintet/tests/test_shards.py.

use std::collections::BTreeMap;
use std::io::Read;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use quintet::package::sha256_hex;
use quintet_contract::records::{self, FileEntry};
use quintet_contract::{sample_path, ManifestEntry, SampleRecord, CONTRACT_VERSION};
use serde_json::{json, Value};

/// The test dataset: (id, split, bytes of frame 0; frame K has K more). One id has a dot and a
/// percent sign, which a webdataset key cannot keep as they are.
const SAMPLES: [(&str, &str, usize); 5] = [
    ("attic-0000", "train", 3000),
    ("attic-0001", "train", 5000),
    ("loft.v2%-0000", "train", 700),
    ("cellar-0000", "eval", 2000),
    ("attic-0002", "train", 1000),
];
const FRAMES: usize = 5;

/// Deterministic filler bytes for a file of the test dataset.
fn filler(seed: &str, len: usize) -> Vec<u8> {
    let mut state = u64::from_str_radix(&sha256_hex(seed.as_bytes())[..16], 16).unwrap();
    (0..len)
        .map(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 56) as u8
        })
        .collect()
}

/// Writes the finalized dataset of [`SAMPLES`] into `dir`: samples/<id>/ with sample.json,
/// frame_0.exr … frame_4.exr and preview.png, manifest.jsonl (in [`SAMPLES`] order) and
/// dataset.json.
fn write_dataset(dir: &Path) {
    let mut manifest = String::new();
    for (id, split, size) in SAMPLES {
        let sample = dir.join("samples").join(id);
        std::fs::create_dir_all(&sample).unwrap();
        let mut files = BTreeMap::new();
        let names = (0..FRAMES).map(|k| (format!("frame_{k}.exr"), size + k)).chain([("preview.png".into(), 64)]);
        for (name, len) in names {
            let bytes = filler(&format!("{id}/{name}"), len);
            std::fs::write(sample.join(&name), &bytes).unwrap();
            files.insert(name, FileEntry { bytes: len as u64, sha256: sha256_hex(&bytes) });
        }
        let meta = sample_record(id, split, files);
        // Compact, so that it stays near the size the shard-size test counts on.
        std::fs::write(sample.join("sample.json"), serde_json::to_vec(&meta).unwrap()).unwrap();
        manifest.push_str(
            &(serde_json::to_string(&ManifestEntry {
                camera_path: "move_camera".into(),
                contract_version: CONTRACT_VERSION,
                id: id.to_string(),
                path: sample_path(id),
                scene: "s".into(),
                split: split.to_string(),
                variant: 0,
            })
            .unwrap()
                + "\n"),
        );
    }
    std::fs::write(dir.join("manifest.jsonl"), manifest).unwrap();
    std::fs::write(dir.join("dataset.json"), r#"{"format": "quintuplet/1"}"#).unwrap();
}

/// A `sample.json` of the contract with `files`; the rest is placeholders (the exporter
/// reads only the id, the frames and the files).
fn sample_record(id: &str, split: &str, files: BTreeMap<String, FileEntry>) -> SampleRecord {
    let identity = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
    let frames = (0..FRAMES)
        .map(|k| records::FrameRecord {
            camera: records::CameraRecord {
                fov_x_deg: 60.0,
                intrinsics: [[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]],
                look_at: [0.0, 0.0, 1.0],
                position: [0.0; 3],
                up: [0.0, 1.0, 0.0],
                world_to_camera: identity,
            },
            index: k,
            object_to_world: BTreeMap::new(),
            time: k as f64 / 4.0,
        })
        .collect();
    SampleRecord {
        camera_path: "move_camera".into(),
        contract_version: CONTRACT_VERSION,
        files,
        format: "quintuplet/1".into(),
        frames,
        id: id.into(),
        objects: Vec::new(),
        randomization: json!({}),
        render: records::RenderRecord {
            backend: "mitsuba".into(),
            backend_version: "3.9.1".into(),
            denoiser: None,
            renderer_messages: Vec::new(),
            seconds_per_frame: vec![0.0; FRAMES],
            spp: 1,
            targeted: None,
            variant: "scalar_rgb".into(),
        },
        resolution: [1, 1],
        scene: "s".into(),
        seed: 0,
        self_check: None,
        split: split.into(),
        stats: records::SampleStats { clamped_pixels: 0, environment_fraction: 0.0, max_flow_px: 0.0 },
        variant: 0,
    }
}

fn export(dataset: &Path, out: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quintet"))
        .arg("export")
        .arg(dataset)
        .args(["--format", "webdataset", "--out"])
        .arg(out)
        .args(args)
        .output()
        .unwrap()
}

fn export_ok(dataset: &Path, out: &Path, args: &[&str]) -> String {
    let output = export(dataset, out, args);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "export failed:\n{stderr}");
    stderr
}

/// Every file under `dir` by relative path, with its bytes.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    for entry in walkdir::WalkDir::new(dir).sort_by_file_name() {
        let entry = entry.unwrap();
        if entry.file_type().is_file() {
            files.insert(entry.path().strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(entry.path()).unwrap());
        }
    }
    files
}

fn index(out: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(out.join("index.json")).unwrap()).unwrap()
}

/// The members of a shard: (name, bytes), with each header's fields checked.
fn members(path: &Path) -> Vec<(String, Vec<u8>)> {
    let mut archive = tar::Archive::new(std::fs::File::open(path).unwrap());
    let mut members = Vec::new();
    for entry in archive.entries().unwrap() {
        let mut entry = entry.unwrap();
        let header = entry.header();
        let name = entry.path().unwrap().to_string_lossy().into_owned();
        assert_eq!(header.entry_type(), tar::EntryType::Regular, "{name}");
        assert_eq!(
            (header.mode().unwrap(), header.uid().unwrap(), header.gid().unwrap(), header.mtime().unwrap()),
            (0o644, 0, 0, 0),
            "{name}: mode, uid, gid, mtime"
        );
        assert_eq!((header.username().unwrap(), header.groupname().unwrap()), (Some(""), Some("")), "{name}");
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).unwrap();
        members.push((name, bytes));
    }
    members
}

#[test]
fn shards_hold_each_sample_as_one_key_and_reruns_are_byte_identical() {
    let dataset = tempfile::tempdir().unwrap();
    write_dataset(dataset.path());
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let stderr = export_ok(dataset.path(), a.path(), &["--shard-samples", "2"]);
    assert!(stderr.contains("wrote       train/shard-000001.tar (2 samples, "), "{stderr}");
    export_ok(dataset.path(), &b.path().join("elsewhere"), &["--shard-samples", "2"]);
    let files = tree(a.path());
    assert_eq!(files, tree(&b.path().join("elsewhere")), "two exports are byte-identical");
    let names: Vec<&str> = files.keys().map(|p| p.to_str().unwrap()).collect();
    assert_eq!(
        names,
        ["dataset.json", "eval/shard-000000.tar", "index.json", "train/shard-000000.tar", "train/shard-000001.tar"]
    );
    assert_eq!(files[Path::new("dataset.json")], std::fs::read(dataset.path().join("dataset.json")).unwrap());

    // Samples in manifest order, per split; members sample.json then the frames, unchanged.
    let mut keys_seen = Vec::new();
    for shard in ["train/shard-000000.tar", "train/shard-000001.tar", "eval/shard-000000.tar"] {
        let mut keys: Vec<String> = Vec::new();
        for (name, bytes) in members(&a.path().join(shard)) {
            let (key, file) = name.split_once('.').unwrap();
            assert!(!file.is_empty() && !key.is_empty(), "{name}");
            if keys.last().map(String::as_str) != Some(key) {
                keys.push(key.to_string());
            }
            let id = key.replace("%2E", ".").replace("%25", "%");
            assert_eq!(bytes, std::fs::read(dataset.path().join("samples").join(&id).join(file)).unwrap(), "{name}");
        }
        keys_seen.push(keys);
    }
    assert_eq!(
        keys_seen,
        [vec!["attic-0000", "attic-0001"], vec!["loft%2Ev2%25-0000", "attic-0002"], vec!["cellar-0000"]]
    );
    let expected: Vec<String> = std::iter::once("sample.json".to_string())
        .chain((0..FRAMES).map(|k| format!("frame_{k}.exr")))
        .map(|file| format!("attic-0000.{file}"))
        .collect();
    let first: Vec<String> =
        members(&a.path().join("train/shard-000000.tar")).into_iter().map(|m| m.0).take(6).collect();
    assert_eq!(first, expected, "preview.png is left out");

    let index = index(a.path());
    assert_eq!(index["format"], "quintet-webdataset/1");
    assert_eq!(index["complete"], true);
    assert_eq!(index["manifest_sha256"], sha256_hex(&std::fs::read(dataset.path().join("manifest.jsonl")).unwrap()));
    assert_eq!(index["shard_limits"], json!({"bytes": 1u64 << 30, "samples": 2}));
    assert_eq!(index["splits"]["train"]["samples"], 4);
    assert_eq!(index["splits"]["train"]["urls"], "train/shard-{000000..000001}.tar");
    assert_eq!(index["splits"]["eval"]["urls"], "eval/shard-000000.tar");
    for set in index["splits"].as_object().unwrap().values() {
        for shard in set["shards"].as_array().unwrap() {
            let bytes = &files[Path::new(shard["path"].as_str().unwrap())];
            assert_eq!(shard["sha256"], sha256_hex(bytes));
            assert_eq!(shard["bytes"], bytes.len());
        }
    }
}

/// (path, samples) of every shard in index.json.
fn shard_counts(out: &Path) -> Vec<(String, u64)> {
    let index = index(out);
    let sets = index["splits"].as_object().unwrap().values();
    sets.flat_map(|set| set["shards"].as_array().unwrap().clone())
        .map(|s| (s["path"].as_str().unwrap().to_string(), s["samples"].as_u64().unwrap()))
        .collect()
}

#[test]
fn a_shard_ends_before_it_would_pass_the_size() {
    let dataset = tempfile::tempdir().unwrap();
    write_dataset(dataset.path());
    let out = tempfile::tempdir().unwrap();
    // The train samples' files are 15 010, 25 010, 3 510 and 5 010 bytes of frames plus about
    // 2 500 of sample.json: at 20 000 bytes a shard, attic-0001 (larger than that) gets one of
    // its own and the last two share one.
    export_ok(dataset.path(), out.path(), &["--shard-size", "20000"]);
    let counts = shard_counts(out.path());
    let expected = [("eval/shard-000000.tar", 1), ("train/shard-000000.tar", 1), ("train/shard-000001.tar", 1)];
    assert_eq!(counts[..3], expected.map(|(p, n)| (p.to_string(), n)));
    assert_eq!(counts[3], ("train/shard-000002.tar".to_string(), 2));
    assert_eq!(counts.len(), 4);
}

#[test]
fn a_stopped_export_resumes_keeping_finished_shards() {
    let dataset = tempfile::tempdir().unwrap();
    write_dataset(dataset.path());
    let (fresh, stopped) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    export_ok(dataset.path(), fresh.path(), &["--shard-samples", "1"]);
    export_ok(dataset.path(), stopped.path(), &["--shard-samples", "1"]);
    let out = stopped.path();

    // The state a run stopped while writing train shard 3 leaves, with train shard 1 damaged
    // since: shard 3 half written, shard 2 renamed but not yet in the index.
    let mut state = index(out);
    state["complete"] = json!(false);
    for n in [2, 3] {
        state["splits"]["train"]["shards"][n]["sha256"] = Value::Null;
        state["splits"]["train"]["shards"][n]["bytes"] = Value::Null;
    }
    std::fs::write(out.join("index.json"), serde_json::to_vec_pretty(&state).unwrap()).unwrap();
    std::fs::rename(out.join("train/shard-000003.tar"), out.join("train/shard-000003.tar.partial")).unwrap();
    let damaged = out.join("train/shard-000001.tar");
    let length = std::fs::metadata(&damaged).unwrap().len();
    std::fs::OpenOptions::new().write(true).open(&damaged).unwrap().set_len(length - 512).unwrap();
    let inode = |name: &str| std::fs::metadata(out.join(name)).unwrap().ino();
    let kept = inode("train/shard-000000.tar");

    let stderr = export_ok(dataset.path(), out, &["--shard-samples", "1"]);
    assert!(stderr.contains("kept        train/shard-000000.tar"), "{stderr}");
    for rewritten in ["train/shard-000001.tar", "train/shard-000002.tar", "train/shard-000003.tar"] {
        assert!(stderr.contains(&format!("wrote       {rewritten}")), "{rewritten} rewritten:\n{stderr}");
    }
    assert_eq!(inode("train/shard-000000.tar"), kept, "the finished shard is not written again");
    assert_eq!(tree(out), tree(fresh.path()), "the resumed export is the fresh one, no .partial left");

    // Rerun with other limits: every shard is redone and the earlier export's extra shards go.
    export_ok(dataset.path(), out, &["--shard-samples", "3"]);
    let other = tempfile::tempdir().unwrap();
    export_ok(dataset.path(), other.path(), &["--shard-samples", "3"]);
    assert_eq!(tree(out), tree(other.path()));
}

#[test]
fn a_corrupt_sample_or_a_foreign_folder_is_refused() {
    let dataset = tempfile::tempdir().unwrap();
    write_dataset(dataset.path());
    let frame = dataset.path().join("samples/attic-0001/frame_3.exr");
    let mut bytes = std::fs::read(&frame).unwrap();
    bytes[100] ^= 1;
    std::fs::write(&frame, bytes).unwrap();
    let out = tempfile::tempdir().unwrap();
    let output = export(dataset.path(), out.path(), &[]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains(&format!("{}: sha256 ", frame.display())) && stderr.contains("sample.json records"),
        "{stderr}"
    );
    assert!(!out.path().join("train/shard-000000.tar").exists(), "no shard of a corrupt sample");

    let foreign = tempfile::tempdir().unwrap();
    std::fs::write(foreign.path().join("notes.txt"), "mine").unwrap();
    let output = export(dataset.path(), foreign.path(), &[]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success() && stderr.contains("is not empty and holds no index.json"), "{stderr}");
}
