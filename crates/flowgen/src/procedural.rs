//! Procedural static images, used when no `--source` data set is given: a random palette over
//! value noise, stripes or checkers, shaded by low-frequency noise, with smooth positive depth.

use crate::appearance::{Appearance, DEPTH, PLANES_WITHOUT_NORMALS};
use crate::dist::{self, SampleRng};
use crate::grid::{floor_i32, Size};

/// Draws one procedural static image of `size` (no normals).
pub fn texture(rng: &mut SampleRng, size: Size) -> Appearance {
    let palette: Vec<[f32; 3]> =
        (0..dist::int(rng, 2, 5)).map(|_| std::array::from_fn(|_| dist::uniform(rng, 0.03, 0.9) as f32)).collect();
    let pattern = Pattern::draw(rng, size);
    let shading = ValueNoise::draw(rng, size, 64.0, 256.0);
    let relief = ValueNoise::draw(rng, size, 64.0, 256.0);
    let base_depth = dist::uniform(rng, 2.0, 20.0) as f32;
    let tilt_dir = dist::direction(rng);
    let tilt = dist::uniform(rng, 0.0, 0.5) as f32 / size.w.max(size.h) as f32;
    let (tx, ty) = (tilt_dir[0] as f32 * tilt, tilt_dir[1] as f32 * tilt);
    let (cx, cy) = (size.w as f32 / 2.0, size.h as f32 / 2.0);

    let channels = PLANES_WITHOUT_NORMALS;
    let mut data = vec![0.0f32; size.len() * channels];
    let pixels = data.chunks_exact_mut(channels);
    let coords = (0..size.h).flat_map(|y| (0..size.w).map(move |x| (x, y)));
    for (pixel, (x, y)) in pixels.zip(coords) {
        let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
        let albedo = gradient(&palette, pattern.value(x, y, px, py));
        let shade = 0.55 + 0.6 * shading.value(x, y);
        for c in 0..3 {
            pixel[c] = albedo[c] * shade;
            pixel[3 + c] = albedo[c];
        }
        let plane_offset = tx * (px - cx) + ty * (py - cy);
        pixel[DEPTH] = base_depth * (1.0 + plane_offset + 0.3 * (relief.value(x, y) - 0.5));
    }
    Appearance { size, channels, data }
}

/// Piecewise-linear colour ramp through the palette, `s` in [0, 1].
fn gradient(palette: &[[f32; 3]], s: f32) -> [f32; 3] {
    let g = s.clamp(0.0, 1.0) * (palette.len() - 1) as f32;
    let i = (g as usize).min(palette.len() - 2);
    let t = g - i as f32;
    std::array::from_fn(|c| palette[i][c] * (1.0 - t) + palette[i + 1][c] * t)
}

/// The scalar pattern that indexes the palette.
enum Pattern {
    /// Two octaves of value noise.
    Noise(ValueNoise, ValueNoise),
    /// Smooth stripes across direction `dir` with `period` pixels.
    Stripes { dir: [f32; 2], period: f32, phase: f32 },
    /// Checkers of `cell` pixels, rotated to `dir`.
    Checkers { dir: [f32; 2], cell: f32 },
}

impl Pattern {
    fn draw(rng: &mut SampleRng, size: Size) -> Pattern {
        let dir = dist::direction(rng).map(|d| d as f32);
        match dist::index(rng, 3) {
            0 => {
                let coarse = ValueNoise::draw(rng, size, 6.0, 48.0);
                let fine = ValueNoise::new(rng, size, coarse.cell / 2.3);
                Pattern::Noise(coarse, fine)
            }
            1 => Pattern::Stripes {
                dir,
                period: dist::uniform(rng, 4.0, 64.0) as f32,
                phase: dist::uniform(rng, 0.0, std::f64::consts::TAU) as f32,
            },
            _ => Pattern::Checkers { dir, cell: dist::uniform(rng, 6.0, 64.0) as f32 },
        }
    }

    /// The pattern at pixel `(x, y)`, whose centre is `(px, py)`.
    fn value(&self, x: usize, y: usize, px: f32, py: f32) -> f32 {
        match self {
            Pattern::Noise(a, b) => 0.65 * a.value(x, y) + 0.35 * b.value(x, y),
            Pattern::Stripes { dir, period, phase } => {
                let u = px * dir[0] + py * dir[1];
                0.5 + 0.5 * (u / period * std::f32::consts::TAU + phase).sin()
            }
            Pattern::Checkers { dir, cell } => {
                let u = (px * dir[0] + py * dir[1]) / cell;
                let v = (py * dir[0] - px * dir[1]) / cell;
                ((floor_i32(u) + floor_i32(v)) & 1) as f32
            }
        }
    }
}

/// Smoothly interpolated random values on a square lattice of `cell` pixels, in [0, 1], over
/// the pixel centres of an image of a given size.
struct ValueNoise {
    cell: f32,
    cols: usize,
    values: Vec<f32>,
    /// The lattice coordinate of every column's and every row's pixel centre, computed once
    /// (they depend on one axis only).
    columns: Vec<Coord>,
    rows: Vec<Coord>,
}

/// Where a pixel centre falls on one axis of the lattice: the cell and the smoothed fraction.
#[derive(Debug, Clone, Copy)]
struct Coord {
    cell: usize,
    t: f32,
}

impl Coord {
    fn new(p: f32, cell: f32) -> Coord {
        let g = p / cell;
        let i = g as usize;
        let t = g - i as f32;
        Coord { cell: i, t: t * t * (3.0 - 2.0 * t) }
    }
}

impl ValueNoise {
    /// A lattice with a cell size drawn uniformly from `[lo, hi)` pixels.
    fn draw(rng: &mut SampleRng, size: Size, lo: f64, hi: f64) -> ValueNoise {
        let cell = dist::uniform(rng, lo, hi) as f32;
        ValueNoise::new(rng, size, cell)
    }

    fn new(rng: &mut SampleRng, size: Size, cell: f32) -> ValueNoise {
        let cols = (size.w as f32 / cell) as usize + 2;
        let rows = (size.h as f32 / cell) as usize + 2;
        let values = (0..cols * rows).map(|_| dist::uniform(rng, 0.0, 1.0) as f32).collect();
        let centres = |n: usize| (0..n).map(|i| Coord::new(i as f32 + 0.5, cell)).collect();
        ValueNoise { cell, cols, values, columns: centres(size.w), rows: centres(size.h) }
    }

    /// The noise at the centre of pixel `(x, y)`.
    fn value(&self, x: usize, y: usize) -> f32 {
        let (cx, cy) = (self.columns[x], self.rows[y]);
        let (ix, iy, fx, fy) = (cx.cell, cy.cell, cx.t, cy.t);
        let at = |i: usize, j: usize| self.values[j * self.cols + i];
        let top = at(ix, iy) + (at(ix + 1, iy) - at(ix, iy)) * fx;
        let bottom = at(ix, iy + 1) + (at(ix + 1, iy + 1) - at(ix, iy + 1)) * fx;
        top + (bottom - top) * fy
    }
}
