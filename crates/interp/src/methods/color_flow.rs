//! `color-flow`: interpolation from the key frames' colour alone, as a renderer without
//! auxiliary buffers of the in-between frame would have to do it.
//!
//! Flow both ways between the keys on tonemapped colour, occlusion from forward–backward
//! consistency, both flows splatted to time t, then both keys backward-warped to t and blended
//! by time and by which key sees each pixel.

use super::Inputs;
use crate::flow::{estimate_flow, forward_backward_visibility, project_to_time, FlowSettings, KeySide};
use crate::image::Image;
use crate::tonemap::aces_srgb;

pub(super) fn run(inputs: &Inputs) -> Image {
    let [key_a, key_b] = inputs.keys.map(|j| inputs.quintuplet.frame(j));
    let (a, b) = (aces_srgb(&key_a.color), aces_srgb(&key_b.color));
    let settings = FlowSettings::for_size(a.width(), a.height());
    let (forward, backward) = rayon::join(|| estimate_flow(&a, &b, &settings), || estimate_flow(&b, &a, &settings));
    let seen_by_b = forward_backward_visibility(&forward, &backward);
    let seen_by_a = forward_backward_visibility(&backward, &forward);
    let t = inputs.t;
    let mid = project_to_time(
        &KeySide { image: &a, flow: &forward, visible: &seen_by_b },
        &KeySide { image: &b, flow: &backward, visible: &seen_by_a },
        t,
    );
    Image::from_fn(a.width(), a.height(), 3, |x, y, out| {
        let (fa, fb) = (mid.to_a.pixel(x, y), mid.to_b.pixel(x, y));
        let (mut ca, mut cb) = ([0.0; 3], [0.0; 3]);
        key_a.color.sample_bicubic(x as f32 + fa[0], y as f32 + fa[1], &mut ca);
        key_b.color.sample_bicubic(x as f32 + fb[0], y as f32 + fb[1], &mut cb);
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
