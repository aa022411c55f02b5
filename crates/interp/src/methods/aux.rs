//! `aux-mv` and `aux-flow`: interpolation with frame K's auxiliary buffers.
//!
//! Both warp the keys to frame K along motion from K and blend by feature agreement
//! ([`blend_by_features`]); they differ only in where the motion comes from: rendered
//! (`flow_to_J` and its `V`) or estimated on the features of frame K and each key, with
//! visibility from forward–backward consistency.

use anyhow::{Context, Result};
use quintet_contract::channels::quintuplet::flow_to;

use super::aux_blend::{blend_by_features, WarpSource};
use super::features::{depth_scale, feature_image};
use super::Inputs;
use crate::flow::{estimate_flow, forward_backward_visibility, FlowSettings};
use crate::image::Image;
use crate::quintuplet::Motion;

/// `aux-mv`: the renderer's motion from frame K to each key.
pub(super) fn run_rendered(inputs: &Inputs) -> Result<Image> {
    let target = inputs.quintuplet.frame(inputs.k);
    let [a, b] = inputs.keys.map(|j| {
        target.motion[j].as_ref().with_context(|| {
            let [x, y, v] = flow_to(j);
            format!(
                "frame {} has no {x}, {y}, {v} channels; aux-mv needs the rendered motion from \
                 the in-between frame to each key frame",
                inputs.k
            )
        })
    });
    Ok(blend(inputs, [a?, b?]))
}

/// `aux-flow`: motion from frame K to each key estimated on the auxiliary features.
pub(super) fn run_estimated(inputs: &Inputs) -> Image {
    let target = inputs.quintuplet.frame(inputs.k);
    let scale = depth_scale(target);
    let target_features = feature_image(target, scale);
    let settings = FlowSettings::for_size(target.width(), target.height());
    let estimate = |j: usize| {
        let key_features = feature_image(inputs.quintuplet.frame(j), scale);
        let (to_key, from_key) = rayon::join(
            || estimate_flow(&target_features, &key_features, &settings),
            || estimate_flow(&key_features, &target_features, &settings),
        );
        let visible = forward_backward_visibility(&to_key, &from_key);
        Motion { flow: to_key, visible, reliable: None }
    };
    let (a, b) = rayon::join(|| estimate(inputs.keys[0]), || estimate(inputs.keys[1]));
    blend(inputs, [&a, &b])
}

fn blend(inputs: &Inputs, motions: [&Motion; 2]) -> Image {
    let target = inputs.quintuplet.frame(inputs.k);
    let [a, b] = inputs.keys.map(|j| inputs.quintuplet.frame(j));
    blend_by_features(
        target,
        [
            WarpSource { frame: a, motion: motions[0], temporal: 1.0 - inputs.t },
            WarpSource { frame: b, motion: motions[1], temporal: inputs.t },
        ],
        depth_scale(target),
    )
}
