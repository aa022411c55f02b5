//! quintet: synthetic training data for frame interpolation of rendered content.
//!
//! Tungsten scenes are loaded into a renderer-neutral [`scene::Scene`], rendered by a backend
//! (Mitsuba 3 through a long-lived Python worker, [`render`]), and written as EXR buffers per
//! the data contract in `docs/dataset-format.md` ([`frame`]).

pub mod cluster;
pub mod commands;
pub mod export;
pub mod frame;
pub mod generate;
pub mod geometry;
pub mod inspect;
pub mod motion;
pub mod objects;
pub mod package;
pub mod progress;
pub mod recipe;
pub mod render;
pub mod scene;
pub mod study;
pub mod variant;
pub mod view;
