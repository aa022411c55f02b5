//! Mean ꟻLIP error (LDR-ꟻLIP, NVIDIA), computed by the reference C++ code via `nv-flip`.
//!
//! `nv-flip` takes 8-bit sRGB images, so inputs are quantised to 8 bits (round to nearest)
//! first; for 8-bit PNG inputs this is exact, for tonemapped EXRs it changes the mean by far
//! less than the 1e-3 this crate is tested to.

use nv_flip::{FlipImageRgb8, FlipPool, DEFAULT_PIXELS_PER_DEGREE};

use crate::image::Image;

/// Mean ꟻLIP error at the default 67 pixels per degree.
pub fn flip(reference: &Image, test: &Image) -> f64 {
    let (width, height) = (reference.width() as u32, reference.height() as u32);
    let error = nv_flip::flip(
        FlipImageRgb8::with_data(width, height, &to_u8(reference)),
        FlipImageRgb8::with_data(width, height, &to_u8(test)),
        DEFAULT_PIXELS_PER_DEGREE,
    );
    f64::from(FlipPool::from_image(&error).mean())
}

fn to_u8(image: &Image) -> Vec<u8> {
    image.data().iter().map(|&v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect()
}
