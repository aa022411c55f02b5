//! Image quality metrics between a reference and a test image.
//!
//! Every metric takes display-referred RGB images with values in [0, 1] (an EXR is first
//! mapped by [`crate::tonemap`]). Each one is checked against a reference implementation's
//! numbers in `tests/metrics_reference.rs`.

mod flip;
mod psnr;
mod smape;
mod ssim;

use anyhow::{ensure, Result};
use serde::{Serialize, Serializer};

use crate::image::Image;

pub use flip::flip;
pub use psnr::{psnr, psnr_json, psnr_of_mse, psnr_text};
pub use smape::{smape, SMAPE_EPSILON};
pub use ssim::ssim;

/// All metrics between two images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// Peak signal-to-noise ratio in dB; `inf` for identical images (JSON: `"inf"`).
    #[serde(serialize_with = "serialize_psnr")]
    pub psnr: f64,
    /// Structural similarity, 1 for identical images.
    pub ssim: f64,
    /// Symmetric mean absolute percentage error as a fraction in [0, 2), 0 for identical images.
    pub smape: f64,
    /// Mean ꟻLIP error in [0, 1].
    pub flip: f64,
}

impl Metrics {
    /// Computes every metric; fails unless both are RGB images of the same size.
    pub fn compute(reference: &Image, test: &Image) -> Result<Self> {
        ensure_comparable(reference, test)?;
        Ok(Self {
            psnr: psnr(reference, test),
            ssim: ssim(reference, test),
            smape: smape(reference, test),
            flip: flip(reference, test),
        })
    }

    /// One `name value` line per metric, PSNR printed as `inf` when infinite.
    pub fn to_lines(&self) -> String {
        format!(
            "psnr {}\nssim {:.6}\nsmape {:.6}\nflip {:.6}",
            psnr_text(self.psnr, 4),
            self.ssim,
            self.smape,
            self.flip
        )
    }
}

/// Fails with a message naming both shapes unless the images are RGB of equal size.
pub fn ensure_comparable(reference: &Image, test: &Image) -> Result<()> {
    ensure!(
        reference.channels() == 3 && test.channels() == 3,
        "metrics need RGB images, got {} and {} channels",
        reference.channels(),
        test.channels()
    );
    ensure!(
        reference.same_shape(test),
        "image sizes differ: reference is {}x{}, test is {}x{}; compare images of one resolution",
        reference.width(),
        reference.height(),
        test.width(),
        test.height()
    );
    Ok(())
}

fn serialize_psnr<S: Serializer>(psnr: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    psnr_json(*psnr).serialize(serializer)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_are_perfect_and_serialise_inf() {
        let image = Image::from_fn(5, 3, 3, |x, y, p| p.fill((x * y) as f32 / 8.0));
        let metrics = Metrics::compute(&image, &image).unwrap();
        assert_eq!((metrics.psnr, metrics.ssim, metrics.smape), (f64::INFINITY, 1.0, 0.0));
        let json = serde_json::to_value(metrics).unwrap();
        assert_eq!(json["psnr"], "inf");
        assert!(metrics.to_lines().starts_with("psnr inf\n"));
    }

    #[test]
    fn size_mismatch_is_reported() {
        let error = Metrics::compute(&Image::new(4, 4, 3), &Image::new(4, 5, 3)).unwrap_err();
        assert!(error.to_string().contains("reference is 4x4, test is 4x5"));
    }

    #[test]
    fn one_pixel_images_give_finite_numbers() {
        let a = Image::from_vec(1, 1, 3, vec![0.2, 0.4, 0.6]).unwrap();
        let b = Image::from_vec(1, 1, 3, vec![0.3, 0.4, 0.5]).unwrap();
        let m = Metrics::compute(&a, &b).unwrap();
        for value in [m.psnr, m.ssim, m.smape, m.flip] {
            assert!(value.is_finite(), "{m:?}");
        }
    }
}
