//! Helpers shared by the integration tests.
#![allow(dead_code)] // each test binary uses a different subset

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{LazyLock, Mutex, MutexGuard};

use exr::prelude::{read_all_flat_layers_from_file, FlatSamples};
use quintet::render::{Blender, Mitsuba};
use serde_json::Value;

pub mod compare;
pub mod contract;
pub mod tungsten_types;

/// The shipped scenes the small test recipes use: the first for training, the second for eval.
pub const SCENES: [&str; 2] = ["living-room", "study"];

/// A small recipe over the two [`SCENES`], denoised, seed 7; `extra` is more JSON fields, each
/// starting with a comma.
pub fn recipe_file(dir: &Path, variants: u32, (w, h): (u32, u32), spp: u32, extra: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let path = dir.join("recipe.json");
    let text = format!(
        r#"{{"name": "test", "train_scenes": ["{}"], "eval_scenes": ["{}"], "variants_per_scene": {variants},
            "resolution": [{w}, {h}], "spp": {spp}, "denoise": true, "seed": 7 {extra}}}"#,
        root.join(SCENES[0]).display(),
        root.join(SCENES[1]).display()
    );
    std::fs::write(&path, text).unwrap();
    path
}

pub fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

pub fn lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// The folders under `out/samples`, sorted (temporary ones included).
pub fn sample_dirs(out: &Path) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(out.join("samples")).unwrap().flatten().map(|e| e.path()).collect();
    dirs.sort();
    dirs
}

/// A frame's channels by name.
pub fn channels(path: &Path) -> BTreeMap<String, FlatSamples> {
    let image = read_all_flat_layers_from_file(path).unwrap();
    assert_eq!(image.layer_data.len(), 1, "{}: one part", path.display());
    image.layer_data[0].channel_data.list.iter().map(|c| (c.name.to_string(), c.sample_data.clone())).collect()
}

pub fn floats(samples: &FlatSamples) -> Vec<f32> {
    samples.values_as_f32().collect()
}

/// sample.json without its timings, and the auxiliary buffers (every channel but the
/// colour), of every sample folder, by name.
pub fn fingerprint(out: &Path) -> BTreeMap<String, (Value, Vec<u8>)> {
    sample_dirs(out)
        .into_iter()
        .map(|dir| {
            let mut meta = json(&dir.join("sample.json"));
            meta["render"]["seconds_per_frame"] = Value::Null;
            meta["files"] = Value::Null; // the checksums cover the colour, which is left out here
            let mut aux = Vec::new();
            let frames = meta["frames"].as_array().map_or(0, Vec::len);
            for k in 0..frames {
                for (name, samples) in channels(&dir.join(format!("frame_{k}.exr"))) {
                    if !["R", "G", "B"].contains(&name.as_str()) {
                        aux.extend(name.into_bytes());
                        aux.extend(floats(&samples).iter().flat_map(|v| v.to_le_bytes()));
                    }
                }
            }
            (dir.file_name().unwrap().to_string_lossy().into_owned(), (meta, aux))
        })
        .collect()
}

/// A real scene from `../shared/scenes/`, or `None` (with a note) where that folder is absent.
pub fn shared_scene(relative: &str) -> Option<PathBuf> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes").join(relative);
    if path.is_file() {
        Some(path)
    } else {
        eprintln!("note: {} is not here; skipping the part that needs it", path.display());
        None
    }
}

/// Writes `json` as `scene.json` in a fresh temporary directory.
pub fn write_scene(json: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.json");
    std::fs::write(&path, json).unwrap();
    (dir, path)
}

/// One Mitsuba worker for the whole test binary (start-up and kernel compilation paid once).
pub fn mitsuba() -> MutexGuard<'static, Mitsuba> {
    static WORKER: LazyLock<Mutex<Mitsuba>> = LazyLock::new(|| Mutex::new(Mitsuba::start().expect("Mitsuba starts")));
    WORKER.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// One Blender worker for the whole test binary, or `None` (with the reason printed) where
/// its `bpy` environment cannot be set up here (no CPython 3.11, no package index). A worker
/// that fails to start once its environment is ready is a failure, not a skip.
pub fn blender() -> Option<MutexGuard<'static, Blender>> {
    static WORKER: LazyLock<Option<Mutex<Blender>>> = LazyLock::new(|| {
        if let Err(error) = quintet::render::python_env::ensure(quintet::render::python_env::BLENDER_REQUIREMENTS) {
            eprintln!("note: skipping the Blender renders: its bpy environment cannot be set up here: {error:#}");
            return None;
        }
        Some(Mutex::new(Blender::start().expect("the Blender worker starts once its environment is ready")))
    });
    WORKER.as_ref().map(|w| w.lock().unwrap_or_else(|poisoned| poisoned.into_inner()))
}

/// A camera at (0, 0, 5·s) looking at the origin (fov 60° along x) at a 4·s × 4·s quad in the
/// z = 0 plane facing it, with albedo (0.25, 0.5, 0.75) and an `emission` on a second quad far
/// behind the camera's view. Every length is multiplied by `s`.
pub fn quad_scene(s: f64, resolution: (u32, u32), fov: f64, emission: f64) -> String {
    format!(
        r#"{{
        "bsdfs": [{{"name": "paint", "type": "lambert", "albedo": [0.25, 0.5, 0.75]}}],
        "primitives": [
            {{"type": "quad", "bsdf": "paint",
              "transform": {{"position": [0, 0, 0], "scale": [{q}, 1, {q}], "rotation": [90, 0, 0]}}}},
            {{"type": "quad", "bsdf": "paint", "emission": {emission},
              "transform": {{"position": [0, 0, {light}], "scale": {q}, "rotation": [-90, 0, 0]}}}}
        ],
        "camera": {{"type": "pinhole", "fov": {fov}, "resolution": [{w}, {h}],
            "transform": {{"position": [0, 0, {d}], "look_at": [0, 0, 0], "up": [0, 1, 0]}}}},
        "integrator": {{"type": "path_tracer", "max_bounces": 4}},
        "renderer": {{"spp": 4}}
    }}"#,
        q = 4.0 * s,
        d = 5.0 * s,
        light = 10.0 * s,
        w = resolution.0,
        h = resolution.1,
    )
}
