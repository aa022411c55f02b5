//! `quintet eval` on a tiny dataset of synthetic quintuplets.

use std::path::Path;

use quintet_contract::{sample_path, ManifestEntry};
use quintet_interp::eval::{ordering_sentence, run, table, EvalOptions, Frames, Summary};
use quintet_interp::methods::Method;
use quintet_interp::synthetic::Scene;
use quintet_interp::tonemap::TONEMAP_NAME;
use serde_json::Value;

/// Writes `samples/<id>/frame_*.exr` and a manifest line for each (id, split, speed).
fn dataset(dir: &Path, samples: &[(&str, &str, f32)]) {
    let mut manifest = String::new();
    for (id, split, speed) in samples {
        let sample = dir.join("samples").join(id);
        std::fs::create_dir_all(&sample).unwrap();
        Scene::occluding_planes(160, 96, *speed).quintuplet().save(&sample).unwrap();
        manifest.push_str(
            &(serde_json::to_string(&ManifestEntry {
                camera_path: "move_camera".into(),
                id: id.to_string(),
                path: sample_path(id),
                scene: "planes".into(),
                split: split.to_string(),
                variant: 0,
            })
            .unwrap()
                + "\n"),
        );
    }
    std::fs::write(dir.join("manifest.jsonl"), manifest).unwrap();
}

fn options(dataset: &Path, out: &Path, split: &str, frames: Frames) -> EvalOptions {
    EvalOptions {
        dataset: dataset.to_owned(),
        out: out.to_owned(),
        methods: vec![Method::AuxMv, Method::Blend, Method::ColorFlow],
        split: split.to_owned(),
        frames,
        extra_metrics: false,
    }
}

fn number(value: &Value) -> f64 {
    value.as_f64().unwrap_or_else(|| panic!("not a number: {value}"))
}

#[test]
fn reports_every_method_in_order() {
    let temp = tempfile::tempdir().unwrap();
    let (data, out) = (temp.path().join("data"), temp.path().join("report"));
    dataset(&data, &[("planes-0000", "eval", 2.0), ("planes-0001", "train", 1.0), ("planes-0002", "eval", 1.5)]);
    let mut lines = Vec::new();
    let report = run(&options(&data, &out, "eval", Frames::Middle), |line| lines.push(line.to_owned())).unwrap();
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert_eq!((report.samples, report.frames.clone()), (2, vec![2]));

    let json: Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["tonemap"], TONEMAP_NAME);
    assert_eq!(json["samples"], 2);
    assert_eq!(json["frames"], serde_json::json!([2]));
    assert_eq!(json["per_sample"].as_array().unwrap().len(), 2);
    let methods = json["methods"].as_object().unwrap();
    assert_eq!(methods.len(), 3);
    for (name, summary) in methods {
        for key in ["psnr", "ssim", "flip", "smape", "seconds_per_frame"] {
            let value = number(&summary[key]);
            assert!(value.is_finite() && value >= 0.0, "{name} {key} = {value}");
        }
    }
    let text = std::fs::read_to_string(out.join("report.json")).unwrap();
    assert!(!text.contains("NaN") && !text.contains("null"), "{text}");
    let psnr = |name: &str| number(&methods[name]["psnr"]);
    assert!(psnr("aux-mv") > psnr("color-flow"), "{text}");
    assert!(psnr("color-flow") > psnr("blend"), "{text}");

    let markdown = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(markdown, report.markdown);
    let rows: Vec<&str> = markdown
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| method") && !l.starts_with("| ---"))
        .collect();
    let order: Vec<&str> = rows.iter().map(|r| r.split('|').nth(1).unwrap().trim()).collect();
    assert_eq!(order, ["blend", "color-flow", "aux-mv"], "{markdown}");
    assert!(markdown.contains("aux-mv beats color-flow by "), "{markdown}");
    assert!(markdown.contains("which beats blend by "), "{markdown}");
    assert!(markdown.contains("aux-mv > color-flow > blend holds (aux-mv − color-flow = "), "{markdown}");
    assert!(markdown.contains(TONEMAP_NAME));

    for id in ["planes-0000", "planes-0002"] {
        let picture = image::open(out.join("pictures").join(format!("{id}.png"))).unwrap();
        // Key frames row plus one frame row; reference plus result and error map per method.
        assert_eq!((picture.width(), picture.height()), (7 * 160 + 6 * 2, 2 * 96 + 2));
    }
    assert!(!out.join("pictures/planes-0001.png").exists());
}

#[test]
fn all_frames_and_all_splits() {
    let temp = tempfile::tempdir().unwrap();
    let (data, out) = (temp.path().join("data"), temp.path().join("report"));
    dataset(&data, &[("planes-0000", "train", 2.0)]);
    let mut options = options(&data, &out, "all", Frames::All);
    options.methods = vec![Method::Blend];
    let report = run(&options, |_| {}).unwrap();
    assert_eq!((report.samples, report.frames.clone()), (1, vec![1, 2, 3]));
    let json: Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["per_sample"][0]["frames"].as_array().unwrap().len(), 3);
    assert!(report.markdown.contains("cannot be checked: aux-mv, color-flow not evaluated"), "{}", report.markdown);
}

#[test]
fn missing_manifest_and_empty_split_are_errors() {
    let temp = tempfile::tempdir().unwrap();
    let out = temp.path().join("report");
    let error = run(&options(temp.path(), &out, "eval", Frames::Middle), |_| {}).unwrap_err();
    assert!(format!("{error:#}").contains("manifest.jsonl"), "{error:#}");

    let data = temp.path().join("data");
    dataset(&data, &[("planes-0000", "train", 2.0)]);
    let error = run(&options(&data, &out, "eval", Frames::Middle), |_| {}).unwrap_err();
    let message = format!("{error:#}");
    assert!(message.contains("split `eval` has no samples") && message.contains("train (1)"), "{message}");
}

#[test]
fn exact_results_report_inf_not_nan() {
    let temp = tempfile::tempdir().unwrap();
    let (data, out) = (temp.path().join("data"), temp.path().join("report"));
    dataset(&data, &[("still-0000", "eval", 0.0)]);
    let mut options = options(&data, &out, "eval", Frames::Middle);
    options.methods = vec![Method::Blend];
    let report = run(&options, |_| {}).unwrap();
    let json: Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["methods"]["blend"]["psnr"], "inf");
    assert_eq!(json["methods"]["blend"]["psnr_infinite_frames"], 1);
    assert_eq!(json["per_sample"][0]["frames"][0]["methods"]["blend"]["psnr"], "inf");
    assert!(report.markdown.contains("| blend | inf |"), "{}", report.markdown);
    assert!(report.markdown.contains("left out of its mean PSNR"), "{}", report.markdown);
}

#[test]
fn a_broken_ordering_is_said_plainly() {
    let summary = |psnr: f64| Summary {
        psnr,
        psnr_infinite: 0,
        ssim: 0.9,
        flip: 0.1,
        smape: 0.1,
        seconds_per_frame: 0.0,
        lpips: None,
        vmaf: None,
    };
    let methods = [(Method::Blend, summary(30.0)), (Method::ColorFlow, summary(28.0)), (Method::AuxMv, summary(33.0))];
    let sentence = ordering_sentence(&methods);
    assert!(
        sentence.starts_with("By mean PSNR, aux-mv beats blend by 3.00 dB PSNR, which beats color-flow by 2.00 dB.")
    );
    assert!(
        sentence.contains("does NOT hold: color-flow does not beat blend (aux-mv − color-flow = 5.00 dB, color-flow − blend = -2.00 dB)"),
        "{sentence}"
    );
}

#[test]
fn the_table_has_lpips_and_vmaf_columns_only_when_every_method_has_them() {
    let base = Summary {
        psnr: 30.0,
        psnr_infinite: 0,
        ssim: 0.9,
        flip: 0.1,
        smape: 0.1,
        seconds_per_frame: 0.5,
        lpips: None,
        vmaf: None,
    };
    let with = Summary { lpips: Some(0.0123), vmaf: Some(87.654), ..base };
    let full = table(&[(Method::Blend, with), (Method::AuxMv, with)]);
    assert!(full
        .starts_with("| method | PSNR (dB) ↑ | SSIM ↑ | ꟻLIP ↓ | SMAPE ↓ | LPIPS ↓ | VMAF ↑ | seconds per frame |\n"));
    assert!(full.contains("| blend | 30.00 | 0.9000 | 0.1000 | 0.1000 | 0.0123 | 87.65 | 0.5000 |"), "{full}");
    let plain = table(&[(Method::Blend, with), (Method::AuxMv, base)]);
    assert!(
        !plain.contains("LPIPS") && plain.contains("| blend | 30.00 | 0.9000 | 0.1000 | 0.1000 | 0.5000 |"),
        "{plain}"
    );
}
