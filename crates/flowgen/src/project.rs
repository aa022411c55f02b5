//! ProjectFlow(g): the flow on the target grid that points back, by normalized splatting,
//! with Gaussian hole filling.
//!
//! Every pixel p splats `−g(p)` to `p + g(p)` with bilinear weights; the result is the weighted
//! mean wherever any weight landed. Pixels that received nothing (holes) are filled by
//! repeatedly averaging the known pixels of their `k × k` Gaussian neighbourhood (normalized
//! convolution that writes only holes), until none is left.

use crate::grid::{floor_i32, Flow, Size};
use crate::recipe::HoleFillParams;

/// ProjectFlow(g) for `g = sign · field` on a grid of `size` (`sign` is 1 or −1, so that
/// `ProjectFlow(−f)` needs no negated copy of `f`).
pub fn project(field: &Flow, sign: f32, size: Size, fill: &HoleFillParams) -> Flow {
    let n = size.len();
    // Interleaved (Σ w·vx, Σ w·vy, Σ w): one cache line per tap.
    let mut acc = vec![[0.0f32; 3]; n];
    for y in 0..size.h {
        for x in 0..size.w {
            let i = y * size.w + x;
            let (gx, gy) = (sign * field.x[i], sign * field.y[i]);
            splat(&mut acc, size, x as f32 + gx, y as f32 + gy, -gx, -gy);
        }
    }
    let mut out = Flow::zeros(n);
    let mut known = vec![false; n];
    for (i, &[sx, sy, w]) in acc.iter().enumerate() {
        if w > 0.0 {
            out.x[i] = sx / w;
            out.y[i] = sy / w;
            known[i] = true;
        }
    }
    // When nothing landed (every target outside the image), the mean of −g stands in for it.
    let fallback = [-sign * mean(&field.x), -sign * mean(&field.y)];
    fill_holes(&mut out, &mut known, size, fill, fallback);
    out
}

/// Adds `(vx, vy)` with bilinear weights at pixel-index position `(u, v)`; taps outside are dropped.
#[inline]
fn splat(acc: &mut [[f32; 3]], size: Size, u: f32, v: f32, vx: f32, vy: f32) {
    // Far-away targets are dropped before the integer conversion (which saturates).
    if !(u > -1.0 && v > -1.0 && u < size.w as f32 && v < size.h as f32) {
        return;
    }
    let (x0, y0) = (floor_i32(u), floor_i32(v));
    let (ax, ay) = (u - x0 as f32, v - y0 as f32);
    let weights = [(1.0 - ax) * (1.0 - ay), ax * (1.0 - ay), (1.0 - ax) * ay, ax * ay];
    let add = |a: &mut [f32; 3], w: f32| {
        a[0] += w * vx;
        a[1] += w * vy;
        a[2] += w;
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
/// Chebyshev distance `d` from the known pixels with `ceil(d / r) = p + 1`. The distance is
/// found by a breadth-first search over the holes only, in 8-neighbour steps, starting from the
/// holes next to a known pixel; it is exact for the Chebyshev metric because a shortest
/// Chebyshev path to the nearest known pixel runs through holes only.
fn holes_by_pass(known: &[bool], size: Size, r: usize) -> Vec<Vec<usize>> {
    let (w, h) = (size.w as i64, size.h as i64);
    let neighbours = |i: usize| {
        let (x, y) = ((i % size.w) as i64, (i / size.w) as i64);
        (-1..=1i64)
            .flat_map(move |dy| (-1..=1i64).map(move |dx| (x + dx, y + dy)))
            .filter(move |&(nx, ny)| (nx, ny) != (x, y) && nx >= 0 && ny >= 0 && nx < w && ny < h)
            .map(move |(nx, ny)| ny as usize * size.w + nx as usize)
    };
    let mut distance = vec![0u32; size.len()];
    let mut frontier: Vec<usize> = (0..size.len()).filter(|&i| !known[i] && neighbours(i).any(|j| known[j])).collect();
    for &i in &frontier {
        distance[i] = 1;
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
            for j in neighbours(i) {
                if !known[j] && distance[j] == 0 {
                    distance[j] = d as u32 + 1;
                    next.push(j);
                }
            }
        }
        frontier = next;
        d += 1;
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
