//! `quintet study` end to end with the real Mitsuba at a tiny size: every file is written and
//! reads back, the tables have their rows, and more samples per pixel mean less error.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The rows of a CSV file (header first), split into cells.
fn csv(path: &Path) -> Vec<Vec<String>> {
    read(path).lines().map(|l| l.split(',').map(str::to_string).collect()).collect()
}

fn column(table: &[Vec<String>], name: &str) -> usize {
    table[0].iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name} in {:?}", table[0]))
}

#[test]
fn a_tiny_study_writes_every_table_and_plot() {
    let out = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/living-room/scene.json");
    let output = Command::new(env!("CARGO_BIN_EXE_quintet"))
        .args(["study", "--scene"])
        .arg(&scene)
        .arg("--out")
        .arg(out.path())
        .args(["--resolution", "16x10", "--spp", "1,4", "--reference-spp", "16"])
        .args(["--resolutions", "16x10,24x15", "--sequence-spp", "4", "--aux-repeats", "1"])
        .args(["--target-error", "0.05", "--max-spp", "32", "--target-frames", "2", "--target-scene"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/kitchen"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "study failed:\n{stderr}");
    assert!(stderr.contains("reference pass 1/2: 8 spp"), "progress on stderr:\n{stderr}");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("aux-mv") && stdout.contains("denoised"), "{stdout}");

    let dir = out.path();
    let spp = csv(&dir.join("spp.csv"));
    assert_eq!(spp.len(), 1 + 2 * 2, "a row per spp and option: {spp:?}");
    assert_eq!(csv(&dir.join("resolution.csv")).len(), 1 + 2);
    let methods = csv(&dir.join("methods.csv"));
    assert_eq!(methods.len(), 1 + 4);
    let names: Vec<&str> = methods[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(names, ["blend", "color-flow", "aux-mv", "aux-flow"]);

    // More samples, less error (noisy: robust even at this size).
    let (option, psnr, flip) = (column(&spp, "option"), column(&spp, "psnr"), column(&spp, "flip"));
    let noisy: Vec<&Vec<String>> = spp[1..].iter().filter(|r| r[option] == "noisy").collect();
    let value = |row: &Vec<String>, c: usize| row[c].parse::<f64>().unwrap();
    assert!(value(noisy[1], psnr) > value(noisy[0], psnr), "{spp:?}");
    assert!(value(noisy[1], flip) < value(noisy[0], flip), "{spp:?}");

    let study: Value = serde_json::from_str(&read(&dir.join("study.json"))).unwrap();
    assert_eq!(study["format"], "quintet-study/1");
    assert!(study["machine"]["nproc"].as_u64().unwrap() >= 1);
    assert!(study["renderer"]["variant"].is_string() && study["renderer"]["version"].is_string());
    assert!(study["tonemap"].as_str().unwrap().contains("ACES"));
    assert_eq!(study["reference"]["spp"], 16);
    assert_eq!(study["spp_sweep"].as_array().unwrap().len(), 4);
    assert_eq!(study["interpolation"]["methods"].as_array().unwrap().len(), 4);
    assert!(study["auxiliary"]["seconds_median"].as_f64().unwrap() > 0.0);
    // Targeted sampling: every frame's rounds with the estimate beside the truth, the fixed
    // ladder, and the comparison.
    let targeted = &study["targeted_sampling"];
    assert_eq!(targeted["target_error"], 0.05);
    let frames = targeted["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 2);
    assert_eq!((&frames[0]["scene"], &frames[1]["scene"]), (&"living-room".into(), &"kitchen".into()));
    for frame in frames {
        let rounds = frame["rounds"].as_array().unwrap();
        assert!(!rounds.is_empty() && !frame["fixed"].as_array().unwrap().is_empty(), "{frame}");
        for round in rounds {
            for key in ["estimated_error", "true_error"] {
                assert!(round[key].as_f64().is_some_and(|v| v.is_finite() && v >= 0.0), "{key}: {round}");
            }
        }
        let last = rounds.last().unwrap();
        assert!(last["estimated_error"].as_f64().unwrap() <= 0.05 || frame["spp"] == 32, "{frame}");
        assert!(frame["core_seconds"].as_f64().unwrap() > 0.0, "{frame}");
    }
    assert!(targeted["targeted"]["worst_true_error"].as_f64().unwrap() > 0.0);
    assert!(targeted["estimate_over_truth"]["median"].as_f64().unwrap() > 0.0);
    // The ladder stops at the first spp as good as the targeted frames' worst, else at the cap.
    match targeted["fixed_match"].as_object() {
        Some(m) => assert!(m["worst_true_error"].as_f64() <= targeted["targeted"]["worst_true_error"].as_f64()),
        None => assert!(frames.iter().all(|f| f["fixed"].as_array().unwrap().last().unwrap()["spp"] == 32)),
    }
    let rounds = csv(&dir.join("targeted.csv"));
    assert_eq!(rounds.len() - 1, frames.iter().map(|f| f["rounds"].as_array().unwrap().len()).sum::<usize>());
    let fixed = csv(&dir.join("fixed.csv"));
    let (frame, sampling) = (column(&fixed, "frame"), column(&fixed, "sampling"));
    assert!(fixed[1..].iter().any(|row| row[frame] == "1" && row[sampling] == "fixed"), "{fixed:?}");
    for name in ["study.json", "spp.csv", "resolution.csv", "methods.csv", "targeted.csv", "fixed.csv"] {
        let text = read(&dir.join(name)).to_lowercase();
        assert!(!text.contains("nan"), "{name} holds a NaN");
    }

    let plots = [
        ("error_vs_seconds.png", (1400, 560)),
        ("seconds_vs_resolution.png", (800, 560)),
        ("estimate_vs_truth.png", (800, 640)),
    ];
    for (name, size) in plots {
        let image = image::open(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((image.width(), image.height()), size, "{name}");
    }
    assert_eq!(image::open(dir.join("reference.png")).unwrap().width(), 16);
    let leftovers: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().filter(|e| e.path().is_dir()).collect();
    assert!(leftovers.is_empty(), "the sequence's temporary folder is removed: {leftovers:?}");
}

#[test]
fn a_reference_no_better_than_the_sweep_is_refused() {
    let out = tempfile::tempdir().unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_quintet"))
        .args(["study", "--scene", "scenes/living-room", "--out"])
        .arg(out.path())
        .args(["--spp", "1,64", "--reference-spp", "64"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("must exceed the sweep's largest spp 64"));
}

#[test]
fn help_states_every_default() {
    let output = Command::new(env!("CARGO_BIN_EXE_quintet")).args(["study", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&output.stdout);
    let defaults = [
        "160x98",
        "1,4,16,64,256,1024",
        "[default: 4096]",
        "80x49,160x98,320x195,640x390",
        "[default: 16]",
        "[default: 0.01]",
    ];
    for default in defaults {
        assert!(help.contains(default), "{default} in\n{help}");
    }
    let defaults = quintet::study::StudyOptions::new("s".into(), "o".into());
    assert_eq!(defaults.resolution, (160, 98));
    assert_eq!(defaults.spp, [1, 4, 16, 64, 256, 1024]);
    assert_eq!(defaults.resolutions, [(80, 49), (160, 98), (320, 195), (640, 390)]);
}
