//! Structural similarity, matching scikit-image's `structural_similarity` with
//! `gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=1` on RGB
//! (`channel_axis`): Gaussian window of radius 5 with `reflect` borders, the SSIM map averaged
//! over the pixels at least 5 from the border, then over channels.
//!
//! scikit-image refuses images smaller than the 11 × 11 window; here such an image is
//! averaged over all its pixels instead, so every size has a score.

use crate::image::Image;

const SIGMA: f64 = 1.5;
/// `int(3.5 * SIGMA + 0.5)`: scipy's `truncate = 3.5` radius.
const RADIUS: usize = 5;
const C1: f64 = 0.01 * 0.01;
const C2: f64 = 0.03 * 0.03;

/// Mean SSIM over the channels of two equally shaped images.
pub fn ssim(reference: &Image, test: &Image) -> f64 {
    let channels = reference.channels().max(1);
    let total: f64 = (0..channels).map(|c| channel_ssim(reference, test, c)).sum();
    total / channels as f64
}

fn channel_ssim(reference: &Image, test: &Image, c: usize) -> f64 {
    let (w, h) = (reference.width(), reference.height());
    let x: Vec<f64> = reference.plane(c).into_iter().map(f64::from).collect();
    let y: Vec<f64> = test.plane(c).into_iter().map(f64::from).collect();
    let product = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a * b).collect::<Vec<_>>();
    let kernel = gaussian_kernel();
    let blur = |plane: &[f64]| gaussian_blur(plane, w, h, &kernel);
    let (ux, uy) = (blur(&x), blur(&y));
    let (uxx, uyy, uxy) = (blur(&product(&x, &x)), blur(&product(&y, &y)), blur(&product(&x, &y)));
    let ssim_at = |i: usize| {
        let vx = uxx[i] - ux[i] * ux[i];
        let vy = uyy[i] - uy[i] * uy[i];
        let vxy = uxy[i] - ux[i] * uy[i];
        let numerator = (2.0 * ux[i] * uy[i] + C1) * (2.0 * vxy + C2);
        let denominator = (ux[i] * ux[i] + uy[i] * uy[i] + C1) * (vx + vy + C2);
        numerator / denominator
    };
    let interior = |size: usize| {
        if size > 2 * RADIUS {
            RADIUS..size - RADIUS
        } else {
            0..size
        }
    };
    let (xs, ys) = (interior(w), interior(h));
    let count = (xs.len() * ys.len()).max(1) as f64;
    let sum: f64 = ys.flat_map(|py| xs.clone().map(move |px| py * w + px)).map(ssim_at).sum();
    sum / count
}

fn gaussian_kernel() -> [f64; 2 * RADIUS + 1] {
    let mut kernel = [0.0; 2 * RADIUS + 1];
    for (i, k) in kernel.iter_mut().enumerate() {
        let d = i as f64 - RADIUS as f64;
        *k = (-0.5 * d * d / (SIGMA * SIGMA)).exp();
    }
    let sum: f64 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= sum);
    kernel
}

/// Separable Gaussian blur with scipy's `reflect` border (`d c b a | a b c d | d c b a`).
fn gaussian_blur(plane: &[f64], w: usize, h: usize, kernel: &[f64]) -> Vec<f64> {
    let tap = |i: usize, k: usize, size: usize| reflect(i as isize + k as isize - RADIUS as isize, size);
    let mut rows = vec![0.0; plane.len()];
    for y in 0..h {
        for x in 0..w {
            rows[y * w + x] = kernel.iter().enumerate().map(|(k, weight)| weight * plane[y * w + tap(x, k, w)]).sum();
        }
    }
    let mut out = vec![0.0; plane.len()];
    for y in 0..h {
        for x in 0..w {
            out[y * w + x] = kernel.iter().enumerate().map(|(k, weight)| weight * rows[tap(y, k, h) * w + x]).sum();
        }
    }
    out
}

/// Index `i` reflected into `0..size` about the sample edges, for any distance outside.
fn reflect(i: isize, size: usize) -> usize {
    let period = 2 * size as isize;
    let m = i.rem_euclid(period);
    if m < size as isize {
        m as usize
    } else {
        (period - 1 - m) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::reflect;

    #[test]
    fn reflect_matches_scipy_mode() {
        let got: Vec<usize> = (-4..7).map(|i| reflect(i, 3)).collect();
        assert_eq!(got, [2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0]);
        assert_eq!(reflect(-7, 1), 0);
    }
}
