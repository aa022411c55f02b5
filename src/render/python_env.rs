//! The Mitsuba worker's Python environment, made by the shared bootstrap of `quintet-pyenv`.

pub use quintet_pyenv::{ensure, home, PythonEnv};

/// Pinned packages of the Mitsuba worker.
pub const MITSUBA_REQUIREMENTS: &str = include_str!("../../python/requirements-mitsuba.txt");

/// Pinned packages of the Blender worker (`bpy` needs CPython 3.11: see `QUINTET_PYTHON`).
pub const BLENDER_REQUIREMENTS: &str = include_str!("../../python/requirements-blender.txt");
