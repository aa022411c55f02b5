//! Symmetric mean absolute percentage error.

use crate::image::Image;

/// Added to the denominator so that 0 vs 0 scores 0 and near-black pixels do not dominate.
pub const SMAPE_EPSILON: f64 = 1e-2;

/// `mean over all samples of 2 |t - r| / (|t| + |r| + SMAPE_EPSILON)`, a fraction in [0, 2).
pub fn smape(reference: &Image, test: &Image) -> f64 {
    let count = reference.data().len().max(1) as f64;
    let total: f64 = reference
        .data()
        .iter()
        .zip(test.data())
        .map(|(&r, &t)| {
            let (r, t) = (f64::from(r), f64::from(t));
            2.0 * (t - r).abs() / (t.abs() + r.abs() + SMAPE_EPSILON)
        })
        .sum();
    total / count
}
