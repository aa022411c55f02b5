//! `key-mv-warp`: interpolation from the key frames and their engine motion vectors only, as
//! frame generation in games does it (no buffers of the in-between frame exist there).
//!
//! It is `color-flow` with the estimated flows replaced by what the keys carry: key a's
//! rendered `flow_to_b` and key b's `flow_to_a`, with their `V` as visibility. Splatting them
//! to time t scales each key's motion by t (or 1 − t), i.e. assumes linear motion between
//! the keys; the motion to frame K that the keys also carry is not used, as a game has none.

use anyhow::{Context, Result};
use quintet_contract::channels::quintuplet::flow_to;

use super::mid_warp::warp_and_blend;
use super::Inputs;
use crate::flow::{project_to_time, KeySide};
use crate::image::Image;
use crate::tonemap::aces_srgb;

pub(super) fn run(inputs: &Inputs) -> Result<Image> {
    let [a, b] = inputs.keys;
    let [key_a, key_b] = inputs.keys.map(|j| inputs.quintuplet.frame(j));
    let motion = |from: usize, to: usize| {
        inputs.quintuplet.frame(from).motion[to].as_ref().with_context(|| {
            let [x, y, v] = flow_to(to);
            format!("frame {from} has no {x}, {y}, {v} channels; key-mv-warp needs each key's motion to the other")
        })
    };
    let (forward, backward) = (motion(a, b)?, motion(b, a)?);
    let (display_a, display_b) = (aces_srgb(&key_a.color), aces_srgb(&key_b.color));
    let mid = project_to_time(
        &KeySide { image: &display_a, flow: &forward.flow, visible: &forward.visible },
        &KeySide { image: &display_b, flow: &backward.flow, visible: &backward.visible },
        inputs.t,
    );
    Ok(warp_and_blend(&key_a.color, &key_b.color, &mid, inputs.t))
}
