//! The Mitsuba worker's Python environment, made by the shared bootstrap of `quintet-pyenv`.

pub use quintet_pyenv::{ensure, home, PythonEnv};

/// Pinned packages of the Mitsuba worker.
pub const MITSUBA_REQUIREMENTS: &str = include_str!("../../python/requirements-mitsuba.txt");
