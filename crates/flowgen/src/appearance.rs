//! Static images (SampleStaticCGImage's result): colour, albedo, depth and optional normals.

use crate::grid::{Size, Window};

/// Names of the planes of an [`Appearance`], in order; the last three only when it has normals.
pub const PLANE_NAMES: [&str; 10] =
    ["R", "G", "B", "albedo.R", "albedo.G", "albedo.B", "Z", "normal.X", "normal.Y", "normal.Z"];
/// Index of the depth plane.
pub const DEPTH: usize = 6;
/// Number of planes without and with normals.
pub const PLANES_WITHOUT_NORMALS: usize = 7;
pub const PLANES_WITH_NORMALS: usize = 10;

/// A static frame: pixels row-major, each with its channels named by [`PLANE_NAMES`]
/// interleaved (7, or 10 with normals), so one bilinear tap reads one pixel's channels
/// together.
#[derive(Debug, Clone, PartialEq)]
pub struct Appearance {
    pub size: Size,
    /// Channels per pixel.
    pub channels: usize,
    /// `size.len() × channels` values.
    pub data: Vec<f32>,
}

impl Appearance {
    /// Interleaves row-major planes (one per channel).
    pub fn from_planes(size: Size, planes: &[Vec<f32>]) -> Appearance {
        let channels = planes.len();
        let mut data = vec![0.0; size.len() * channels];
        for (c, plane) in planes.iter().enumerate() {
            for (pixel, &v) in data.chunks_exact_mut(channels).zip(plane) {
                pixel[c] = v;
            }
        }
        Appearance { size, channels, data }
    }

    /// Whether the normal channels are present.
    pub fn has_normals(&self) -> bool {
        self.channels == PLANES_WITH_NORMALS
    }

    /// The channels of pixel `i`.
    pub fn pixel(&self, i: usize) -> &[f32] {
        &self.data[i * self.channels..][..self.channels]
    }

    /// The window of a `crop`-sized region at `(x0, y0)`.
    pub fn window(&self, x0: usize, y0: usize, crop: Size) -> Window {
        Window { stride: self.size.w, x0, y0, size: crop }
    }

    /// Bilinear resize to `size` (pixel centres mapped onto pixel centres).
    pub fn resized(&self, size: Size) -> Appearance {
        let window = Window::full(self.size);
        let sx = self.size.w as f32 / size.w as f32;
        let sy = self.size.h as f32 / size.h as f32;
        let mut data = vec![0.0; size.len() * self.channels];
        for (i, out) in data.chunks_exact_mut(self.channels).enumerate() {
            let (x, y) = (i % size.w, i / size.w);
            let taps = window.taps((x as f32 + 0.5) * sx - 0.5, (y as f32 + 0.5) * sy - 0.5);
            taps.sample_pixels(&self.data, out);
        }
        Appearance { size, channels: self.channels, data }
    }
}
