//! `quintet generate` end to end with the real Mitsuba at a tiny resolution: every point of
//! the data contract, exact flows, determinism across --jobs and --shard, resuming after
//! SIGKILL, and a crashing or hanging worker. The contract and the flows are also checked on
//! a dataset made with `--backend blender` (where the `bpy` environment can be set up).

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::LazyLock;

use common::{channels, fingerprint, floats, json, lines, sample_dirs, SCENES};
use exr::prelude::*;
use glam::{DMat3, DMat4, DVec3};
use quintet_contract::SurfaceClass;
use serde_json::Value;

/// The test datasets' resolution.
const W: usize = 128;
const H: usize = 80;

/// A small recipe over two shipped scenes.
fn recipe_file(dir: &Path, variants: u32, extra: &str) -> PathBuf {
    common::recipe_file(dir, variants, (W as u32, H as u32), 32, &format!(r#", "denoise_quality": "balanced" {extra}"#))
}

fn generate(out: &Path, recipe: &Path, args: &[&str]) -> std::process::Output {
    let output = Command::new(env!("CARGO_BIN_EXE_quintet"))
        .arg("generate")
        .arg("--recipe")
        .arg(recipe)
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    assert!(output.status.success(), "generate failed:\n{}", String::from_utf8_lossy(&output.stderr));
    output
}

/// One dataset for the tests that only read it.
static DATASET: LazyLock<(tempfile::TempDir, PathBuf)> = LazyLock::new(|| {
    let dir = tempfile::tempdir().unwrap();
    let recipe = recipe_file(dir.path(), 3, "");
    let out = dir.path().join("out");
    generate(&out, &recipe, &["--jobs", "1"]);
    (dir, out)
});

/// The same recipe rendered by the Blender backend, or `None` (with the reason printed)
/// where its environment cannot be set up.
static BLENDER_DATASET: LazyLock<Option<(tempfile::TempDir, PathBuf)>> = LazyLock::new(|| {
    drop(common::blender()?);
    let dir = tempfile::tempdir().unwrap();
    let recipe = recipe_file(dir.path(), 3, "");
    let out = dir.path().join("out");
    generate(&out, &recipe, &["--jobs", "1", "--backend", "blender"]);
    Some((dir, out))
});

#[test]
fn the_dataset_follows_the_contract() {
    let (_dir, out) = &*DATASET;
    check_dataset(out, "mitsuba", "3.9.1");
}

#[test]
fn the_blender_dataset_follows_the_contract() {
    let Some((_dir, out)) = &*BLENDER_DATASET else { return };
    check_dataset(out, "blender", "5.0.1");
}

fn check_dataset(out: &Path, backend: &str, version: &str) {
    let card = json(&out.join("dataset.json"));
    let manifest = lines(&out.join("manifest.jsonl"));
    let rejected = lines(&out.join("rejected.jsonl"));
    let samples = sample_dirs(out);
    assert!(!samples.is_empty(), "some samples are kept");
    assert_eq!(card["format"], "quintuplet/1");
    assert_eq!(card["counts"]["planned"], 6);
    assert_eq!(card["counts"]["accepted"].as_u64().unwrap() as usize, samples.len());
    assert_eq!(card["counts"]["rejected"].as_u64().unwrap() as usize, rejected.len());
    assert_eq!(samples.len() + rejected.len(), 6, "every planned variant is accounted for");
    assert_eq!(card["recipe"]["spp"], 32);
    assert_eq!(card["recipe"]["camera"]["clearance"], 0.02, "defaults are written out");
    assert_eq!(card["split"]["train"][0], SCENES[0]);
    assert_eq!(card["split"]["eval"][0], SCENES[1]);
    assert_eq!(card["conventions"]["flow"], "pixels, x right, y down, from this frame to frame J");
    assert_eq!(card["conventions"]["depth"], "camera z");
    for scene in SCENES {
        let warnings = card["scene_warnings"][scene].as_array().unwrap_or_else(|| panic!("scene_warnings.{scene}"));
        assert!(warnings.iter().any(|w| w.as_str().unwrap().contains("renderer.output_file")), "{warnings:?}");
    }
    for record in &rejected {
        assert!(record["reason"].is_string() && record["id"].is_string() && record["details"].is_string());
    }
    assert_eq!(manifest.len(), samples.len());

    for (dir, line) in samples.iter().zip(&manifest) {
        let id = dir.file_name().unwrap().to_str().unwrap();
        assert!(!id.starts_with('.'), "no temporary folder is left: {id}");
        let (scene, number) = id.rsplit_once('-').unwrap();
        assert!(SCENES.contains(&scene) && number.len() == 4 && number.parse::<u32>().is_ok(), "{id}");
        assert_eq!(line["id"], id);
        assert_eq!(line["path"], format!("samples/{id}"));
        let meta = json(&dir.join("sample.json"));
        assert_eq!(meta["format"], "quintuplet/1");
        assert_eq!(meta["id"], id);
        assert_eq!(meta["scene"], scene);
        assert_eq!(meta["split"], if scene == SCENES[0] { "train" } else { "eval" });
        assert_eq!(meta["resolution"], serde_json::json!([W, H]));
        assert!(["move_camera", "move_look_at", "move_both"].contains(&meta["camera_path"].as_str().unwrap()));
        assert_eq!(meta["render"]["backend"], backend);
        assert_eq!(meta["render"]["backend_version"], version);
        assert_eq!(meta["render"]["spp"], 32);
        assert_eq!(meta["render"]["seconds_per_frame"].as_array().unwrap().len(), 5);
        for key in ["clamped_pixels", "environment_fraction", "max_flow_px"] {
            assert!(meta["stats"][key].is_number(), "stats.{key}");
        }
        for key in ["camera", "materials", "environment", "emission", "added_objects", "added_lights", "motion"] {
            assert!(!meta["randomization"][key].is_null(), "randomization.{key}");
        }
        let objects = meta["objects"].as_array().unwrap();
        assert!(objects
            .iter()
            .all(|o| o["name"].is_string() && ["scene", "added"].contains(&o["source"].as_str().unwrap())));
        let frames = meta["frames"].as_array().unwrap();
        assert_eq!(frames.len(), 5);
        for (k, frame) in frames.iter().enumerate() {
            assert_eq!(frame["index"], k);
            assert!((frame["time"].as_f64().unwrap() - k as f64 / 4.0).abs() < 1e-12);
            assert_eq!(frame["object_to_world"].as_object().unwrap().len(), objects.len());
            check_camera(&frame["camera"]);
        }
        let files = meta["files"].as_object().unwrap();
        for name in ["frame_0.exr", "frame_1.exr", "frame_2.exr", "frame_3.exr", "frame_4.exr", "preview.png"] {
            let bytes = std::fs::read(dir.join(name)).unwrap();
            assert_eq!(files[name]["bytes"], bytes.len(), "{name}");
            let digest: String = sha2::Digest::finalize(<sha2::Sha256 as sha2::Digest>::new_with_prefix(&bytes))
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            assert_eq!(files[name]["sha256"], digest, "{name}");
        }
        for k in 0..5 {
            check_frame(&dir.join(format!("frame_{k}.exr")), k, objects.len());
        }
    }
}

/// The camera block: world_to_camera is the OpenCV-style view of position/look_at/up and the
/// intrinsics put the look-at point at the image centre.
fn check_camera(camera: &Value) {
    let v = |key: &str| {
        DVec3::from_slice(&camera[key].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>())
    };
    let m = matrix(&camera["world_to_camera"]);
    let k = camera["intrinsics"].as_array().unwrap();
    let k = |r: usize, c: usize| k[r][c].as_f64().unwrap();
    let target = m.transform_point3(v("look_at"));
    assert!(
        target.x.abs() < 1e-9 && target.y.abs() < 1e-9 && target.z > 0.0,
        "the look-at point is straight ahead: {target}"
    );
    assert!(m.transform_point3(v("position")).length() < 1e-9);
    let up_in_camera = DMat3::from_mat4(m) * v("up");
    assert!(up_in_camera.y < 0.0, "world up is image up (camera y points down)");
    let fov = camera["fov_x_deg"].as_f64().unwrap();
    assert!((k(0, 0) - (W as f64 / 2.0) / (fov.to_radians() / 2.0).tan()).abs() < 1e-9);
    assert_eq!((k(0, 0), k(0, 2), k(1, 2)), (k(1, 1), W as f64 / 2.0, H as f64 / 2.0));
}

fn matrix(value: &Value) -> DMat4 {
    let rows: Vec<f64> = value
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
        .collect();
    DMat4::from_cols_array(&rows.try_into().unwrap()).transpose()
}

fn check_frame(path: &Path, k: usize, object_count: usize) {
    let meta = exr::meta::MetaData::read_from_file(path, false).unwrap();
    let header = &meta.headers[0];
    assert_eq!(meta.headers.len(), 1);
    assert_eq!(header.compression, Compression::ZIP16, "ZIP compression");
    assert_eq!(header.blocks, exr::meta::BlockDescription::ScanLines);
    assert_eq!(header.own_attributes.layer_position, Vec2(0, 0), "data window at (0, 0)");
    let channels = channels(path);
    let mut expected: Vec<String> = [
        "R",
        "G",
        "B",
        "albedo.R",
        "albedo.G",
        "albedo.B",
        "normal.X",
        "normal.Y",
        "normal.Z",
        "Z",
        "id",
        "surface_class",
    ]
    .map(String::from)
    .to_vec();
    for j in (0..5).filter(|&j| j != k) {
        expected.extend(["X", "Y", "V", "reliable"].map(|c| format!("flow_to_{j}.{c}")));
    }
    expected.sort();
    assert_eq!(channels.keys().cloned().collect::<Vec<_>>(), expected, "{}", path.display());
    for (name, samples) in &channels {
        let kind = match samples {
            FlatSamples::F16(_) => "half",
            FlatSamples::F32(_) => "float",
            FlatSamples::U32(_) => "uint",
        };
        let expected_kind = if name == "id" || name == "surface_class" {
            "uint"
        } else if name == "Z"
            || name.ends_with(".X") && name.starts_with("flow")
            || name.ends_with(".Y") && name.starts_with("flow")
        {
            "float"
        } else {
            "half"
        };
        assert_eq!(kind, expected_kind, "{name}");
    }
    for c in ["R", "G", "B"] {
        assert!(floats(&channels[c]).iter().all(|v| v.is_finite()), "{c} is finite");
    }
    let z = floats(&channels["Z"]);
    let FlatSamples::U32(id) = &channels["id"] else { unreachable!() };
    let FlatSamples::U32(class) = &channels["surface_class"] else { unreachable!() };
    for ((z, &id), &class) in z.iter().zip(id).zip(class) {
        if id == u32::MAX {
            assert_eq!(*z, f32::INFINITY, "environment has depth +inf");
            assert_eq!(SurfaceClass::from_code(class), Some(SurfaceClass::Environment), "the environment's class");
        } else {
            assert!(z.is_finite() && *z > 0.0 && (id as usize) < object_count, "surface pixel: Z {z}, id {id}");
            let class = SurfaceClass::from_code(class).unwrap_or_else(|| panic!("surface class {class}"));
            assert_ne!(class, SurfaceClass::Environment, "a surface pixel's class");
        }
    }
    for j in (0..5).filter(|&j| j != k) {
        let v = floats(&channels[&format!("flow_to_{j}.V")]);
        assert!(v.iter().all(|&v| v == 0.0 || v == 1.0));
        assert!(floats(&channels[&format!("flow_to_{j}.X")]).iter().all(|f| f.is_finite()));
        let reliable = floats(&channels[&format!("flow_to_{j}.reliable")]);
        for (&r, &class) in reliable.iter().zip(class) {
            assert!(r == 0.0 || r == 1.0, "flow_to_{j}.reliable is 0 or 1, not {r}");
            let carries = SurfaceClass::from_code(class).is_some_and(SurfaceClass::motion_carries_colour);
            assert!(carries || r == 0.0, "a specular or transmissive pixel is not reliable (class {class})");
        }
    }
}

/// An independent reprojection from Z, intrinsics and world_to_camera (and each object's
/// poses) agrees with the stored flows; forward and backward flows agree where visible; and
/// colour warped by the flow matches much better than with zero flow.
#[test]
fn flows_are_exact() {
    let (_dir, out) = &*DATASET;
    check_flows(out);
}

#[test]
fn blender_flows_are_exact() {
    let Some((_dir, out)) = &*BLENDER_DATASET else { return };
    check_flows(out);
}

fn check_flows(out: &Path) {
    let (mut static_errors, mut moving_errors, mut round_trip) = (Vec::new(), Vec::new(), Vec::new());
    let mut colour_ratios = Vec::new();
    for dir in sample_dirs(out) {
        let (mut warped_error, mut unwarped_error) = (0.0f64, 0.0f64);
        let meta = json(&dir.join("sample.json"));
        let names: Vec<String> =
            meta["objects"].as_array().unwrap().iter().map(|o| o["name"].as_str().unwrap().to_string()).collect();
        let moving: Vec<bool> =
            meta["objects"].as_array().unwrap().iter().map(|o| o["moving"].as_bool().unwrap()).collect();
        let frames: Vec<_> = (0..5).map(|k| channels(&dir.join(format!("frame_{k}.exr")))).collect();
        let poses = |k: usize| -> (DMat4, DMat3, Vec<DMat4>) {
            let frame = &meta["frames"][k];
            let w2c = matrix(&frame["camera"]["world_to_camera"]);
            let i = frame["camera"]["intrinsics"].as_array().unwrap();
            let i = DMat3::from_cols_array(&std::array::from_fn(|n| i[n % 3][n / 3].as_f64().unwrap()));
            (w2c, i, names.iter().map(|n| matrix(&frame["object_to_world"][n])).collect())
        };
        let (width, height) = (W, H);
        for (k, j) in [(0usize, 4usize), (2, 0), (2, 4), (4, 1)] {
            let (w2c_k, intr_k, objects_k) = poses(k);
            let (w2c_j, intr_j, objects_j) = poses(j);
            let z = floats(&frames[k]["Z"]);
            let FlatSamples::U32(id) = &frames[k]["id"] else { unreachable!() };
            let fx = floats(&frames[k][&format!("flow_to_{j}.X")]);
            let fy = floats(&frames[k][&format!("flow_to_{j}.Y")]);
            let v = floats(&frames[k][&format!("flow_to_{j}.V")]);
            let back_x = floats(&frames[j][&format!("flow_to_{k}.X")]);
            let back_y = floats(&frames[j][&format!("flow_to_{k}.Y")]);
            for p in 0..width * height {
                if !z[p].is_finite() {
                    continue;
                }
                let (u, vv) = ((p % width) as f64 + 0.5, (p / width) as f64 + 0.5);
                let camera_point = intr_k.inverse() * DVec3::new(u, vv, 1.0) * z[p] as f64;
                let world = w2c_k.inverse().transform_point3(camera_point);
                let o = id[p] as usize;
                let moved = objects_j[o].transform_point3(objects_k[o].inverse().transform_point3(world));
                let projected = intr_j * w2c_j.transform_point3(moved);
                let expected = (projected.x / projected.z - u, projected.y / projected.z - vv);
                let error = (expected.0 - fx[p] as f64).hypot(expected.1 - fy[p] as f64);
                if moving[o] {
                    moving_errors.push(error)
                } else {
                    static_errors.push(error)
                }
                if v[p] == 1.0 {
                    let (lx, ly) = (u + fx[p] as f64, vv + fy[p] as f64);
                    let q = (ly.floor().clamp(0.0, height as f64 - 1.0) as usize) * width
                        + lx.floor().clamp(0.0, width as f64 - 1.0) as usize;
                    round_trip.push((fx[p] + back_x[q]).hypot(fy[p] + back_y[q]) as f64);
                    if (fx[p] as f64).hypot(fy[p] as f64) >= 1.5 {
                        let a = colour_at(&frames[k], u, vv, width, height);
                        warped_error +=
                            (0..3).map(|i| (a[i] - colour_at(&frames[j], lx, ly, width, height)[i]).abs()).sum::<f64>();
                        unwarped_error +=
                            (0..3).map(|i| (a[i] - colour_at(&frames[j], u, vv, width, height)[i]).abs()).sum::<f64>();
                    }
                }
            }
        }
        if unwarped_error > 0.0 {
            colour_ratios.push(warped_error / unwarped_error);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let (s, m, r) = (median(&mut static_errors), median(&mut moving_errors), median(&mut round_trip));
    eprintln!(
        "flow check: median error {s:.2e} px static ({} px), {m:.2e} px moving ({} px); round trip median {r:.3} px; \
         warped/unwarped colour error per sample {colour_ratios:.3?}",
        static_errors.len(),
        moving_errors.len()
    );
    let colour = median(&mut colour_ratios);
    assert!(s < 0.01, "static geometry: median {s} px");
    assert!(moving_errors.is_empty() || m < 0.01, "moving objects: median {m} px");
    assert!(r < 0.5, "forward–backward round trip: median {r} px (nearest-pixel lookup)");
    assert!(colour < 0.7, "warping by the flow explains the colour: median ratio {colour} of warped to unwarped error");
}

/// A frame's colour at continuous pixel coordinates, bilinear between pixel centres.
fn colour_at(frame: &BTreeMap<String, FlatSamples>, x: f64, y: f64, width: usize, height: usize) -> [f64; 3] {
    let (fx, fy) = ((x - 0.5).clamp(0.0, width as f64 - 1.0), (y - 0.5).clamp(0.0, height as f64 - 1.0));
    let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(width - 1), (y0 + 1).min(height - 1));
    let (tx, ty) = (fx - x0 as f64, fy - y0 as f64);
    ["R", "G", "B"].map(|c| {
        let values = floats(&frame[c]);
        let at = |x: usize, y: usize| values[y * width + x] as f64;
        (at(x0, y0) * (1.0 - tx) + at(x1, y0) * tx) * (1.0 - ty) + (at(x0, y1) * (1.0 - tx) + at(x1, y1) * tx) * ty
    })
}

#[test]
fn jobs_and_shards_give_the_same_samples() {
    let (_dir, reference) = &*DATASET;
    let expected = fingerprint(reference);
    let dir = tempfile::tempdir().unwrap();
    let recipe = recipe_file(dir.path(), 3, "");
    let two_jobs = dir.path().join("two-jobs");
    generate(&two_jobs, &recipe, &["--jobs", "2"]);
    assert_eq!(fingerprint(&two_jobs), expected, "--jobs 2 gives the same samples as --jobs 1");
    let sharded = dir.path().join("sharded");
    generate(&sharded, &recipe, &["--shard", "0/2"]);
    generate(&sharded, &recipe, &["--shard", "1/2"]);
    assert_eq!(fingerprint(&sharded), expected, "two shards give the same samples");
    assert_eq!(lines(&sharded.join("rejected.jsonl")), lines(&reference.join("rejected.jsonl")));
}

#[test]
fn killing_and_rerunning_completes_the_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = recipe_file(dir.path(), 3, "");
    let out = dir.path().join("out");
    let mut kept: BTreeMap<String, std::time::SystemTime> = BTreeMap::new();
    for (round, delay_ms) in [900u64, 2300, 1700, 3100, 2600].into_iter().enumerate() {
        let mut child = Command::new(env!("CARGO_BIN_EXE_quintet"))
            .args(["generate", "--recipe"])
            .arg(&recipe)
            .arg("--out")
            .arg(&out)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        // What was complete before stays untouched.
        for (id, modified) in &kept {
            let now = std::fs::metadata(out.join("samples").join(id).join("sample.json")).unwrap().modified().unwrap();
            assert_eq!(&now, modified, "round {round}: {id} was not rewritten");
        }
        if out.join("samples").exists() {
            for dir in sample_dirs(&out) {
                let id = dir.file_name().unwrap().to_string_lossy().into_owned();
                if !id.starts_with('.') && dir.join("sample.json").is_file() {
                    kept.entry(id)
                        .or_insert_with(|| std::fs::metadata(dir.join("sample.json")).unwrap().modified().unwrap());
                }
            }
        }
    }
    generate(&out, &recipe, &[]);
    for (id, modified) in &kept {
        let now = std::fs::metadata(out.join("samples").join(id).join("sample.json")).unwrap().modified().unwrap();
        assert_eq!(&now, modified, "{id} was not rendered again");
    }
    let (_dir, reference) = &*DATASET;
    assert_eq!(fingerprint(&out), fingerprint(reference), "the resumed dataset is the complete one");
    assert!(sample_dirs(&out).iter().all(|d| !d.file_name().unwrap().to_string_lossy().starts_with('.')));
}

#[test]
fn a_crashing_or_hanging_worker_does_not_stop_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = recipe_file(dir.path(), 2, r#", "worker": {"timeout_s": 20, "retries": 1}"#);
    let out = dir.path().join("out");
    let output = Command::new(env!("CARGO_BIN_EXE_quintet"))
        .args(["generate", "--recipe"])
        .arg(&recipe)
        .arg("--out")
        .arg(&out)
        .env("QUINTET_INJECT_FAULT", "living-room-0000=crash,study-0001=hang")
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let rejected = lines(&out.join("rejected.jsonl"));
    for id in ["living-room-0000", "study-0001"] {
        let record = rejected.iter().find(|r| r["id"] == id).unwrap_or_else(|| panic!("{id} is rejected"));
        assert_eq!(record["reason"], "render_failed", "{record}");
    }
    let card = json(&out.join("dataset.json"));
    assert_eq!(card["counts"]["planned"], 4);
    let others = card["counts"]["accepted"].as_u64().unwrap() + card["counts"]["rejected"].as_u64().unwrap();
    assert_eq!(others, 4, "the other variants were still made");
}

/// The scalar fallback that a machine without libLLVM renders with, end to end on the embedded
/// quick recipe (one variant of each of its three scenes, small): the same accepted samples,
/// rejections and flows as the variant this machine would choose (`llvm_ad_rgb` in CI, which
/// installs libLLVM), with Mitsuba's warnings on its stderr (not in the reply channel), and
/// the plain progress lines of a run whose stderr is not a terminal.
#[test]
fn the_scalar_variant_gives_the_same_samples_and_plain_progress() {
    let dir = tempfile::tempdir().unwrap();
    let best = quintet::render::mitsuba::mitsuba_variant::choose().name;
    let mut outputs = Vec::new();
    for variant in ["scalar_rgb", best.as_str()] {
        let out = dir.path().join(variant);
        let output = Command::new(env!("CARGO_BIN_EXE_quintet"))
            .args(["generate", "--variants", "1", "--resolution", "48x30", "--spp", "8", "--out"])
            .arg(&out)
            .env("QUINTET_MITSUBA_VARIANT", variant)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(output.status.success(), "{variant}: {stderr}");
        let rejected = lines(&out.join("rejected.jsonl"));
        assert!(rejected.iter().all(|r| r["reason"] != "render_failed"), "{variant}: {rejected:?}");
        let progress: Vec<&str> = stderr.lines().filter(|l| l.contains(" done (") && l.contains("ETA")).collect();
        assert!(progress.len() >= 3, "{variant}: a progress line per finished sample:\n{stderr}");
        assert!(progress.last().unwrap().starts_with("quintet: 3/3 done"), "{stderr}");
        outputs.push(out);
    }
    let ids = |out: &Path| lines(&out.join("manifest.jsonl")).iter().map(|l| l["id"].clone()).collect::<Vec<_>>();
    let reasons = |out: &Path| {
        lines(&out.join("rejected.jsonl")).iter().map(|r| (r["id"].clone(), r["reason"].clone())).collect::<Vec<_>>()
    };
    eprintln!("scalar_rgb and {best}: accepted {:?}, rejected {:?}", ids(&outputs[0]), reasons(&outputs[0]));
    assert_eq!(ids(&outputs[0]), ids(&outputs[1]), "the same accepted samples");
    assert_eq!(reasons(&outputs[0]), reasons(&outputs[1]), "the same rejections");
    let (mut largest, mut differing, mut pixels) = (0.0f32, 0usize, 0usize);
    for (scalar, other) in sample_dirs(&outputs[0]).iter().zip(sample_dirs(&outputs[1])) {
        for k in 0..5 {
            let name = format!("frame_{k}.exr");
            let (a, b) = (channels(&scalar.join(&name)), channels(&other.join(&name)));
            for j in (0..5).filter(|&j| j != k) {
                let channel =
                    |frame: &BTreeMap<String, FlatSamples>, c: &str| floats(&frame[&format!("flow_to_{j}.{c}")]);
                let (va, vb) = (channel(&a, "V"), channel(&b, "V"));
                let both: Vec<bool> = va.iter().zip(&vb).map(|(x, y)| *x > 0.5 && *y > 0.5).collect();
                differing += va.iter().zip(&vb).filter(|(x, y)| x != y).count();
                pixels += va.len();
                for c in ["X", "Y"] {
                    for ((x, y), both) in channel(&a, c).iter().zip(channel(&b, c)).zip(&both) {
                        if *both {
                            largest = largest.max((x - y).abs());
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "flows: largest difference {largest} px where both are visible; visibility differs at {differing} of {pixels}"
    );
    assert!(pixels > 0, "some samples were kept");
    assert!(largest < 1e-2, "flows agree: {largest} px");
    assert!((differing as f64) < 0.002 * pixels as f64, "visibility agrees: {differing} of {pixels}");
}

/// A variant that renders black (every light and the environment scaled to zero) is rejected
/// as `black_frame`, never packaged.
#[test]
fn black_frames_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let unlit = r#", "lights": {"emission_scale": [0, 0], "added": [0, 0]}, "environment": {"intensity": [0, 0]}"#;
    let recipe = common::recipe_file(dir.path(), 1, (24, 16), 4, unlit);
    let out = dir.path().join("out");
    generate(&out, &recipe, &[]);
    let rejected = lines(&out.join("rejected.jsonl"));
    assert_eq!(rejected.len(), 2, "{rejected:?}");
    assert!(rejected.iter().all(|r| r["reason"] == "black_frame"), "{rejected:?}");
    assert_eq!(json(&out.join("dataset.json"))["counts"]["rejected_by_reason"]["black_frame"], 2);
}

/// `--target-error`: every frame is rendered in rounds (up 8, 16, 32, … spp) until its estimate
/// is at most the target or it reaches `--max-spp`, and `render.targeted` records each.
#[test]
fn targeted_sampling_records_each_frame() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = recipe_file(dir.path(), 1, "");
    let out = dir.path().join("out");
    generate(&out, &recipe, &["--target-error", "0.05", "--max-spp", "64"]);
    let samples = sample_dirs(&out);
    assert!(!samples.is_empty(), "no sample was accepted");
    for sample in samples {
        let record = json(&sample.join("sample.json"));
        let targeted = &record["render"]["targeted"];
        assert_eq!(targeted["target_error"], 0.05);
        assert_eq!(targeted["max_spp"], 64);
        let frames = targeted["frames"].as_array().unwrap();
        assert_eq!(frames.len(), 5, "{targeted}");
        let mut most = 0;
        for frame in frames {
            let (spp, rounds) = (frame["spp"].as_u64().unwrap(), frame["rounds"].as_u64().unwrap());
            let estimate = frame["estimated_error"].as_f64().unwrap();
            // A round may skip rungs of the ladder that noise alone could not have reached.
            assert!([8, 16, 32, 64].contains(&spp) && rounds >= 1 && 8 << (rounds - 1) <= spp, "{frame}");
            assert!(estimate.is_finite() && estimate >= 0.0, "{frame}");
            assert!(estimate <= 0.05 || spp == 64, "a frame stopped early: {frame}");
            most = most.max(spp);
        }
        assert_eq!(record["render"]["spp"], most);
        for k in 0..5 {
            let frame = channels(&sample.join(format!("frame_{k}.exr")));
            assert!(frame.contains_key("R") && frame.contains_key("Z"), "frame {k}: {:?}", frame.keys());
        }
    }
}

#[test]
fn targeted_sampling_on_blender_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = recipe_file(dir.path(), 1, "");
    let output = Command::new(env!("CARGO_BIN_EXE_quintet"))
        .args(["generate", "--backend", "blender", "--target-error", "0.02", "--recipe"])
        .arg(&recipe)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(stderr.contains("--target-error") && stderr.contains("use the Mitsuba backend"), "{stderr}");
}
