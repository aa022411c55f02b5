//! ProjectFlow(g): the flow on the target grid that points back, by normalized splatting,
//! with Gaussian hole filling.
//!
//! Every pixel p splats `−g(p)` to `p + g(p)` with bilinear weights; the result is the weighted
//! mean wherever any weight landed. Pixels that received nothing (holes) are filled by
//! repeatedly averaging the known pixels of their `k × k` Gaussian neighbourhood (normalized
//! convolution that writes only holes), until none is left.

use crate::grid::{floor_i32, Flow, Size};
use crate::recipe::HoleFillParams;

/// ProjectFlow(g) for a field `g` on a grid of `size`.
pub fn project(g: &Flow, size: Size, fill: &HoleFillParams) -> Flow {
    let n = size.len();
    let mut sum = Flow::zeros(n);
    let mut weight = vec![0.0f32; n];
    for y in 0..size.h {
        for x in 0..size.w {
            let i = y * size.w + x;
            let (gx, gy) = (g.x[i], g.y[i]);
            splat(&mut sum, &mut weight, size, x as f32 + gx, y as f32 + gy, -gx, -gy);
        }
    }
    let mut known = vec![false; n];
    for i in 0..n {
        if weight[i] > 0.0 {
            sum.x[i] /= weight[i];
            sum.y[i] /= weight[i];
            known[i] = true;
        }
    }
    // When nothing landed (every target outside the image), the mean of −g stands in for it.
    let fallback = [-mean(&g.x), -mean(&g.y)];
    fill_holes(&mut sum, &mut known, size, fill, fallback);
    sum
}

/// Adds `(vx, vy)` with bilinear weights at pixel-index position `(u, v)`; taps outside are dropped.
#[inline]
fn splat(sum: &mut Flow, weight: &mut [f32], size: Size, u: f32, v: f32, vx: f32, vy: f32) {
    // Far-away targets are dropped before the integer conversion (which saturates).
    if !(u > -1.0 && v > -1.0 && u < size.w as f32 && v < size.h as f32) {
        return;
    }
    let (x0, y0) = (floor_i32(u), floor_i32(v));
    let (ax, ay) = (u - x0 as f32, v - y0 as f32);
    let taps = [(0, 0, (1.0 - ax) * (1.0 - ay)), (1, 0, ax * (1.0 - ay)), (0, 1, (1.0 - ax) * ay), (1, 1, ax * ay)];
    for (dx, dy, w) in taps {
        let (tx, ty) = (x0 + dx, y0 + dy);
        if tx < 0 || ty < 0 || tx >= size.w as i32 || ty >= size.h as i32 {
            continue;
        }
        let i = ty as usize * size.w + tx as usize;
        sum.x[i] += w * vx;
        sum.y[i] += w * vy;
        weight[i] += w;
    }
}

fn mean(v: &[f32]) -> f32 {
    (v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64) as f32
}

/// The hole filling of ProjectFlow. `flow` holds values where `known`; on return every pixel is
/// known and pixels that were known are untouched. Each pass sets every hole that has a known
/// pixel in its `k × k` window to the Gaussian-weighted mean of those known pixels, all at
/// once. If no pixel is known at all, holes take `fallback`.
///
/// A hole gains its first known neighbour in pass `ceil(d / r)`, with `d` its Chebyshev
/// distance to the initially known pixels and `r = k / 2`, so holes are bucketed by that
/// distance and each is visited in its pass only; the window sums are separable (row sums
/// first, computed once per pass where needed).
pub fn fill_holes(flow: &mut Flow, known: &mut [bool], size: Size, fill: &HoleFillParams, fallback: [f32; 2]) {
    if known.iter().all(|&k| k) {
        return;
    }
    if !known.iter().any(|&k| k) {
        flow.x.fill(fallback[0]);
        flow.y.fill(fallback[1]);
        known.fill(true);
        return;
    }
    let r = (fill.kernel_size / 2) as usize;
    let taps: Vec<f32> = (0..fill.kernel_size)
        .map(|i| {
            let d = i as f64 - r as f64;
            (-(d * d) / (2.0 * fill.sigma * fill.sigma)).exp() as f32
        })
        .collect();
    let passes = holes_by_pass(known, size, r);
    // Known values premultiplied by the known mask: (x·m, y·m, m), so row sums need no branches.
    let mut premultiplied: Vec<[f32; 3]> =
        (0..size.len()).map(|i| if known[i] { [flow.x[i], flow.y[i], 1.0] } else { [0.0; 3] }).collect();
    // Row sums (weighted x, weighted y, weight) per pixel, computed on demand once per pass.
    let mut row_sums = vec![[0.0f32; 3]; size.len()];
    let mut stamp = vec![0u32; size.len()];
    let mut updates: Vec<(usize, [f32; 3])> = Vec::new();
    for (pass, holes) in passes.iter().enumerate() {
        let pass = pass as u32 + 1;
        updates.clear();
        for &i in holes {
            let (x, y) = (i % size.w, i / size.w);
            let mut acc = [0.0f32; 3];
            for (t, &wy) in taps.iter().enumerate() {
                let Some(yy) = (y + t).checked_sub(r).filter(|&yy| yy < size.h) else { continue };
                let j = yy * size.w + x;
                if stamp[j] != pass {
                    stamp[j] = pass;
                    row_sums[j] = row_sum(&premultiplied, size.w, &taps, r, j);
                }
                for (a, s) in acc.iter_mut().zip(row_sums[j]) {
                    *a += wy * s;
                }
            }
            debug_assert!(acc[2] > 0.0, "a hole of this pass has a known neighbour");
            updates.push((i, acc));
        }
        for &(i, [sx, sy, w]) in &updates {
            flow.x[i] = sx / w;
            flow.y[i] = sy / w;
            known[i] = true;
            premultiplied[i] = [flow.x[i], flow.y[i], 1.0];
        }
    }
}

/// The holes grouped by the pass that fills them: pass `p` (0-based) holds the holes at
/// Chebyshev distance `d` from the known pixels with `ceil(d / r) = p + 1`. The distance comes
/// from the two-sweep 8-neighbour chamfer transform, which is exact for the Chebyshev metric.
fn holes_by_pass(known: &[bool], size: Size, r: usize) -> Vec<Vec<usize>> {
    let (w, h) = (size.w, size.h);
    let far = u32::MAX / 2;
    let mut d: Vec<u32> = known.iter().map(|&k| if k { 0 } else { far }).collect();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let mut v = d[i];
            if x > 0 {
                v = v.min(d[i - 1] + 1);
            }
            if y > 0 {
                v = v.min(d[i - w] + 1);
                if x > 0 {
                    v = v.min(d[i - w - 1] + 1);
                }
                if x + 1 < w {
                    v = v.min(d[i - w + 1] + 1);
                }
            }
            d[i] = v;
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let i = y * w + x;
            let mut v = d[i];
            if x + 1 < w {
                v = v.min(d[i + 1] + 1);
            }
            if y + 1 < h {
                v = v.min(d[i + w] + 1);
                if x + 1 < w {
                    v = v.min(d[i + w + 1] + 1);
                }
                if x > 0 {
                    v = v.min(d[i + w - 1] + 1);
                }
            }
            d[i] = v;
        }
    }
    let mut passes: Vec<Vec<usize>> = Vec::new();
    for (i, &di) in d.iter().enumerate().filter(|(_, &di)| di > 0) {
        let pass = (di as usize).div_ceil(r) - 1;
        if passes.len() <= pass {
            passes.resize_with(pass + 1, Vec::new);
        }
        passes[pass].push(i);
    }
    passes
}

/// The horizontal Gaussian sums of the premultiplied known values around pixel `j` of a row
/// of width `w`: weighted x, weighted y, weight.
fn row_sum(premultiplied: &[[f32; 3]], w: usize, taps: &[f32], r: usize, j: usize) -> [f32; 3] {
    let (x, row) = (j % w, j - j % w);
    let lo = x.saturating_sub(r);
    let hi = (x + r + 1).min(w);
    let taps = &taps[lo + r - x..][..hi - lo];
    let mut out = [0.0f32; 3];
    for (p, &t) in premultiplied[row + lo..row + hi].iter().zip(taps) {
        out[0] += t * p[0];
        out[1] += t * p[1];
        out[2] += t * p[2];
    }
    out
}
