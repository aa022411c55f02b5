//! The synthesis step of the aux methods: backward-warp both keys along frame K's motion and
//! blend them per pixel by how well each warped key's features match frame K's own.
//!
//! Weight of key J at a pixel: `temporal_J · prior_J · exp(-mismatch_J)`, where `temporal` is
//! 1 - t for key a and t for key b, `prior` is 1 where the
//! motion says the point is visible in J and [`OCCLUDED_PRIOR`] where not. The weights are
//! normalised in the log domain, so where both keys match badly (a disocclusion of both) the
//! better-matching side still wins instead of the sum underflowing.

use super::features::{features, mismatch, FEATURE_CHANNELS};
use crate::image::Image;
use crate::quintuplet::{Frame, Motion};

/// Prior weight of a key where the motion marks the point as not visible there.
const OCCLUDED_PRIOR: f32 = 1e-3;

/// One key frame as the blend sees it.
pub struct WarpSource<'a> {
    /// The key frame.
    pub frame: &'a Frame,
    /// Motion from frame K to this key.
    pub motion: &'a Motion,
    /// Blend weight from time alone: 1 - t for key a, t for key b.
    pub temporal: f32,
}

/// Frame K's colour from two keys; `scale` is the depth scale of the features.
pub fn blend_by_features(target: &Frame, keys: [WarpSource; 2], scale: f32) -> Image {
    let target_features = features(target, scale, None);
    let stacks = keys.each_ref().map(|key| features(key.frame, scale, Some(&key.frame.color)));
    let channels = FEATURE_CHANNELS + 3;
    Image::from_fn(target.width(), target.height(), 3, |x, y, out| {
        let wanted = target_features.pixel(x, y);
        let mut samples = [[0.0f32; FEATURE_CHANNELS + 3]; 2];
        let mut scores = [0.0f32; 2];
        for (side, key) in keys.iter().enumerate() {
            let f = key.motion.flow.pixel(x, y);
            stacks[side].sample_bilinear(x as f32 + f[0], y as f32 + f[1], &mut samples[side][..channels]);
            let prior = if key.motion.visible.pixel(x, y)[0] > 0.5 { 1.0 } else { OCCLUDED_PRIOR };
            let weight = key.temporal.max(f32::MIN_POSITIVE) * prior;
            scores[side] = mismatch(wanted, &samples[side][..FEATURE_CHANNELS]) - weight.ln();
        }
        let best = scores[0].min(scores[1]);
        let weights = scores.map(|s| (best - s).exp());
        let total = weights[0] + weights[1];
        for (c, o) in out.iter_mut().enumerate() {
            let value =
                (weights[0] * samples[0][FEATURE_CHANNELS + c] + weights[1] * samples[1][FEATURE_CHANNELS + c]) / total;
            *o = if value.is_finite() { value } else { 0.0 };
        }
    })
}
