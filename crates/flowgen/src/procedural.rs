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
    let (mut pattern_rows, mut shading_row, mut relief_row) = Default::default();
    let mut pattern_values = Vec::with_capacity(size.w);
    for (y, row) in data.chunks_exact_mut(size.w * channels).enumerate() {
        let py = y as f32 + 0.5;
        pattern.row(y, size.w, &mut pattern_rows, &mut pattern_values);
        let shades = shading.row(y, &mut shading_row);
        let reliefs = relief.row(y, &mut relief_row);
        for (x, pixel) in row.chunks_exact_mut(channels).enumerate() {
            let px = x as f32 + 0.5;
            let albedo = gradient(&palette, pattern_values[x]);
            let shade = 0.55 + 0.6 * shades[x];
            for c in 0..3 {
                pixel[c] = albedo[c] * shade;
                pixel[3 + c] = albedo[c];
            }
            let plane_offset = tx * (px - cx) + ty * (py - cy);
            pixel[DEPTH] = base_depth * (1.0 + plane_offset + 0.3 * (reliefs[x] - 0.5));
        }
    }
    Appearance { size, channels, data }
}

/// Piecewise-linear colour ramp through the palette, `s` in [0, 1].
fn gradient(palette: &[[f32; 3]], s: f32) -> [f32; 3] {
    let g = s.clamp(0.0, 1.0) * (palette.len() - 1) as f32;
    // In [0, len − 1], so converting through u32 (one instruction) is exact.
    let i = (g as u32 as usize).min(palette.len() - 2);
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

    /// The pattern along pixel row `y` of an image `width` pixels wide into `out`.
    fn row(&self, y: usize, width: usize, noise_rows: &mut [NoiseRow; 2], out: &mut Vec<f32>) {
        out.clear();
        let py = y as f32 + 0.5;
        match self {
            Pattern::Noise(a, b) => {
                let [a_row, b_row] = noise_rows;
                let (a, b) = (a.row(y, a_row), b.row(y, b_row));
                out.extend(a.iter().zip(b).map(|(&a, &b)| 0.65 * a + 0.35 * b));
            }
            Pattern::Stripes { dir, period, phase } => out.extend((0..width).map(|x| {
                let u = (x as f32 + 0.5) * dir[0] + py * dir[1];
                0.5 + 0.5 * (u / period * std::f32::consts::TAU + phase).sin()
            })),
            Pattern::Checkers { dir, cell } => out.extend((0..width).map(|x| {
                let px = x as f32 + 0.5;
                let u = (px * dir[0] + py * dir[1]) / cell;
                let v = (py * dir[0] - px * dir[1]) / cell;
                ((floor_i32(u) + floor_i32(v)) & 1) as f32
            })),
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

    /// The noise at the pixel centres of row `y`. Pixel rows within one lattice row share its
    /// interpolation along x, which `row` keeps; the arithmetic per pixel is that of a plain
    /// bilinear lookup (x first, then y).
    fn row<'r>(&self, y: usize, row: &'r mut NoiseRow) -> &'r [f32] {
        let cy = self.rows[y];
        if row.lattice_row != Some(cy.cell) {
            row.lattice_row = Some(cy.cell);
            let iy = cy.cell;
            let at = |i: usize, j: usize| self.values[j * self.cols + i];
            let along_x = |j: usize| {
                self.columns.iter().map(move |cx| at(cx.cell, j) + (at(cx.cell + 1, j) - at(cx.cell, j)) * cx.t)
            };
            row.top.clear();
            row.top.extend(along_x(iy));
            row.bottom.clear();
            row.bottom.extend(along_x(iy + 1));
        }
        row.values.clear();
        row.values.extend(row.top.iter().zip(&row.bottom).map(|(&top, &bottom)| top + (bottom - top) * cy.t));
        &row.values
    }
}

/// The rows of one [`ValueNoise`] as [`ValueNoise::row`] computes them.
#[derive(Debug, Default)]
struct NoiseRow {
    /// The lattice row that `top` and `bottom` interpolate along x.
    lattice_row: Option<usize>,
    top: Vec<f32>,
    bottom: Vec<f32>,
    values: Vec<f32>,
}
