//! The `quintet` binary end to end: `inspect` and `render` on real scenes, as a user runs them.

mod common;

use std::process::Command;

fn quintet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_quintet"))
}

#[test]
fn inspect_prints_counts_and_approximations() {
    let Some(path) = common::shared_scene("materialtest/materialtest.json") else { return };
    let output = quintet().arg("inspect").arg(&path).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let text = String::from_utf8_lossy(&output.stdout);
    // The coat renders through quintet's own Tungsten coat plugin (no Mitsuba approximation);
    // what Tungsten would do and quintet does not is listed by JSON path.
    for expected in [
        "primitives  5 total: 1 infinite_sphere, 3 mesh, 1 quad",
        "triangles   80768",
        "smooth_coat",
        "`camera.tonemap`: `filmic` is not applied",
        "`renderer.adaptive_sampling`",
        "mitsuba approximations 0",
    ] {
        assert!(text.contains(expected), "{expected:?} in\n{text}");
    }
}

#[test]
fn inspect_fails_with_the_error() {
    let (_dir, path) = common::write_scene(r#"{"primitives": [{"type": "mesh", "file": "gone.obj"}]}"#);
    let output = quintet().arg("inspect").arg(&path).output().unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("gone.obj"));
}

fn render_and_check(scene: &std::path::Path, variant: Option<&str>, resolution: &str) {
    let out = tempfile::tempdir().unwrap();
    let mut command = quintet();
    command.arg("render").arg(scene).arg("--out").arg(out.path()).args(["--resolution", resolution, "--spp", "4"]);
    if let Some(variant) = variant {
        command.env("QUINTET_MITSUBA_VARIANT", variant);
    }
    let output = command.output().unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&output.stderr));
    assert!(stdout.contains("colour") && stdout.contains("auxiliary"), "{stdout}");
    if let Some(variant) = variant {
        assert!(stdout.contains(variant), "{stdout}");
    }
    let image = exr::prelude::read_all_flat_layers_from_file(out.path().join("frame.exr")).unwrap();
    let names: Vec<String> = image.layer_data[0].channel_data.list.iter().map(|c| c.name.to_string()).collect();
    assert_eq!(
        names,
        [
            "B",
            "G",
            "R",
            "Z",
            "albedo.B",
            "albedo.G",
            "albedo.R",
            "id",
            "normal.X",
            "normal.Y",
            "normal.Z",
            "surface_class"
        ]
    );
    assert!(out.path().join("frame.png").is_file());
}

#[test]
fn render_writes_the_contract_channels() {
    let Some(path) = common::shared_scene("cornell-box/scene.json") else { return };
    render_and_check(&path, None, "40x30");
}

#[test]
fn render_works_on_the_scalar_variant_too() {
    let (_dir, path) = common::write_scene(&common::quad_scene(1.0, (8, 6), 60.0, 1.0));
    render_and_check(&path, Some("scalar_rgb"), "8x6");
}

#[test]
fn eval_prints_the_table_and_names_the_splits() {
    let data = tempfile::tempdir().unwrap();
    let sample = data.path().join("samples/planes-0000");
    std::fs::create_dir_all(&sample).unwrap();
    quintet_interp::synthetic::Scene::occluding_planes(64, 40, 1.0).quintuplet().save(&sample).unwrap();
    let entry = quintet_contract::ManifestEntry {
        camera_path: "move_camera".into(),
        contract_version: quintet_contract::CONTRACT_VERSION,
        id: "planes-0000".into(),
        path: quintet_contract::sample_path("planes-0000"),
        scene: "planes".into(),
        split: "eval".into(),
        variant: 0,
    };
    std::fs::write(data.path().join("manifest.jsonl"), serde_json::to_string(&entry).unwrap() + "\n").unwrap();
    let out = tempfile::tempdir().unwrap();

    let output = quintet()
        .arg("eval")
        .arg(data.path())
        .arg("--out")
        .arg(out.path())
        .args(["--methods", "aux-mv,blend"])
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("eval [1/1] planes-0000: blend "), "{stderr}");
    assert!(
        stdout.contains("| blend |") && stdout.contains("| aux-mv |") && stdout.contains("aux-mv beats blend by"),
        "{stdout}"
    );
    assert!(out.path().join("report.json").is_file() && out.path().join("pictures/planes-0000.png").is_file());

    let output = quintet()
        .arg("eval")
        .arg(data.path())
        .arg("--out")
        .arg(out.path())
        .args(["--split", "train"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("splits present: eval (1)"));

    let output = quintet()
        .arg("eval")
        .arg(data.path())
        .arg("--out")
        .arg(out.path())
        .args(["--task", "extrapolate"])
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success(), "{stderr}");
    assert!(stdout.starts_with("task: extrapolate\n"), "{stdout}");
    assert!(["| repeat |", "| mv-extrapolate |", "| aux-mv-next |"].iter().all(|row| stdout.contains(row)), "{stdout}");
    let report = std::fs::read_to_string(out.path().join("report.json")).unwrap();
    assert!(report.contains("\"task\": \"extrapolate\""), "{report}");

    let output = quintet()
        .arg("eval")
        .arg(data.path())
        .arg("--out")
        .arg(out.path())
        .args(["--task", "key-mv", "--methods", "aux-mv"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("method aux-mv does not fit task key-mv"));

    let help = quintet().args(["eval", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(help.contains("--task <TASK>") && help.contains("key-mv") && help.contains("extrapolate"), "{help}");
}
