//! Dense coarse-to-fine Lucas–Kanade: at each pyramid level, warp the second image by the
//! current flow, solve the windowed, regularised 2 × 2 normal equations for an update, repeat.

use rayon::prelude::*;

use super::pyramid::{build, upsample_flow};
use crate::image::Image;
use crate::warp::backward_warp;

/// Parameters of [`estimate_flow`].
#[derive(Debug, Clone, Copy)]
pub struct FlowSettings {
    /// Most pyramid levels, the full resolution included.
    pub max_levels: usize,
    /// Smallest side length a coarser level may have.
    pub min_size: usize,
    /// Warp-and-solve iterations per level.
    pub iterations: usize,
    /// Radius of the square window the normal equations are averaged over.
    pub window_radius: usize,
    /// Tikhonov term per channel: keeps the coarser flow where the window has no texture.
    pub regularization: f32,
    /// Largest update per iteration in pixels of that level (linearisation holds near 1 px).
    pub max_step: f32,
    /// Leave the full-resolution level unrefined and upsample the half-resolution flow:
    /// about 4× cheaper, for large images where the flow is smooth at that scale.
    pub skip_full_resolution: bool,
}

impl FlowSettings {
    /// The defaults, skipping the full-resolution level above a quarter megapixel.
    pub fn for_size(width: usize, height: usize) -> Self {
        Self { skip_full_resolution: width * height > 250_000, ..Self::default() }
    }
}

impl Default for FlowSettings {
    fn default() -> Self {
        Self {
            max_levels: 6,
            min_size: 8,
            iterations: 3,
            window_radius: 3,
            regularization: 1e-4,
            max_step: 1.0,
            skip_full_resolution: false,
        }
    }
}

/// Flow `u` with `from(p) ≈ to(p + u(p))`, 2 channels, the size of `from` (same as `to`).
pub fn estimate_flow(from: &Image, to: &Image, settings: &FlowSettings) -> Image {
    let from_levels = build(from, settings.max_levels, settings.min_size);
    let to_levels = build(to, settings.max_levels, settings.min_size);
    let mut flow: Option<Image> = None;
    for (level, (from_level, to_level)) in from_levels.iter().zip(&to_levels).enumerate().rev() {
        let (w, h) = (from_level.width(), from_level.height());
        let mut level_flow = match &flow {
            Some(coarse) => upsample_flow(coarse, w, h),
            None => Image::new(w, h, 2),
        };
        let refine_here = level > 0 || !settings.skip_full_resolution || flow.is_none();
        for _ in 0..if refine_here { settings.iterations } else { 0 } {
            refine(from_level, to_level, &mut level_flow, settings);
        }
        flow = Some(level_flow);
    }
    flow.expect("pyramid has a level")
}

/// One Lucas–Kanade update of `flow` in place.
fn refine(from: &Image, to: &Image, flow: &mut Image, settings: &FlowSettings) {
    let warped = backward_warp(to, flow);
    let terms = Image::from_fn(from.width(), from.height(), 5, |x, y, out| {
        out.fill(0.0);
        let (a, b) = (from.pixel(x, y), warped.pixel(x, y));
        for c in 0..from.channels() {
            let gx = 0.5 * (derivative(from, x, y, c, true) + derivative(&warped, x, y, c, true));
            let gy = 0.5 * (derivative(from, x, y, c, false) + derivative(&warped, x, y, c, false));
            let it = b[c] - a[c];
            out[0] += gx * gx;
            out[1] += gx * gy;
            out[2] += gy * gy;
            out[3] += gx * it;
            out[4] += gy * it;
        }
    });
    let terms = box_mean(&terms, settings.window_radius);
    let lambda = settings.regularization * from.channels() as f32;
    flow.par_rows_mut().for_each(|(y, row)| {
        for (x, f) in row.chunks_exact_mut(2).enumerate() {
            let t = terms.pixel(x, y);
            let (a, b, d) = (t[0] + lambda, t[1], t[2] + lambda);
            let det = a * d - b * b;
            let du = -(d * t[3] - b * t[4]) / det;
            let dv = -(a * t[4] - b * t[3]) / det;
            let length = (du * du + dv * dv).sqrt();
            let scale = if length > settings.max_step { settings.max_step / length } else { 1.0 };
            if scale.is_finite() && du.is_finite() && dv.is_finite() {
                f[0] += du * scale;
                f[1] += dv * scale;
            }
        }
    });
}

/// Central difference of channel `c` along x (`along_x`) or y, one-sided at the edges.
fn derivative(image: &Image, x: usize, y: usize, c: usize, along_x: bool) -> f32 {
    let (size, i) = if along_x { (image.width(), x) } else { (image.height(), y) };
    let (lo, hi) = (i.saturating_sub(1), (i + 1).min(size - 1));
    let span = (hi - lo).max(1) as f32;
    let at = |j: usize| {
        if along_x {
            image.pixel(j, y)[c]
        } else {
            image.pixel(x, j)[c]
        }
    };
    (at(hi) - at(lo)) / span
}

/// Mean over a (2r + 1)² window, edges replicated; separable.
fn box_mean(image: &Image, r: usize) -> Image {
    let pass = |source: &Image, along_x: bool| {
        let (w, h, c) = (source.width(), source.height(), source.channels());
        let norm = 1.0 / (2 * r + 1) as f32;
        Image::from_fn(w, h, c, |x, y, out| {
            out.fill(0.0);
            for k in 0..=2 * r {
                let p = if along_x {
                    source.pixel((x + k).saturating_sub(r).min(w - 1), y)
                } else {
                    source.pixel(x, (y + k).saturating_sub(r).min(h - 1))
                };
                out.iter_mut().zip(p).for_each(|(o, v)| *o += v * norm);
            }
        })
    };
    pass(&pass(image, true), false)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texture(x: f32, y: f32) -> f32 {
        0.5 + 0.2 * (0.35 * x + 0.2 * y).sin() + 0.2 * (0.15 * x - 0.3 * y).cos()
    }

    #[test]
    fn recovers_a_translation() {
        let (dx, dy) = (5.3, -2.6);
        let from = Image::from_fn(64, 48, 1, |x, y, p| p[0] = texture(x as f32, y as f32));
        let to = Image::from_fn(64, 48, 1, |x, y, p| p[0] = texture(x as f32 - dx, y as f32 - dy));
        let flow = estimate_flow(&from, &to, &FlowSettings::default());
        let f = flow.pixel(32, 24);
        assert!((f[0] - dx).abs() < 0.1 && (f[1] - dy).abs() < 0.1, "{f:?}");
    }
}
