//! The synthesis step of the aux methods: backward-warp both keys along frame K's motion and
//! blend them per pixel by how well each warped key's features match frame K's own.
//!
//! Colour is sampled from the four bilinear taps re-weighted by how well each tap's features
//! match frame K's (a joint bilateral sample): at an edge the taps on the far side drop out, so
//! the warp does not blur edges the way a plain bilinear sample does (+2 dB PSNR on the quick
//! dataset, `docs/interp.md`). A key's mismatch is that of its best-matching tap.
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
            let taps = BilinearTaps::new(x as f32 + f[0], y as f32 + f[1], w, h);
            let found = sample_matching(key.frame, &taps, &wanted, scale, &mut colors[side]);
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

/// The joint bilateral sample of `frame`'s colour at `taps`: bilinear weights times
/// `exp(-mismatch)` of each tap's features against `wanted`, normalised; returns the smallest
/// mismatch of the four taps. Mismatches are taken relative to that smallest one, so the
/// weights cannot all underflow; where the best tap has bilinear weight 0 and the others
/// vanish, its colour is taken as it is.
#[inline]
fn sample_matching(frame: &Frame, taps: &BilinearTaps, wanted: &Features, scale: f32, out: &mut [f32; 3]) -> f32 {
    let mismatches = taps.pixels.map(|p| mismatch(wanted, &features_at(frame, p, scale)));
    let (best, best_mismatch) =
        mismatches.iter().copied().enumerate().min_by(|a, b| a.1.total_cmp(&b.1)).expect("four taps");
    let colors = frame.color.data();
    let mut sum = [0.0f32; 3];
    let mut total = 0.0f32;
    for ((&p, &bilinear), &m) in taps.pixels.iter().zip(&taps.weights).zip(&mismatches) {
        // Most taps match as well as the best one (flat regions): skip the exp there.
        let weight = if m == best_mismatch { bilinear } else { bilinear * (best_mismatch - m).exp() };
        total += weight;
        sum.iter_mut().zip(&colors[3 * p..3 * p + 3]).for_each(|(s, c)| *s += weight * c);
    }
    if total > 0.0 {
        *out = sum.map(|s| s / total);
    } else {
        let p = taps.pixels[best];
        out.copy_from_slice(&colors[3 * p..3 * p + 3]);
    }
    best_mismatch
}
