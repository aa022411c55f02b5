//! `Image`: a width × height grid of interleaved `f32` channels, row 0 at the top.
//!
//! One type serves colour (3 channels), auxiliary buffers, flow fields (2) and masks (1),
//! so sampling, warping and filtering are written once for all of them.

use anyhow::{ensure, Result};
use rayon::prelude::*;

/// A row-major image of `channels` interleaved `f32` values per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    width: usize,
    height: usize,
    channels: usize,
    data: Vec<f32>,
}

impl Image {
    /// An image of zeros.
    pub fn new(width: usize, height: usize, channels: usize) -> Self {
        Self { width, height, channels, data: vec![0.0; width * height * channels] }
    }

    /// Wraps interleaved samples; fails if their count is not `width * height * channels`.
    pub fn from_vec(width: usize, height: usize, channels: usize, data: Vec<f32>) -> Result<Self> {
        ensure!(
            data.len() == width * height * channels,
            "image of {width}x{height} with {channels} channels needs {} samples, got {}",
            width * height * channels,
            data.len()
        );
        Ok(Self { width, height, channels, data })
    }

    /// Builds an image by evaluating `f(x, y, pixel)` for every pixel, rows in parallel.
    pub fn from_fn(width: usize, height: usize, channels: usize, f: impl Fn(usize, usize, &mut [f32]) + Sync) -> Self {
        let mut image = Self::new(width, height, channels);
        image.par_rows_mut().for_each(|(y, row)| {
            for (x, pixel) in row.chunks_exact_mut(channels.max(1)).enumerate() {
                f(x, y, pixel);
            }
        });
        image
    }

    /// Interleaves equally long planes, one per channel.
    pub fn from_planes(width: usize, height: usize, planes: &[&[f32]]) -> Result<Self> {
        let count = width * height;
        for (c, plane) in planes.iter().enumerate() {
            ensure!(
                plane.len() == count,
                "plane {c} has {} samples, a {width}x{height} image needs {count}",
                plane.len()
            );
        }
        Ok(Self::from_fn(width, height, planes.len(), |x, y, pixel| {
            for (value, plane) in pixel.iter_mut().zip(planes) {
                *value = plane[y * width + x];
            }
        }))
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Channels per pixel.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width * self.height
    }

    /// All samples, interleaved, row-major.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// All samples, mutable.
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }

    /// The channels of pixel (x, y).
    pub fn pixel(&self, x: usize, y: usize) -> &[f32] {
        let start = (y * self.width + x) * self.channels;
        &self.data[start..start + self.channels]
    }

    /// Channel `c` as its own plane (e.g. to write it to a file).
    pub fn plane(&self, c: usize) -> Vec<f32> {
        self.data.chunks_exact(self.channels).map(|pixel| pixel[c]).collect()
    }

    /// Rows with their index, in parallel, for writing.
    pub fn par_rows_mut(&mut self) -> impl IndexedParallelIterator<Item = (usize, &mut [f32])> {
        let stride = (self.width * self.channels).max(1);
        self.data.par_chunks_mut(stride).enumerate()
    }

    /// True when both images have the same width, height and channel count.
    pub fn same_shape(&self, other: &Image) -> bool {
        (self.width, self.height, self.channels) == (other.width, other.height, other.channels)
    }

    /// Bilinear sample at continuous pixel-index coordinates (pixel (x, y) has its centre at
    /// (x, y) here), clamped to the edge; a non-finite coordinate reads pixel 0 of that axis.
    pub fn sample_bilinear(&self, x: f32, y: f32, out: &mut [f32]) {
        self.sample_taps(&BilinearTaps::new(x, y, self.width, self.height), out);
    }

    /// The bilinear sample described by `taps` (which must be made for this image's size), for
    /// reading several equally sized images at one position.
    #[inline]
    pub fn sample_taps(&self, taps: &BilinearTaps, out: &mut [f32]) {
        let c = self.channels;
        let out = &mut out[..c];
        out.fill(0.0);
        for (&p, w) in taps.pixels.iter().zip(taps.weights) {
            let pixel = &self.data[p * c..p * c + c];
            out.iter_mut().zip(pixel).for_each(|(o, v)| *o += w * v);
        }
    }

    /// Catmull–Rom bicubic sample at continuous pixel-index coordinates, edge-clamped, each
    /// channel limited to the range of the 2 × 2 nearest pixels (so no overshoot at edges).
    ///
    /// Sharper than bilinear: a half-pixel shift of a box-filtered edge stays nearly as steep
    /// instead of spreading over two pixels, which is most of what a warp loses at edges.
    pub fn sample_bicubic(&self, x: f32, y: f32, out: &mut [f32]) {
        match self.channels {
            3 => out[..3].copy_from_slice(&self.bicubic::<3>(x, y)),
            1 => out[0] = self.bicubic::<1>(x, y)[0],
            c => panic!("sample_bicubic takes 1- or 3-channel images, not {c}"),
        }
    }

    /// [`Self::sample_bicubic`] for `C` channels: rows first (each of the four rows' horizontal
    /// sum), then the vertical sum of those; the clamp range from the middle 2 × 2.
    #[inline]
    fn bicubic<const C: usize>(&self, x: f32, y: f32) -> [f32; C] {
        let (xs, wx) = cubic_axis(x, self.width);
        let (ys, wy) = cubic_axis(y, self.height);
        let pixel = |row: usize, column: usize| -> [f32; C] {
            let p = (row * self.width + column) * C;
            self.data[p..p + C].try_into().expect("C channels")
        };
        let mut sum = [0.0f32; C];
        // Away from the border the four columns are consecutive: one slice per row.
        let consecutive = xs[3] == xs[0] + 3;
        for (&row, &weight_y) in ys.iter().zip(&wy) {
            let mut across = [0.0f32; C];
            if consecutive {
                let start = (row * self.width + xs[0]) * C;
                let block = &self.data[start..start + 4 * C];
                for (i, &weight_x) in wx.iter().enumerate() {
                    for c in 0..C {
                        across[c] += weight_x * block[i * C + c];
                    }
                }
            } else {
                for (&column, &weight_x) in xs.iter().zip(&wx) {
                    let value = pixel(row, column);
                    for c in 0..C {
                        across[c] += weight_x * value[c];
                    }
                }
            }
            for c in 0..C {
                sum[c] += weight_y * across[c];
            }
        }
        let nearest = [pixel(ys[1], xs[1]), pixel(ys[1], xs[2]), pixel(ys[2], xs[1]), pixel(ys[2], xs[2])];
        std::array::from_fn(|c| {
            let low = nearest.iter().map(|p| p[c]).fold(f32::INFINITY, f32::min);
            let high = nearest.iter().map(|p| p[c]).fold(f32::NEG_INFINITY, f32::max);
            sum[c].max(low).min(high)
        })
    }
}

/// The four pixels and weights of one bilinear sample, edge-clamped.
#[derive(Debug, Clone, Copy)]
pub struct BilinearTaps {
    /// Pixel indices (y * width + x).
    pub pixels: [usize; 4],
    /// Their weights, summing to 1.
    pub weights: [f32; 4],
}

impl BilinearTaps {
    /// Taps for position (x, y) in pixel-index coordinates in a `width` × `height` image.
    pub fn new(x: f32, y: f32, width: usize, height: usize) -> Self {
        let (x0, x1, fx) = axis_taps(x, width);
        let (y0, y1, fy) = axis_taps(y, height);
        let (row0, row1) = (y0 * width, y1 * width);
        Self {
            pixels: [row0 + x0, row0 + x1, row1 + x0, row1 + x1],
            weights: [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy],
        }
    }
}

/// The four indices (edge-clamped) and Catmull–Rom weights of a cubic sample at `t` on an axis
/// of `size` samples; positions outside [0, size - 1] are clamped first.
fn cubic_axis(t: f32, size: usize) -> ([usize; 4], [f32; 4]) {
    let last = size.saturating_sub(1);
    let t = if t.is_finite() { t.clamp(0.0, last as f32) } else { 0.0 };
    let i = t as usize;
    let f = t - i as f32;
    let index = |offset: isize| (i as isize + offset).clamp(0, last as isize) as usize;
    let (f2, f3) = (f * f, f * f * f);
    let weights = [
        0.5 * (-f3 + 2.0 * f2 - f),
        0.5 * (3.0 * f3 - 5.0 * f2 + 2.0),
        0.5 * (-3.0 * f3 + 4.0 * f2 + f),
        0.5 * (f3 - f2),
    ];
    ([index(-1), index(0), index(1), index(2)], weights)
}

/// The two neighbouring indices and the weight of the second for sampling at `t` on an axis of
/// `size` samples, clamped to [0, size - 1].
fn axis_taps(t: f32, size: usize) -> (usize, usize, f32) {
    let last = size.saturating_sub(1) as f32;
    let t = if t.is_finite() { t.clamp(0.0, last) } else { 0.0 };
    // t ≥ 0, so truncation is the floor (and avoids a libm call).
    let i0 = t as usize;
    let i1 = (i0 + 1).min(size.saturating_sub(1));
    (i0, i1, t - i0 as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_interpolates_and_clamps() {
        let image = Image::from_vec(2, 1, 1, vec![0.0, 1.0]).unwrap();
        let mut out = [0.0];
        image.sample_bilinear(0.25, 0.0, &mut out);
        assert!((out[0] - 0.25).abs() < 1e-6);
        image.sample_bilinear(9.0, -3.0, &mut out);
        assert_eq!(out[0], 1.0);
        image.sample_bilinear(f32::NAN, f32::INFINITY, &mut out);
        assert_eq!(out[0], 0.0);
    }

    #[test]
    fn bicubic_is_exact_on_pixels_and_never_overshoots_an_edge() {
        let step = Image::from_fn(6, 1, 1, |x, _, p| p[0] = if x < 3 { 0.0 } else { 1.0 });
        let mut out = [0.0];
        for x in 0..6 {
            step.sample_bicubic(x as f32, 0.0, &mut out);
            assert_eq!(out[0], step.pixel(x, 0)[0]);
        }
        for i in 0..=50 {
            step.sample_bicubic(i as f32 * 0.1, 0.0, &mut out);
            assert!((0.0..=1.0).contains(&out[0]), "overshoot {} at {}", out[0], i as f32 * 0.1);
        }
        step.sample_bicubic(2.5, 0.0, &mut out);
        assert!((out[0] - 0.5).abs() < 1e-6);
        step.sample_bicubic(f32::NAN, f32::NEG_INFINITY, &mut out);
        assert_eq!(out[0], 0.0);
        let one = Image::from_vec(1, 1, 1, vec![0.25]).unwrap();
        one.sample_bicubic(0.7, -4.0, &mut out);
        assert_eq!(out[0], 0.25);
    }

    #[test]
    fn from_vec_rejects_wrong_length() {
        let error = Image::from_vec(2, 2, 3, vec![0.0; 5]).unwrap_err();
        assert!(error.to_string().contains("needs 12 samples, got 5"));
    }
}
