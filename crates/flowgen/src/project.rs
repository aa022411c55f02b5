//! ProjectFlow(g): the flow on the target grid that points back, by normalized splatting,
//! with Gaussian hole filling.
//!
//! Every pixel p splats `−g(p)` to `p + g(p)` with bilinear weights; the result is the weighted
//! mean wherever any weight landed. Pixels that received nothing (holes) are filled by
//! repeatedly averaging the known pixels of their `k × k` Gaussian neighbourhood (normalized
//! convolution that writes only holes), until none is left.

use crate::grid::{floor_i32, Flow, Size};
use crate::recipe::HoleFillParams;

/// Reusable full-frame buffers of ProjectFlow, so that the layers of a sample do not allocate
/// (and page-fault) them again for every projection.
#[derive(Debug, Default)]
pub struct Scratch {
    acc: Vec<[f32; 4]>,
    known: Vec<bool>,
}

/// ProjectFlow(g) for `g = sign · field` on a grid of `size` (`sign` is 1 or −1, so that
/// `ProjectFlow(−f)` needs no negated copy of `f`).
pub fn project(field: &Flow, sign: f32, size: Size, fill: &HoleFillParams, scratch: &mut Scratch) -> Flow {
    let n = size.len();
    // Interleaved (Σ w·vx, Σ w·vy, Σ w, unused): one aligned group per tap.
    let acc = &mut scratch.acc;
    acc.clear();
    acc.resize(n, [0.0; 4]);
    for y in 0..size.h {
        for x in 0..size.w {
            let i = y * size.w + x;
            let (gx, gy) = (sign * field.x[i], sign * field.y[i]);
            splat(acc, size, x as f32 + gx, y as f32 + gy, -gx, -gy);
        }
    }
    let known = &mut scratch.known;
    known.clear();
    known.extend(acc.iter().map(|a| a[2] > 0.0));
    let mean_of = |a: &[f32; 4], c: usize| if a[2] > 0.0 { a[c] / a[2] } else { 0.0 };
    let mut out =
        Flow { x: acc.iter().map(|a| mean_of(a, 0)).collect(), y: acc.iter().map(|a| mean_of(a, 1)).collect() };
    // When nothing landed (every target outside the image), the mean of −g stands in for it.
    fill_holes(&mut out, known, size, fill, || [-sign * mean(&field.x), -sign * mean(&field.y)]);
    out
}

/// Adds `(vx, vy)` with bilinear weights at pixel-index position `(u, v)`; taps outside are dropped.
#[inline]
fn splat(acc: &mut [[f32; 4]], size: Size, u: f32, v: f32, vx: f32, vy: f32) {
    // Far-away targets are dropped before the integer conversion (which saturates).
    if !(u > -1.0 && v > -1.0 && u < size.w as f32 && v < size.h as f32) {
        return;
    }
    let (x0, y0) = (floor_i32(u), floor_i32(v));
    let (ax, ay) = (u - x0 as f32, v - y0 as f32);
    let weights = [(1.0 - ax) * (1.0 - ay), ax * (1.0 - ay), (1.0 - ax) * ay, ax * ay];
    // Four lanes (the last unused) so that each tap is one vector multiply-add.
    let value = [vx, vy, 1.0, 0.0];
    let add = |a: &mut [f32; 4], w: f32| {
        for (a, v) in a.iter_mut().zip(value) {
            *a += w * v;
        }
    };
    let (w, h) = (size.w as i32, size.h as i32);
    if x0 >= 0 && y0 >= 0 && x0 + 1 < w && y0 + 1 < h {
        let i = y0 as usize * size.w + x0 as usize;
        let (top, bottom) = acc[i..].split_at_mut(size.w);
        add(&mut top[0], weights[0]);
        add(&mut top[1], weights[1]);
        add(&mut bottom[0], weights[2]);
        add(&mut bottom[1], weights[3]);
        return;
    }
    for (k, weight) in weights.into_iter().enumerate() {
        let (tx, ty) = (x0 + (k & 1) as i32, y0 + (k >> 1) as i32);
        if tx >= 0 && ty >= 0 && tx < w && ty < h {
            add(&mut acc[ty as usize * size.w + tx as usize], weight);
        }
    }
}

fn mean(v: &[f32]) -> f32 {
    (v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64) as f32
}

/// The hole filling of ProjectFlow. `flow` holds values where `known`; on return every pixel is
/// known and pixels that were known are untouched. Each pass sets every hole that has a known
/// pixel in its `k × k` window to the Gaussian-weighted mean of those known pixels, all at
/// once. If no pixel is known at all, holes take the value `fallback` gives.
///
/// A hole gains its first known neighbour in pass `ceil(d / r)`, with `d` its Chebyshev
/// distance to the initially known pixels and `r = k / 2`, so holes are bucketed by that
/// distance and each is visited in its pass only; the window sums are separable (row sums
/// first, computed once per pass where needed).
pub fn fill_holes(
    flow: &mut Flow,
    known: &mut [bool],
    size: Size,
    fill: &HoleFillParams,
    fallback: impl FnOnce() -> [f32; 2],
) {
    if known.iter().all(|&k| k) {
        return;
    }
    if !known.iter().any(|&k| k) {
        let [fx, fy] = fallback();
        flow.x.fill(fx);
        flow.y.fill(fy);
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
    // Holes are visited column by column, so each column's row sums are computed once per
    // pass and kept in a small per-row cache, stamped with the column visit they belong to.
    let mut column_sums = vec![[0.0f32; 3]; size.h];
    let mut column_stamp = vec![0u32; size.h];
    let mut visit = 0u32;
    let mut updates: Vec<(usize, [f32; 3])> = Vec::new();
    for holes in &passes {
        updates.clear();
        let mut column = usize::MAX;
        for &i in holes.iter() {
            let (x, y) = (i % size.w, i / size.w);
            if x != column {
                column = x;
                visit += 1;
            }
            let mut acc = [0.0f32; 3];
            for (t, &wy) in taps.iter().enumerate() {
                let Some(yy) = (y + t).checked_sub(r).filter(|&yy| yy < size.h) else { continue };
                if column_stamp[yy] != visit {
                    column_stamp[yy] = visit;
                    column_sums[yy] = row_sum(flow, known, size.w, &taps, r, yy * size.w + x);
                }
                for (a, s) in acc.iter_mut().zip(column_sums[yy]) {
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
        }
    }
}

/// The holes grouped by the pass that fills them: pass `p` (0-based) holds the holes at
/// Chebyshev distance `d` from the known pixels with `ceil(d / r) = p + 1`. The distance is
/// found by a breadth-first search over the holes only, in 8-neighbour steps, starting from the
/// holes next to a known pixel; it is exact for the Chebyshev metric because a shortest
/// Chebyshev path to the nearest known pixel runs through holes only.
fn holes_by_pass(known: &[bool], size: Size, r: usize) -> Vec<Vec<usize>> {
    let mut distance = vec![0u32; size.len()];
    let mut frontier: Vec<usize> = Vec::new();
    for i in (0..size.len()).filter(|&i| !known[i]) {
        let mut next_to_known = false;
        for_neighbours(size, i, |j| next_to_known |= known[j]);
        if next_to_known {
            distance[i] = 1;
            frontier.push(i);
        }
    }
    let mut passes: Vec<Vec<usize>> = Vec::new();
    let mut d = 1usize;
    while !frontier.is_empty() {
        let pass = d.div_ceil(r) - 1;
        if passes.len() <= pass {
            passes.push(Vec::new());
        }
        passes[pass].extend_from_slice(&frontier);
        let mut next = Vec::new();
        for &i in &frontier {
            for_neighbours(size, i, |j| {
                if !known[j] && distance[j] == 0 {
                    distance[j] = d as u32 + 1;
                    next.push(j);
                }
            });
        }
        frontier = next;
        d += 1;
    }
    for holes in &mut passes {
        sort_by_column(holes, size);
    }
    passes
}

/// Calls `visit` with every 8-neighbour of pixel `i` inside the image.
#[inline]
fn for_neighbours(size: Size, i: usize, mut visit: impl FnMut(usize)) {
    let (x, y) = (i % size.w, i / size.w);
    for ny in y.saturating_sub(1)..(y + 2).min(size.h) {
        for nx in x.saturating_sub(1)..(x + 2).min(size.w) {
            if (nx, ny) != (x, y) {
                visit(ny * size.w + nx);
            }
        }
    }
}

/// Groups pixel indices by column, columns left to right (a stable counting sort), which is
/// the visiting order [`fill_holes`] caches its row sums for.
fn sort_by_column(pixels: &mut [usize], size: Size) {
    let mut starts = vec![0usize; size.w + 1];
    for &i in pixels.iter() {
        starts[i % size.w + 1] += 1;
    }
    for x in 0..size.w {
        starts[x + 1] += starts[x];
    }
    let mut sorted = vec![0usize; pixels.len()];
    for &i in pixels.iter() {
        let slot = &mut starts[i % size.w];
        sorted[*slot] = i;
        *slot += 1;
    }
    pixels.copy_from_slice(&sorted);
}

/// The horizontal Gaussian sums of the known values around pixel `j` of rows of width `w`:
/// weighted x, weighted y, weight (branch-free: unknown pixels count with weight 0).
fn row_sum(flow: &Flow, known: &[bool], w: usize, taps: &[f32], r: usize, j: usize) -> [f32; 3] {
    let (x, row) = (j % w, j - j % w);
    let lo = x.saturating_sub(r);
    let hi = (x + r + 1).min(w);
    let taps = &taps[lo + r - x..][..hi - lo];
    let mut out = [0.0f32; 3];
    let (xs, ys, ks) = (&flow.x[row + lo..row + hi], &flow.y[row + lo..row + hi], &known[row + lo..row + hi]);
    for (((&t, &vx), &vy), &k) in taps.iter().zip(xs).zip(ys).zip(ks) {
        let m = t * f32::from(u8::from(k));
        out[0] += m * vx;
        out[1] += m * vy;
        out[2] += m;
    }
    out
}
