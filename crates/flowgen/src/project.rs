//! ProjectFlow(g): the flow on the target grid that points back, by normalized splatting,
//! with Gaussian hole filling.
//!
//! Every pixel p splats `−g(p)` to `p + g(p)` with bilinear weights; the result is the weighted
//! mean wherever any weight landed. Pixels that received nothing (holes) are filled by
//! repeatedly averaging the known pixels of their `k × k` Gaussian neighbourhood (normalized
//! convolution that writes only holes), until none is left.

use crate::grid::{floor_i32, Flow, Rect, Size};
use crate::recipe::HoleFillParams;

/// Reusable buffers of ProjectFlow and its hole filling, so that the layers of a sample do not
/// allocate (and page-fault) them again for every projection.
#[derive(Debug, Default)]
pub struct Scratch {
    /// Per projection, interleaved (Σ w·vx, Σ w·vy, Σ w, unused): one aligned group per tap.
    acc: [Vec<[f32; 4]>; 2],
    known: Vec<bool>,
    fill: FillScratch,
}

/// ProjectFlow of both signs of a layer's `f = f_{t→1}`, in one pass over `f`:
/// `[ProjectFlow(−f), ProjectFlow(f)]`, i.e. `[f_{0→t}, f_{1→t}]`. Each projection receives its
/// splats in pixel order, as if computed on its own.
///
/// Each projection is computed on its rectangle of `targets`: splats landing outside it are
/// dropped, hole filling treats it as the whole image, and the result is 0 outside it. With the
/// full frame for both ([`crate::grid::full_rect`]) this is ProjectFlow exactly.
pub fn project_both(
    field: &Flow,
    size: Size,
    targets: [Rect; 2],
    fill: &HoleFillParams,
    scratch: &mut Scratch,
) -> [Flow; 2] {
    for (acc, &target) in scratch.acc.iter_mut().zip(&targets) {
        acc.clear();
        acc.resize(rect_size(target).len(), [0.0; 4]);
    }
    let [back, forth] = &mut scratch.acc;
    let [back_rect, forth_rect] = targets.map(Target::new);
    for y in 0..size.h {
        let row = y * size.w..(y + 1) * size.w;
        for (x, (&fx, &fy)) in field.x[row.clone()].iter().zip(&field.y[row]).enumerate() {
            let (px, py) = (x as f32, y as f32);
            // g = −f: splat −g = f at p + g = p − f.
            splat(back, &back_rect, px - fx, py - fy, fx, fy);
            // g = f: splat −f at p + f.
            splat(forth, &forth_rect, px + fx, py + fy, -fx, -fy);
        }
    }
    // When nothing landed (every target outside the image), the mean of −g stands in for it.
    let mean_f = || [mean(&field.x), mean(&field.y)];
    let (acc, known, fill_scratch) = (&scratch.acc, &mut scratch.known, &mut scratch.fill);
    [0, 1].map(|k| {
        let (acc, target, mean_sign) = (&acc[k], targets[k], [1.0f32, -1.0][k]);
        let grid = rect_size(target);
        known.clear();
        known.extend(acc.iter().map(|a| a[2] > 0.0));
        let mean_of = |a: &[f32; 4], c: usize| if a[2] > 0.0 { a[c] / a[2] } else { 0.0 };
        let mut out =
            Flow { x: acc.iter().map(|a| mean_of(a, 0)).collect(), y: acc.iter().map(|a| mean_of(a, 1)).collect() };
        fill_holes(&mut out, known, grid, fill, fill_scratch, || mean_f().map(|m| mean_sign * m));
        if grid == size {
            return out;
        }
        let mut frame = Flow::zeros(size.len());
        let [x0, y0, x1, _] = target;
        for (r, y) in (0..grid.h).zip(y0..) {
            let (src, dest) = (r * grid.w..(r + 1) * grid.w, y * size.w + x0..y * size.w + x1);
            frame.x[dest.clone()].copy_from_slice(&out.x[src.clone()]);
            frame.y[dest].copy_from_slice(&out.y[src]);
        }
        frame
    })
}

/// The size of a rectangle.
fn rect_size([x0, y0, x1, y1]: Rect) -> Size {
    Size { w: x1.saturating_sub(x0), h: y1.saturating_sub(y0) }
}

/// A splat target rectangle, with its bounds in the forms the splat compares and indexes with.
struct Target {
    lo: [f32; 2],
    hi: [f32; 2],
    origin: [i32; 2],
    size: Size,
    w: i32,
    h: i32,
}

impl Target {
    fn new(rect: Rect) -> Target {
        let size = rect_size(rect);
        let [x0, y0, x1, y1] = rect;
        Target {
            lo: [x0 as f32 - 1.0, y0 as f32 - 1.0],
            hi: [x1 as f32, y1 as f32],
            origin: [x0 as i32, y0 as i32],
            size,
            w: size.w as i32,
            h: size.h as i32,
        }
    }
}

/// Adds `(vx, vy)` with bilinear weights at pixel-index position `(u, v)` into the accumulator
/// of `target`; taps outside the target are dropped.
#[inline(always)]
fn splat(acc: &mut [[f32; 4]], target: &Target, u: f32, v: f32, vx: f32, vy: f32) {
    // Far-away targets are dropped before the integer conversion (which saturates).
    if !(u > target.lo[0] && v > target.lo[1] && u < target.hi[0] && v < target.hi[1]) {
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
    let (x0, y0) = (x0 - target.origin[0], y0 - target.origin[1]);
    let (w, h) = (target.w, target.h);
    if x0 >= 0 && y0 >= 0 && x0 + 1 < w && y0 + 1 < h {
        let i = y0 as usize * target.size.w + x0 as usize;
        let (top, bottom) = acc[i..].split_at_mut(target.size.w);
        add(&mut top[0], weights[0]);
        add(&mut top[1], weights[1]);
        add(&mut bottom[0], weights[2]);
        add(&mut bottom[1], weights[3]);
        return;
    }
    for (k, weight) in weights.into_iter().enumerate() {
        let (tx, ty) = (x0 + (k & 1) as i32, y0 + (k >> 1) as i32);
        if tx >= 0 && ty >= 0 && tx < w && ty < h {
            add(&mut acc[ty as usize * target.size.w + tx as usize], weight);
        }
    }
}

fn mean(v: &[f32]) -> f32 {
    (v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64) as f32
}

/// Reusable buffers of [`fill_holes`].
#[derive(Debug, Default)]
pub struct FillScratch {
    /// Pixels already reached by the breadth-first search (known ones included).
    reached: Vec<bool>,
    /// The holes as `[x, y]`, in breadth-first order, then each pass sorted by column.
    holes: Vec<[u32; 2]>,
    /// End of each pass in `holes`.
    pass_ends: Vec<usize>,
    sorted: Vec<[u32; 2]>,
    column_starts: Vec<usize>,
    /// Per row, the row sums of the column being visited (lanes as in [`row_sum`]).
    column_sums: Vec<[f32; 4]>,
    column_stamp: Vec<u32>,
    updates: Vec<(usize, [f32; 3])>,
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
    scratch: &mut FillScratch,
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
    holes_by_pass(known, size, r, scratch);
    // Holes are visited column by column, so each column's row sums are computed once per
    // pass and kept in a small per-row cache, stamped with the column visit they belong to.
    let FillScratch { holes, pass_ends, column_sums, column_stamp, updates, .. } = scratch;
    column_sums.clear();
    column_sums.resize(size.h, [0.0; 4]);
    column_stamp.clear();
    column_stamp.resize(size.h, 0);
    let mut visit = 0u32;
    let mut start = 0;
    for &end in pass_ends.iter() {
        updates.clear();
        let mut column = usize::MAX;
        for &[x, y] in &holes[start..end] {
            let (x, y) = (x as usize, y as usize);
            if x != column {
                column = x;
                visit += 1;
            }
            // The taps whose rows lie inside the image: rows y + t − r in 0..h.
            let rows = r.saturating_sub(y)..(size.h + r - y).min(taps.len());
            for yy in rows.clone().map(|t| y + t - r) {
                if column_stamp[yy] != visit {
                    column_stamp[yy] = visit;
                    column_sums[yy] = row_sum(flow, known, size.w, &taps, r, x, yy);
                }
            }
            let sums = &column_sums[y + rows.start - r..y + rows.end - r];
            let (sx, sy, sw) = taps[rows].iter().zip(sums).fold((0.0f32, 0.0f32, 0.0f32), |(sx, sy, sw), (&wy, s)| {
                (sx + wy * s[0], sy + wy * s[1], sw + wy * s[2])
            });
            debug_assert!(sw > 0.0, "a hole of this pass has a known neighbour");
            updates.push((y * size.w + x, [sx, sy, sw]));
        }
        for &(i, [sx, sy, w]) in updates.iter() {
            flow.x[i] = sx / w;
            flow.y[i] = sy / w;
            known[i] = true;
        }
        start = end;
    }
}

/// The holes grouped by the pass that fills them, into `scratch.holes` and `scratch.pass_ends`:
/// pass `p` (0-based) holds the holes at Chebyshev distance `d` from the known pixels with
/// `ceil(d / r) = p + 1`. The distance is found by a breadth-first search over the holes only,
/// in 8-neighbour steps, starting from the holes next to a known pixel; it is exact for the
/// Chebyshev metric because a shortest Chebyshev path to the nearest known pixel runs through
/// holes only. The search visits the holes in increasing distance, so each pass is a contiguous
/// run of its order.
fn holes_by_pass(known: &[bool], size: Size, r: usize, scratch: &mut FillScratch) {
    let FillScratch { reached, holes, pass_ends, .. } = scratch;
    holes.clear();
    pass_ends.clear();
    for y in 0..size.h {
        for x in (0..size.w).filter(|&x| !known[y * size.w + x]) {
            let mut next_to_known = false;
            for_neighbours(size, x, y, |nx, ny| next_to_known |= known[ny * size.w + nx]);
            if next_to_known {
                holes.push([x as u32, y as u32]);
            }
        }
    }
    reached.clear();
    reached.extend_from_slice(known);
    for &[x, y] in holes.iter() {
        reached[y as usize * size.w + x as usize] = true;
    }
    // holes[start..] is the frontier at distance d.
    let (mut start, mut d) = (0, 1usize);
    while start < holes.len() {
        let end = holes.len();
        for k in start..end {
            let [x, y] = holes[k];
            for_neighbours(size, x as usize, y as usize, |nx, ny| {
                let reached = &mut reached[ny * size.w + nx];
                if !*reached {
                    *reached = true;
                    holes.push([nx as u32, ny as u32]);
                }
            });
        }
        if d % r == 0 || holes.len() == end {
            pass_ends.push(end);
        }
        (start, d) = (end, d + 1);
    }
    let mut start = 0;
    for &end in pass_ends.iter() {
        sort_by_column(&mut holes[start..end], size, &mut scratch.sorted, &mut scratch.column_starts);
        start = end;
    }
}

/// Calls `visit` with every 8-neighbour `(nx, ny)` of pixel `(x, y)` inside the image, rows
/// top to bottom, left to right.
#[inline(always)]
fn for_neighbours(size: Size, x: usize, y: usize, mut visit: impl FnMut(usize, usize)) {
    if x > 0 && y > 0 && x + 1 < size.w && y + 1 < size.h {
        // Away from the border: the eight fixed offsets, without range bounds.
        for (dx, dy) in [(0, 0), (1, 0), (2, 0), (0, 1), (2, 1), (0, 2), (1, 2), (2, 2)] {
            visit(x + dx - 1, y + dy - 1);
        }
        return;
    }
    for ny in y.saturating_sub(1)..(y + 2).min(size.h) {
        for nx in x.saturating_sub(1)..(x + 2).min(size.w) {
            if (nx, ny) != (x, y) {
                visit(nx, ny);
            }
        }
    }
}

/// Groups pixels by column, columns left to right (a stable counting sort), which is the
/// visiting order [`fill_holes`] caches its row sums for.
fn sort_by_column(pixels: &mut [[u32; 2]], size: Size, sorted: &mut Vec<[u32; 2]>, starts: &mut Vec<usize>) {
    starts.clear();
    starts.resize(size.w + 1, 0);
    for &[x, _] in pixels.iter() {
        starts[x as usize + 1] += 1;
    }
    for x in 0..size.w {
        starts[x + 1] += starts[x];
    }
    sorted.clear();
    sorted.resize(pixels.len(), [0, 0]);
    for &p in pixels.iter() {
        let slot = &mut starts[p[0] as usize];
        sorted[*slot] = p;
        *slot += 1;
    }
    pixels.copy_from_slice(sorted);
}

/// The horizontal Gaussian sums of the known values around pixel `(x, y)` of rows of width `w`:
/// weighted x, weighted y, weight, and an unused 0 lane (branch-free: unknown pixels count with
/// weight 0).
fn row_sum(flow: &Flow, known: &[bool], w: usize, taps: &[f32], r: usize, x: usize, y: usize) -> [f32; 4] {
    let row = y * w;
    let lo = x.saturating_sub(r);
    let hi = (x + r + 1).min(w);
    let taps = &taps[lo + r - x..][..hi - lo];
    let mut out = [0.0f32; 4];
    let (xs, ys, ks) = (&flow.x[row + lo..row + hi], &flow.y[row + lo..row + hi], &known[row + lo..row + hi]);
    for (((&t, &vx), &vy), &k) in taps.iter().zip(xs).zip(ys).zip(ks) {
        let m = t * f32::from(u8::from(k));
        out[0] += m * vx;
        out[1] += m * vy;
        out[2] += m;
    }
    out
}
