//! Helpers shared by the integration tests.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::{Path, PathBuf};
use std::sync::{LazyLock, Mutex, MutexGuard};

use quintet::render::{Blender, Mitsuba};

pub mod contract;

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
