//! The contract's constants: versions, frame counts, sentinel values and conventions.

/// The version of the quintuplet format, in every `sample.json` (`format`).
pub const QUINTUPLET_FORMAT: &str = "quintuplet/1";
/// The version of the dataset's JSON records this build writes and the newest it reads, as
/// `contract_version` in every `sample.json`, `dataset.json`, manifest line and rejection
/// record. A record without the field was written before it existed: version 0, the same
/// shape as version 1, and read as such. A record of a newer version is refused
/// ([`crate::records::VersionError`]). Raise it when a record's shape or meaning changes, and say
/// what changed in docs/dataset-format.md ("Versions").
pub const CONTRACT_VERSION: u32 = 1;
/// Frames in a quintuplet: `frame_0.exr` … `frame_4.exr`. Recipes refuse any other count,
/// since the interpolation crate and the Python loader read exactly these.
pub const FRAME_COUNT: usize = 5;
/// The `id` of a pixel that sees no surface.
pub const NO_ID: u32 = u32::MAX;
/// The depth (`Z`) of a pixel that sees no surface: the environment is infinitely far.
pub const ENVIRONMENT_DEPTH: f32 = f32::INFINITY;
/// The largest finite half value; half channels are clamped to ±this (colour clamps counted).
pub const HALF_MAX: f32 = 65504.0;
/// The conventions by name, as the dataset card (`conventions`) states them.
pub const CONVENTIONS: [(&str, &str); 6] = [
    ("flow", "pixels, x right, y down, from this frame to frame J"),
    ("depth", "camera z"),
    ("pixel_centre", "(x + 0.5, y + 0.5), row 0 at the top"),
    ("world_to_camera", "x right, y down, z forward (OpenCV)"),
    ("world", "the scene file's own (Tungsten: y up, right-handed)"),
    ("visibility", "V = 1 where the point is inside frame J and not occluded there"),
];

/// The card's `format` of the layered synthetic flow set (`flowset.json`).
pub const FLOWSET_FORMAT: &str = "quintet-flowset";
/// The card's `version` of the layered synthetic flow set.
pub const FLOWSET_VERSION: u32 = 1;

/// The file of frame `k` in a sample folder: `frame_K.exr`.
pub fn frame_file(k: usize) -> String {
    format!("frame_{k}.exr")
}

/// Whether a file name in a sample folder is a frame's (`frame_K.exr`).
pub fn is_frame_file(name: &str) -> bool {
    name.strip_prefix("frame_").and_then(|rest| rest.strip_suffix(".exr")).is_some_and(|k| k.parse::<usize>().is_ok())
}
