//! `mv-extrapolate`: the last frame pushed one more step along its own motion, from nothing
//! of the predicted frame: frame K−1's rendered motion to K−2, negated, is taken as its
//! motion to K (constant velocity), and every pixel of K−1 is forward-splatted there.
//!
//! The motion is splatted, not the colour: each pixel of K gets the motion back to K−1 of the
//! pixel that lands on it, and K−1 is then sampled there (clamped Catmull–Rom, as the other
//! warps), so a fractional motion shifts by its fraction instead of a rounded whole pixel
//! (copying colour lost to `repeat` at 0.3 px a frame). Where several pixels land on one, the
//! nearest (smallest depth) wins, then the lowest index, so the result is deterministic.
//! Pixels nobody lands on (disocclusions, the edge the view moves into) get their motion by
//! pull–push from their neighbours ([`fill_holes`]): nothing of K−1 shows them anyway.

use anyhow::{Context, Result};
use quintet_contract::channels::quintuplet::flow_to;

use super::Inputs;
use crate::flow::fill_holes;
use crate::image::Image;

pub(super) fn run(inputs: &Inputs) -> Result<Image> {
    let [before, last] = inputs.keys;
    let frame = inputs.quintuplet.frame(last);
    let motion = frame.motion[before].as_ref().with_context(|| {
        let [x, y, v] = flow_to(before);
        format!("frame {last} has no {x}, {y}, {v} channels; mv-extrapolate needs its motion to frame {before}")
    })?;
    let (w, h) = (frame.width(), frame.height());
    // Per target pixel: (depth, source) of the winner so far.
    let mut winners: Vec<Option<(f32, usize)>> = vec![None; w * h];
    for (p, &depth) in frame.depth.data().iter().enumerate() {
        let f = motion.flow.pixel(p % w, p / w);
        let (tx, ty) = (((p % w) as f32 - f[0]).round(), ((p / w) as f32 - f[1]).round());
        if !(tx >= 0.0 && ty >= 0.0 && tx < w as f32 && ty < h as f32) {
            continue;
        }
        let slot = &mut winners[ty as usize * w + tx as usize];
        if slot.is_none_or(|(nearest, _)| depth < nearest) {
            *slot = Some((depth, p));
        }
    }
    // Motion from each pixel of K back to K−1: the lander's own motion to K−2, as K−1 lies
    // one constant-velocity step back.
    let mut back = Image::new(w, h, 2);
    let known: Vec<bool> = winners.iter().map(Option::is_some).collect();
    for (target, winner) in winners.iter().enumerate() {
        if let Some((_, source)) = winner {
            back.data_mut()[2 * target..2 * target + 2].copy_from_slice(motion.flow.pixel(source % w, source / w));
        }
    }
    fill_holes(&mut back, &known);
    Ok(Image::from_fn(w, h, 3, |x, y, out| {
        let f = back.pixel(x, y);
        frame.color.sample_bicubic(x as f32 + f[0], y as f32 + f[1], out);
    }))
}
