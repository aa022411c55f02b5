//! The synthesis step of the key-to-key flow methods (`color-flow`, `key-mv-warp`): both keys
//! backward-warped along the flow projected to time t, blended by time and by which key sees
//! each pixel. Only the flows differ between them, so the step lives once.

use crate::flow::MidFlow;
use crate::image::Image;

/// Frame K's colour from the keys' linear colour `a`, `b` and the flow `mid` at time `t`.
pub(super) fn warp_and_blend(a: &Image, b: &Image, mid: &MidFlow, t: f32) -> Image {
    Image::from_fn(a.width(), a.height(), 3, |x, y, out| {
        let (fa, fb) = (mid.to_a.pixel(x, y), mid.to_b.pixel(x, y));
        let (mut ca, mut cb) = ([0.0; 3], [0.0; 3]);
        a.sample_bicubic(x as f32 + fa[0], y as f32 + fa[1], &mut ca);
        b.sample_bicubic(x as f32 + fb[0], y as f32 + fb[1], &mut cb);
        let seen = mid.visible.pixel(x, y);
        let (mut wa, mut wb) = ((1.0 - t) * seen[0], t * seen[1]);
        if wa + wb <= 0.0 {
            (wa, wb) = (1.0 - t, t);
        }
        for (o, (ca, cb)) in out.iter_mut().zip(ca.iter().zip(cb)) {
            *o = (wa * ca + wb * cb) / (wa + wb);
        }
    })
}
