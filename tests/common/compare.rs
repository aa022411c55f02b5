//! The measure renders are compared with: a 4×4 box downsample, then the sRGB curve clamped to
//! [0, 1] (the downsample averages the noise of 16 pixels, so that a bias shows above it; the
//! curve weighs dark and bright regions as the eye does), as `../shared/references/README.md`
//! says Tungsten's references are compared.
#![allow(dead_code)] // each test binary uses a different subset

/// The sRGB curve of a radiance clamped to [0, 1].
fn srgb(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.0031308 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Mean squared difference of two colour buffers of `width` × `height` after the downsample
/// and the curve.
pub fn downsampled_srgb_mse(width: usize, height: usize, a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let (w, h) = (width / 4, height / 4);
    let mean = |image: &[[f32; 3]], x: usize, y: usize, c: usize| {
        srgb((0..16).map(|i| f64::from(image[(4 * y + i / 4) * width + 4 * x + i % 4][c])).sum::<f64>() / 16.0)
    };
    let mut squared = 0.0;
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                squared += (mean(a, x, y, c) - mean(b, x, y, c)).powi(2);
            }
        }
    }
    squared / (w * h * 3) as f64
}

/// The PSNR of a mean squared difference of values in [0, 1].
pub fn psnr_of(mse: f64) -> f64 {
    -10.0 * mse.log10()
}
