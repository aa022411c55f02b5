//! Occlusion reasoning from forward–backward flow consistency.

use crate::image::Image;

/// 1 where following `forward` and then `backward` returns near the start (so the pixel is
/// seen in the other image), else 0; also 0 where `forward` leaves the frame. The test is
/// `|f + b|² ≤ 0.01 (|f|² + |b|²) + 0.5` (Sundaram et al. 2010).
pub fn forward_backward_visibility(forward: &Image, backward: &Image) -> Image {
    let (w, h) = (forward.width() as f32, forward.height() as f32);
    Image::from_fn(forward.width(), forward.height(), 1, |x, y, out| {
        let f = forward.pixel(x, y);
        let (tx, ty) = (x as f32 + f[0], y as f32 + f[1]);
        let inside = tx > -0.5 && ty > -0.5 && tx < w - 0.5 && ty < h - 0.5;
        let mut b = [0.0; 2];
        backward.sample_bilinear(tx, ty, &mut b);
        let sum = (f[0] + b[0]).powi(2) + (f[1] + b[1]).powi(2);
        let norms = f[0] * f[0] + f[1] * f[1] + b[0] * b[0] + b[1] * b[1];
        out[0] = if inside && sum <= 0.01 * norms + 0.5 { 1.0 } else { 0.0 };
    })
}
