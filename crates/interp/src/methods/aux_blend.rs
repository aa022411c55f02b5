//! The synthesis step of the aux methods: backward-warp both keys along frame K's motion and
//! blend them per pixel by how well each warped key's features match frame K's own.
//!
//! Colour is sampled by clamped Catmull–Rom ([`Image::sample_bicubic`]), which keeps edges
//! nearly as steep as the key frame had them where bilinear sampling at fractional positions
//! blurs every edge. A key's feature mismatch is that of the best-matching of the four nearest
//! pixels, since first-hit buffers are not to be blended across edges.
//!
//! Weight of key J at a pixel: `temporal_J · prior_J · exp(-mismatch_J)`, where `temporal` is
//! 1 - t for key a and t for key b, `prior` is 1 where the
//! motion says the point is visible in J and [`OCCLUDED_PRIOR`] where not. The weights are
//! normalised in the log domain, so where both keys match badly (a disocclusion of both) the
//! better-matching side still wins instead of the sum underflowing.

use super::features::{features_at, mismatch, Features};
use crate::image::{BilinearTaps, Image};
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
    let (w, h) = (target.width(), target.height());
    let log_temporal = keys.each_ref().map(|key| key.temporal.max(f32::MIN_POSITIVE).ln());
    let log_occluded = OCCLUDED_PRIOR.ln();
    Image::from_fn(w, h, 3, |x, y, out| {
        let wanted = features_at(target, y * w + x, scale);
        let mut colors = [[0.0f32; 3]; 2];
        let mut scores = [0.0f32; 2];
        for (side, key) in keys.iter().enumerate() {
            let f = key.motion.flow.pixel(x, y);
            let (u, v) = (x as f32 + f[0], y as f32 + f[1]);
            key.frame.color.sample_bicubic(u, v, &mut colors[side]);
            let found = best_mismatch(key.frame, &BilinearTaps::new(u, v, w, h), &wanted, scale);
            let visible = key.motion.visible.pixel(x, y)[0] > 0.5;
            let log_prior = log_temporal[side] + if visible { 0.0 } else { log_occluded };
            scores[side] = found - log_prior;
        }
        // Softmax of the negated scores, with the winner's weight 1: never 0/0.
        let loser = (-(scores[0] - scores[1]).abs()).exp();
        let weights = if scores[0] <= scores[1] { [1.0, loser] } else { [loser, 1.0] };
        let total = 1.0 + loser;
        for (c, o) in out.iter_mut().enumerate() {
            let value = (weights[0] * colors[0][c] + weights[1] * colors[1][c]) / total;
            *o = if value.is_finite() { value } else { 0.0 };
        }
    })
}

/// The smallest feature mismatch between `wanted` and the four pixels of `taps`.
#[inline]
fn best_mismatch(frame: &Frame, taps: &BilinearTaps, wanted: &Features, scale: f32) -> f32 {
    taps.pixels.iter().map(|&p| mismatch(wanted, &features_at(frame, p, scale))).fold(f32::INFINITY, f32::min)
}
