//! The contract's constants: versions, frame counts, sentinel values and conventions.

/// The version of the quintuplet format, in every `sample.json` (`format`).
pub const QUINTUPLET_FORMAT: &str = "quintuplet/1";
/// Frames in a quintuplet: `frame_0.exr` … `frame_4.exr`. Recipes refuse any other count,
/// since the interpolation crate and the Python loader read exactly these.
pub const FRAME_COUNT: usize = 5;
/// The `id` of a pixel that sees no surface.
pub const NO_ID: u32 = u32::MAX;
/// The depth (`Z`) of a pixel that sees no surface: the environment is infinitely far.
pub const ENVIRONMENT_DEPTH: f32 = f32::INFINITY;
/// The largest finite half value; half channels are clamped to ±this (colour clamps counted).
pub const HALF_MAX: f32 = 65504.0;
/// The flow convention, by name, as the dataset card states it.
pub const FLOW_CONVENTION: &str = "pixels, x right, y down, from this frame to frame J";
/// The depth convention, by name, as the dataset card states it.
pub const DEPTH_CONVENTION: &str = "camera z";

/// The card's `format` of the layered synthetic flow set (`flowset.json`).
pub const FLOWSET_FORMAT: &str = "quintet-flowset";
/// The card's `version` of the layered synthetic flow set.
pub const FLOWSET_VERSION: u32 = 1;
