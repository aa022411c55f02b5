//! Auxiliary-buffer features: what the aux methods compare across frames and track flow on.
//!
//! Per pixel 7 bounded values: albedo RGB, normal XYZ / 2, and the depth mapped to
//! `s / (s + z)` (1 at the camera, 0 for `+inf`), where `s` is one depth scale per quintuplet,
//! so depth is finite, comparable between frames and on the scale of the other channels.

use crate::image::Image;
use crate::quintuplet::Frame;

/// Channels of a feature image.
pub const FEATURE_CHANNELS: usize = 7;
/// Per-channel tolerances of [`mismatch`]: albedo, normal / 2, depth feature.
const TOLERANCES: [f32; FEATURE_CHANNELS] = [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.02];

/// Median finite positive depth of a frame (on a sparse grid), 1 if it sees no surface.
pub fn depth_scale(frame: &Frame) -> f32 {
    let mut depths: Vec<f32> =
        frame.depth.data().iter().step_by(7).copied().filter(|z| z.is_finite() && *z > 0.0).collect();
    if depths.is_empty() {
        return 1.0;
    }
    let middle = depths.len() / 2;
    *depths.select_nth_unstable_by(middle, f32::total_cmp).1
}

/// The features of a frame, followed by `extra` (e.g. colour) if given, per pixel.
pub fn features(frame: &Frame, scale: f32, extra: Option<&Image>) -> Image {
    let extra_channels = extra.map_or(0, Image::channels);
    Image::from_fn(frame.width(), frame.height(), FEATURE_CHANNELS + extra_channels, |x, y, out| {
        out[..3].copy_from_slice(frame.albedo.pixel(x, y));
        for (o, n) in out[3..6].iter_mut().zip(frame.normal.pixel(x, y)) {
            *o = 0.5 * n;
        }
        let z = frame.depth.pixel(x, y)[0].max(0.0);
        out[6] = scale / (scale + z);
        if let Some(extra) = extra {
            out[FEATURE_CHANNELS..].copy_from_slice(extra.pixel(x, y));
        }
    })
}

/// How badly two feature vectors disagree: the sum of absolute differences over tolerance.
pub fn mismatch(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).zip(TOLERANCES).map(|((a, b), tolerance)| (a - b).abs() / tolerance).sum()
}
