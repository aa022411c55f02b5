//! `quintet eval`'s error split by surface class and reliability, on synthetic datasets whose
//! nearest rectangle is a mirror (specular, its motion unreliable), and on one written before
//! the channels.

mod common;

use std::path::Path;

use quintet_interp::eval::{run, EvalOptions, Frames, Report};
use quintet_interp::quintuplet::Quintuplet;
use quintet_interp::synthetic::Scene;
use quintet_interp::task::Task;
use serde_json::Value;

use common::dataset_of;

fn reflecting(speed: f32) -> Quintuplet {
    Scene::reflecting_planes(160, 96, speed).quintuplet()
}

/// The quintuplet as a dataset written before `surface_class` and `flow_to_J.reliable`.
fn without_channels(speed: f32) -> Quintuplet {
    let mut frames = reflecting(speed).into_frames();
    for frame in &mut frames {
        frame.surface_class = None;
        frame.motion.iter_mut().flatten().for_each(|m| m.reliable = None);
    }
    Quintuplet::new(frames).unwrap()
}

fn evaluate(data: &Path, out: &Path, task: Task) -> (Report, Value, String) {
    let options = EvalOptions {
        dataset: data.to_owned(),
        out: out.to_owned(),
        task,
        methods: Vec::new(),
        split: "eval".into(),
        frames: Frames::All,
        extra_metrics: false,
        predictions: None,
    };
    let report = run(&options, |_| {}).unwrap();
    let text = std::fs::read_to_string(out.join("report.json")).unwrap();
    (report, serde_json::from_str(&text).unwrap(), text)
}

fn pixels(regions: &Value, name: &str) -> u64 {
    regions.get(name).map_or(0, |r| r["pixels"].as_u64().unwrap())
}

fn psnr(regions: &Value, name: &str) -> f64 {
    regions[name]["psnr"].as_f64().unwrap_or_else(|| panic!("{name}: {regions}"))
}

/// Counts add up, empty regions are absent (not null, not NaN).
fn check_partitions(regions: &Value, expected_pixels: u64) {
    let all = pixels(regions, "all");
    assert_eq!(all, expected_pixels, "{regions}");
    assert_eq!(pixels(regions, "reliable") + pixels(regions, "unreliable"), all, "{regions}");
    let classes = ["environment", "opaque", "specular", "transmissive", "emissive"];
    assert_eq!(classes.iter().map(|c| pixels(regions, c)).sum::<u64>(), all, "{regions}");
    let names: Vec<&str> = regions.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(names, ["all", "opaque", "reliable", "specular", "unreliable"], "{regions}");
}

#[test]
fn the_error_is_where_motion_does_not_carry_the_colour() {
    let temp = tempfile::tempdir().unwrap();
    let data = temp.path().join("data");
    dataset_of(&data, &[("mirror-0000", "eval", 2.0), ("mirror-0001", "eval", 1.0)], reflecting);
    for task in [Task::Interpolate, Task::KeyMv, Task::Extrapolate] {
        let (report, json, text) = evaluate(&data, &temp.path().join(task.name()), task);
        assert!(!text.contains("NaN") && !text.contains("null"), "{task}: {text}");
        let split_frames = 2 * task.frames(Frames::All).len();
        assert_eq!(json["regions"]["split_frames"], split_frames, "{task}");
        assert_eq!(json["regions"]["reliable_to"], serde_json::json!(task.sources()), "{task}");
        for (name, summary) in json["methods"].as_object().unwrap() {
            let regions = &summary["regions"];
            check_partitions(regions, (split_frames * 160 * 96) as u64);
            assert_eq!(pixels(regions, "unreliable"), pixels(regions, "specular"), "{task} {name}");
            let (reliable, unreliable) = (psnr(regions, "reliable"), psnr(regions, "unreliable"));
            println!("{task} {name}: reliable {reliable:.2} dB, unreliable {unreliable:.2} dB");
            // blend follows no motion: its error is the blur of everything that moves, which
            // gathers at the moving edges rather than on the mirror.
            if name != "blend" {
                assert!(reliable > unreliable + 3.0, "{task} {name}: {regions}");
            }
        }
        for sample in json["per_sample"].as_array().unwrap() {
            for frame in sample["frames"].as_array().unwrap() {
                for summary in frame["methods"].as_object().unwrap().values() {
                    check_partitions(&summary["regions"], 160 * 96);
                }
            }
        }
        assert!(report.markdown.contains("\n## Error by region\n"), "{}", report.markdown);
        assert!(report.by_region.contains("| method | all pixels | reliable ("), "{}", report.by_region);
        let verdict = match task {
            Task::Extrapolate => "every method's error is concentrated there (PSNR reliable − unreliable: repeat ",
            _ => {
                "the error is NOT concentrated there (a gap under 1 dB) for blend (PSNR reliable − unreliable: blend -"
            }
        };
        assert!(report.by_region.contains(verdict), "{}", report.by_region);
        println!("{}", report.by_region);
    }
}

#[test]
fn a_dataset_without_the_channels_has_no_split_and_says_so_once() {
    let temp = tempfile::tempdir().unwrap();
    let data = temp.path().join("data");
    dataset_of(&data, &[("old-0000", "eval", 2.0)], without_channels);
    let (report, _, text) = evaluate(&data, &temp.path().join("report"), Task::Interpolate);
    assert!(!text.contains("regions"), "{text}");
    assert_eq!(report.markdown.matches("No split by surface class and reliability").count(), 1, "{}", report.markdown);
    assert!(report.by_region.contains("(datasets written before them)"), "{}", report.by_region);
    assert!(!report.markdown.contains("## Error by region"));
}

#[test]
fn only_the_frames_with_the_channels_are_split() {
    let temp = tempfile::tempdir().unwrap();
    let data = temp.path().join("data");
    let both = |speed: f32| if speed > 1.5 { reflecting(speed) } else { without_channels(speed) };
    dataset_of(&data, &[("mirror-0000", "eval", 2.0), ("old-0001", "eval", 1.0)], both);
    let (report, json, _) = evaluate(&data, &temp.path().join("report"), Task::Interpolate);
    assert_eq!(json["regions"]["split_frames"], 3);
    for summary in json["methods"].as_object().unwrap().values() {
        check_partitions(&summary["regions"], 3 * 160 * 96);
    }
    let [split, old] = [0, 1].map(|i| json["per_sample"][i].clone());
    assert!(split["methods"]["blend"]["regions"].is_object() && old["methods"]["blend"].get("regions").is_none());
    assert!(
        report.by_region.contains("the 3 of 6 scored frames that have the channels (the other 3"),
        "{}",
        report.by_region
    );
}

#[test]
fn an_exact_region_scores_inf_not_nan() {
    let temp = tempfile::tempdir().unwrap();
    let data = temp.path().join("data");
    dataset_of(&data, &[("still-0000", "eval", 0.0)], reflecting);
    let (report, json, text) = evaluate(&data, &temp.path().join("report"), Task::Interpolate);
    assert!(!text.contains("NaN"), "{text}");
    let regions = &json["methods"]["blend"]["regions"];
    for name in ["all", "reliable", "unreliable", "opaque", "specular"] {
        assert_eq!(regions[name]["psnr"], "inf", "{name}: {regions}");
        assert_eq!(regions[name]["mae"], 0.0, "{name}: {regions}");
    }
    assert!(report.by_region.contains("| blend | inf | inf |"), "{}", report.by_region);
    assert!(report.by_region.contains("none of blend's (it is exact)"), "{}", report.by_region);
}
