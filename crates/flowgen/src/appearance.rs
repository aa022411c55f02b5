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

/// A static frame: row-major planes named by [`PLANE_NAMES`] (7, or 10 with normals).
#[derive(Debug, Clone, PartialEq)]
pub struct Appearance {
    pub size: Size,
    pub planes: Vec<Vec<f32>>,
}

impl Appearance {
    /// Whether the normal planes are present.
    pub fn has_normals(&self) -> bool {
        self.planes.len() == PLANES_WITH_NORMALS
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
        let mut planes = vec![vec![0.0; size.len()]; self.planes.len()];
        for y in 0..size.h {
            for x in 0..size.w {
                let taps = window.taps((x as f32 + 0.5) * sx - 0.5, (y as f32 + 0.5) * sy - 0.5);
                for (out, src) in planes.iter_mut().zip(&self.planes) {
                    out[y * size.w + x] = taps.sample(src);
                }
            }
        }
        Appearance { size, planes }
    }
}
