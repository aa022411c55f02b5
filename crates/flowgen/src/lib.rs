//! The layered synthetic optical-flow data set (supplementary Algorithm 1).
//!
//! Samples are built bottom-up from randomly moving, masked layers with known flow over colour,
//! albedo and depth. [`generator::Generator`] yields them in memory; [`cli`] writes them as EXR
//! files or streams them (`quintet flowgen`). See docs/flowgen.md.

pub mod appearance;
pub mod card;
pub mod channels;
pub mod cli;
pub mod coco;
pub mod compose;
pub mod deflate;
pub mod dist;
pub mod exr_write;
pub mod files;
pub mod flow;
pub mod generator;
pub mod grid;
pub mod outline;
pub mod procedural;
pub mod project;
pub mod recipe;
pub mod source;
pub mod stream;
