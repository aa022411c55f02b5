//! `aux-mv-next`: extrapolation with the predicted frame's auxiliary buffers, the setting of
//! a renderer that rasterises frame K's G-buffer and motion but not its shading.
//!
//! Frame K's rendered motion to K−1 and K−2 backward-warps both, blended by feature agreement
//! exactly as `aux-mv` blends the keys ([`blend_by_features`]); K−1 is nearer in time and gets
//! twice K−2's temporal weight, while K−2 fills what K−1 does not see. Where the motion says
//! neither sees the point (a disocclusion: no earlier frame shows it), the warp would fetch
//! the occluder; its colour is pulled–pushed from the pixels they do see instead
//! ([`fill_holes`]), a guess from the surroundings.

use anyhow::{Context, Result};
use quintet_contract::channels::quintuplet::flow_to;

use super::aux_blend::{blend_by_features, WarpSource};
use super::features::depth_scale;
use super::Inputs;
use crate::flow::fill_holes;
use crate::image::Image;

/// Temporal weights of K−2 and K−1.
const TEMPORAL: [f32; 2] = [1.0 / 3.0, 2.0 / 3.0];

pub(super) fn run(inputs: &Inputs) -> Result<Image> {
    let target = inputs.quintuplet.frame(inputs.k);
    let [a, b] = inputs.keys.map(|j| {
        target.motion[j].as_ref().with_context(|| {
            let [x, y, v] = flow_to(j);
            format!("frame {} has no {x}, {y}, {v} channels; aux-mv-next needs its motion to frame {j}", inputs.k)
        })
    });
    let [frame_a, frame_b] = inputs.keys.map(|j| inputs.quintuplet.frame(j));
    let (a, b) = (a?, b?);
    let mut color = blend_by_features(
        target,
        [
            WarpSource { frame: frame_a, motion: a, temporal: TEMPORAL[0] },
            WarpSource { frame: frame_b, motion: b, temporal: TEMPORAL[1] },
        ],
        depth_scale(target),
    );
    let seen: Vec<bool> = a.visible.data().iter().zip(b.visible.data()).map(|(a, b)| a.max(*b) > 0.5).collect();
    fill_holes(&mut color, &seen);
    Ok(color)
}
