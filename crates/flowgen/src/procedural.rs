//! Procedural static images, used when no `--source` data set is given: a random palette over
//! value noise, stripes or checkers, shaded by low-frequency noise, with smooth positive depth.

use crate::appearance::{Appearance, DEPTH, PLANES_WITHOUT_NORMALS};
use crate::dist::{self, SampleRng};
use crate::grid::{floor_i32, Size};

/// Draws one procedural static image of `size` (no normals).
pub fn texture(rng: &mut SampleRng, size: Size) -> Appearance {
    texture_in(rng, size, Vec::new(), |_| {})
}

/// [`texture`] in the storage of `buffer`, which may hold anything: every value is painted,
/// so a buffer kept from an earlier image saves the allocation, its page faults and zeroing,
/// and never shows. Each row, once painted, is handed to `each_row` while it is in cache.
pub fn texture_in(rng: &mut SampleRng, size: Size, buffer: Vec<f32>, mut each_row: impl FnMut(&[f32])) -> Appearance {
    let palette: Vec<[f32; 3]> =
        (0..dist::int(rng, 2, 5)).map(|_| std::array::from_fn(|_| dist::uniform(rng, 0.03, 0.9) as f32)).collect();
    let pattern = Pattern::draw(rng, size);
    let shading = ValueNoise::draw(rng, size, 64.0, 256.0);
    let relief = ValueNoise::draw(rng, size, 64.0, 256.0);
    let base_depth = dist::uniform(rng, 2.0, 20.0) as f32;
    let tilt_dir = dist::direction(rng);
    let tilt = dist::uniform(rng, 0.0, 0.5) as f32 / size.w.max(size.h) as f32;
    let look = Look {
        palette,
        base_depth,
        tilt: [tilt_dir[0] as f32 * tilt, tilt_dir[1] as f32 * tilt],
        centre: [size.w as f32 / 2.0, size.h as f32 / 2.0],
    };

    let channels = PLANES_WITHOUT_NORMALS;
    let mut data = buffer;
    data.resize(size.len() * channels, 0.0);
    let (mut pattern_rows, mut shading_row, mut relief_row) = Default::default();
    let mut pattern_values = Vec::with_capacity(size.w);
    for (y, row) in data.chunks_exact_mut(size.w * channels).enumerate() {
        pattern.row(y, size.w, &mut pattern_rows, &mut pattern_values);
        let rows = Rows {
            pattern: &pattern_values,
            shades: shading.row(y, &mut shading_row),
            reliefs: relief.row(y, &mut relief_row),
        };
        look.paint_row(y, &rows, row);
        each_row(row);
    }
    Appearance { size, channels, data }
}

/// What turns a texture's noise rows into pixels: the palette, and the tilted plane of depth.
struct Look {
    palette: Vec<[f32; 3]>,
    base_depth: f32,
    /// Depth slope per pixel along x and y, relative to `base_depth`.
    tilt: [f32; 2],
    /// The image centre, where the tilt adds nothing.
    centre: [f32; 2],
}

/// The scalar rows of one pixel row that [`Look`] paints from, each one value per pixel.
struct Rows<'a> {
    /// Palette position in [0, 1].
    pattern: &'a [f32],
    shades: &'a [f32],
    reliefs: &'a [f32],
}

impl Look {
    /// The pixels (colour, albedo, depth) of pixel row `y` into `row`. On x86-64 with AVX2
    /// (detected at run time) eight pixels at a time, with the same operations in the same
    /// order as [`Look::paint_pixels`], which does the rest.
    fn paint_row(&self, y: usize, rows: &Rows, row: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if self.palette.len() <= 8 && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present.
            let done = unsafe { self.paint_row_avx2(y, rows, row) };
            self.paint_pixels(y, rows, row, done..rows.pattern.len());
            return;
        }
        self.paint_pixels(y, rows, row, 0..rows.pattern.len());
    }

    /// [`Look::paint_row`] at the pixels `columns`, one at a time.
    fn paint_pixels(&self, y: usize, rows: &Rows, row: &mut [f32], columns: std::ops::Range<usize>) {
        let channels = PLANES_WITHOUT_NORMALS;
        let ([tx, ty], [cx, cy], py) = (self.tilt, self.centre, y as f32 + 0.5);
        for x in columns {
            let pixel = &mut row[x * channels..(x + 1) * channels];
            let px = x as f32 + 0.5;
            let albedo = gradient(&self.palette, rows.pattern[x]);
            let shade = 0.55 + 0.6 * rows.shades[x];
            for c in 0..3 {
                pixel[c] = albedo[c] * shade;
                pixel[3 + c] = albedo[c];
            }
            let plane_offset = tx * (px - cx) + ty * (py - cy);
            pixel[DEPTH] = self.base_depth * (1.0 + plane_offset + 0.3 * (rows.reliefs[x] - 0.5));
        }
    }

    /// [`Look::paint_pixels`] eight pixels at a time from the start of the row, as long as a
    /// float past the group is still in `row` (each pixel is stored as eight lanes, the eighth
    /// overwritten by the next pixel); returns how many pixels it painted. The palette (at
    /// most eight colours) is looked up by lane permutes, and the eight pixels' planes are
    /// transposed into their seven interleaved channels.
    ///
    /// # Safety
    ///
    /// The CPU has AVX2. The loads and stores are bounds-checked.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn paint_row_avx2(&self, y: usize, rows: &Rows, row: &mut [f32]) -> usize {
        use crate::grid::{load8 as load, store8, transpose8};
        use std::arch::x86_64::*;
        const _: () = assert!(PLANES_WITHOUT_NORMALS == 7 && DEPTH == 6, "colour, albedo, depth");
        let channels = PLANES_WITHOUT_NORMALS;
        let n = self.palette.len();
        let palette: [__m256; 3] = std::array::from_fn(|c| {
            let lanes: [f32; 8] = std::array::from_fn(|k| self.palette.get(k).map_or(0.0, |colour| colour[c]));
            load(&lanes, 0)
        });
        let (zero, half, one) = (_mm256_set1_ps(0.0), _mm256_set1_ps(0.5), _mm256_set1_ps(1.0));
        let ([tx, ty], [cx, cy], py) = (self.tilt, self.centre, y as f32 + 0.5);
        let plane_y = _mm256_set1_ps(ty * (py - cy));
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let mut x = 0;
        while (x + 8) * channels < row.len() {
            // gradient(): the palette position, its segment and the fraction along it.
            let s = _mm256_min_ps(_mm256_max_ps(load(rows.pattern, x), zero), one);
            let g = _mm256_mul_ps(s, _mm256_set1_ps((n - 1) as f32));
            let i = _mm256_min_epi32(_mm256_cvttps_epi32(g), _mm256_set1_epi32(n as i32 - 2));
            let t = _mm256_sub_ps(g, _mm256_cvtepi32_ps(i));
            let next = _mm256_add_epi32(i, _mm256_set1_epi32(1));
            let albedo = palette.map(|p| {
                let from = _mm256_mul_ps(_mm256_permutevar8x32_ps(p, i), _mm256_sub_ps(one, t));
                _mm256_add_ps(from, _mm256_mul_ps(_mm256_permutevar8x32_ps(p, next), t))
            });
            let shade = _mm256_add_ps(_mm256_set1_ps(0.55), _mm256_mul_ps(_mm256_set1_ps(0.6), load(rows.shades, x)));
            // Column indices below 2^24 are exact as floats.
            let px = _mm256_add_ps(_mm256_cvtepi32_ps(_mm256_add_epi32(_mm256_set1_epi32(x as i32), lanes)), half);
            let plane_offset =
                _mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(tx), _mm256_sub_ps(px, _mm256_set1_ps(cx))), plane_y);
            let relief = _mm256_mul_ps(_mm256_set1_ps(0.3), _mm256_sub_ps(load(rows.reliefs, x), half));
            let depth =
                _mm256_mul_ps(_mm256_set1_ps(self.base_depth), _mm256_add_ps(_mm256_add_ps(one, plane_offset), relief));
            let colour = albedo.map(|a| _mm256_mul_ps(a, shade));
            let planes = [colour[0], colour[1], colour[2], albedo[0], albedo[1], albedo[2], depth, zero];
            for (k, pixel) in transpose8(planes).into_iter().enumerate() {
                store8(row, (x + k) * channels, pixel);
            }
            x += 8;
        }
        x
    }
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
    /// Smooth stripes across direction `dir` with `period` pixels: `0.5 + 0.5 sin(a)` with the
    /// angle `a = 2π u / period + phase` of the position `u` along `dir`.
    Stripes(Stripes),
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
            1 => {
                let period = dist::uniform(rng, 4.0, 64.0);
                let phase = dist::uniform(rng, 0.0, std::f64::consts::TAU);
                Pattern::Stripes(Stripes::new(dir.map(f64::from), period, phase, size.w))
            }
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
            Pattern::Stripes(stripes) => stripes.row(y, out),
            Pattern::Checkers { dir, cell } => out.extend((0..width).map(|x| {
                let px = x as f32 + 0.5;
                let u = (px * dir[0] + py * dir[1]) / cell;
                let v = (py * dir[0] - px * dir[1]) / cell;
                ((floor_i32(u) + floor_i32(v)) & 1) as f32
            })),
        }
    }
}

/// The columns' part of the stripes' angle, as sine and cosine, so that a row needs one sine
/// and cosine of its own part and then a product sum per pixel (the angle of a pixel is the
/// sum of the two: `sin(a + b) = sin a cos b + cos a sin b`).
struct Stripes {
    /// The angle per pixel along y, and its offset (the phase).
    per_row: f64,
    phase: f64,
    /// Per column, `[sin, cos]` of its angle.
    columns: Vec<[f32; 2]>,
}

impl Stripes {
    fn new(dir: [f64; 2], period: f64, phase: f64, width: usize) -> Stripes {
        let per_pixel = dir.map(|d| d / period * std::f64::consts::TAU);
        let columns = (0..width)
            .map(|x| {
                let (s, c) = ((x as f64 + 0.5) * per_pixel[0]).sin_cos();
                [s as f32, c as f32]
            })
            .collect();
        Stripes { per_row: per_pixel[1], phase, columns }
    }

    fn row(&self, y: usize, out: &mut Vec<f32>) {
        let (s, c) = ((y as f64 + 0.5) * self.per_row + self.phase).sin_cos();
        let (s, c) = (s as f32, c as f32);
        out.extend(self.columns.iter().map(|&[sx, cx]| 0.5 + 0.5 * (sx * c + cx * s)));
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector path of [`Look::paint_row`] (where the CPU has it) paints the same bits as
    /// the pixel-by-pixel one, for every palette size and for rows that do not fill a group.
    #[test]
    fn the_row_paths_agree() {
        let mut rng = dist::sample_rng(7, 0);
        for (colours, width) in [(2, 1), (2, 9), (3, 16), (4, 17), (5, 64), (8, 77), (9, 40)] {
            let mut draw = |lo, hi| (0..width).map(|_| dist::uniform(&mut rng, lo, hi) as f32).collect::<Vec<_>>();
            // Pattern values reach past [0, 1] and hit it exactly, to test the clamp.
            let mut pattern = draw(-0.2, 1.2);
            pattern[0] = 1.0;
            let (shades, reliefs) = (draw(0.0, 1.0), draw(0.0, 1.0));
            let palette = (0..colours).map(|c| [0.1 * c as f32, 0.9 - 0.05 * c as f32, 0.5]).collect();
            let look = Look { palette, base_depth: 7.5, tilt: [0.001, -0.0004], centre: [width as f32 / 2.0, 3.0] };
            let rows = Rows { pattern: &pattern, shades: &shades, reliefs: &reliefs };
            let channels = PLANES_WITHOUT_NORMALS;
            let (mut fast, mut plain) = (vec![0.0; width * channels], vec![0.0; width * channels]);
            look.paint_row(5, &rows, &mut fast);
            look.paint_pixels(5, &rows, &mut plain, 0..width);
            assert_eq!(
                fast.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                plain.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "{colours} colours, width {width}"
            );
        }
    }
}
