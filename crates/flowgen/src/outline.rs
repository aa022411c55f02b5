//! SampleCOCOOutline()'s shapes: outlines in their own coordinates, their random placement,
//! and anti-aliased rasterization into a coverage mask in [0, 1].

use crate::dist::{self, SampleRng};
use crate::grid::{Mask, Rect, Size, Window};
use crate::recipe::Recipe;

/// Vertical sub-scanlines per pixel row of the polygon rasterizer (horizontal coverage is exact).
const SUBROWS: usize = 4;

/// An object outline in its own coordinate frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Closed polygons (even-odd inside each, union across them), as in COCO polygon segmentations.
    Polygons(Vec<Vec<[f32; 2]>>),
    /// A coverage bitmap with a zero border, as decoded from COCO run-length segmentations.
    Bitmap { size: Size, coverage: Vec<f32> },
}

impl Shape {
    /// Bounding box `[x_min, y_min, x_max, y_max]` in the shape's coordinates.
    fn bounds(&self) -> [f32; 4] {
        match self {
            Shape::Polygons(rings) => rings
                .iter()
                .flatten()
                .fold([f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY], |b, p| {
                    [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])]
                }),
            Shape::Bitmap { size, .. } => [0.0, 0.0, size.w as f32, size.h as f32],
        }
    }

    /// Places the shape at a random scale (its longer side a `recipe.outline_size` fraction of
    /// the image's shorter side) and position (its centre uniform over the image), and
    /// rasterizes it into a mask of `size`, in the storage of `buffer`: either an all-zero
    /// mask of `size` kept from an earlier one ([`Mask::cleared`]), which saves zeroing the
    /// whole frame again, or a buffer of any other length, replaced by zeros. The mask's bounds
    /// are found within the rectangle the rasterization touched.
    pub fn place(&self, rng: &mut SampleRng, recipe: &Recipe, size: Size, buffer: Vec<f32>) -> Mask {
        let b = self.bounds();
        let extent = (b[2] - b[0]).max(b[3] - b[1]).max(1e-6);
        let [lo, hi] = recipe.outline_size;
        let scale = (dist::uniform(rng, lo, hi) * size.w.min(size.h) as f64) as f32 / extent;
        let centre = [dist::uniform(rng, 0.0, size.w as f64) as f32, dist::uniform(rng, 0.0, size.h as f64) as f32];
        let origin = [(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0];
        let mut mask = buffer;
        if mask.len() == size.len() {
            debug_assert!(mask.iter().all(|&v| v == 0.0), "a kept mask buffer is all zero");
        } else {
            mask.clear();
            mask.resize(size.len(), 0.0);
        }
        let touched = match self {
            Shape::Polygons(rings) => {
                let mut touched = [size.w, size.h, 0, 0];
                for ring in rings {
                    let placed: Vec<[f32; 2]> = ring
                        .iter()
                        .map(|p| [(p[0] - origin[0]) * scale + centre[0], (p[1] - origin[1]) * scale + centre[1]])
                        .collect();
                    if let Some([x0, y0, x1, y1]) = fill_ring(&placed, size, &mut mask) {
                        touched = [touched[0].min(x0), touched[1].min(y0), touched[2].max(x1), touched[3].max(y1)];
                    }
                }
                touched
            }
            Shape::Bitmap { size: bitmap_size, coverage } => {
                let window = Window::full(*bitmap_size);
                let half = [(b[2] - b[0]) * scale / 2.0, (b[3] - b[1]) * scale / 2.0];
                let (x_range, y_range) = (
                    pixel_span(centre[0] - half[0], centre[0] + half[0], size.w),
                    pixel_span(centre[1] - half[1], centre[1] + half[1], size.h),
                );
                for y in y_range.clone() {
                    for x in x_range.clone() {
                        let u = (x as f32 + 0.5 - centre[0]) / scale + origin[0] - 0.5;
                        let v = (y as f32 + 0.5 - centre[1]) / scale + origin[1] - 0.5;
                        mask[y * size.w + x] = window.taps(u, v).sample(coverage);
                    }
                }
                [x_range.start, y_range.start, x_range.end, y_range.end]
            }
        };
        Mask::within(mask, size, touched)
    }
}

/// The pixel indices in `0..n` touched by the interval `[lo, hi]`, widened by one pixel.
fn pixel_span(lo: f32, hi: f32, n: usize) -> std::ops::Range<usize> {
    let start = (lo.floor() - 1.0).clamp(0.0, n as f32) as usize;
    let end = (hi.ceil() + 1.0).clamp(0.0, n as f32) as usize;
    start..end
}

/// Rasterizes one closed polygon (even-odd) with anti-aliasing and merges it into `mask` by max;
/// returns the rectangle outside which it wrote nothing (none for a degenerate ring). Each row's
/// coverage is computed and merged over the polygon's columns only (outside them it is 0).
fn fill_ring(ring: &[[f32; 2]], size: Size, mask: &mut [f32]) -> Option<Rect> {
    if ring.len() < 3 {
        return None;
    }
    let [x_min, y_min, x_max, y_max] = ring
        .iter()
        .fold([f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY], |[x0, y0, x1, y1], p| {
            [x0.min(p[0]), y0.min(p[1]), x1.max(p[0]), y1.max(p[1])]
        });
    let (columns, rows) = (pixel_span(x_min, x_max, size.w), pixel_span(y_min, y_max, size.h));
    let mut row = vec![0.0f32; size.w];
    let mut crossings: Vec<f32> = Vec::new();
    for y in rows.clone() {
        row[columns.clone()].fill(0.0);
        for s in 0..SUBROWS {
            let ys = y as f32 + (s as f32 + 0.5) / SUBROWS as f32;
            crossings.clear();
            for (a, b) in ring.iter().zip(ring.iter().cycle().skip(1)) {
                if (a[1] <= ys) != (b[1] <= ys) {
                    crossings.push(a[0] + (ys - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
                }
            }
            crossings.sort_by(f32::total_cmp);
            for span in crossings.chunks_exact(2) {
                add_span(&mut row, span[0], span[1], 1.0 / SUBROWS as f32);
            }
        }
        for (m, &c) in mask[y * size.w..][columns.clone()].iter_mut().zip(&row[columns.clone()]) {
            *m = m.max(c.min(1.0));
        }
    }
    Some([columns.start, rows.start, columns.end, rows.end])
}

/// Adds `weight` times the exact horizontal overlap of `[xa, xb]` with each pixel of `row`.
fn add_span(row: &mut [f32], xa: f32, xb: f32, weight: f32) {
    let w = row.len() as f32;
    let (xa, xb) = (xa.clamp(0.0, w), xb.clamp(0.0, w));
    if xb <= xa {
        return;
    }
    let (ia, ib) = (xa as usize, xb as usize);
    if ia == ib {
        row[ia] += (xb - xa) * weight;
        return;
    }
    row[ia] += (ia as f32 + 1.0 - xa) * weight;
    for r in &mut row[ia + 1..ib] {
        *r += weight;
    }
    if ib < row.len() {
        row[ib] += (xb - ib as f32) * weight;
    }
}

/// A procedural outline: a random star-shaped polygon or a smooth blob, in unit coordinates.
pub fn procedural(rng: &mut SampleRng) -> Shape {
    let ring = if dist::bernoulli(rng, 0.5) {
        let n = dist::int(rng, 5, 16) as usize;
        let radii: Vec<f64> = (0..n).map(|_| dist::uniform(rng, 0.3, 1.0)).collect();
        let turn = dist::uniform(rng, 0.0, std::f64::consts::TAU);
        polar(n, turn, |i| radii[i])
    } else {
        let harmonics: Vec<(f64, f64)> = (1..=4)
            .map(|k| (dist::uniform(rng, 0.0, 0.35 / k as f64), dist::uniform(rng, 0.0, std::f64::consts::TAU)))
            .collect();
        let n = 64;
        polar(n, 0.0, |i| {
            let theta = i as f64 / n as f64 * std::f64::consts::TAU;
            1.0 + harmonics
                .iter()
                .enumerate()
                .map(|(k, (a, phi))| a * ((k + 1) as f64 * theta + phi).cos())
                .sum::<f64>()
        })
    };
    Shape::Polygons(vec![ring])
}

/// `n` vertices at evenly spaced angles (offset by `turn`) and the given radii.
fn polar(n: usize, turn: f64, radius: impl Fn(usize) -> f64) -> Vec<[f32; 2]> {
    (0..n)
        .map(|i| {
            let theta = i as f64 / n as f64 * std::f64::consts::TAU + turn;
            let r = radius(i);
            [(r * theta.cos()) as f32, (r * theta.sin()) as f32]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{full_rect, nonzero_bounds};

    /// The bounds of a placed mask, found within what the rasterization touched, are those of
    /// its non-zeros over the whole frame: for polygons and bitmaps, placed anywhere (partly
    /// outside the frame too), and into a kept buffer.
    #[test]
    fn placed_masks_have_the_whole_frames_bounds() {
        let recipe = Recipe::default();
        let mut rng = crate::dist::sample_rng(4, 7);
        let size = Size { w: 61, h: 37 };
        let coverage: Vec<f32> = (0..12 * 9)
            .map(|i| if i % 12 == 0 || i % 12 == 11 || !(12..96).contains(&i) { 0.0 } else { 0.8 })
            .collect();
        let bitmap = Shape::Bitmap { size: Size { w: 12, h: 9 }, coverage };
        let mut buffer = Vec::new();
        for n in 0..60 {
            let shape = if n % 3 == 0 { bitmap.clone() } else { procedural(&mut rng) };
            let mask = shape.place(&mut rng, &recipe, size, buffer);
            assert_eq!(mask.bounds, nonzero_bounds(&mask.alpha, size, full_rect(size)), "shape {n}");
            buffer = mask.cleared(size);
        }
    }
}
