//! `color-flow`: interpolation from the key frames' colour alone, as a renderer without
//! auxiliary buffers of the in-between frame would have to do it.
//!
//! Flow both ways between the keys on tonemapped colour, occlusion from forward–backward
//! consistency, both flows splatted to time t, then both keys backward-warped to t and blended
//! by time and by which key sees each pixel.

use super::mid_warp::warp_and_blend;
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
    warp_and_blend(&key_a.color, &key_b.color, &mid, t)
}
