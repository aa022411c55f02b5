//! Backward warping: reading an image at positions displaced by a flow field.

use crate::image::Image;

/// `out(p) = source(p + flow(p))`, bilinear and clamped to the edge; `flow` has 2 channels
/// (x right, y down, in pixels) and the size of the output.
pub fn backward_warp(source: &Image, flow: &Image) -> Image {
    Image::from_fn(flow.width(), flow.height(), source.channels(), |x, y, out| {
        let f = flow.pixel(x, y);
        source.sample_bilinear(x as f32 + f[0], y as f32 + f[1], out);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifts_by_whole_pixels() {
        let source = Image::from_fn(4, 1, 1, |x, _, p| p[0] = x as f32);
        let flow = Image::from_fn(4, 1, 2, |_, _, f| f.copy_from_slice(&[1.0, 0.0]));
        assert_eq!(backward_warp(&source, &flow).data(), &[1.0, 2.0, 3.0, 3.0]);
    }
}
