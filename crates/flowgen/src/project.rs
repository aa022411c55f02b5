//! ProjectFlow(g): the flow on the target grid that points back, by normalized splatting,
//! with Gaussian hole filling.
//!
//! Every pixel p splats `−g(p)` to `p + g(p)` with bilinear weights; the result is the weighted
//! mean wherever any weight landed. Pixels that received nothing (holes) are filled by
//! repeatedly averaging the known pixels of their `k × k` Gaussian neighbourhood (normalized
//! convolution that writes only holes), until none is left.

use crate::grid::{coord, floor_i32, full_rect, rect_is_empty, Flow, FlowPatch, Rect, Size};
use crate::recipe::HoleFillParams;
use std::ops::Range;

/// Reusable buffers of ProjectFlow and its hole filling, so that the layers of a sample do not
/// allocate (and page-fault) them again for every projection.
#[derive(Debug, Default)]
pub struct Scratch {
    /// The splat sums, interleaved (Σ w·vx, Σ w·vy, Σ w, unused): one aligned group per tap.
    /// The normalisation turns them in place into the known values that the hole filling sums.
    acc: Vec<[f32; 4]>,
    known: Vec<bool>,
    fill: FillScratch,
}

/// The margin around a needed rectangle that a projection is first computed on (see
/// [`project_both`]).
const FIRST_MARGIN: usize = 16;

/// ProjectFlow of both signs of a layer's `f = f_{t→1}`: `[ProjectFlow(−f), ProjectFlow(f)]`,
/// i.e. `[f_{0→t}, f_{1→t}]`, each on its rectangle of `need` only but exactly as computed on
/// the whole frame (an empty rectangle gives an empty patch). `range` is [`Flow::range`] of
/// `f`.
///
/// A projection is computed on its needed rectangle grown by a margin, as if that were the
/// whole image: splats landing outside it are dropped and the hole filling stays inside it.
/// Splat sums and normalisation are then exact everywhere inside, and the hole filling is
/// exact at a pixel filled in pass `p` if the pixel lies more than `p · r` (Chebyshev, `r`
/// half the kernel) from every frame pixel outside the rectangle, since each pass carries what
/// differs across the rectangle's border by at most `r` pixels. When a needed hole misses
/// that, the projection is computed again with the sides it missed by moved out that far, or
/// on a four times larger margin when the rectangle held no known pixel; on the whole frame
/// it is ProjectFlow itself.
pub fn project_both(
    field: &Flow,
    range: [[f32; 2]; 2],
    size: Size,
    need: [Rect; 2],
    fill: &HoleFillParams,
    scratch: &mut Scratch,
) -> [FlowPatch; 2] {
    [0, 1].map(|k| project(field, range, [-1.0, 1.0][k], size, need[k], fill, scratch))
}

/// ProjectFlow(`sign · f`) on the rectangle `need` (see [`project_both`]).
fn project(
    field: &Flow,
    range: [[f32; 2]; 2],
    sign: f32,
    size: Size,
    need: Rect,
    fill: &HoleFillParams,
    scratch: &mut Scratch,
) -> FlowPatch {
    if rect_is_empty(need) {
        return FlowPatch { rect: need, flow: Flow::zeros(0) };
    }
    let [[x, x_hi], [y, y_hi]] = range;
    if x == x_hi && y == y_hi {
        // A constant flow (a layer drawn with only its uniform component): every splat and
        // every hole-filling mean averages the one value −g, so ProjectFlow is −g exactly,
        // and the splats would only add rounding (`0.0 −` keeps a zero flow +0, as the splat
        // sums make it).
        let n = rect_size(need).len();
        let (vx, vy) = (0.0 - sign * x, 0.0 - sign * y);
        return FlowPatch { rect: need, flow: Flow { x: vec![vx; n], y: vec![vy; n] } };
    }
    project_splatted(field, range, sign, size, need, fill, scratch)
}

/// [`project`] by splatting and hole filling, for any flow.
fn project_splatted(
    field: &Flow,
    range: [[f32; 2]; 2],
    sign: f32,
    size: Size,
    need: Rect,
    fill: &HoleFillParams,
    scratch: &mut Scratch,
) -> FlowPatch {
    let r = (fill.kernel_size / 2) as usize;
    // Left, top, right, bottom.
    let mut margins = [FIRST_MARGIN; 4];
    loop {
        let target = grow(need, margins, size);
        let Scratch { acc, known, fill: fill_scratch } = &mut *scratch;
        splat_all(field, range, sign, size, target, acc);
        // When nothing landed (every target outside the image), the mean of −g stands in.
        let fallback = || [mean(&field.x), mean(&field.y)].map(|m| -sign * m);
        let (flow, from_known) = normalize_and_fill(acc, target, known, fill_scratch, fill, fallback);
        if target == full_rect(size) {
            return crop(flow, target, need);
        }
        if !from_known {
            margins = margins.map(|m| m.saturating_mul(4));
            continue;
        }
        match fill_shortfall(need, target, size, r, fill_scratch) {
            [0, 0, 0, 0] => return crop(flow, target, need),
            shortfall => margins = std::array::from_fn(|side| margins[side] + shortfall[side]),
        }
    }
}

/// Splats `g = sign · f` into `acc`, the accumulator of the rectangle `target` (cleared
/// first): every pixel p adds `−g(p)` at `p + g(p)`, in pixel order. Only the pixels whose
/// splat can land in `target` are visited, found from the range of `g`.
fn splat_all(field: &Flow, range: [[f32; 2]; 2], sign: f32, size: Size, target: Rect, acc: &mut Vec<[f32; 4]>) {
    acc.clear();
    acc.resize(rect_size(target).len(), [0.0; 4]);
    let target_splats = Target::new(target);
    // A splat at u lands in [t0, t1) when t0 − 1 < u < t1, so with u = p + g for g in
    // [g_lo, g_hi], p lies in (t0 − 1 − g_hi, t1 − g_lo); one pixel more covers rounding.
    let sources = |t0: usize, t1: usize, [lo, hi]: [f32; 2], n: usize| {
        let [g_lo, g_hi] = if sign > 0.0 { [lo, hi] } else { [-hi, -lo] };
        let clamp = |p: f64| p.clamp(0.0, n as f64) as usize;
        clamp((t0 as f64 - 2.0 - g_hi as f64).floor())..clamp((t1 as f64 + 1.0 - g_lo as f64).ceil() + 1.0)
    };
    let (columns, rows) =
        (sources(target[0], target[2], range[0], size.w), sources(target[1], target[3], range[1], size.h));
    // A slice, so that its start and length stay in registers across the splats' stores.
    let acc = acc.as_mut_slice();
    for y in rows {
        let row = y * size.w + columns.start..y * size.w + columns.end.max(columns.start);
        splat_row(acc, &target_splats, [&field.x[row.clone()], &field.y[row]], [columns.start, y], sign);
    }
}

/// Splats `g = sign · f` of the pixels of row `y` from column `x0` on, whose `f` is `row`
/// (`[x, y]` components), in pixel order. On x86-64 with AVX2 (detected at run time) eight
/// pixels' targets and weights at a time.
#[inline]
fn splat_row(acc: &mut [[f32; 4]], target: &Target, row: [&[f32]; 2], [x0, y]: [usize; 2], sign: f32) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present.
        let done = unsafe { splat_row_avx2(acc, target, row, [x0, y], sign) };
        splat_pixels(acc, target, [&row[0][done..], &row[1][done..]], [x0 + done, y], sign);
        return;
    }
    splat_pixels(acc, target, row, [x0, y], sign);
}

/// [`splat_row`] one pixel at a time.
#[inline(always)]
fn splat_pixels(acc: &mut [[f32; 4]], target: &Target, [fx, fy]: [&[f32]; 2], [x0, y]: [usize; 2], sign: f32) {
    for (x, (&fx, &fy)) in (x0..).zip(fx.iter().zip(fy)) {
        let (gx, gy) = (sign * fx, sign * fy);
        splat(acc, target, coord(x) + gx, coord(y) + gy, -gx, -gy);
    }
}

/// [`splat_pixels`] of the row's groups of eight pixels from its start, the targets and
/// weights of a group computed side by side (the same operations as [`splat`]), then added
/// pixel by pixel; returns how many pixels it splatted. Pixels whose four taps are not all
/// inside the target take [`splat`] itself.
///
/// # Safety
///
/// The CPU has AVX2. The loads and stores are bounds-checked.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn splat_row_avx2(
    acc: &mut [[f32; 4]],
    target: &Target,
    [fx, fy]: [&[f32]; 2],
    [x0, y]: [usize; 2],
    sign: f32,
) -> usize {
    use crate::grid::{load8 as load, store8, transpose8};
    use std::arch::x86_64::*;
    let store = |vector: __m256| {
        let mut lanes = [0.0f32; 8];
        store8(&mut lanes, 0, vector);
        lanes
    };
    let lanes = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let (zero, one, negative_zero) = (_mm256_set1_ps(0.0), _mm256_set1_ps(1.0), _mm256_set1_ps(-0.0));
    let [lo_x, lo_y, hi_x, hi_y] = [target.lo[0], target.lo[1], target.hi[0], target.hi[1]].map(|b| _mm256_set1_ps(b));
    // The four taps lie inside when x0 − origin is in 0..w − 1 (and likewise y).
    let [origin_x, origin_y] = target.origin.map(|o| _mm256_set1_epi32(o));
    let (last_x, last_y) = (_mm256_set1_epi32(target.w - 1), _mm256_set1_epi32(target.h - 1));
    let (minus_one, stride) = (_mm256_set1_epi32(-1), _mm256_set1_epi32(target.size.w as i32));
    let v_row = _mm256_set1_ps(coord(y));
    let mut k = 0;
    while k + 8 <= fx.len() {
        let (gx, gy) =
            (_mm256_mul_ps(_mm256_set1_ps(sign), load(fx, k)), _mm256_mul_ps(_mm256_set1_ps(sign), load(fy, k)));
        // Pixel indices below 2^24 are exact as floats, so `coord(x0 + k) + j` is `coord(x0 + k + j)`.
        let u = _mm256_add_ps(_mm256_add_ps(_mm256_set1_ps(coord(x0 + k)), lanes), gx);
        let v = _mm256_add_ps(v_row, gy);
        let inside = _mm256_and_ps(
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(u, lo_x), _mm256_cmp_ps::<_CMP_GT_OQ>(v, lo_y)),
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(u, hi_x), _mm256_cmp_ps::<_CMP_LT_OQ>(v, hi_y)),
        );
        let inside = _mm256_movemask_ps(inside) as u32;
        if inside == 0 {
            k += 8;
            continue;
        }
        // Inside the target the coordinates are small, and the floors are floor_i32's.
        let (floor_u, floor_v) = (_mm256_floor_ps(u), _mm256_floor_ps(v));
        let (ax, ay) = (_mm256_sub_ps(u, floor_u), _mm256_sub_ps(v, floor_v));
        let (bx, by) = (_mm256_sub_ps(one, ax), _mm256_sub_ps(one, ay));
        let weights =
            [_mm256_mul_ps(bx, by), _mm256_mul_ps(ax, by), _mm256_mul_ps(bx, ay), _mm256_mul_ps(ax, ay)].map(store);
        let cell_x = _mm256_sub_epi32(_mm256_cvtps_epi32(floor_u), origin_x);
        let cell_y = _mm256_sub_epi32(_mm256_cvtps_epi32(floor_v), origin_y);
        let all_taps = _mm256_and_si256(
            _mm256_and_si256(_mm256_cmpgt_epi32(cell_x, minus_one), _mm256_cmpgt_epi32(cell_y, minus_one)),
            _mm256_and_si256(_mm256_cmpgt_epi32(last_x, cell_x), _mm256_cmpgt_epi32(last_y, cell_y)),
        );
        let all_taps = _mm256_movemask_ps(_mm256_castsi256_ps(all_taps)) as u32 & inside;
        let mut cells = [0i32; 8];
        // SAFETY: the store writes the eight integers of `cells`.
        unsafe {
            _mm256_storeu_si256(cells.as_mut_ptr().cast(), _mm256_add_epi32(_mm256_mullo_epi32(cell_y, stride), cell_x))
        };
        // The splatted values −g, and per pixel the four lanes (−gx, −gy, 1, 0) it adds.
        let (vx, vy) = (_mm256_xor_ps(gx, negative_zero), _mm256_xor_ps(gy, negative_zero));
        let values = transpose8([vx, vy, one, zero, zero, zero, zero, zero]);
        let mut pixels = inside;
        while pixels != 0 {
            let j = pixels.trailing_zeros() as usize;
            pixels &= pixels - 1;
            if all_taps >> j & 1 == 0 {
                let [u, v, vx, vy] = [u, v, vx, vy].map(store).map(|lane| lane[j]);
                splat(acc, target, u, v, vx, vy);
                continue;
            }
            // `splat`'s four adds, with the value kept in a register: `add_weighted`, which
            // reads it from memory, made this function 10 % more instructions (2 samples:
            // 217 M against 237–249 M).
            let value = _mm256_castps256_ps128(values[j]);
            let add = |a: &mut [f32; 4], w: f32| {
                // SAFETY: the loads read the four floats of `a`, the store writes them.
                unsafe {
                    _mm_storeu_ps(
                        a.as_mut_ptr(),
                        _mm_add_ps(_mm_loadu_ps(a.as_ptr()), _mm_mul_ps(_mm_set1_ps(w), value)),
                    )
                };
            };
            let (top, bottom) = acc[cells[j] as usize..].split_at_mut(target.size.w);
            add(&mut top[0], weights[0][j]);
            add(&mut top[1], weights[1][j]);
            add(&mut bottom[0], weights[2][j]);
            add(&mut bottom[1], weights[3][j]);
        }
        k += 8;
    }
    k
}

/// The projection on `target` from its splat accumulator: the normalised values with every
/// hole filled, and whether the filling started from known pixels (not from `fallback`).
fn normalize_and_fill(
    acc: &mut [[f32; 4]],
    target: Rect,
    known: &mut Vec<bool>,
    fill_scratch: &mut FillScratch,
    fill: &HoleFillParams,
    fallback: impl FnOnce() -> [f32; 2],
) -> (Flow, bool) {
    let grid = rect_size(target);
    let mut out = Flow { x: Vec::with_capacity(grid.len()), y: Vec::with_capacity(grid.len()) };
    normalize(acc, grid.w, &mut out, known, &mut fill_scratch.holes);
    let from_known = fill_listed_holes(&mut out, acc, known, grid, fill, fill_scratch, fallback);
    (out, from_known)
}

/// How many pixels each side of `target` (left, top, right, bottom) falls short of making
/// the hole filling just done on it (as the whole image; holes and passes in `fill`) exact at
/// every hole inside `need`: all 0 when each such hole, filled in pass `p`, lies more than
/// `p · r` from the frame pixels outside `target` across every side inside the frame. Moving
/// the sides out by their shortfall makes it exact, as a larger rectangle holds the same holes
/// and fills each no later.
fn fill_shortfall(need: Rect, target: Rect, size: Size, r: usize, fill: &FillScratch) -> [usize; 4] {
    let [tx0, ty0, tx1, ty1] = target;
    let [nx0, ny0, nx1, ny1] = need;
    let open = [tx0 > 0, ty0 > 0, tx1 < size.w, ty1 < size.h];
    let (mut shortfall, mut start) = ([0; 4], 0);
    for (pass, &end) in fill.pass_ends.iter().enumerate() {
        let reach = (pass + 1) * r;
        for &[x, y] in &fill.holes[start..end] {
            let (fx, fy) = (tx0 + x as usize, ty0 + y as usize);
            if fx < nx0 || fx >= nx1 || fy < ny0 || fy >= ny1 {
                continue;
            }
            // Distance to the frame pixels across each side.
            let across = [x as usize + 1, y as usize + 1, tx1 - fx, ty1 - fy];
            for side in 0..4 {
                if open[side] {
                    shortfall[side] = shortfall[side].max((reach + 1).saturating_sub(across[side]));
                }
            }
        }
        start = end;
    }
    shortfall
}

/// The part `rect` of a flow computed on `target` (which holds it), moved to the front of the
/// flow's own planes: each row of the part starts no later in them than it did, so the rows
/// move in order without overwriting any still to move.
fn crop(mut flow: Flow, target: Rect, rect: Rect) -> FlowPatch {
    if rect == target {
        return FlowPatch { rect, flow };
    }
    let (w, [x0, y0, x1, y1]) = (rect_size(target).w, rect);
    let width = x1 - x0;
    for plane in [&mut flow.x, &mut flow.y] {
        for (k, y) in (y0..y1).enumerate() {
            let from = (y - target[1]) * w + x0 - target[0];
            plane.copy_within(from..from + width, k * width);
        }
        plane.truncate(rect_size(rect).len());
    }
    FlowPatch { rect, flow }
}

/// `rect` grown by `margins` (left, top, right, bottom), within the frame of `size`.
fn grow([x0, y0, x1, y1]: Rect, [left, top, right, bottom]: [usize; 4], size: Size) -> Rect {
    [
        x0.saturating_sub(left),
        y0.saturating_sub(top),
        x1.saturating_add(right).min(size.w),
        y1.saturating_add(bottom).min(size.h),
    ]
}

/// The normalisation of one projection's accumulator `acc` (rows of width `w`), in one pass:
/// `out` (empty on entry: rows are appended, not zeroed first) gets the weighted means where
/// any weight landed and `known` marks those pixels; the others (holes, set to 0) go to
/// `holes` in raster order, and `acc` becomes the known values as the hole filling sums them
/// ([`known_value`]).
fn normalize(acc: &mut [[f32; 4]], w: usize, out: &mut Flow, known: &mut Vec<bool>, holes: &mut Vec<[u32; 2]>) {
    known.clear();
    known.resize(acc.len(), false);
    holes.clear();
    if w == 0 {
        return;
    }
    for (y, (acc, known)) in acc.chunks_exact_mut(w).zip(known.chunks_exact_mut(w)).enumerate() {
        let mut row = NormalRow { acc, out: [&mut out.x, &mut out.y], known, y: y as u32 };
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present.
            done = unsafe { row.normalize_avx2(holes) };
        }
        row.normalize(done, holes);
    }
}

/// One row of [`normalize`]: the accumulator, the output planes (which the row is appended
/// to) and the known marks of row `y`.
struct NormalRow<'a> {
    acc: &'a mut [[f32; 4]],
    out: [&'a mut Vec<f32>; 2],
    known: &'a mut [bool],
    y: u32,
}

impl NormalRow<'_> {
    /// [`normalize`] of the row's pixels from `start` on, one at a time.
    fn normalize(&mut self, start: usize, holes: &mut Vec<[u32; 2]>) {
        for x in start..self.acc.len() {
            let a = &mut self.acc[x];
            let weight = a[2];
            if weight > 0.0 {
                let (vx, vy) = (a[0] / weight, a[1] / weight);
                self.out[0].push(vx);
                self.out[1].push(vy);
                self.known[x] = true;
                *a = known_value(vx, vy);
            } else {
                self.out[0].push(0.0);
                self.out[1].push(0.0);
                holes.push([x as u32, self.y]);
                *a = [0.0; 4];
            }
        }
    }

    /// [`NormalRow::normalize`] of the row's groups of eight pixels from its start, their
    /// sums transposed into lanes and divided side by side; returns how many it did.
    ///
    /// # Safety
    ///
    /// The CPU has AVX2. The loads and stores are bounds-checked.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn normalize_avx2(&mut self, holes: &mut Vec<[u32; 2]>) -> usize {
        use crate::grid::{store8, transpose4x2};
        use std::arch::x86_64::*;
        let (zero, one) = (_mm256_set1_ps(0.0), _mm256_set1_ps(1.0));
        let mut k = 0;
        while k + 8 <= self.acc.len() {
            let cells: &mut [[f32; 4]; 8] = (&mut self.acc[k..k + 8]).try_into().expect("8 cells");
            // Cells j and j + 4 side by side, so that the in-lane transpose below gives the
            // eight pixels in order.
            // SAFETY: each load reads the four floats of a cell.
            let pairs: [__m256; 4] = std::array::from_fn(|j| unsafe {
                _mm256_setr_m128(_mm_loadu_ps(cells[j].as_ptr()), _mm_loadu_ps(cells[j + 4].as_ptr()))
            });
            let [sum_x, sum_y, weight, _] = transpose4x2(pairs);
            let known = _mm256_cmp_ps::<_CMP_GT_OQ>(weight, zero);
            // Holes divide by zero here, and the mask then clears what they got.
            let vx = _mm256_and_ps(known, _mm256_div_ps(sum_x, weight));
            let vy = _mm256_and_ps(known, _mm256_div_ps(sum_y, weight));
            for (plane, v) in self.out.iter_mut().zip([vx, vy]) {
                let mut lanes = [0.0; 8];
                store8(&mut lanes, 0, v);
                plane.extend_from_slice(&lanes);
            }
            let values = transpose4x2([vx, vy, _mm256_and_ps(known, one), zero]);
            for (j, pair) in values.into_iter().enumerate() {
                // SAFETY: each store writes the four floats of a cell.
                unsafe {
                    _mm_storeu_ps(cells[j].as_mut_ptr(), _mm256_castps256_ps128(pair));
                    _mm_storeu_ps(cells[j + 4].as_mut_ptr(), _mm256_extractf128_ps::<1>(pair));
                }
            }
            let bits = _mm256_movemask_ps(known) as u32;
            for (j, known) in self.known[k..k + 8].iter_mut().enumerate() {
                *known = bits >> j & 1 != 0;
            }
            let mut hole_bits = !bits & 0xff;
            while hole_bits != 0 {
                holes.push([(k + hole_bits.trailing_zeros() as usize) as u32, self.y]);
                hole_bits &= hole_bits - 1;
            }
            k += 8;
        }
        k
    }
}

/// A known pixel as the window sums of the hole filling take it: value, value, weight 1 and an
/// unused 0 lane, so that a tap weight times it is one vector multiply (holes are all zeros).
#[inline]
fn known_value(vx: f32, vy: f32) -> [f32; 4] {
    [vx, vy, 1.0, 0.0]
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
    // Four lanes (the last unused) so that each tap is one vector multiply and add.
    let value = [vx, vy, 1.0, 0.0];
    let add = |a: &mut [f32; 4], w: f32| add_weighted(a, w, &value);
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

/// `a += w · value`, lane by lane: on x86-64 as one SSE2 multiply and add, which the compiler
/// does not reliably make of the plain loop below (it splits the lanes).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn add_weighted(a: &mut [f32; 4], w: f32, value: &[f32; 4]) {
    use std::arch::x86_64::{_mm_add_ps, _mm_loadu_ps, _mm_mul_ps, _mm_set1_ps, _mm_storeu_ps};
    // SAFETY: SSE2 is part of the x86-64 baseline; the loads read the four floats of `a` and
    // `value`, the store writes the four of `a`.
    unsafe {
        let product = _mm_mul_ps(_mm_set1_ps(w), _mm_loadu_ps(value.as_ptr()));
        _mm_storeu_ps(a.as_mut_ptr(), _mm_add_ps(_mm_loadu_ps(a.as_ptr()), product));
    }
}

/// `a += w · value`, lane by lane.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn add_weighted(a: &mut [f32; 4], w: f32, value: &[f32; 4]) {
    for (a, v) in a.iter_mut().zip(value) {
        *a += w * v;
    }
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

fn mean(v: &[f32]) -> f32 {
    (v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64) as f32
}

/// Reusable buffers of [`fill_holes`].
#[derive(Debug, Default)]
pub struct FillScratch {
    /// The known values as the window sums take them ([`known_value`]), for [`fill_holes`]
    /// (ProjectFlow passes its accumulator instead).
    values: Vec<[f32; 4]>,
    /// The holes as `[x, y]`: first all of them in raster order, then in breadth-first order,
    /// each pass sorted by column.
    holes: Vec<[u32; 2]>,
    /// End of each pass in `holes`.
    pass_ends: Vec<usize>,
    sorted: Vec<[u32; 2]>,
    column_starts: Vec<usize>,
    /// Per row, the row sums of the column being visited (lanes as in [`row_sums`]).
    column_sums: Vec<[f32; 4]>,
    /// A bit per row: the rows whose sums the column being visited needs, as its holes'
    /// windows are collected (all clear between visits).
    needed_bits: Vec<u64>,
    /// Those rows, in increasing order.
    needed_rows: Vec<usize>,
    updates: Vec<(usize, [f32; 4])>,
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
    let mut values = std::mem::take(&mut scratch.values);
    values.clear();
    scratch.holes.clear();
    for (i, &k) in known.iter().enumerate() {
        values.push(if k { known_value(flow.x[i], flow.y[i]) } else { [0.0; 4] });
        if !k {
            scratch.holes.push([(i % size.w) as u32, (i / size.w) as u32]);
        }
    }
    fill_listed_holes(flow, &mut values, known, size, fill, scratch, fallback);
    scratch.values = values;
}

/// [`fill_holes`] with the known values already in `values` (as [`known_value`], zeros at
/// holes; updated as holes are filled) and the holes in `scratch.holes` in raster order.
/// Leaves the holes grouped by pass in `scratch` and returns whether any pixel was known
/// (else `fallback` filled them all).
fn fill_listed_holes(
    flow: &mut Flow,
    values: &mut [[f32; 4]],
    known: &mut [bool],
    size: Size,
    fill: &HoleFillParams,
    scratch: &mut FillScratch,
    fallback: impl FnOnce() -> [f32; 2],
) -> bool {
    if scratch.holes.is_empty() {
        scratch.pass_ends.clear();
        return true;
    }
    if scratch.holes.len() == size.len() {
        let [fx, fy] = fallback();
        flow.x.fill(fx);
        flow.y.fill(fy);
        known.fill(true);
        return false;
    }
    let r = (fill.kernel_size / 2) as usize;
    let taps: Vec<f32> = (0..fill.kernel_size)
        .map(|i| {
            let d = i as f64 - r as f64;
            (-(d * d) / (2.0 * fill.sigma * fill.sigma)).exp() as f32
        })
        .collect();
    holes_by_pass(known, size, r, scratch);
    // Holes are visited column by column: per column, the row sums its holes need are computed
    // once, several rows at a time, into a per-row cache.
    let FillScratch { holes, pass_ends, column_sums, needed_bits, needed_rows, updates, .. } = scratch;
    column_sums.clear();
    column_sums.resize(size.h, [0.0; 4]);
    needed_bits.clear();
    needed_bits.resize(size.h.div_ceil(64), 0);
    let mut start = 0;
    // The taps whose rows lie inside the image for a hole in row y: rows y + t − r in 0..h.
    let tap_rows = |y: usize| r.saturating_sub(y)..(size.h + r - y).min(taps.len());
    for &end in pass_ends.iter() {
        updates.clear();
        for column in holes[start..end].chunk_by(|a, b| a[0] == b[0]) {
            let x = column[0][0] as usize;
            // The union of the holes' windows, as bit ranges (the holes of a pass are in no
            // order along the column), then read off in order.
            let (mut first, mut last) = (usize::MAX, 0);
            for &[_, y] in column {
                let (y, taps) = (y as usize, tap_rows(y as usize));
                let rows = y + taps.start - r..y + taps.end - r;
                (first, last) = (first.min(rows.start), last.max(rows.end));
                set_bits(needed_bits, rows);
            }
            needed_rows.clear();
            let words = first / 64..last.div_ceil(64);
            for (word, bits) in words.clone().zip(&mut needed_bits[words]) {
                let mut bits = std::mem::take(bits);
                while bits != 0 {
                    needed_rows.push(word * 64 + bits.trailing_zeros() as usize);
                    bits &= bits - 1;
                }
            }
            row_sums(values, size.w, &taps, r, x, needed_rows, column_sums);
            for &[_, y] in column {
                let (y, rows) = (y as usize, tap_rows(y as usize));
                let sums = &column_sums[y + rows.start - r..y + rows.end - r];
                let sum = taps[rows].iter().zip(sums).fold([0.0f32; 4], |mut sum, (&wy, s)| {
                    for (sum, s) in sum.iter_mut().zip(s) {
                        *sum += wy * s;
                    }
                    sum
                });
                debug_assert!(sum[2] > 0.0, "a hole of this pass has a known neighbour");
                updates.push((y * size.w + x, sum));
            }
        }
        for &(i, [sx, sy, w, _]) in updates.iter() {
            (flow.x[i], flow.y[i]) = (sx / w, sy / w);
            values[i] = known_value(flow.x[i], flow.y[i]);
        }
        start = end;
    }
    true
}

/// Sets the bits `range` of the bit set `bits` (bit `i` is bit `i % 64` of word `i / 64`).
fn set_bits(bits: &mut [u64], range: Range<usize>) {
    let (mut lo, hi) = (range.start, range.end);
    while lo < hi {
        let (word, bit) = (lo / 64, lo % 64);
        let n = (hi - lo).min(64 - bit);
        bits[word] |= (u64::MAX >> (64 - n)) << bit;
        lo += n;
    }
}

/// The holes grouped by the pass that fills them, from `scratch.holes` (all holes, raster
/// order) into `scratch.holes` and `scratch.pass_ends`: pass `p` (0-based) holds the holes at
/// Chebyshev distance `d` from the known pixels with `ceil(d / r) = p + 1`. The distance is
/// found by a breadth-first search over the holes only, in 8-neighbour steps, starting from the
/// holes next to a known pixel; it is exact for the Chebyshev metric because a shortest
/// Chebyshev path to the nearest known pixel runs through holes only. The search visits the
/// holes in increasing distance, so each pass is a contiguous run of its order. `known` serves
/// as the set of pixels reached and ends all true.
fn holes_by_pass(known: &mut [bool], size: Size, r: usize, scratch: &mut FillScratch) {
    let FillScratch { holes, pass_ends, .. } = scratch;
    pass_ends.clear();
    // The holes next to a known pixel, kept in raster order at the front.
    let mut seeds = 0;
    for k in 0..holes.len() {
        let [x, y] = holes[k];
        let mut next_to_known = false;
        for_neighbours(size, x as usize, y as usize, |nx, ny| next_to_known |= known[ny * size.w + nx]);
        if next_to_known {
            holes[seeds] = [x, y];
            seeds += 1;
        }
    }
    holes.truncate(seeds);
    for &[x, y] in holes.iter() {
        known[y as usize * size.w + x as usize] = true;
    }
    let reached = known;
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
    sorted.clear();
    sorted.resize(pixels.len(), [0, 0]);
    // Slices, so that their starts and lengths stay in registers across the stores.
    let (starts, sorted) = (starts.as_mut_slice(), sorted.as_mut_slice());
    for &[x, _] in pixels.iter() {
        starts[x as usize + 1] += 1;
    }
    for x in 0..size.w {
        starts[x + 1] += starts[x];
    }
    for &p in pixels.iter() {
        let slot = &mut starts[p[0] as usize];
        sorted[*slot] = p;
        *slot += 1;
    }
    pixels.copy_from_slice(sorted);
}

/// The horizontal Gaussian sums of the known values around pixel `(x, y)` of rows of width `w`,
/// for every `y` of `rows`, into `sums[y]`: weighted x, weighted y, weight, and an unused 0 lane
/// (holes are zeros, so they add nothing). Four rows are summed side by side, each in tap
/// order, so that their chains of additions overlap instead of waiting on each other.
fn row_sums(values: &[[f32; 4]], w: usize, taps: &[f32], r: usize, x: usize, rows: &[usize], sums: &mut [[f32; 4]]) {
    let lo = x.saturating_sub(r);
    let hi = (x + r + 1).min(w);
    let taps = &taps[lo + r - x..][..hi - lo];
    let row = |y: usize| &values[y * w + lo..y * w + hi];
    let mut quads = rows.chunks_exact(4);
    for quad in &mut quads {
        let cells = [row(quad[0]), row(quad[1]), row(quad[2]), row(quad[3])];
        let mut out = [[0.0f32; 4]; 4];
        for (k, &t) in taps.iter().enumerate() {
            for (out, cells) in out.iter_mut().zip(&cells) {
                for (out, v) in out.iter_mut().zip(&cells[k]) {
                    *out += t * v;
                }
            }
        }
        for (&y, out) in quad.iter().zip(out) {
            sums[y] = out;
        }
    }
    for &y in quads.remainder() {
        let mut out = [0.0f32; 4];
        for (&t, v) in taps.iter().zip(row(y)) {
            for (out, v) in out.iter_mut().zip(v) {
                *out += t * v;
            }
        }
        sums[y] = out;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recipe::Recipe;

    /// The vector path of [`splat_row`] (where the CPU has it) adds the same bits as the
    /// pixel-by-pixel one, for splats inside, across and outside the target's border and rows
    /// that do not fill a group.
    #[test]
    fn the_splat_row_paths_agree() {
        let mut rng = crate::dist::sample_rng(3, 1);
        let target = Target::new([5, 4, 37, 29]);
        for (width, spread) in [(1, 3.0), (7, 3.0), (8, 0.5), (45, 6.0), (64, 40.0), (100, 1e3)] {
            for sign in [-1.0, 1.0] {
                let mut draw =
                    || (0..width).map(|_| crate::dist::uniform(&mut rng, -spread, spread) as f32).collect::<Vec<_>>();
                let (fx, fy) = (draw(), draw());
                let (mut fast, mut plain) = (vec![[0.0; 4]; 32 * 25], vec![[0.0; 4]; 32 * 25]);
                for y in [3, 10, 28] {
                    splat_row(&mut fast, &target, [&fx, &fy], [2, y], sign);
                    splat_pixels(&mut plain, &target, [&fx, &fy], [2, y], sign);
                }
                let bits = |acc: &[[f32; 4]]| acc.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fast), bits(&plain), "width {width}, spread {spread}, sign {sign}");
                assert!(width < 8 || spread > 100.0 || plain.iter().any(|a| a[2] > 0.0), "nothing landed");
            }
        }
    }

    /// [`normalize`] (with its vector path where the CPU has it) gives the bits, marks and
    /// holes that the pixel-by-pixel row normalisation gives.
    #[test]
    fn the_normalize_paths_agree() {
        let mut rng = crate::dist::sample_rng(5, 2);
        for (w, h) in [(1, 3), (7, 2), (8, 1), (21, 5), (64, 3)] {
            let acc: Vec<[f32; 4]> = (0..w * h)
                .map(|_| {
                    let mut u = || crate::dist::uniform(&mut rng, -40.0, 40.0) as f32;
                    let weight = u();
                    [u(), u(), if weight < 0.0 { 0.0 } else { weight / 10.0 }, 0.0]
                })
                .collect();
            let (mut fast_acc, mut fast_out, mut fast_known, mut fast_holes) =
                (acc.clone(), Flow::zeros(0), Vec::new(), Vec::new());
            normalize(&mut fast_acc, w, &mut fast_out, &mut fast_known, &mut fast_holes);
            let (mut plain_acc, mut plain_out, mut plain_known, mut plain_holes) =
                (acc, Flow::zeros(0), vec![false; w * h], Vec::new());
            for (y, (acc, known)) in plain_acc.chunks_exact_mut(w).zip(plain_known.chunks_exact_mut(w)).enumerate() {
                let out = [&mut plain_out.x, &mut plain_out.y];
                NormalRow { acc, out, known, y: y as u32 }.normalize(0, &mut plain_holes);
            }
            let bits = |v: &[f32]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(fast_acc.as_flattened()), bits(plain_acc.as_flattened()), "{w}×{h}");
            assert_eq!((bits(&fast_out.x), bits(&fast_out.y)), (bits(&plain_out.x), bits(&plain_out.y)), "{w}×{h}");
            assert_eq!((fast_known, fast_holes), (plain_known, plain_holes), "{w}×{h}");
        }
    }

    /// The splatting path, which constant flows skip, still inverts them up to rounding.
    #[test]
    fn splatting_a_constant_flow_gives_the_constant_up_to_rounding() {
        let size = Size { w: 40, h: 30 };
        let fill = Recipe::default().hole_fill;
        for c in [[0.0, 0.0], [3.0, -2.0], [0.37, 0.81], [-12.5, 7.25], [39.9, 0.0], [1000.0, -800.0], [-1e6, 1e6]] {
            let field = Flow { x: vec![c[0]; size.len()], y: vec![c[1]; size.len()] };
            for sign in [-1.0, 1.0] {
                let projected = project_splatted(
                    &field,
                    field.range(),
                    sign,
                    size,
                    full_rect(size),
                    &fill,
                    &mut Scratch::default(),
                );
                let shortcut =
                    project(&field, field.range(), sign, size, full_rect(size), &fill, &mut Scratch::default());
                let tolerance = 1e-4 * (1.0 + c[0].abs().max(c[1].abs()));
                for i in 0..size.len() {
                    let (x, y) = (projected.flow.x[i], projected.flow.y[i]);
                    assert!(
                        (x - shortcut.flow.x[i]).abs().max((y - shortcut.flow.y[i]).abs()) <= tolerance,
                        "flow {c:?}, sign {sign}: pixel {i} splatted to ({x}, {y})"
                    );
                }
            }
        }
    }
}
