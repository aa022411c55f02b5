//! Auxiliary-buffer features: what the aux methods compare across frames and track flow on.
//!
//! Per pixel 7 bounded values: albedo RGB, normal XYZ / 2, and the depth mapped to
//! `s / (s + z)` (1 at the camera, 0 for `+inf`), where `s` is one depth scale per quintuplet,
//! so depth is finite, comparable between frames and on the scale of the other channels.

use crate::image::Image;
use crate::quintuplet::Frame;

/// Channels of a feature vector.
pub const FEATURE_CHANNELS: usize = 7;
/// A feature vector.
pub type Features = [f32; FEATURE_CHANNELS];
/// Per-channel tolerances of [`mismatch`]: albedo, normal / 2, depth feature.
const TOLERANCES: Features = [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.02];
/// Their reciprocals, so the per-pixel loop multiplies instead of divides.
const INVERSE_TOLERANCES: Features = {
    let mut inverse = [0.0; FEATURE_CHANNELS];
    let mut c = 0;
    while c < FEATURE_CHANNELS {
        inverse[c] = 1.0 / TOLERANCES[c];
        c += 1;
    }
    inverse
};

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

/// The features of pixel `p` (index y * width + x) of a frame.
#[inline]
pub fn features_at(frame: &Frame, p: usize, scale: f32) -> Features {
    let (albedo, normal) = (&frame.albedo.data()[3 * p..3 * p + 3], &frame.normal.data()[3 * p..3 * p + 3]);
    let depth = depth_feature(frame.depth.data()[p], scale);
    [albedo[0], albedo[1], albedo[2], 0.5 * normal[0], 0.5 * normal[1], 0.5 * normal[2], depth]
}

/// `s / (s + z)` for depth `z` ≥ 0 (negative depth counts as 0).
#[inline]
fn depth_feature(z: f32, scale: f32) -> f32 {
    scale / (scale + z.max(0.0))
}

/// The features of every pixel of a frame, as a 7-channel image.
pub fn feature_image(frame: &Frame, scale: f32) -> Image {
    let width = frame.width();
    Image::from_fn(width, frame.height(), FEATURE_CHANNELS, |x, y, out| {
        out.copy_from_slice(&features_at(frame, y * width + x, scale));
    })
}

/// How badly two feature vectors disagree: the sum of absolute differences over tolerance.
#[inline]
pub fn mismatch(a: &Features, b: &Features) -> f32 {
    a.iter().zip(b).zip(INVERSE_TOLERANCES).map(|((a, b), inverse)| (a - b).abs() * inverse).sum()
}
