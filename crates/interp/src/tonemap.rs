//! The one fixed tonemapping operator that turns linear-light colour into display colour.
//!
//! Colour metrics are only comparable across reports when computed on the same display
//! values, so every EXR is mapped by this operator before scoring: exposure 1 (no scaling),
//! the ACES filmic curve as fitted by Narkowicz (2015), the sRGB OETF, clamp to [0, 1].
//! Reports record [`TONEMAP_NAME`] next to their numbers.

use crate::image::Image;

/// Name of the operator, for reports.
pub const TONEMAP_NAME: &str = "exposure 1, ACES fitted (Narkowicz 2015), sRGB OETF, clamp [0,1]";

/// Linear inputs above this are treated as this (the curve is flat there; keeps `inf` finite).
const LINEAR_CEILING: f32 = 1.0e4;

/// Maps one linear-light value to a display value in [0, 1]; NaN and negatives map to 0.
pub fn aces_srgb_value(linear: f32) -> f32 {
    let x = if linear.is_nan() { 0.0 } else { linear.clamp(0.0, LINEAR_CEILING) };
    let aces = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
    srgb_oetf(aces.clamp(0.0, 1.0))
}

/// The sRGB opto-electronic transfer function (IEC 61966-2-1) on [0, 1].
fn srgb_oetf(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Tonemaps every sample of a linear-light image ([`aces_srgb_value`]).
pub fn aces_srgb(image: &Image) -> Image {
    let mut out = image.clone();
    out.data_mut().iter_mut().for_each(|v| *v = aces_srgb_value(*v));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_extremes_into_unit_range() {
        assert_eq!(aces_srgb_value(0.0), 0.0);
        assert_eq!(aces_srgb_value(-1.0), 0.0);
        assert_eq!(aces_srgb_value(f32::NAN), 0.0);
        assert!((aces_srgb_value(f32::INFINITY) - 1.0).abs() < 1e-6);
        // ACES fit of 0.18 is ~0.2669, whose sRGB encoding is ~0.5535.
        assert!((aces_srgb_value(0.18) - 0.5535).abs() < 1e-3);
    }

    #[test]
    fn is_monotonic() {
        let values: Vec<f32> = (0..200).map(|i| aces_srgb_value(i as f32 * 0.05)).collect();
        assert!(values.windows(2).all(|w| w[0] <= w[1]));
    }
}
