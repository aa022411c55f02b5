//! Peak signal-to-noise ratio with a data range of 1.

use crate::image::Image;

/// PSNR in dB, `10 log10(1 / MSE)` over all samples; `f64::INFINITY` when the MSE is 0.
pub fn psnr(reference: &Image, test: &Image) -> f64 {
    let count = reference.data().len().max(1) as f64;
    let squared: f64 =
        reference.data().iter().zip(test.data()).map(|(&r, &t)| (f64::from(r) - f64::from(t)).powi(2)).sum();
    psnr_of_mse(squared / count)
}

/// `10 log10(1 / mse)`, `f64::INFINITY` for 0: one rule for whole images and for the pooled
/// errors of eval's regions ([`crate::regions`]).
pub fn psnr_of_mse(mse: f64) -> f64 {
    if mse == 0.0 {
        f64::INFINITY
    } else {
        -10.0 * mse.log10()
    }
}

/// PSNR as reports write it: `inf`, or the value with `decimals` decimals.
pub fn psnr_text(psnr: f64, decimals: usize) -> String {
    if psnr.is_infinite() {
        "inf".to_owned()
    } else {
        format!("{psnr:.decimals$}")
    }
}

/// PSNR as JSON: a number, or the string `"inf"` (JSON has no infinity, and never NaN).
pub fn psnr_json(psnr: f64) -> serde_json::Value {
    if psnr.is_infinite() {
        "inf".into()
    } else {
        psnr.into()
    }
}
