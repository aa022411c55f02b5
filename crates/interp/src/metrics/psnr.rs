//! Peak signal-to-noise ratio with a data range of 1.

use crate::image::Image;

/// PSNR in dB, `10 log10(1 / MSE)` over all samples; `f64::INFINITY` when the MSE is 0.
pub fn psnr(reference: &Image, test: &Image) -> f64 {
    let count = reference.data().len().max(1) as f64;
    let squared: f64 =
        reference.data().iter().zip(test.data()).map(|(&r, &t)| (f64::from(r) - f64::from(t)).powi(2)).sum();
    let mse = squared / count;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        -10.0 * mse.log10()
    }
}
