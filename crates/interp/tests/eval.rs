//! `quintet eval` on a tiny dataset of synthetic quintuplets.

mod common;

use std::path::Path;

use quintet_interp::eval::{ordering_sentence, run, table, EvalOptions, Frames, Summary, KEYS};
use quintet_interp::exr_io::write_color;
use quintet_interp::extra_metrics::write_png;
use quintet_interp::image::Image;
use quintet_interp::methods::Method;
use quintet_interp::quintuplet::Quintuplet;
use quintet_interp::task::Task;
use quintet_interp::tonemap::{aces_srgb, TONEMAP_NAME};
use serde_json::Value;

use common::dataset;

fn options(dataset: &Path, out: &Path, split: &str, frames: Frames) -> EvalOptions {
    EvalOptions {
        dataset: dataset.to_owned(),
        out: out.to_owned(),
        task: Task::Interpolate,
        methods: vec![Method::AuxMv, Method::Blend, Method::ColorFlow],
        split: split.to_owned(),
        frames,
        extra_metrics: false,
        predictions: None,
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

    // Every pixel of the occluding planes is opaque and reliable: no other region is listed.
    for summary in methods.values() {
        let regions: Vec<&str> = summary["regions"].as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(regions, ["all", "opaque", "reliable"], "{summary}");
    }

    let markdown = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(markdown, report.markdown);
    assert!(markdown.ends_with(&report.by_region), "{markdown}");
    assert!(report.by_region.contains("Every scored pixel is reliable"), "{markdown}");
    // The first table: the methods' overall scores.
    let rows: Vec<&str> = markdown
        .lines()
        .skip_while(|l| !l.starts_with("| method"))
        .take_while(|l| l.starts_with('|'))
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
        seconds_per_frame: Some(0.0),
        lpips: None,
        vmaf: None,
        regions: None,
    };
    let methods = [
        (Method::Blend.into(), summary(30.0)),
        (Method::ColorFlow.into(), summary(28.0)),
        (Method::AuxMv.into(), summary(33.0)),
    ];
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
        seconds_per_frame: Some(0.5),
        lpips: None,
        vmaf: None,
        regions: None,
    };
    let with = Summary { lpips: Some(0.0123), vmaf: Some(87.654), ..base };
    let full = table(&[(Method::Blend.into(), with), (Method::AuxMv.into(), with)]);
    assert!(full
        .starts_with("| method | PSNR (dB) ↑ | SSIM ↑ | ꟻLIP ↓ | SMAPE ↓ | LPIPS ↓ | VMAF ↑ | seconds per frame |\n"));
    assert!(full.contains("| blend | 30.00 | 0.9000 | 0.1000 | 0.1000 | 0.0123 | 87.65 | 0.5000 |"), "{full}");
    let plain = table(&[(Method::Blend.into(), with), (Method::AuxMv.into(), base)]);
    assert!(
        !plain.contains("LPIPS") && plain.contains("| blend | 30.00 | 0.9000 | 0.1000 | 0.1000 | 0.5000 |"),
        "{plain}"
    );
}

/// Writes `Method::Blend`'s result for every (sample, frame) under `dir` as `<id>/frame_<k>.exr`
/// (half colour, as `quintet interp` writes it), or as the PNG of its tonemapped colour.
fn blend_predictions(data: &Path, dir: &Path, ids: &[&str], frames: Frames, png: bool) {
    for id in ids {
        let quintuplet = Quintuplet::load(&data.join("samples").join(id)).unwrap();
        std::fs::create_dir_all(dir.join(id)).unwrap();
        for k in frames.indices() {
            let (color, _) = Method::Blend.run(&quintuplet, KEYS, k).unwrap();
            if png {
                write_png(&dir.join(id).join(format!("frame_{k}.png")), &aces_srgb(&color)).unwrap();
            } else {
                write_color(&dir.join(id).join(format!("frame_{k}.exr")), &color).unwrap();
            }
        }
    }
}

#[test]
fn predictions_equal_to_blend_score_blends_psnr() {
    let temp = tempfile::tempdir().unwrap();
    let (data, out, predicted) = (temp.path().join("data"), temp.path().join("report"), temp.path().join("pred"));
    let ids = ["planes-0000", "planes-0001"];
    dataset(&data, &[(ids[0], "eval", 2.0), (ids[1], "eval", 1.5), ("planes-0002", "train", 1.0)]);
    blend_predictions(&data, &predicted, &ids, Frames::All, false);
    let mut options = options(&data, &out, "eval", Frames::All);
    options.methods = vec![Method::Blend];
    options.predictions = Some(predicted.clone());
    let report = run(&options, |_| {}).unwrap();

    let json: Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let methods = &json["methods"];
    let (blend, predictions) = (number(&methods["blend"]["psnr"]), number(&methods["predictions"]["psnr"]));
    assert!((blend - predictions).abs() < 0.01, "blend {blend} dB, predictions {predictions} dB");
    for sample in json["per_sample"].as_array().unwrap() {
        for frame in sample["frames"].as_array().unwrap() {
            let psnr = |name: &str| number(&frame["methods"][name]["psnr"]);
            assert!((psnr("blend") - psnr("predictions")).abs() < 0.01, "{frame}");
            assert!(frame["methods"]["predictions"]["seconds"].is_null(), "{frame}");
        }
    }
    assert!(methods["predictions"]["seconds_per_frame"].is_null());
    assert!((number(&methods["blend"]["ssim"]) - number(&methods["predictions"]["ssim"])).abs() < 1e-3);

    let names: Vec<&str> = report.methods.iter().map(|(c, _)| c.name()).collect();
    assert_eq!(names, ["blend", "predictions"]);
    assert!(report.markdown.contains(&format!("| predictions | {predictions:.2} |")), "{}", report.markdown);
    assert!(report.markdown.contains(" — |\n"), "{}", report.markdown);
    assert!(report.markdown.contains(&format!("the frames read from {}", predicted.display())), "{}", report.markdown);
    // Key frames row plus three frame rows; reference plus result and error map for blend and
    // the predictions.
    let picture = image::open(out.join("pictures/planes-0000.png")).unwrap();
    assert_eq!((picture.width(), picture.height()), (5 * 160 + 4 * 2, 4 * 96 + 3 * 2));
}

#[test]
fn png_predictions_are_compared_as_display_values() {
    let temp = tempfile::tempdir().unwrap();
    let (data, out, predicted) = (temp.path().join("data"), temp.path().join("report"), temp.path().join("pred"));
    dataset(&data, &[("planes-0000", "eval", 2.0)]);
    blend_predictions(&data, &predicted, &["planes-0000"], Frames::Middle, true);
    let mut options = options(&data, &out, "eval", Frames::Middle);
    options.methods = vec![Method::Blend];
    options.predictions = Some(predicted);
    let report = run(&options, |_| {}).unwrap();
    let [(_, blend), (_, predictions)] = report.methods.as_slice() else { panic!("{:?}", report.methods) };
    // Only the 8-bit rounding of the display values differs.
    assert!((blend.psnr - predictions.psnr).abs() < 0.05, "blend {} dB, PNG {} dB", blend.psnr, predictions.psnr);
}

#[test]
fn every_unusable_prediction_is_listed_in_one_error() {
    let temp = tempfile::tempdir().unwrap();
    let (data, out, predicted) = (temp.path().join("data"), temp.path().join("report"), temp.path().join("pred"));
    let ids = ["planes-0000", "planes-0001"];
    dataset(&data, &[(ids[0], "eval", 2.0), (ids[1], "eval", 1.5)]);
    blend_predictions(&data, &predicted, &ids, Frames::All, false);
    let file = |id: &str, name: &str| predicted.join(id).join(name);
    // Sample 0: frame 1 good, frame 2 of the wrong size, frame 3 missing.
    write_color(&file(ids[0], "frame_2.exr"), &Image::new(80, 48, 3)).unwrap();
    std::fs::remove_file(file(ids[0], "frame_3.exr")).unwrap();
    // Sample 1: frame 1 with a NaN, frame 2 as both EXR and PNG, frame 3 not an EXR at all.
    let mut nan = Image::new(160, 96, 3);
    nan.data_mut()[3 * (160 * 5 + 7) + 1] = f32::NAN;
    write_color(&file(ids[1], "frame_1.exr"), &nan).unwrap();
    write_png(&file(ids[1], "frame_2.png"), &Image::new(160, 96, 3)).unwrap();
    std::fs::write(file(ids[1], "frame_3.exr"), b"not an EXR").unwrap();

    let mut options = options(&data, &out, "eval", Frames::All);
    options.predictions = Some(predicted.clone());
    let error = format!("{:#}", run(&options, |_| {}).unwrap_err());
    let lines: Vec<&str> = error.lines().collect();
    assert_eq!(lines.len(), 6, "{error}");
    assert!(lines[0].contains("5 of the 6 predicted frames are missing or unusable"), "{error}");
    assert!(lines[0].contains("DIR/<sample id>/frame_<k>.exr (linear colour in half or float R, G, B"), "{error}");
    let expect = |needle: String| assert!(lines[1..].iter().any(|l| l.contains(&needle)), "{needle}:\n{error}");
    let shown = |id: &str, name: &str| file(id, name).display().to_string();
    expect(format!("{}: 80x48, expected 160x96 (the size of sample planes-0000)", shown(ids[0], "frame_2.exr")));
    expect(format!("{}.exr (or .png): missing", shown(ids[0], "frame_3")));
    expect(format!(
        "{}: 1 colour value(s) are NaN or infinite, the first at pixel (7, 5)",
        shown(ids[1], "frame_1.exr")
    ));
    expect(format!("{}.exr and .png: both exist, keep one", shown(ids[1], "frame_2")));
    expect(format!("cannot read EXR file {}", shown(ids[1], "frame_3.exr")));
    assert!(!out.join("report.json").exists());

    let error = format!(
        "{:#}",
        run(&EvalOptions { predictions: Some(temp.path().join("none")), ..options }, |_| {}).unwrap_err()
    );
    assert!(error.contains("none: not a folder; expected DIR/<sample id>/frame_<k>.exr"), "{error}");
}

#[test]
fn every_task_reports_its_methods_and_metrics() {
    let temp = tempfile::tempdir().unwrap();
    let data = temp.path().join("data");
    dataset(&data, &[("planes-0000", "eval", 2.0), ("planes-0001", "eval", 1.0)]);
    for (task, frames, keys) in [
        (Task::Interpolate, vec![1, 2, 3], vec![0, 4]),
        (Task::KeyMv, vec![1, 2, 3], vec![0, 4]),
        (Task::Extrapolate, vec![4], vec![0, 1, 2, 3]),
    ] {
        let out = temp.path().join(task.name());
        let options = EvalOptions { task, methods: Vec::new(), ..options(&data, &out, "eval", Frames::All) };
        let report = run(&options, |_| {}).unwrap();
        let names: Vec<&str> = report.methods.iter().map(|(c, _)| c.name()).collect();
        let expected: Vec<&str> = task.methods().iter().map(|m| m.name()).collect();
        assert_eq!((report.task, names, report.frames.clone()), (task, expected.clone(), frames.clone()));

        let text = std::fs::read_to_string(out.join("report.json")).unwrap();
        assert!(!text.contains("NaN") && !text.contains("null"), "{task}: {text}");
        let json: Value = serde_json::from_str(&text).unwrap();
        // The default task leaves report.json as it was before tasks.
        let recorded = if task == Task::Interpolate { Value::Null } else { task.name().into() };
        assert_eq!(json["task"], recorded, "{task}");
        assert_eq!(
            (json["frames"].clone(), json["keys"].clone()),
            (serde_json::json!(frames), serde_json::json!(keys))
        );
        let methods = json["methods"].as_object().unwrap();
        assert_eq!(methods.len(), expected.len(), "{task}: {methods:?}");
        for name in &expected {
            for key in ["psnr", "ssim", "flip", "smape", "seconds_per_frame"] {
                let value = number(&methods[*name][key]);
                assert!(value.is_finite() && value >= 0.0, "{task}: {name} {key} = {value}");
            }
        }
        for sample in json["per_sample"].as_array().unwrap() {
            let scored: Vec<u64> =
                sample["frames"].as_array().unwrap().iter().map(|f| f["frame"].as_u64().unwrap()).collect();
            assert_eq!(scored, frames.iter().map(|&k| k as u64).collect::<Vec<_>>());
        }
        let picture = image::open(out.join("pictures/planes-0000.png")).unwrap();
        let columns = 1 + 2 * expected.len();
        let rows = 1 + frames.len();
        assert_eq!(
            (picture.width(), picture.height()),
            ((columns * 160 + (columns - 1) * 2) as u32, (rows * 96 + (rows - 1) * 2) as u32)
        );

        let [best, _, baseline] = task.expected_ordering().map(|m| number(&methods[m.name()]["psnr"]));
        assert!(best > baseline + 3.0, "{task}: {text}");
        match task {
            Task::Interpolate => assert!(report.markdown.starts_with("# Interpolation of ")),
            Task::KeyMv => {
                assert!(report.markdown.starts_with("# Interpolation from the key frames' motion vectors of "));
                assert!(report
                    .markdown
                    .contains("Task `key-mv`. Split `eval`: 2 samples; frames 1, 2, 3 interpolated"));
                assert!(
                    report.markdown.contains("expected ordering key-mv-warp > color-flow > blend"),
                    "{}",
                    report.markdown
                );
            }
            Task::Extrapolate => {
                assert!(report.markdown.starts_with("# Extrapolation of "));
                assert!(report
                    .markdown
                    .contains("Task `extrapolate`. Split `eval`: 2 samples; frame 4 extrapolated from frames 0–3"));
                assert!(
                    report.markdown.contains("expected ordering aux-mv-next > mv-extrapolate > repeat"),
                    "{}",
                    report.markdown
                );
                assert!(report
                    .markdown
                    .contains("the top row holds frames 2 and 3; then one row per extrapolated frame"));
            }
        }
    }
}

#[test]
fn a_method_outside_its_task_and_extra_metrics_of_extrapolation_are_errors() {
    let temp = tempfile::tempdir().unwrap();
    let (data, out) = (temp.path().join("data"), temp.path().join("report"));
    dataset(&data, &[("planes-0000", "eval", 2.0)]);
    let base = options(&data, &out, "eval", Frames::Middle);
    let error =
        run(&EvalOptions { task: Task::KeyMv, methods: vec![Method::Blend, Method::AuxMv], ..base.clone() }, |_| {})
            .unwrap_err()
            .to_string();
    assert_eq!(error, "method aux-mv does not fit task key-mv; its methods are blend, color-flow, key-mv-warp");
    let error =
        run(&EvalOptions { task: Task::Extrapolate, extra_metrics: true, ..base }, |_| {}).unwrap_err().to_string();
    assert!(error.contains("task extrapolate predicts frame 4, which has no frame after it"), "{error}");
    assert!(!out.exists());
}

#[test]
fn extrapolation_scores_predictions_of_frame_4() {
    let temp = tempfile::tempdir().unwrap();
    let (data, out, predicted) = (temp.path().join("data"), temp.path().join("report"), temp.path().join("pred"));
    dataset(&data, &[("planes-0000", "eval", 2.0)]);
    let quintuplet = Quintuplet::load(&data.join("samples/planes-0000")).unwrap();
    std::fs::create_dir_all(predicted.join("planes-0000")).unwrap();
    write_color(&predicted.join("planes-0000/frame_4.exr"), &quintuplet.frame(3).color).unwrap();
    let options = EvalOptions {
        task: Task::Extrapolate,
        methods: vec![Method::Repeat],
        predictions: Some(predicted),
        ..options(&data, &out, "eval", Frames::All)
    };
    let report = run(&options, |_| {}).unwrap();
    let [(_, repeat), (_, predictions)] = report.methods.as_slice() else { panic!("{:?}", report.methods) };
    // Only the half-float rounding of the written frame differs.
    assert!(
        (repeat.psnr - predictions.psnr).abs() < 0.05,
        "repeat {} dB, predictions {} dB",
        repeat.psnr,
        predictions.psnr
    );
}
