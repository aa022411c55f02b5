//! Tungsten's fibre BCSDFs in terms of what both backends have: `hair` (d'Eon et al. 2011) as
//! Chiang et al.'s 2016 hair model (Mitsuba's `hair`, Cycles' Principled Hair), `rough_wire` as
//! a rough conductor, `lambertian_fiber` as a Lambertian surface on the round fibre. The
//! parameter maps and the warnings' wording are shared so that the backends say the same.
//!
//! Hair. Both models have the same three lobes R, TT, TRT with longitudinal variances v, v/4, 4v,
//! the same d'Eon longitudinal function, the same scale tilts (−2α, α, 4α), IOR 1.55 and
//! absorption per unit fibre radius, so those carry over exactly: v = β_R² with Tungsten's
//! β_R = max(π/2 · roughness, 0.04), and Chiang's β_m solves 0.726β_m + 0.812β_m² + 3.7β_m²⁰ = β_R.
//! They differ in the azimuth: Tungsten convolves each lobe with a Gaussian of width β_R and
//! integrates it over the fibre's width (far field); Chiang's logistic of scale s is evaluated
//! where the ray hits the fibre (near field), and adds the higher-order lobes (TRRT …) that
//! Tungsten leaves out. β_n is chosen so that the logistic's standard deviation s·π/√3 equals
//! β_R, with s = √(π/8) · (0.265β_n + 1.194β_n² + 5.372β_n²²).
//!
//! Wire. Tungsten's `rough_wire` reflects like a smooth metal cylinder across the fibre and with
//! a longitudinal Gaussian of width β = π/2 · roughness along it. A rough conductor on the round
//! fibre gives the cylinder's azimuthal spread by its geometry; a Beckmann α spreads a reflection
//! by √2·α for small α, so α = β/√2 (it also roughens across the fibre, which the cylinder's own
//! spread mostly hides).

use std::f64::consts::{FRAC_PI_2, PI, SQRT_2};

/// Tungsten's hair fibre IOR (`HairBcsdf::Eta`).
pub const HAIR_IOR: f64 = 1.55;

/// Chiang et al.'s roughnesses for Tungsten's hair `roughness`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChiangRoughness {
    /// β_m, Mitsuba's `longitudinal_roughness` and Cycles' Roughness.
    pub longitudinal: f64,
    /// β_n, Mitsuba's `azimuthal_roughness` and Cycles' Radial Roughness.
    pub azimuthal: f64,
}

/// Tungsten's longitudinal width of the R lobe, β_R (radians).
pub fn hair_beta(roughness: f64) -> f64 {
    (FRAC_PI_2 * roughness).max(0.04)
}

pub fn chiang_roughness(roughness: f64) -> ChiangRoughness {
    let beta = hair_beta(roughness);
    ChiangRoughness {
        longitudinal: invert(|b| 0.726 * b + 0.812 * b * b + 3.7 * b.powi(20), beta),
        azimuthal: invert(
            |b| (PI / 8.0).sqrt() * (0.265 * b + 1.194 * b * b + 5.372 * b.powi(22)),
            beta * 3f64.sqrt() / PI,
        ),
    }
}

/// The b in [0, 1] where the increasing `f` reaches `target` (1 where it never does).
fn invert(f: impl Fn(f64) -> f64, target: f64) -> f64 {
    let (mut low, mut high) = (0.0, 1.0);
    if f(high) <= target {
        return high;
    }
    for _ in 0..60 {
        let mid = 0.5 * (low + high);
        if f(mid) < target {
            low = mid;
        } else {
            high = mid;
        }
    }
    0.5 * (low + high)
}

/// The Beckmann α of a rough conductor for Tungsten's `rough_wire` roughness.
pub fn wire_alpha(roughness: f64) -> f64 {
    (FRAC_PI_2 * roughness / SQRT_2).clamp(1e-3, 1.0)
}

/// The warning for `hair` rendered by `model` (e.g. "Mitsuba's `hair`").
pub fn hair_message(model: &str, roughness: f64) -> String {
    let chiang = chiang_roughness(roughness);
    format!(
        "Tungsten's `hair` (d'Eon et al.: three lobes, far field) is rendered with {model} (Chiang et al.: near field, \
         plus the higher-order lobes Tungsten leaves out: more light, most from light-coloured hair): the same absorption, IOR, scale \
         tilt and longitudinal widths (β_m {:.3}); its azimuthal Gaussian of width {:.3} as a logistic of the same \
         spread (β_n {:.3})",
        chiang.longitudinal,
        hair_beta(roughness),
        chiang.azimuthal
    )
}

/// The warning for `rough_wire` rendered by `model` (e.g. "Mitsuba's `roughconductor`").
pub fn wire_message(model: &str, roughness: f64) -> String {
    format!(
        "Tungsten's `rough_wire` (a smooth metal cylinder across, a Gaussian lobe of width {:.3} along) is rendered as \
         {model} on the round fibre, Beckmann α {:.3} (the same spread along the fibre, slightly rougher across)",
        FRAC_PI_2 * roughness,
        wire_alpha(roughness)
    )
}

/// The warning for `lambertian_fiber`.
pub const LAMBERTIAN_FIBER_MESSAGE: &str = "Tungsten's `lambertian_fiber` (the far-field response of a Lambertian \
                                            cylinder, the same at every point of the fibre) is rendered as a \
                                            Lambertian BSDF on the round fibre: the same light from each fibre as a \
                                            whole, shaded across its width";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chiangs_widths_match_tungstens() {
        for roughness in [0.0, 0.1, 0.3, 0.6] {
            let beta = hair_beta(roughness);
            let c = chiang_roughness(roughness);
            let b = c.longitudinal;
            assert!((0.726 * b + 0.812 * b * b + 3.7 * b.powi(20) - beta).abs() < 1e-9, "{roughness}");
            let n = c.azimuthal;
            let s = (PI / 8.0).sqrt() * (0.265 * n + 1.194 * n * n + 5.372 * n.powi(22));
            assert!((s * PI / 3f64.sqrt() - beta).abs() < 1e-9, "{roughness}");
            assert!((0.0..=1.0).contains(&b) && (0.0..=1.0).contains(&n));
        }
        // Tungsten's floor of β_R = 0.04 holds for a smooth fibre.
        assert_eq!(chiang_roughness(0.0), chiang_roughness(0.01));
        assert!((wire_alpha(0.1) - 0.111_072).abs() < 1e-6);
    }
}
