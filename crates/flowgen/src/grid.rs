//! Pixel grids: sizes, flow fields and bilinear sampling with edge clamping.
//!
//! Pixel (x, y) covers [x, x+1) × [y, y+1) with its centre at (x+0.5, y+0.5), row 0 at the
//! top. Sampling works in pixel-index coordinates (centres at integers), so `X(p + f(p))` for
//! pixel (x, y) is the sample at (x + f.x, y + f.y).

/// Parses a command line's `WIDTHxHEIGHT` (`x`, `X` or `×`; each side 1 to 65536): the one
/// parser behind `--resolution` of every quintet command (the root crate's and flowgen's).
/// `example` is the command's own default, shown in the error messages.
pub fn parse_resolution(text: &str, example: &str) -> Result<(u32, u32), String> {
    let (w, h) =
        text.split_once(['x', 'X', '×']).ok_or_else(|| format!("`{text}` is not WIDTHxHEIGHT, e.g. {example}"))?;
    let parse = |s: &str| s.trim().parse::<u32>().ok().filter(|&v| (1..=65536).contains(&v));
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("`{text}`: width and height must be whole numbers from 1 to 65536, e.g. {example}")),
    }
}

/// Width and height of an image in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    pub w: usize,
    pub h: usize,
}

impl Size {
    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.w * self.h
    }

    /// Whether the grid has no pixel.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A pixel rectangle `[x0, x1) × [y0, y1)` written `[x0, y0, x1, y1]`; empty when `x0 >= x1`
/// or `y0 >= y1`.
pub type Rect = [usize; 4];

/// Whether a rectangle holds no pixel.
pub fn rect_is_empty([x0, y0, x1, y1]: Rect) -> bool {
    x0 >= x1 || y0 >= y1
}

/// The rectangle of a whole image of `size`.
pub fn full_rect(size: Size) -> Rect {
    [0, 0, size.w, size.h]
}

/// A flow field in pixels: per-pixel displacement, row-major planes.
#[derive(Debug, Clone, PartialEq)]
pub struct Flow {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
}

impl Flow {
    /// A field of `n` zero vectors.
    pub fn zeros(n: usize) -> Flow {
        Flow { x: vec![0.0; n], y: vec![0.0; n] }
    }

    /// The `[smallest, largest]` of the x components and of the y components.
    pub fn range(&self) -> [[f32; 2]; 2] {
        [value_range(&self.x), value_range(&self.y)]
    }
}

/// A coverage plane of a frame (alpha in [0, 1]) with the bounding rectangle of its non-zeros.
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    pub alpha: Vec<f32>,
    pub bounds: Rect,
}

impl Mask {
    /// The mask `alpha` of a frame of `size`.
    pub fn new(alpha: Vec<f32>, size: Size) -> Mask {
        Mask::within(alpha, size, full_rect(size))
    }

    /// The mask `alpha` of a frame of `size` that is 0 outside `rect`.
    pub fn within(alpha: Vec<f32>, size: Size, rect: Rect) -> Mask {
        let bounds = nonzero_bounds(&alpha, size, rect);
        Mask { alpha, bounds }
    }

    /// The mask's storage with its non-zeros (those within `bounds`) set to zero, for the next
    /// mask of a frame of `size` to be rasterized into.
    pub fn cleared(self, size: Size) -> Vec<f32> {
        let Mask { mut alpha, bounds: [x0, y0, x1, y1] } = self;
        for y in y0..y1 {
            alpha[y * size.w + x0..y * size.w + x1].fill(0.0);
        }
        alpha
    }
}

/// A flow field known on a rectangle of a larger frame: `flow` holds the rectangle's rows.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowPatch {
    pub rect: Rect,
    pub flow: Flow,
}

impl FlowPatch {
    /// A field covering the whole frame of `size`.
    pub fn full(size: Size, flow: Flow) -> FlowPatch {
        debug_assert_eq!(flow.x.len(), size.len());
        FlowPatch { rect: full_rect(size), flow }
    }

    /// The `[x, y]` components at frame row `y`, frame columns `columns` (inside the rectangle).
    pub fn row(&self, y: usize, columns: std::ops::Range<usize>) -> [&[f32]; 2] {
        let [x0, y0, x1, _] = self.rect;
        debug_assert!(y >= y0 && columns.start >= x0 && columns.end <= x1, "row inside the patch");
        let start = (y - y0) * (x1 - x0) + columns.start - x0;
        let range = start..start + columns.len();
        [&self.flow.x[range.clone()], &self.flow.y[range]]
    }
}

/// The positions whose clamped bilinear sample in an image of `size` reads a pixel of `rect`
/// with a positive weight lie strictly inside these bounds, per axis `[lo, hi]` (raw
/// coordinates). Clamping maps far positions onto the edge pixels, so a side of `rect` at the
/// image's edge is no bound at all (infinite).
pub fn sample_reach(rect: Rect, size: Size) -> [[f32; 2]; 2] {
    let open = |lo: usize, hi: usize, n: usize| {
        [if lo == 0 { f32::NEG_INFINITY } else { lo as f32 - 1.0 }, if hi >= n { f32::INFINITY } else { hi as f32 }]
    };
    [open(rect[0], rect[2], size.w), open(rect[1], rect[3], size.h)]
}

/// A rectangle of a larger row-major plane that is sampled as an image of its own:
/// positions are clamped to the rectangle's edge pixels.
#[derive(Debug, Clone, Copy)]
pub struct Window {
    pub stride: usize,
    pub x0: usize,
    pub y0: usize,
    pub size: Size,
}

impl Window {
    /// The whole of a plane of `size`.
    pub fn full(size: Size) -> Window {
        Window { stride: size.w, x0: 0, y0: 0, size }
    }

    /// The four taps and weights of the bilinear sample at `(u, v)` (window pixel-index coordinates).
    #[inline]
    pub fn taps(&self, u: f32, v: f32) -> Taps {
        let (ix, fx, nx) = axis(u, self.size.w);
        let (iy, fy, ny) = axis(v, self.size.h);
        let i00 = (self.y0 + iy) * self.stride + self.x0 + ix;
        let i01 = i00 + ny * self.stride;
        Taps { i00, i10: i00 + nx, i01, i11: i01 + nx, fx, fy }
    }
}

/// `floor(v)` as an integer, for `|v| < 2^22` (every caller passes a coordinate within a few
/// image sizes of the image). Faster than `f32::floor`, a library call on baseline x86-64,
/// and than `as i32`, which saturates: adding `1.5 · 2^23` rounds `v` to the nearest integer,
/// which then sits in the low mantissa bits, and one comparison turns rounding into flooring.
#[inline]
pub fn floor_i32(v: f32) -> i32 {
    const MAGIC: f32 = 12_582_912.0; // 1.5 · 2^23
    debug_assert!(v.abs() < 4_194_304.0, "floor_i32({v}) is outside |v| < 2^22");
    let nearest = ((v + MAGIC).to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
    nearest - i32::from((nearest as f32) > v)
}

/// A pixel index as a coordinate, exact for any image size here (< 2^24). Through `u32`,
/// which converts in one instruction on x86-64 (`usize` does not).
#[inline(always)]
pub fn coord(i: usize) -> f32 {
    i as u32 as f32
}

/// Clamps a coordinate into `[0, n-1]` and splits it into cell, fraction and step to the next cell.
#[inline]
fn axis(u: f32, n: usize) -> (usize, f32, usize) {
    let u = u.clamp(0.0, (n - 1) as f32);
    // In [0, n − 1], so converting through u32 (one instruction each way) is exact.
    let cell = u as u32;
    let i = cell as usize;
    let step = usize::from(i + 1 < n);
    (i, u - cell as f32, step)
}

/// A bilinear sample position resolved to plane indices and weights.
#[derive(Debug, Clone, Copy)]
pub struct Taps {
    i00: usize,
    i10: usize,
    i01: usize,
    i11: usize,
    fx: f32,
    fy: f32,
}

impl Taps {
    /// The bilinear interpolation of `plane` at this position.
    #[inline]
    pub fn sample(&self, plane: &[f32]) -> f32 {
        self.mix([self.i00, self.i10, self.i01, self.i11].map(|i| plane[i]))
    }

    /// The bilinear interpolation of every channel of interleaved pixels (`out.len()` channels
    /// per pixel) into `out`; per channel the same arithmetic as [`Taps::sample`].
    #[inline]
    pub fn sample_pixels(&self, data: &[f32], out: &mut [f32]) {
        let n = out.len();
        let pixel = |i: usize| &data[i * n..][..n];
        let corners = [self.i00, self.i10, self.i01, self.i11].map(pixel);
        for (c, out) in out.iter_mut().enumerate() {
            *out = self.mix(corners.map(|p| p[c]));
        }
    }

    /// [`Taps::sample_pixels`] for pixels of exactly `N ≥ 4` channels: on x86-64 four channels
    /// at a time with SSE2 (the last group overlapping the one before when 4 does not divide
    /// `N`), which the compiler does not do on its own; the same arithmetic per channel.
    #[inline(always)]
    pub fn sample_pixel<const N: usize>(&self, data: &[f32]) -> [f32; N] {
        let pixel = |i: usize| -> &[f32; N] { data[i * N..][..N].try_into().expect("N channels") };
        let corners = [pixel(self.i00), pixel(self.i10), pixel(self.i01), pixel(self.i11)];
        let mut out = [0.0; N];
        let mut start = 0;
        while start < N {
            let group = start.min(N - 4)..start.min(N - 4) + 4;
            let taps = corners.map(|p| -> &[f32; 4] { p[group.clone()].try_into().expect("4 channels") });
            let into: &mut [f32; 4] = (&mut out[group]).try_into().expect("4 channels");
            self.mix4(taps, into);
            start += 4;
        }
        out
    }

    /// [`Taps::mix`] of four channels side by side.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn mix4(&self, [v00, v10, v01, v11]: [&[f32; 4]; 4], out: &mut [f32; 4]) {
        use std::arch::x86_64::{_mm_add_ps, _mm_loadu_ps, _mm_mul_ps, _mm_set1_ps, _mm_storeu_ps};
        // SAFETY: SSE2 is part of the x86-64 baseline; each load reads the four floats of its
        // array and the store writes the four of `out`.
        unsafe {
            let (fx, gx) = (_mm_set1_ps(self.fx), _mm_set1_ps(1.0 - self.fx));
            let (fy, gy) = (_mm_set1_ps(self.fy), _mm_set1_ps(1.0 - self.fy));
            let load = |v: &[f32; 4]| _mm_loadu_ps(v.as_ptr());
            let top = _mm_add_ps(_mm_mul_ps(load(v00), gx), _mm_mul_ps(load(v10), fx));
            let bottom = _mm_add_ps(_mm_mul_ps(load(v01), gx), _mm_mul_ps(load(v11), fx));
            _mm_storeu_ps(out.as_mut_ptr(), _mm_add_ps(_mm_mul_ps(top, gy), _mm_mul_ps(bottom, fy)));
        }
    }

    /// [`Taps::mix`] of four channels side by side.
    #[cfg(not(target_arch = "x86_64"))]
    #[inline(always)]
    fn mix4(&self, [v00, v10, v01, v11]: [&[f32; 4]; 4], out: &mut [f32; 4]) {
        for (c, out) in out.iter_mut().enumerate() {
            *out = self.mix([v00[c], v10[c], v01[c], v11[c]]);
        }
    }

    /// The bilinear blend of the values at the four taps `[00, 10, 01, 11]`.
    #[inline(always)]
    fn mix(&self, [v00, v10, v01, v11]: [f32; 4]) -> f32 {
        let top = v00 * (1.0 - self.fx) + v10 * self.fx;
        let bottom = v01 * (1.0 - self.fx) + v11 * self.fx;
        top * (1.0 - self.fy) + bottom * self.fy
    }

    /// The four plane indices the sample reads.
    pub fn indices(&self) -> [usize; 4] {
        [self.i00, self.i10, self.i01, self.i11]
    }
}

/// Backward warp `W_f(X)(p) = X(p + f(p))` of one plane, bilinear, clamped at the edges.
pub fn backwarp(src: &[f32], window: Window, flow: &Flow, size: Size) -> Vec<f32> {
    let mut out = vec![0.0; size.len()];
    for y in 0..size.h {
        for x in 0..size.w {
            let i = y * size.w + x;
            out[i] = window.taps(x as f32 + flow.x[i], y as f32 + flow.y[i]).sample(src);
        }
    }
    out
}

/// Row `y` of [`backwarp`] of a mask that is zero outside the pixel rectangle `bounds` (in
/// the window's coordinates), from column `x0` on, into `out`, given the row's flow `[x, y]`
/// components (as long as `out`): positions that cannot reach a non-zero pixel read 0 without
/// sampling, so the result equals the plain warp's, faster for small masks. Returns the range
/// of `out` from its first to its last positive value, if it has one.
pub fn backwarp_sparse_row(
    src: &[f32],
    window: Window,
    bounds: Rect,
    flow: [&[f32]; 2],
    [x0, y]: [usize; 2],
    out: &mut [f32],
) -> Option<std::ops::Range<usize>> {
    out.fill(0.0);
    if rect_is_empty(bounds) {
        return None;
    }
    debug_assert!(bounds[2] <= window.size.w && bounds[3] <= window.size.h, "bounds inside the window");
    let reach = sample_reach(bounds, window.size);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && window.fits_taps8(src.len()) {
        // SAFETY: AVX2 is present, and every index the function reads lies in `src`.
        return unsafe { backwarp_sparse_row_avx2(src, window, reach, flow, [x0, y], out) };
    }
    backwarp_sparse_row_portable(src, window, reach, flow, [x0, y], out)
}

/// [`backwarp_sparse_row`] pixel by pixel, on `out` zeroed, for sample positions that reach
/// a non-zero pixel strictly inside `reach` ([`sample_reach`] of the bounds).
fn backwarp_sparse_row_portable(
    src: &[f32],
    window: Window,
    [[u_lo, u_hi], [v_lo, v_hi]]: [[f32; 2]; 2],
    flow: [&[f32]; 2],
    [x0, y]: [usize; 2],
    out: &mut [f32],
) -> Option<std::ops::Range<usize>> {
    let reaches = |x: usize, fx: f32, fy: f32| {
        let (u, v) = (coord(x) + fx, coord(y) + fy);
        (u > u_lo) & (u < u_hi) & (v > v_lo) & (v < v_hi)
    };
    const CHUNK: usize = 16;
    let mut positive: Option<std::ops::Range<usize>> = None;
    let chunks = flow[0].chunks(CHUNK).zip(flow[1].chunks(CHUNK)).zip(out.chunks_mut(CHUNK));
    for (c, ((flow_x, flow_y), out)) in chunks.enumerate() {
        let x = x0 + c * CHUNK;
        let offsets = flow_x.iter().zip(flow_y);
        // A branch-free test of the whole chunk first: most chunks reach nothing.
        if !offsets.clone().enumerate().fold(false, |any, (k, (&fx, &fy))| any | reaches(x + k, fx, fy)) {
            continue;
        }
        for (k, ((&fx, &fy), out)) in offsets.zip(out).enumerate() {
            if reaches(x + k, fx, fy) {
                *out = window.taps(coord(x + k) + fx, coord(y) + fy).sample(src);
                if *out > 0.0 {
                    let i = c * CHUNK + k;
                    positive = Some(positive.map_or(i, |p| p.start)..i + 1);
                }
            }
        }
    }
    positive
}

/// [`Window::taps`] of eight positions at once: the plane index of each top-left tap, the
/// steps to the tap on the right and the one below (0 at the window's last column and row),
/// and the fractions with their complements (`1 − f`), computed as the scalar path does.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub struct Taps8 {
    pub top_left: std::arch::x86_64::__m256i,
    pub right: std::arch::x86_64::__m256i,
    pub down: std::arch::x86_64::__m256i,
    pub fx: std::arch::x86_64::__m256,
    pub gx: std::arch::x86_64::__m256,
    pub fy: std::arch::x86_64::__m256,
    pub gy: std::arch::x86_64::__m256,
}

#[cfg(target_arch = "x86_64")]
impl Taps8 {
    /// Whether the eight pixels' top-left taps are consecutive pixels, each with its right
    /// and lower neighbours as its other taps (none clamped at the window's edge), so that
    /// each row of taps is nine consecutive pixels.
    ///
    /// # Safety
    ///
    /// Outside code compiled for AVX2, the caller makes sure the CPU has it. The function reads
    /// no memory.
    #[target_feature(enable = "avx2")]
    pub fn consecutive(&self) -> bool {
        use std::arch::x86_64::*;
        let first = _mm256_set1_epi32(_mm256_extract_epi32::<0>(self.top_left));
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let all = _mm256_and_si256(
            _mm256_cmpeq_epi32(self.top_left, _mm256_add_epi32(first, lanes)),
            _mm256_and_si256(
                _mm256_cmpeq_epi32(self.right, _mm256_set1_epi32(1)),
                _mm256_cmpeq_epi32(self.down, _mm256_set1_epi32(_mm256_extract_epi32::<0>(self.down))),
            ),
        );
        _mm256_movemask_epi8(all) == -1
    }

    /// The weights as [`mix8`] takes them: `[fx, 1 − fx, fy, 1 − fy]`.
    pub fn weights(&self) -> [std::arch::x86_64::__m256; 4] {
        [self.fx, self.gx, self.fy, self.gy]
    }
}

#[cfg(target_arch = "x86_64")]
impl Window {
    /// Whether [`Window::taps8`] may index a plane of `len` values per channel with this
    /// window: the window is not empty, lies inside the plane, and its indices fit in 32 bits.
    pub fn fits_taps8(&self, len: usize) -> bool {
        let Window { stride, x0, y0, size } = *self;
        let end = (y0 + size.h).saturating_sub(1).saturating_mul(stride).saturating_add(x0 + size.w);
        !size.is_empty() && x0 + size.w <= stride && end <= len && len <= i32::MAX as usize
    }

    /// The taps of the positions `(u, v)`, lane by lane. The indices are those of a plane the
    /// window passes [`Window::fits_taps8`] for.
    ///
    /// # Safety
    ///
    /// Outside code compiled for AVX2, the caller makes sure the CPU has it. The function
    /// reads no memory.
    #[target_feature(enable = "avx2")]
    pub fn taps8(&self, u: std::arch::x86_64::__m256, v: std::arch::x86_64::__m256) -> Taps8 {
        use std::arch::x86_64::*;
        let zero = _mm256_setzero_ps();
        let one = _mm256_set1_ps(1.0);
        // `f32::clamp(p, 0, n − 1)`: below 0 becomes 0, above n − 1 becomes n − 1 (−0 stays −0).
        let axis = |p: __m256, n: usize| {
            let last = _mm256_set1_ps(coord(n - 1));
            let p = _mm256_blendv_ps(p, zero, _mm256_cmp_ps::<_CMP_LT_OQ>(p, zero));
            let p = _mm256_blendv_ps(p, last, _mm256_cmp_ps::<_CMP_GT_OQ>(p, last));
            let cell = _mm256_cvttps_epi32(p);
            let has_next = _mm256_cmpgt_epi32(_mm256_set1_epi32(n as i32 - 1), cell);
            (cell, _mm256_sub_ps(p, _mm256_cvtepi32_ps(cell)), has_next)
        };
        let (column, fx, right) = axis(u, self.size.w);
        let (row, fy, below) = axis(v, self.size.h);
        let stride = _mm256_set1_epi32(self.stride as i32);
        let origin = _mm256_set1_epi32((self.y0 * self.stride + self.x0) as i32);
        Taps8 {
            top_left: _mm256_add_epi32(origin, _mm256_add_epi32(_mm256_mullo_epi32(row, stride), column)),
            right: _mm256_and_si256(right, _mm256_set1_epi32(1)),
            down: _mm256_and_si256(below, stride),
            fx,
            gx: _mm256_sub_ps(one, fx),
            fy,
            gy: _mm256_sub_ps(one, fy),
        }
    }
}

/// The eight floats of `values` from `at` on, as a vector: an unaligned load, bounds-checked
/// (`at + 8` past the end panics).
///
/// # Safety
///
/// Outside code compiled for AVX2, the caller makes sure the CPU has it.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn load8(values: &[f32], at: usize) -> std::arch::x86_64::__m256 {
    let values: &[f32; 8] = values[at..at + 8].try_into().expect("8 floats");
    // SAFETY: the load reads the eight floats of `values`.
    unsafe { std::arch::x86_64::_mm256_loadu_ps(values.as_ptr()) }
}

/// Stores the lanes of `vector` into the eight floats of `out` from `at` on: an unaligned
/// store, bounds-checked (`at + 8` past the end panics).
///
/// # Safety
///
/// Outside code compiled for AVX2, the caller makes sure the CPU has it.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn store8(out: &mut [f32], at: usize, vector: std::arch::x86_64::__m256) {
    let out: &mut [f32; 8] = (&mut out[at..at + 8]).try_into().expect("8 floats");
    // SAFETY: the store writes the eight floats of `out`.
    unsafe { std::arch::x86_64::_mm256_storeu_ps(out.as_mut_ptr(), vector) }
}

/// The sample positions `p + f(p)` (pixel-index coordinates) of the eight pixels `k..k + 8`
/// of the row `flow` belongs to, row `y` from column `x0` on; as the scalar paths compute them.
///
/// # Safety
///
/// Outside code compiled for AVX2, the caller makes sure the CPU has it. The reads are
/// bounds-checked (`k + 8` past a row's end panics).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn positions8(flow: [&[f32]; 2], [x0, y]: [usize; 2], k: usize) -> [std::arch::x86_64::__m256; 2] {
    use std::arch::x86_64::*;
    let lanes = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    // Pixel indices below 2^24 are exact as floats, so `coord(x0 + k) + j` is `coord(x0 + k + j)`.
    let u = _mm256_add_ps(_mm256_add_ps(_mm256_set1_ps(coord(x0 + k)), lanes), load8(flow[0], k));
    [u, _mm256_add_ps(_mm256_set1_ps(coord(y)), load8(flow[1], k))]
}

/// The 4 × 4 transpose of each 128-bit half of four vectors: lane `j` of vector `i` becomes
/// lane `i` of vector `j`, in the low and the high half alike.
///
/// # Safety
///
/// Outside code compiled for AVX2, the caller makes sure the CPU has it. The function reads
/// no memory.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn transpose4x2([r0, r1, r2, r3]: [std::arch::x86_64::__m256; 4]) -> [std::arch::x86_64::__m256; 4] {
    use std::arch::x86_64::*;
    let (t0, t1) = (_mm256_unpacklo_ps(r0, r1), _mm256_unpackhi_ps(r0, r1));
    let (t2, t3) = (_mm256_unpacklo_ps(r2, r3), _mm256_unpackhi_ps(r2, r3));
    [
        _mm256_shuffle_ps::<0x44>(t0, t2),
        _mm256_shuffle_ps::<0xee>(t0, t2),
        _mm256_shuffle_ps::<0x44>(t1, t3),
        _mm256_shuffle_ps::<0xee>(t1, t3),
    ]
}

/// The 8 × 8 transpose of eight vectors: lane `j` of vector `i` becomes lane `i` of vector
/// `j`, which turns eight planes of eight pixels into eight pixels of eight channels and back.
///
/// # Safety
///
/// Outside code compiled for AVX2, the caller makes sure the CPU has it. The function reads
/// no memory.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn transpose8(rows: [std::arch::x86_64::__m256; 8]) -> [std::arch::x86_64::__m256; 8] {
    use std::arch::x86_64::*;
    // Each half of each group of four rows transposed, then the halves swapped across.
    let [r0, r1, r2, r3, r4, r5, r6, r7] = rows;
    let [s0, s1, s2, s3] = transpose4x2([r0, r1, r2, r3]);
    let [s4, s5, s6, s7] = transpose4x2([r4, r5, r6, r7]);
    [
        _mm256_permute2f128_ps::<0x20>(s0, s4),
        _mm256_permute2f128_ps::<0x20>(s1, s5),
        _mm256_permute2f128_ps::<0x20>(s2, s6),
        _mm256_permute2f128_ps::<0x20>(s3, s7),
        _mm256_permute2f128_ps::<0x31>(s0, s4),
        _mm256_permute2f128_ps::<0x31>(s1, s5),
        _mm256_permute2f128_ps::<0x31>(s2, s6),
        _mm256_permute2f128_ps::<0x31>(s3, s7),
    ]
}

/// [`Taps::mix`] lane by lane: the bilinear blend of the values at the taps
/// `[00, 10, 01, 11]` with the weights `[fx, 1 − fx, fy, 1 − fy]`, the same operations in the
/// same order (no fused multiply-adds).
///
/// # Safety
///
/// Outside code compiled for AVX2, the caller makes sure the CPU has it. The function reads
/// no memory.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn mix8(
    [v00, v10, v01, v11]: [std::arch::x86_64::__m256; 4],
    [fx, gx, fy, gy]: [std::arch::x86_64::__m256; 4],
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let top = _mm256_add_ps(_mm256_mul_ps(v00, gx), _mm256_mul_ps(v10, fx));
    let bottom = _mm256_add_ps(_mm256_mul_ps(v01, gx), _mm256_mul_ps(v11, fx));
    _mm256_add_ps(_mm256_mul_ps(top, gy), _mm256_mul_ps(bottom, fy))
}

/// [`backwarp_sparse_row_portable`] eight pixels at a time, with the same arithmetic in the
/// same order per pixel (no fused multiply-adds), so the two agree bit for bit. The last
/// `len % 8` pixels go through the portable path.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn backwarp_sparse_row_avx2(
    src: &[f32],
    window: Window,
    reach: [[f32; 2]; 2],
    flow: [&[f32]; 2],
    [x0, y]: [usize; 2],
    out: &mut [f32],
) -> Option<std::ops::Range<usize>> {
    use std::arch::x86_64::*;
    let [[u_lo, u_hi], [v_lo, v_hi]] = reach.map(|axis| axis.map(|b| _mm256_set1_ps(b)));
    let zero = _mm256_setzero_ps();
    let n = out.len().min(flow[0].len()).min(flow[1].len());
    let body = n - n % 8;
    let mut positive: Option<std::ops::Range<usize>> = None;
    for k in (0..body).step_by(8) {
        let [u, v] = positions8(flow, [x0, y], k);
        let inside_u = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(u, u_lo), _mm256_cmp_ps::<_CMP_LT_OQ>(u, u_hi));
        let inside_v = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(v, v_lo), _mm256_cmp_ps::<_CMP_LT_OQ>(v, v_hi));
        let reaches = _mm256_and_ps(inside_u, inside_v);
        if _mm256_movemask_ps(reaches) == 0 {
            continue;
        }
        let t = window.taps8(u, v);
        let below = _mm256_add_epi32(t.top_left, t.down);
        let corners = [t.top_left, _mm256_add_epi32(t.top_left, t.right), below, _mm256_add_epi32(below, t.right)];
        // Where the flow is smooth, the eight pixels' taps are often consecutive: each corner
        // is then one load of eight floats, the same ones the gathers would read.
        let values = if t.consecutive() {
            let first = _mm256_extract_epi32::<0>(t.top_left) as usize;
            let down = _mm256_extract_epi32::<0>(t.down) as usize;
            // SAFETY: the loads read the taps of the eight pixels, which lie inside the window,
            // which lies in `src` (`fits_taps8`).
            [first, first + 1, first + down, first + down + 1].map(|i| _mm256_loadu_ps(src[i..i + 8].as_ptr()))
        } else {
            // SAFETY: the taps lie inside the window, which lies in `src` (`fits_taps8`).
            corners.map(|i| _mm256_i32gather_ps::<4>(src.as_ptr(), i))
        };
        let sample = _mm256_and_ps(mix8(values, t.weights()), reaches);
        // SAFETY: k + 8 ≤ n, the length of `out`.
        _mm256_storeu_ps(out[k..].as_mut_ptr(), sample);
        let above = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(sample, zero)) as u32;
        if above != 0 {
            let (first, last) = (k + above.trailing_zeros() as usize, k + 32 - above.leading_zeros() as usize);
            positive = Some(positive.map_or(first, |p| p.start)..last);
        }
    }
    let tail = backwarp_sparse_row_portable(
        src,
        window,
        reach,
        [&flow[0][body..n], &flow[1][body..n]],
        [x0 + body, y],
        &mut out[body..n],
    );
    match (positive, tail) {
        (Some(p), Some(t)) => Some(p.start..body + t.end),
        (p, None) => p,
        (None, Some(t)) => Some(body + t.start..body + t.end),
    }
}

/// The smallest and largest of `values` (`[+inf, −inf]` when empty), NaNs aside. Sixteen
/// running extremes side by side, so that the comparisons vectorize instead of chaining.
pub fn value_range(values: &[f32]) -> [f32; 2] {
    const LANES: usize = 16;
    let mut lo = [f32::INFINITY; LANES];
    let mut hi = [f32::NEG_INFINITY; LANES];
    let chunks = values.chunks_exact(LANES);
    let tail = chunks.remainder();
    for chunk in chunks {
        for k in 0..LANES {
            lo[k] = if chunk[k] < lo[k] { chunk[k] } else { lo[k] };
            hi[k] = if chunk[k] > hi[k] { chunk[k] } else { hi[k] };
        }
    }
    for (k, &v) in tail.iter().enumerate() {
        lo[k] = lo[k].min(v);
        hi[k] = hi[k].max(v);
    }
    [lo.into_iter().fold(f32::INFINITY, f32::min), hi.into_iter().fold(f32::NEG_INFINITY, f32::max)]
}

/// The bounding rectangle `[x0, y0, x1, y1)` of the non-zero pixels of a plane of `size`, all
/// of which lie within the rectangle `within` (only that is scanned).
pub fn nonzero_bounds(plane: &[f32], size: Size, within: Rect) -> Rect {
    const CHUNK: usize = 16;
    // Branch-free per chunk, so that all-zero stretches are skipped 16 pixels at a time.
    let any_nonzero = |chunk: &[f32]| chunk.iter().fold(false, |any, &v| any | (v != 0.0));
    let [x0, y0, x1, y1] = within;
    let mut b = [size.w, size.h, 0, 0];
    for y in y0..y1.max(y0) {
        let row = &plane[y * size.w + x0..y * size.w + x1.max(x0)];
        let Some(first_chunk) = row.chunks(CHUNK).position(any_nonzero) else { continue };
        let first =
            first_chunk * CHUNK + row[first_chunk * CHUNK..].iter().position(|&v| v != 0.0).expect("a non-zero");
        let last_chunk = row.rchunks(CHUNK).position(any_nonzero).expect("a non-zero");
        let last = row[..row.len() - last_chunk * CHUNK].iter().rposition(|&v| v != 0.0).expect("a non-zero");
        b = [b[0].min(x0 + first), b[1].min(y), b[2].max(x0 + last + 1), b[3].max(y + 1)];
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cleared mask is all zero, whatever its bounds (empty, inside, at the frame's edges).
    #[test]
    fn a_cleared_mask_is_all_zero() {
        let size = Size { w: 9, h: 7 };
        for alpha in [
            vec![0.0; size.len()],
            (0..size.len()).map(|i| if i % 5 == 2 { 0.5 } else { 0.0 }).collect(),
            vec![1.0; size.len()],
        ] {
            assert!(Mask::new(alpha, size).cleared(size).iter().all(|&v| v == 0.0));
        }
    }

    /// `sample_pixel` of `N`-channel pixels gives, per channel, what `sample` gives on that
    /// channel's plane, bit for bit.
    fn sample_pixel_matches_sample<const N: usize>() {
        let size = Size { w: 9, h: 7 };
        let data: Vec<f32> = (0..size.len() * N).map(|i| ((i * 7919) % 1013) as f32 / 37.0 - 9.0).collect();
        let planes: Vec<Vec<f32>> = (0..N).map(|c| data.iter().skip(c).step_by(N).copied().collect()).collect();
        let window = Window::full(size);
        for (u, v) in [(0.0, 0.0), (3.25, 2.5), (7.99, 5.01), (-3.0, 9.5), (8.0, 6.0), (4.123, 0.777)] {
            let taps = window.taps(u, v);
            let pixel = taps.sample_pixel::<N>(&data);
            for (c, plane) in planes.iter().enumerate() {
                assert_eq!(pixel[c].to_bits(), taps.sample(plane).to_bits(), "channel {c} at ({u}, {v})");
            }
        }
    }

    #[test]
    fn sample_pixel_is_sample_per_channel() {
        sample_pixel_matches_sample::<4>();
        sample_pixel_matches_sample::<7>();
        sample_pixel_matches_sample::<10>();
    }

    #[test]
    fn floor_i32_is_floor_over_its_domain() {
        let edges = [0.0, -0.0, 0.5, -0.5, 1.5, 2.5, -2.5, 0.999_999_9, -1e-7, 4_194_303.5, -4_194_303.5];
        let sweep = (-20_000..20_000).map(|i| i as f32 * 0.012_345_7);
        for v in edges.into_iter().chain(sweep) {
            assert_eq!(floor_i32(v), v.floor() as i32, "floor_i32({v})");
        }
    }

    /// The row warps of a mask (zero outside `bounds`, values in [0, 1] and some exact 0s and
    /// 1s) through the dispatching function, which takes the vector path where the machine
    /// has one, and through the portable one agree bit for bit: windows at an offset in a
    /// larger plane, bounds at the edges (unbounded reach) and inside, rows of every length up
    /// to 40 from several start columns, flows from 0 to past the image.
    #[test]
    fn the_sparse_row_warp_paths_agree() {
        let plane = Size { w: 37, h: 29 };
        let src: Vec<f32> = (0..plane.len()).map(|i| [0.0, 1.0, ((i * 7919) % 1013) as f32 / 1013.0][i % 3]).collect();
        let windows = [Window::full(plane), Window { stride: plane.w, x0: 5, y0: 3, size: Size { w: 23, h: 17 } }];
        // An offset plus a wave; a small wave keeps eight pixels' taps consecutive (the vector
        // path's plain loads), a large one scatters them (its gathers).
        let flows = |n: usize, (offset, scale): (f32, f32)| -> [Vec<f32>; 2] {
            [0.37f32, 0.61].map(|phase| (0..n).map(|k| offset + (k as f32 * phase).sin() * scale).collect())
        };
        for window in windows {
            let Size { w, h } = window.size;
            for bounds in [[0, 0, w, h], [3, 2, 11, 9], [w - 4, h - 3, w, h]] {
                for wave in [(0.0, 0.0), (0.0, 0.4), (0.0, 6.5), (0.0, 60.0), (2.3, 0.01), (-1.6, 0.02)] {
                    for (x0, len, y) in [(0, 40, 0), (1, 17, 5), (7, 8, h - 1), (2, 1, 4), (3, 0, 2)] {
                        let [fx, fy] = flows(len, wave);
                        let (mut dispatched, mut portable) = (vec![9.0; len], vec![0.0; len]);
                        let got = backwarp_sparse_row(&src, window, bounds, [&fx, &fy], [x0, y], &mut dispatched);
                        let reach = sample_reach(bounds, window.size);
                        let want =
                            backwarp_sparse_row_portable(&src, window, reach, [&fx, &fy], [x0, y], &mut portable);
                        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        let case = format!("window {window:?}, bounds {bounds:?}, flow {wave:?}, row {y} from {x0}");
                        assert_eq!(bits(&dispatched), bits(&portable), "{case}");
                        assert_eq!(got, want, "{case}");
                    }
                }
            }
        }
    }
}
