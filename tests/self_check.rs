//! The self-check of every sample (`sample.json`'s `self_check`), with the real Mitsuba at a
//! tiny resolution: a normal run's samples all pass it with small errors and the card sums
//! them up; a sample spoilt between packaging and the check (`QUINTET_INJECT_FAULT`: its depth
//! written wrong with consistent checksums, or a byte of a frame flipped) is rejected with
//! reason `self_check` and leaves no folder behind.

mod common;

use std::path::Path;
use std::process::Command;

use common::{json, lines, sample_dirs};

fn generate(out: &Path, recipe: &Path, fault: &str) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_quintet"))
        .args(["generate", "--jobs", "1", "--recipe"])
        .arg(recipe)
        .arg("--out")
        .arg(out)
        .env("QUINTET_INJECT_FAULT", fault)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "generate failed:\n{stderr}");
    stderr
}

#[test]
fn every_sample_carries_its_self_check_and_a_corrupted_one_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = common::recipe_file(dir.path(), 2, (64, 40), 4, "");
    let clean = dir.path().join("clean");
    let stderr = generate(&clean, &recipe, "");
    eprintln!("{}", stderr.lines().filter(|l| l.contains("self-check")).collect::<Vec<_>>().join("\n"));
    let samples = sample_dirs(&clean);
    assert!(samples.len() >= 2, "two samples are kept to corrupt: {:?}", lines(&clean.join("rejected.jsonl")));
    let mut ids = Vec::new();
    for dir in &samples {
        let meta = json(&dir.join("sample.json"));
        let check = &meta["self_check"];
        eprintln!("{}: {check}", meta["id"]);
        assert_eq!(check["passed"], true, "{check}");
        assert_eq!(check["failures"], serde_json::json!([]));
        assert_eq!(check["pixels"], 5 * 64, "64 pixels a frame (these scenes have no fibres): {check}");
        assert!(check["flow_comparisons"].as_u64().unwrap() > 0, "{check}");
        assert!(check["depth_max_rel_error"].as_f64().unwrap() < 1e-4, "{check}");
        assert!(check["flow_max_error_px"].as_f64().unwrap() < 0.01, "{check}");
        assert!(check["header_camera_max_error"].as_f64().unwrap() < 1e-7, "{check}");
        assert!(check["id_mismatch_fraction"].as_f64().unwrap() <= 0.02, "{check}");
        ids.push(meta["id"].as_str().unwrap().to_string());
    }
    let card = json(&clean.join("dataset.json"));
    eprintln!("card: {}", card["self_check"]);
    assert_eq!(card["self_check"]["samples"].as_u64().unwrap() as usize, samples.len());
    assert_eq!(card["self_check"]["failed"], 0);
    assert_eq!(card["self_check"]["unchecked"], 0);

    let corrupted = dir.path().join("corrupted");
    generate(&corrupted, &recipe, &format!("{}=corrupt_depth,{}=corrupt_file", ids[0], ids[1]));
    let rejected = lines(&corrupted.join("rejected.jsonl"));
    for (id, what) in [(&ids[0], "depth relative error"), (&ids[1], "frame_2.exr's sha256")] {
        let record = rejected.iter().find(|r| r["id"] == id.as_str()).unwrap_or_else(|| panic!("{id} is rejected"));
        eprintln!("{record}");
        assert_eq!(record["reason"], "self_check", "{record}");
        let details = record["details"].as_str().unwrap();
        assert!(details.contains(what) && !details.contains(".tmp-"), "named within the sample: {record}");
        assert!(!corrupted.join("samples").join(id).exists(), "{id}'s folder is removed");
        assert!(!corrupted.join("samples").join(format!(".tmp-{id}")).exists(), "{id}'s temporary folder too");
    }
    let manifest = lines(&corrupted.join("manifest.jsonl"));
    assert!(manifest.iter().all(|l| l["id"] != ids[0].as_str() && l["id"] != ids[1].as_str()));
    assert_eq!(manifest.len(), samples.len() - 2, "the other samples are kept");
    assert_eq!(json(&corrupted.join("dataset.json"))["self_check"]["failed"], 2);
    // The others are the same samples, self-check included.
    for line in &manifest {
        let id = line["id"].as_str().unwrap();
        let read = |out: &Path| json(&out.join("samples").join(id).join("sample.json"))["self_check"].clone();
        assert_eq!(read(&corrupted), read(&clean), "{id}'s self-check is deterministic");
    }
}
