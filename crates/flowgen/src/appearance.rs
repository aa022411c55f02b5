//! Static images (SampleStaticCGImage's result): colour, albedo, depth and optional normals.

use quintet_contract::channels::flowset::FRAME_PLANES;
use quintet_contract::channels::quintuplet::{ALBEDO, COLOR, DEPTH as DEPTH_CHANNEL, NORMAL};

use crate::grid::{Size, Window};

/// Index of the depth plane: after colour and albedo, as in [`FRAME_PLANES`].
pub const DEPTH: usize = COLOR.names.len() + ALBEDO.names.len();
/// Number of planes without and with normals (which come last, being optional).
pub const PLANES_WITHOUT_NORMALS: usize = DEPTH + DEPTH_CHANNEL.names.len();
pub const PLANES_WITH_NORMALS: usize = PLANES_WITHOUT_NORMALS + NORMAL.names.len();

/// The quintuplet channel names of an [`Appearance`]'s planes, in order (the contract's
/// [`FRAME_PLANES`]); the last three only when it has normals.
pub fn plane_names() -> impl Iterator<Item = &'static str> {
    FRAME_PLANES.into_iter().flat_map(|(source, _)| source.names.iter().copied())
}

/// A static frame: pixels row-major, each with its channels named by [`plane_names`]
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

/// The largest depth of every `w`-wide run of each row of an image, so that the largest depth
/// of any window of that width is a maximum over its rows (a layer's depth shift needs it for
/// every layer, and a sample's few images serve many layers).
#[derive(Debug, Clone)]
pub struct DepthRuns {
    /// Runs per row: `image width − w + 1`.
    runs: usize,
    /// Row after row, the maximum of each run, by its first column.
    maxima: Vec<f32>,
}

impl DepthRuns {
    /// The runs of `image` (at least `w` wide) of width `w ≥ 1`.
    pub fn new(image: &Appearance, w: usize) -> DepthRuns {
        let mut runs = DepthRunsBuilder::new(image.size, w);
        for row in image.data.chunks_exact(image.size.w * image.channels) {
            runs.add_row(row.chunks_exact(image.channels).map(|pixel| pixel[DEPTH]));
        }
        runs.finish()
    }

    /// The largest depth inside `window` (whose width the runs were made for), at least 0.
    pub fn window_max(&self, window: &Window) -> f32 {
        debug_assert!(window.x0 < self.runs, "window inside the image");
        let rows = self.maxima[window.y0 * self.runs..].chunks_exact(self.runs).take(window.size.h);
        rows.fold(0.0, |m, row| m.max(row[window.x0]))
    }
}

/// [`DepthRuns`] of an image given row by row, so that an image being painted can give each
/// row while it is still in cache. By van Herk's algorithm: per `w`-aligned block, the maxima
/// from the block's start and to its end, two of which make up any run. Eight rows side by
/// side, so that the running maxima are vector operations rather than chains of dependent
/// comparisons.
pub struct DepthRunsBuilder {
    w: usize,
    runs: usize,
    maxima: Vec<f32>,
    /// Per column, the depth of the rows of the group being collected.
    depth: Vec<[f32; RUN_ROWS]>,
    /// Rows collected in the group.
    rows: usize,
    from_start: Vec<[f32; RUN_ROWS]>,
    to_end: Vec<[f32; RUN_ROWS]>,
}

/// Rows that [`DepthRunsBuilder`] processes side by side.
const RUN_ROWS: usize = 8;

impl DepthRunsBuilder {
    /// A builder for the runs of width `w ≥ 1` of an image of `size` (at least `w` wide).
    pub fn new(size: Size, w: usize) -> DepthRunsBuilder {
        assert!(w >= 1 && w <= size.w, "runs of width {w} in rows of {}", size.w);
        let runs = size.w - w + 1;
        let columns = vec![[0.0f32; RUN_ROWS]; size.w];
        DepthRunsBuilder {
            w,
            runs,
            maxima: Vec::with_capacity(runs * size.h),
            depth: columns.clone(),
            rows: 0,
            from_start: columns.clone(),
            to_end: columns,
        }
    }

    /// Takes the next row's depth, one value per column.
    pub fn add_row(&mut self, depth: impl Iterator<Item = f32>) {
        let r = self.rows;
        for (d, z) in self.depth.iter_mut().zip(depth) {
            d[r] = z;
        }
        self.rows += 1;
        if self.rows == RUN_ROWS {
            self.flush();
        }
    }

    /// The runs of every row given.
    pub fn finish(mut self) -> DepthRuns {
        self.flush();
        debug_assert_eq!(self.maxima.len(), self.maxima.capacity(), "every row given");
        DepthRuns { runs: self.runs, maxima: self.maxima }
    }

    /// The runs of the rows collected (lanes past them hold stale values, which no run of
    /// those rows reads).
    fn flush(&mut self) {
        let max = |a: [f32; RUN_ROWS], b: [f32; RUN_ROWS]| -> [f32; RUN_ROWS] {
            std::array::from_fn(|r| if b[r] > a[r] { b[r] } else { a[r] })
        };
        let w = self.w;
        let blocks = self.depth.chunks(w).zip(self.from_start.chunks_mut(w)).zip(self.to_end.chunks_mut(w));
        for ((block, start), end) in blocks {
            let mut m = [f32::NEG_INFINITY; RUN_ROWS];
            for (s, &d) in start.iter_mut().zip(block) {
                m = max(m, d);
                *s = m;
            }
            let mut m = [f32::NEG_INFINITY; RUN_ROWS];
            for (e, &d) in end.iter_mut().zip(block).rev() {
                m = max(m, d);
                *e = m;
            }
        }
        for r in 0..self.rows {
            let (to_end, from_start) = (&self.to_end, &self.from_start[w - 1..]);
            self.maxima.extend((0..self.runs).map(|x| to_end[x][r].max(from_start[x][r])));
        }
        self.rows = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_runs_give_every_window_s_largest_depth() {
        let size = Size { w: 23, h: 13 };
        let depth: Vec<f32> = (0..size.len()).map(|i| ((i * 7919) % 101) as f32 * 0.5).collect();
        let planes: Vec<Vec<f32>> = (0..PLANES_WITHOUT_NORMALS)
            .map(|p| if p == DEPTH { depth.clone() } else { vec![0.3; size.len()] })
            .collect();
        let image = Appearance::from_planes(size, &planes);
        for w in [1, 4, 10, 12, 23] {
            let runs = DepthRuns::new(&image, w);
            for (x0, y0, h) in [(0, 0, 13), (size.w - w, 1, 9), ((size.w - w) / 2, 9, 4), (1.min(size.w - w), 12, 1)] {
                let window = image.window(x0, y0, Size { w, h });
                let expected = (y0..y0 + h)
                    .flat_map(|y| depth[y * size.w + x0..y * size.w + x0 + w].iter().copied())
                    .fold(0.0, f32::max);
                assert_eq!(runs.window_max(&window), expected, "width {w} at ({x0}, {y0})");
            }
        }
    }
}
