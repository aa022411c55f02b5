//! Image pyramids for coarse-to-fine estimation.

use crate::image::Image;

/// Halves each side (rounding up) by averaging 2 × 2 blocks, clamped at odd edges.
pub fn downsample(image: &Image) -> Image {
    let (w, h) = (image.width(), image.height());
    let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
    Image::from_fn(w2, h2, image.channels(), |x, y, out| {
        out.fill(0.0);
        for (sx, sy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let p = image.pixel((2 * x + sx).min(w - 1), (2 * y + sy).min(h - 1));
            out.iter_mut().zip(p).for_each(|(o, v)| *o += 0.25 * v);
        }
    })
}

/// Resamples a coarse flow field to `width` × `height`, scaling the vectors by the size ratio.
pub fn upsample_flow(coarse: &Image, width: usize, height: usize) -> Image {
    let sx = coarse.width() as f32 / width as f32;
    let sy = coarse.height() as f32 / height as f32;
    Image::from_fn(width, height, 2, |x, y, out| {
        coarse.sample_bilinear((x as f32 + 0.5) * sx - 0.5, (y as f32 + 0.5) * sy - 0.5, out);
        out[0] /= sx;
        out[1] /= sy;
    })
}

/// Levels from full resolution down, each half the last, while the smaller side stays at least
/// `min_size`, at most `max_levels` in all.
pub fn build(image: &Image, max_levels: usize, min_size: usize) -> Vec<Image> {
    let mut levels = vec![image.clone()];
    while levels.len() < max_levels {
        let last = levels.last().expect("pyramid has a level");
        if last.width().min(last.height()) / 2 < min_size {
            break;
        }
        levels.push(downsample(last));
    }
    levels
}
