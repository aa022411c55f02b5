//! SampleRandomFlow(): the random flow field `f_{t→1}` of one layer.
//!
//! A draw is kept as its few parameters ([`FlowDraw`]) and rendered to a field separately, so
//! the distributions can be checked on the parameters and the field is computed in one pass.

use crate::dist::{self, SampleRng};
use crate::grid::{value_range, Flow, Size};
use crate::recipe::Recipe;

/// The parameters of one SampleRandomFlow() draw.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowDraw {
    /// The uniform flow vector (its length is the Gamma-distributed magnitude).
    pub uniform: [f64; 2],
    /// Zoom about `centre`: flow `factor · (p − centre)`.
    pub zoom: Option<Zoom>,
    /// Rotation about `centre` by `angle_deg` (positive turns x towards y, i.e. clockwise on screen).
    pub rotation: Option<Rotation>,
    /// Local deformation: a k×k grid of vectors upscaled bilinearly over the image.
    pub local: Option<LocalGrid>,
}

/// A zoom term of a flow draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zoom {
    pub centre: [f64; 2],
    pub factor: f64,
}

/// A rotation term of a flow draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation {
    pub centre: [f64; 2],
    pub angle_deg: f64,
}

/// A local deformation term of a flow draw: `k × k` vectors, row-major, node (i, j) sitting at
/// image position `(i / (k−1) · W, j / (k−1) · H)` (the grid's corners are the image's corners).
#[derive(Debug, Clone, PartialEq)]
pub struct LocalGrid {
    pub k: usize,
    pub vectors: Vec<[f64; 2]>,
}

/// Draws the parameters of a random flow for an image of `size`.
pub fn draw(rng: &mut SampleRng, recipe: &Recipe, size: Size) -> FlowDraw {
    let magnitude = dist::gamma(rng, recipe.uniform_magnitude.shape, recipe.uniform_magnitude.scale);
    let dir = dist::direction(rng);
    let uniform = [dir[0] * magnitude, dir[1] * magnitude];
    let centre = |rng: &mut SampleRng| [dist::uniform(rng, 0.0, size.w as f64), dist::uniform(rng, 0.0, size.h as f64)];
    let zoom = dist::bernoulli(rng, recipe.zoom.probability)
        .then(|| Zoom { centre: centre(rng), factor: dist::normal(rng) * recipe.zoom.factor_std });
    let rotation = dist::bernoulli(rng, recipe.rotation.probability)
        .then(|| Rotation { centre: centre(rng), angle_deg: dist::normal(rng) * recipe.rotation.angle_std_deg });
    let local = dist::bernoulli(rng, recipe.local.probability).then(|| {
        let k = dist::int(rng, recipe.local.grid.min, recipe.local.grid.max) as usize;
        let vectors = (0..k * k)
            .map(|_| {
                let m = dist::gamma(rng, recipe.local.magnitude.shape, recipe.local.magnitude.scale);
                let d = dist::direction(rng);
                [d[0] * m, d[1] * m]
            })
            .collect();
        LocalGrid { k, vectors }
    });
    FlowDraw { uniform, zoom, rotation, local }
}

impl FlowDraw {
    /// Renders the field at every pixel centre. The uniform, zoom and rotation terms sum to one
    /// affine map `b + M·p`; the local grid is added by bilinear interpolation, whose
    /// interpolation along x on the two grid rows around a pixel row is computed once per
    /// column for all the pixel rows between the same two grid rows. Each component is written
    /// along a row in its own pass, which the compiler vectorizes. Returns the field and its
    /// [`Flow::range`].
    pub fn render(&self, size: Size) -> (Flow, [[f32; 2]; 2]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present.
            return unsafe { self.render_avx2(size) };
        }
        self.render_rows(size)
    }

    /// [`FlowDraw::render`] compiled for AVX2, whose wider vectors the row passes then use
    /// (the same operations, so the same values).
    ///
    /// # Safety
    ///
    /// The CPU has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn render_avx2(&self, size: Size) -> (Flow, [[f32; 2]; 2]) {
        self.render_rows(size)
    }

    /// [`FlowDraw::render`] for the features the code is compiled for. Each component's row
    /// is computed into a row buffer by a plain loop over slices, which the compiler
    /// vectorizes, and then appended to its plane (not zeroed first) and taken into the
    /// component's range while in cache.
    #[inline(always)]
    fn render_rows(&self, size: Size) -> (Flow, [[f32; 2]; 2]) {
        let (m, b) = self.affine();
        let mut flow = Flow { x: Vec::with_capacity(size.len()), y: Vec::with_capacity(size.len()) };
        let centres: Vec<f64> = (0..size.w).map(|x| x as f64 + 0.5).collect();
        let local = self.local.as_ref().map(|g| (g, GridAxis::table(g.k, size.w), GridAxis::table(g.k, size.h)));
        // Per component, per column, the grid interpolated along x on grid rows `node` and
        // `node + 1`.
        let (mut top, mut bottom, mut node) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()], usize::MAX);
        let mut row = vec![0.0f32; size.w];
        let mut range = [[f32::INFINITY, f32::NEG_INFINITY]; 2];
        let mut extend = |plane: &mut Vec<f32>, row: &[f32], d: usize| {
            plane.extend_from_slice(row);
            let [lo, hi] = value_range(row);
            range[d] = [range[d][0].min(lo), range[d][1].max(hi)];
        };
        for y in 0..size.h {
            let py = y as f64 + 0.5;
            let rows = [b[0] + m[0][1] * py, b[1] + m[1][1] * py];
            let planes = [&mut flow.x, &mut flow.y];
            let Some((grid, columns, grid_rows)) = &local else {
                for (d, plane) in planes.into_iter().enumerate() {
                    for (out, &px) in row.iter_mut().zip(&centres) {
                        *out = (rows[d] + m[d][0] * px) as f32;
                    }
                    extend(plane, &row, d);
                }
                continue;
            };
            let cy = grid_rows[y];
            if cy.node != node {
                node = cy.node;
                top.iter_mut().chain(&mut bottom).for_each(Vec::clear);
                for &cx in columns {
                    let (above, below) = (grid.along_x(cx, node), grid.along_x(cx, node + 1));
                    for d in 0..2 {
                        top[d].push(above[d]);
                        bottom[d].push(below[d]);
                    }
                }
            }
            for (d, plane) in planes.into_iter().enumerate() {
                for (((out, &px), &top), &bottom) in row.iter_mut().zip(&centres).zip(&top[d]).zip(&bottom[d]) {
                    *out = (rows[d] + m[d][0] * px + lerp(top, bottom, cy.frac)) as f32;
                }
                extend(plane, &row, d);
            }
        }
        (flow, range)
    }

    /// The affine part as `(M, b)` with flow `M·p + b` (M indexed `[out][in]`).
    fn affine(&self) -> ([[f64; 2]; 2], [f64; 2]) {
        let mut m = [[0.0; 2]; 2];
        let mut b = self.uniform;
        if let Some(z) = self.zoom {
            // s·(p − c)
            m[0][0] += z.factor;
            m[1][1] += z.factor;
            b[0] -= z.factor * z.centre[0];
            b[1] -= z.factor * z.centre[1];
        }
        if let Some(r) = self.rotation {
            // (R − I)·(p − c)
            let (s, c) = r.angle_deg.to_radians().sin_cos();
            let a = [[c - 1.0, -s], [s, c - 1.0]];
            for (row, a_row) in m.iter_mut().zip(&a) {
                row[0] += a_row[0];
                row[1] += a_row[1];
            }
            b[0] -= a[0][0] * r.centre[0] + a[0][1] * r.centre[1];
            b[1] -= a[1][0] * r.centre[0] + a[1][1] * r.centre[1];
        }
        (m, b)
    }
}

/// Where one pixel row or column falls on the local grid: lower node and fraction.
#[derive(Debug, Clone, Copy)]
struct GridAxis {
    node: usize,
    frac: f64,
}

impl GridAxis {
    /// The grid position of every pixel centre along an axis of `n` pixels for a `k`-node grid.
    fn table(k: usize, n: usize) -> Vec<GridAxis> {
        (0..n)
            .map(|i| {
                let g = (i as f64 + 0.5) / n as f64 * (k - 1) as f64;
                let node = (g.floor() as usize).min(k - 2);
                GridAxis { node, frac: g - node as f64 }
            })
            .collect()
    }
}

impl LocalGrid {
    /// The linear interpolation of the vectors of grid row `j` at column position `cx` (the
    /// first step of the bilinear interpolation).
    fn along_x(&self, cx: GridAxis, j: usize) -> [f64; 2] {
        let (v0, v1) = (self.vectors[j * self.k + cx.node], self.vectors[j * self.k + cx.node + 1]);
        [lerp(v0[0], v1[0], cx.frac), lerp(v0[1], v1[1], cx.frac)]
    }
}

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The range taken row by row while rendering is that of the whole field, for draws with
    /// and without each term, at sizes down to one pixel.
    #[test]
    fn the_rendered_range_is_the_fields() {
        let recipe = Recipe::default();
        let mut rng = crate::dist::sample_rng(7, 3);
        for size in [Size { w: 1, h: 1 }, Size { w: 13, h: 5 }, Size { w: 64, h: 48 }] {
            for _ in 0..40 {
                let (field, range) = draw(&mut rng, &recipe, size).render(size);
                assert_eq!(range, field.range(), "{size:?}");
            }
        }
    }
}
