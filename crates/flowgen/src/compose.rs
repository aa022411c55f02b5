//! The layer stack of one sample: GetLayer() and Merge() of Algorithm 1.
//!
//! Layers are not materialised as full frames: a layer's frame-0 and frame-1 images are
//! backward warps of a window of its static image, evaluated only where its mask is non-zero
//! and merged straight into the composite.

use crate::appearance::{Appearance, DEPTH, PLANES_WITHOUT_NORMALS, PLANES_WITH_NORMALS};
use crate::dist::{self, SampleRng};
use crate::flow::{self, FlowDraw};
use crate::grid::{backwarp_sparse_row, coord, rect_is_empty, sample_reach, Flow, FlowPatch, Mask, Rect, Size, Window};
use crate::project::{project_both, Scratch};
use crate::recipe::{HoleFillParams, Recipe};
use std::ops::Range;

/// Frame indices of the composite: 0, t, 1.
pub const FRAME_0: usize = 0;
pub const FRAME_T: usize = 1;
pub const FRAME_1: usize = 2;

/// Marks a pixel of [`Composite::top`] where the latest write was a partial (anti-aliased) one.
pub const MIXED: u16 = u16::MAX;

/// One layer from GetLayer(): its static image window and flows.
pub struct Layer<'a> {
    pub draw: FlowDraw,
    pub image: &'a Appearance,
    pub window: Window,
    /// `[f_{0→t}, f_{1→t}]`, each on a rectangle of the frame outside which the layer's mask
    /// at that frame is 0 (the whole frame for the first layer).
    pub flows_to_t: [FlowPatch; 2],
}

/// The random part of GetLayer(): `f_{t→1}` from SampleRandomFlow() and a random `size` window
/// of `image` as `(I_t, A_t)`, before the projections (which draw nothing).
pub struct LayerDraw<'a> {
    pub draw: FlowDraw,
    image: &'a Appearance,
    window: Window,
    f_t_to_1: Flow,
    /// [`Flow::range`] of `f_t_to_1`.
    f_range: [[f32; 2]; 2],
}

/// Draws a layer: SampleRandomFlow() and the window of `image`.
pub fn draw_layer<'a>(rng: &mut SampleRng, recipe: &Recipe, size: Size, image: &'a Appearance) -> LayerDraw<'a> {
    let draw = flow::draw(rng, recipe, size);
    let x0 = dist::int(rng, 0, (image.size.w - size.w) as u32) as usize;
    let y0 = dist::int(rng, 0, (image.size.h - size.h) as u32) as usize;
    let (f_t_to_1, f_range) = draw.render(size);
    LayerDraw { draw, image, window: image.window(x0, y0, size), f_t_to_1, f_range }
}

impl<'a> LayerDraw<'a> {
    /// The rest of GetLayer(): `f_{0→t} = ProjectFlow(−f_{t→1})` and `f_{1→t} = ProjectFlow(f_{t→1})`,
    /// exactly, on the rectangles `need` ([`crate::grid::full_rect`] for the first layer,
    /// [`LayerDraw::reach`] for the others).
    pub fn project(self, need: [Rect; 2], recipe: &Recipe, scratch: &mut Scratch) -> Layer<'a> {
        let size = self.window.size;
        let flows_to_t = project_both(&self.f_t_to_1, self.f_range, size, need, &recipe.hole_fill, scratch);
        Layer { draw: self.draw, image: self.image, window: self.window, flows_to_t }
    }

    /// Per frame 0 and 1, a rectangle outside which the layer's mask is 0, for a `mask_t` whose
    /// non-zeros lie in `bounds`. The mask at frame 0 is `mask_t` sampled at `p + f_{0→t}(p)`,
    /// and every value of `f_{0→t} = ProjectFlow(−f)` (`f = f_{t→1}`) is a weighted mean of
    /// values of `f`, whether splatted or hole-filled, so it lies in the range of `f`, widened
    /// here by a bound on the rounding of those means (which depends on the hole filling's
    /// kernel, `fill`); likewise `f_{1→t}` in that of `−f`.
    pub fn reach(&self, bounds: Rect, fill: &HoleFillParams) -> [Rect; 2] {
        let size = self.window.size;
        if rect_is_empty(bounds) {
            return [[0; 4]; 2];
        }
        let ranges = self.f_range;
        let magnitude = ranges.iter().flatten().fold(0.0f32, |m, v| m.max(v.abs()));
        // A mean of n terms is off by at most about n·ε/2 relative to its largest term. A splat
        // sum has up to every pixel as terms; a hole-filling pass sums k row and then k column
        // terms (k the kernel size), and at most ⌈max(w, h) / r⌉ + 1 passes chain (r = k / 2).
        // Each counted twice, for margin.
        let k = fill.kernel_size as usize;
        let passes = size.w.max(size.h).div_ceil((k / 2).max(1)) + 1;
        let terms = 2 * size.len() + 2 * passes * (2 * k + 1) + 16;
        let slack = 1.0 + magnitude * f32::EPSILON * terms as f32;
        let reads = sample_reach(bounds, size);
        [1.0f32, -1.0].map(|sign| {
            // Pixels p with p + v inside `reads` for some value v in `sign · range ± slack`.
            let axis = |[lo, hi]: [f32; 2], [f_lo, f_hi]: [f32; 2], n: usize| {
                let (v_lo, v_hi) = if sign > 0.0 { (f_lo, f_hi) } else { (-f_hi, -f_lo) };
                let clamp = |p: f32| p.clamp(0.0, n as f32) as usize;
                [clamp((lo - v_hi - slack).floor()), clamp((hi - v_lo + slack).floor() + 1.0)]
            };
            let ([x0, x1], [y0, y1]) = (axis(reads[0], ranges[0], size.w), axis(reads[1], ranges[1], size.h));
            [x0, y0, x1, y1]
        })
    }
}

impl Layer<'_> {
    /// The flow of the layer towards t at frame `frame` (none at t itself).
    pub fn flow_to_t(&self, frame: usize) -> Option<&FlowPatch> {
        match frame {
            FRAME_0 => Some(&self.flows_to_t[0]),
            FRAME_1 => Some(&self.flows_to_t[1]),
            _ => None,
        }
    }
}

/// The composite of a sample: frames 0, t, 1 with their buffers, flows towards t, `mask_t` of
/// the top-most added layer, and, when asked for (for checks), which layer is wholly on top at
/// each pixel.
#[derive(Debug, Clone)]
pub struct Composite {
    pub size: Size,
    /// Per frame, the planes of [`crate::appearance::plane_names`].
    pub frames: [Vec<Vec<f32>>; 3],
    pub flow_0_to_t: Flow,
    pub flow_1_to_t: Flow,
    pub mask_t: Vec<f32>,
    /// Per frame, the id of the layer written with alpha 1 last, or [`MIXED`]: only in a
    /// composite from [`Composite::build_tracked`] (and the layers [`Composite::add`]s to it),
    /// as no output needs it.
    pub top: Option<[Vec<u16>; 3]>,
}

/// An added layer with what Algorithm 1 draws for it besides GetLayer(): its id, `mask_t`, and
/// the shift of all depth below it (the layer's largest depth plus its depth offset).
pub struct Added<'a> {
    pub layer: Layer<'a>,
    pub id: u16,
    pub mask_t: Mask,
    pub depth_shift: f32,
}

/// Rows of a frame that [`Composite::build`] takes every layer into before going on, so that
/// they stay in cache meanwhile.
const BAND_ROWS: usize = 16;

/// The bands of [`BAND_ROWS`] rows (the last one shorter) of a frame `h` rows high.
fn bands(h: usize) -> impl Iterator<Item = Range<usize>> {
    (0..h).step_by(BAND_ROWS).map(move |start| start..(start + BAND_ROWS).min(h))
}

/// Reusable row buffers of [`Composite::merge_first`] and [`Composite::merge`].
#[derive(Default)]
struct RowBuffers {
    /// The layer's pixels of a row, plane after plane.
    src: Vec<f32>,
    /// The layer's alpha along a row where no layer above covers the pixel wholly, 0 elsewhere.
    visible: Vec<f32>,
}

/// The masks of a list of added layers on the rows of one band at one frame, and per pixel
/// the top-most of them that covers it wholly (alpha exactly 1). Below such a layer nothing
/// shows, so [`Composite::merge`] neither samples nor blends the layers under it there.
#[derive(Default)]
struct Band {
    rows: Range<usize>,
    /// Per layer and row of the band (layer after layer): the frame columns outside which the
    /// layer's alpha is 0 on that row, and where its values over them start in `alpha`.
    spans: Vec<(Range<usize>, usize)>,
    alpha: Vec<f32>,
    /// Per pixel of the band, row after row: the stack position (1 + the index in the list)
    /// of the top-most layer of alpha exactly 1 there; 0, the first layer, where there is none.
    cover: Vec<u16>,
}

impl Band {
    /// The band of rows `rows` at `frame` for the layers `added`: at t each layer's `mask_t`,
    /// and at 0 and 1 `mask_t` warped by the layer's flow towards t, `W_f(mask_t)`, evaluated
    /// only where it can be non-zero ([`backwarp_sparse_row`]) and kept between its first and
    /// last non-zero of each row.
    fn fill(&mut self, frame: usize, added: &[Added], rows: Range<usize>, size: Size) {
        let w = size.w;
        self.spans.clear();
        self.alpha.clear();
        self.cover.clear();
        self.cover.resize(rows.len() * w, 0);
        for (n, layer) in added.iter().enumerate() {
            let Mask { alpha: mask_t, bounds } = &layer.mask_t;
            let flow = layer.layer.flow_to_t(frame);
            let [x0, y0, x1, y1] = flow.map_or(*bounds, |f| f.rect);
            for y in rows.clone() {
                let at = self.alpha.len();
                let columns = match flow {
                    _ if rect_is_empty(*bounds) || !(y0..y1).contains(&y) || x0 >= x1 => 0..0,
                    Some(f) => {
                        self.alpha.resize(at + x1 - x0, 0.0);
                        let warped = &mut self.alpha[at..];
                        match backwarp_sparse_row(
                            mask_t,
                            Window::full(size),
                            *bounds,
                            f.row(y, x0..x1),
                            [x0, y],
                            warped,
                        ) {
                            Some(nonzero) => {
                                self.alpha.copy_within(at + nonzero.start..at + nonzero.end, at);
                                self.alpha.truncate(at + nonzero.len());
                                x0 + nonzero.start..x0 + nonzero.end
                            }
                            None => {
                                self.alpha.truncate(at);
                                0..0
                            }
                        }
                    }
                    None => {
                        self.alpha.extend_from_slice(&mask_t[y * w + x0..y * w + x1]);
                        x0..x1
                    }
                };
                let cover = &mut self.cover[(y - rows.start) * w..][columns.clone()];
                for (c, &a) in cover.iter_mut().zip(&self.alpha[at..]) {
                    if a == 1.0 {
                        *c = n as u16 + 1;
                    }
                }
                self.spans.push((columns, at));
            }
        }
        self.rows = rows;
    }

    /// The columns and alpha of the layer at stack position `position` (≥ 1) on the band's
    /// row `r`.
    fn span(&self, position: usize, r: usize) -> (Range<usize>, &[f32]) {
        let (columns, at) = self.spans[(position - 1) * self.rows.len() + r].clone();
        let alpha = &self.alpha[at..at + columns.len()];
        (columns, alpha)
    }
}

impl Composite {
    /// The composite of the first layer (unmasked: `I_0 = W_{f_{0→t}}(I_t)`,
    /// `I_1 = W_{f_{1→t}}(I_t)`) and the added layers on top, in order. Built band of rows by
    /// band of rows; a layer is skipped at the pixels that a layer above covers with alpha
    /// exactly 1, where it cannot show (`a·s + (1 − a)·d` with `a = 1` is `s + 0·d`). Every
    /// other pixel sees the same operations in the same order as when the layers are added
    /// one by one ([`Composite::add`]), so the two agree in every value (a zero may differ in
    /// sign where a skipped value was negative).
    pub fn build(first: &Layer, added: &[Added], size: Size) -> Composite {
        Composite::build_bands(first, added, size, false)
    }

    /// [`Composite::build`] with [`Composite::top`], for checks.
    pub fn build_tracked(first: &Layer, added: &[Added], size: Size) -> Composite {
        Composite::build_bands(first, added, size, true)
    }

    fn build_bands(first: &Layer, added: &[Added], size: Size, track_top: bool) -> Composite {
        let planes = first.image.channels;
        // The buffers fill up row by row as the first layer is merged (see `merge_first`).
        let rows = || Vec::with_capacity(size.len());
        let mut composite = Composite {
            size,
            frames: std::array::from_fn(|_| (0..planes).map(|_| rows()).collect()),
            flow_0_to_t: Flow { x: rows(), y: rows() },
            flow_1_to_t: Flow { x: rows(), y: rows() },
            mask_t: added.last().map_or_else(|| vec![0.0; size.len()], |last| last.mask_t.alpha.clone()),
            top: track_top.then(|| std::array::from_fn(|_| vec![0; size.len()])),
        };
        let (mut band, mut buffers) = (Band::default(), RowBuffers::default());
        for frame in [FRAME_0, FRAME_T, FRAME_1] {
            for rows in bands(size.h) {
                band.fill(frame, added, rows, size);
                composite.merge_first(frame, first, &band, &mut buffers);
                for (n, layer) in added.iter().enumerate() {
                    composite.put(frame, layer, n + 1, &band, &mut buffers);
                }
            }
        }
        debug_assert!(composite.frames.iter().flatten().all(|plane| plane.len() == size.len()), "every row merged");
        composite
    }

    /// Adds a layer on top: depth of every frame is first shifted, then each frame takes the
    /// layer by its mask there (`mask_t` at t, `mask_t` warped by the layer's flows at 0 and 1).
    pub fn add(&mut self, layer: &Added) {
        let (mut band, mut buffers) = (Band::default(), RowBuffers::default());
        for frame in [FRAME_0, FRAME_T, FRAME_1] {
            for rows in bands(self.size.h) {
                band.fill(frame, std::slice::from_ref(layer), rows, self.size);
                self.put(frame, layer, 1, &band, &mut buffers);
            }
        }
        self.mask_t.copy_from_slice(&layer.mask_t.alpha);
    }

    /// [`Composite::add`] at one frame, on the band's rows, for the layer at stack position
    /// `position` of the band.
    fn put(&mut self, frame: usize, layer: &Added, position: usize, band: &Band, buffers: &mut RowBuffers) {
        let w = self.size.w;
        for z in &mut self.frames[frame][DEPTH][band.rows.start * w..band.rows.end * w] {
            *z += layer.depth_shift;
        }
        self.merge(frame, &layer.layer, layer.id, position, band, buffers);
    }

    /// The first layer (unmasked) at one frame on the band's rows, appended to the buffers,
    /// which hold the rows above: Merge over the zeros that the composite starts from,
    /// `1·src + 0·0 = src + 0` (a zero of either sign becomes +0), except where a layer above
    /// covers the pixel wholly, which keeps the 0. The layer's id, 0, is what `top` starts with.
    fn merge_first(&mut self, frame: usize, first: &Layer, band: &Band, buffers: &mut RowBuffers) {
        let w = self.size.w;
        let (planes, mut dest_flow, _) = self.frame_mut(frame);
        for (r, y) in band.rows.clone().enumerate() {
            buffers.visible.clear();
            buffers.visible.extend(band.cover[r * w..][..w].iter().map(|&c| if c == 0 { 1.0 } else { 0.0 }));
            let flow_row = sample_row(first, frame, [0, y], &buffers.visible, &mut buffers.src);
            let over_zeros = |dest: &mut Vec<f32>, src: &[f32]| {
                let visible = buffers.visible.iter();
                dest.extend(visible.zip(src).map(|(&a, &s)| if a > 0.0 { s + 0.0 } else { 0.0 }));
            };
            for (dest, src) in planes.iter_mut().zip(buffers.src.chunks_exact(w)) {
                over_zeros(dest, src);
            }
            if let (Some(dest), Some([fx, fy])) = (dest_flow.as_deref_mut(), flow_row) {
                over_zeros(&mut dest.x, fx);
                over_zeros(&mut dest.y, fy);
            }
        }
    }

    /// Merge(dest, src, mask) at one frame on the band's rows: `dest = a·src + (1 − a)·dest`
    /// for every buffer and the flow towards t, with `a` the mask of the added layer at stack
    /// position `position` (≥ 1), except where a layer above covers the pixel wholly; `src`
    /// is the layer's image warped by its flow. Of each row only the columns of the layer's
    /// span in the band are visited.
    ///
    /// Row by row: the layer's visible pixels of the row are sampled first, plane by plane,
    /// then each destination plane takes its row in one branch-free pass that the compiler
    /// vectorizes.
    fn merge(&mut self, frame: usize, layer: &Layer, id: u16, position: usize, band: &Band, buffers: &mut RowBuffers) {
        let w = self.size.w;
        let (planes, mut dest_flow, mut top) = self.frame_mut(frame);
        let position_id = position as u16;
        for r in 0..band.rows.len() {
            let y = band.rows.start + r;
            let (columns, alpha) = band.span(position, r);
            if columns.is_empty() {
                continue;
            }
            let row = y * w + columns.start..y * w + columns.end;
            let cover = &band.cover[r * w..][columns.clone()];
            buffers.visible.clear();
            buffers.visible.extend(alpha.iter().zip(cover).map(|(&a, &c)| if c <= position_id { a } else { 0.0 }));
            let visible = &buffers.visible;
            let flow_row = sample_row(layer, frame, [columns.start, y], visible, &mut buffers.src);
            let dests = planes.iter_mut().map(|dest| &mut dest[row.clone()]);
            let flows = match (dest_flow.as_deref_mut(), flow_row) {
                (Some(dest), Some([fx, fy])) => Some([(&mut dest.x[row.clone()], fx), (&mut dest.y[row.clone()], fy)]),
                _ => None,
            };
            for (dest, src) in dests.zip(buffers.src.chunks_exact(columns.len())).chain(flows.into_iter().flatten()) {
                blend_row(dest, visible, src);
            }
            if let Some(top) = top.as_deref_mut() {
                for (top, &a) in top[row].iter_mut().zip(visible) {
                    if a > 0.0 {
                        *top = if a >= 1.0 { id } else { MIXED };
                    }
                }
            }
        }
    }

    /// The buffers of `frame`: its planes, its flow towards t (none at t itself), and `top`
    /// (if tracked).
    fn frame_mut(&mut self, frame: usize) -> (&mut [Vec<f32>], Option<&mut Flow>, Option<&mut [u16]>) {
        let flow = match frame {
            FRAME_0 => Some(&mut self.flow_0_to_t),
            FRAME_1 => Some(&mut self.flow_1_to_t),
            _ => None,
        };
        (&mut self.frames[frame], flow, self.top.as_mut().map(|top| top[frame].as_mut_slice()))
    }
}

/// The layer's pixels at `frame` along row `y` from column `x0` on, as many as `visible` has,
/// where `visible` is positive, into `src` plane after plane (other pixels get values that no
/// caller reads); returns the layer's flow towards t along those pixels (none at t).
fn sample_row<'l>(
    layer: &'l Layer,
    frame: usize,
    [x0, y]: [usize; 2],
    visible: &[f32],
    src: &mut Vec<f32>,
) -> Option<[&'l [f32]; 2]> {
    let (image, window, channels) = (layer.image, layer.window, layer.image.channels);
    let width = visible.len();
    src.resize(width * channels, 0.0);
    let flow_row = layer.flow_to_t(frame).map(|f| f.row(y, x0..x0 + width));
    match flow_row {
        Some(f) => {
            let warp = match channels {
                PLANES_WITHOUT_NORMALS => warp_row::<PLANES_WITHOUT_NORMALS>,
                _ => warp_row::<PLANES_WITH_NORMALS>,
            };
            warp(layer, [x0, y], visible, f, src);
        }
        // At t the layer is its window itself (what a zero-flow warp reads exactly).
        None => {
            let first = ((window.y0 + y) * window.stride + window.x0 + x0) * channels;
            deinterleave(&image.data[first..], channels, width, src);
        }
    }
    flow_row
}

/// The first `width` pixels of `channels` interleaved channels of `pixels` into `planes`,
/// plane after plane. On x86-64 with AVX2 (detected at run time) and at most eight channels,
/// eight pixels at a time.
fn deinterleave(pixels: &[f32], channels: usize, width: usize, planes: &mut [f32]) {
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if channels <= 8 && std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present.
        done = unsafe { deinterleave_avx2(pixels, channels, width, planes) };
    }
    for k in done..width {
        for c in 0..channels {
            planes[c * width + k] = pixels[k * channels + c];
        }
    }
}

/// [`deinterleave`] of groups of eight pixels from the start, as long as eight floats can be
/// read from a group's last pixel on (one vector per pixel, transposed into planes); returns
/// how many pixels it moved.
///
/// # Safety
///
/// The CPU has AVX2. The loads and stores are bounds-checked.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn deinterleave_avx2(pixels: &[f32], channels: usize, width: usize, planes: &mut [f32]) -> usize {
    use crate::grid::{load8, store8, transpose8};
    let mut k = 0;
    while k + 8 <= width && (k + 7) * channels + 8 <= pixels.len() {
        let rows = std::array::from_fn(|j| load8(pixels, (k + j) * channels));
        for (c, plane) in transpose8(rows).into_iter().take(channels).enumerate() {
            store8(planes, c * width + k, plane);
        }
        k += 8;
    }
    k
}

/// The layer's image warped by `flow` (`[x, y]` components of the row) at the pixels of row
/// `y` from `x0` on where `alpha` is positive, into `src` plane after plane; for images of `N`
/// channels, so that a pixel's taps are read and blended unrolled. Other pixels get values
/// that no caller reads. On x86-64 with AVX2 (detected at run time) eight pixels at a time.
fn warp_row<const N: usize>(layer: &Layer, at: [usize; 2], alpha: &[f32], flow: [&[f32]; 2], src: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && layer.window.fits_taps8(layer.image.data.len() / N) {
        // SAFETY: AVX2 is present, and the window lies inside the image.
        unsafe { warp_row_avx2::<N>(layer, at, alpha, flow, src) };
        return;
    }
    warp_pixels::<N>(layer, at, alpha, flow, src, 0..flow[0].len());
}

/// [`warp_row`] pixel by pixel, for the pixels `columns` of the row (of `flow`'s length).
fn warp_pixels<const N: usize>(
    layer: &Layer,
    [x0, y]: [usize; 2],
    alpha: &[f32],
    [flow_x, flow_y]: [&[f32]; 2],
    src: &mut [f32],
    columns: Range<usize>,
) {
    let span = flow_x.len();
    for k in columns {
        if alpha[k] > 0.0 {
            let (fx, fy) = (flow_x[k], flow_y[k]);
            let pixel = layer.window.taps(coord(x0 + k) + fx, coord(y) + fy).sample_pixel::<N>(&layer.image.data);
            for (c, v) in pixel.into_iter().enumerate() {
                src[c * span + k] = v;
            }
        }
    }
}

/// [`warp_pixels`] eight pixels at a time: their taps at once ([`crate::grid::Window::taps8`]),
/// then per pixel its channels blended eight at a time with masked loads, in the order and
/// with the operations of [`crate::grid::Taps::sample_pixel`] (no fused multiply-adds), so
/// the two agree bit for bit; the eight pixels' channels are then transposed into the planes.
/// A group of eight pixels is skipped when none is visible and written whole otherwise. The
/// last `len % 8` pixels go pixel by pixel.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn warp_row_avx2<const N: usize>(
    layer: &Layer,
    [x0, y]: [usize; 2],
    alpha: &[f32],
    flow: [&[f32]; 2],
    src: &mut [f32],
) {
    use crate::grid::{mix8, positions8, transpose8};
    use std::arch::x86_64::*;
    let span = flow[0].len();
    let body = span - span % 8;
    let data = layer.image.data.as_ptr();
    let zero = _mm256_setzero_ps();
    let lane_index = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    for k in (0..body).step_by(8) {
        // SAFETY (unchecked loads and stores of this loop): k + 8 ≤ span, the length of
        // `alpha` and of each of the N planes of `src`; every tap is a pixel of the
        // window, which lies inside the image (`fits_taps8`), and the masked loads read only
        // the pixel's own channels.
        if _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(_mm256_loadu_ps(alpha[k..].as_ptr()), zero)) == 0 {
            continue;
        }
        let [u, v] = positions8(flow, [x0, y], k);
        let taps = layer.window.taps8(u, v);
        let mut offsets = [[0i32; 8]; 3];
        for (o, indices) in offsets.iter_mut().zip([taps.top_left, taps.right, taps.down]) {
            _mm256_storeu_si256(
                o.as_mut_ptr() as *mut __m256i,
                _mm256_mullo_epi32(indices, _mm256_set1_epi32(N as i32)),
            );
        }
        let mut weights = [[0f32; 8]; 4];
        for (w, lanes) in weights.iter_mut().zip(taps.weights()) {
            _mm256_storeu_ps(w.as_mut_ptr(), lanes);
        }
        for group in (0..N).step_by(8) {
            let channels = (N - group).min(8);
            let mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(channels as i32), lane_index);
            let mut pixels = [zero; 8];
            for (p, pixel) in pixels.iter_mut().enumerate() {
                let [top_left, right, down] = offsets.map(|o| o[p] as usize);
                let load = |offset: usize| _mm256_maskload_ps(data.add(top_left + group + offset), mask);
                let corners = [0, right, down, down + right].map(load);
                *pixel = mix8(corners, weights.map(|w| _mm256_set1_ps(w[p])));
            }
            for (c, plane) in transpose8(pixels).into_iter().take(channels).enumerate() {
                _mm256_storeu_ps(src[(group + c) * span + k..].as_mut_ptr(), plane);
            }
        }
    }
    warp_pixels::<N>(layer, [x0, y], alpha, flow, src, body..span);
}

/// `dest = a·src + (1 − a)·dest` along a row wherever `a > 0` (elsewhere `dest` is kept).
#[inline(always)]
fn blend_row(dest: &mut [f32], alpha: &[f32], src: &[f32]) {
    for ((d, &a), &s) in dest.iter_mut().zip(alpha).zip(src) {
        // Computed for every pixel and then selected, so that it vectorizes.
        let mixed = a * s + (1.0 - a) * *d;
        *d = if a > 0.0 { mixed } else { *d };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::appearance::Appearance;
    use crate::grid::Flow;

    /// A layer over `image` seen through `window`; the warps read nothing else of it.
    fn layer(image: &Appearance, window: Window) -> Layer<'_> {
        let draw = FlowDraw { uniform: [0.0; 2], zoom: None, rotation: None, local: None };
        let none = || FlowPatch { rect: [0; 4], flow: Flow::zeros(0) };
        Layer { draw, image, window, flows_to_t: [none(), none()] }
    }

    fn warp_paths_agree<const N: usize>() {
        let size = Size { w: 31, h: 23 };
        let planes: Vec<Vec<f32>> = (0..N)
            .map(|c| (0..size.len()).map(|i| ((i * 7919 + c * 104729) % 1013) as f32 / 101.3 - 4.0).collect())
            .collect();
        let image = Appearance::from_planes(size, &planes);
        let windows = [image.window(0, 0, size), image.window(4, 3, Size { w: 20, h: 15 })];
        let alphas: [fn(usize) -> f32; 4] =
            [|_| 1.0, |k| (k % 2) as f32, |k| if k % 5 == 3 { 0.5 } else { 0.0 }, |k| [0.0, 0.25, 1.0][k % 3]];
        for window in windows {
            let layer = layer(&image, window);
            for scale in [0.0, 0.4, 7.0, 80.0] {
                for (x0, len, y) in [(0, 40, 0), (3, 13, 7), (1, 8, window.size.h - 1), (5, 1, 2), (2, 0, 1)] {
                    let flow: [Vec<f32>; 2] =
                        [0.29f32, 0.53].map(|phase| (0..len).map(|k| (k as f32 * phase + 0.1).sin() * scale).collect());
                    for alpha in alphas {
                        let alpha: Vec<f32> = (0..len).map(alpha).collect();
                        let (mut dispatched, mut portable) = (vec![0.0; len * N], vec![0.0; len * N]);
                        warp_row::<N>(&layer, [x0, y], &alpha, [&flow[0], &flow[1]], &mut dispatched);
                        warp_pixels::<N>(&layer, [x0, y], &alpha, [&flow[0], &flow[1]], &mut portable, 0..len);
                        for (i, (d, p)) in dispatched.iter().zip(&portable).enumerate() {
                            if alpha[i % len.max(1)] > 0.0 {
                                assert_eq!(
                                    d.to_bits(),
                                    p.to_bits(),
                                    "{N} channels, {window:?}, scale {scale}, value {i}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    /// The vector path of [`deinterleave`] (where the CPU has it) moves every pixel where the
    /// plain loop does, for any channel count and for rows that do not fill a group.
    #[test]
    fn deinterleaving_puts_every_channel_in_its_plane() {
        for channels in [1, 3, 7, 8, 10] {
            for width in [1, 7, 8, 9, 33] {
                let pixels: Vec<f32> = (0..width * channels).map(|i| i as f32).collect();
                let mut planes = vec![-1.0; width * channels];
                deinterleave(&pixels, channels, width, &mut planes);
                for (c, plane) in planes.chunks_exact(width).enumerate() {
                    for (k, &v) in plane.iter().enumerate() {
                        assert_eq!(v, (k * channels + c) as f32, "{channels} channels, width {width}");
                    }
                }
            }
        }
    }

    /// The row warps of the vector path (where the machine has one) and the pixel-by-pixel path
    /// agree bit for bit at every visible pixel, with and without normals.
    #[test]
    fn the_row_warp_paths_agree() {
        warp_paths_agree::<PLANES_WITHOUT_NORMALS>();
        warp_paths_agree::<PLANES_WITH_NORMALS>();
    }
}
