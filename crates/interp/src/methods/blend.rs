//! `blend`: no motion at all, the baseline every other method must beat.

use super::Inputs;
use crate::image::Image;

/// `(1 - t) a + t b`; at the midpoint the plain average of the keys.
pub(super) fn run(inputs: &Inputs) -> Image {
    let a = &inputs.quintuplet.frame(inputs.keys[0]).color;
    let b = &inputs.quintuplet.frame(inputs.keys[1]).color;
    let t = inputs.t;
    let mut out = a.clone();
    out.data_mut().iter_mut().zip(b.data()).for_each(|(o, b)| *o = (1.0 - t) * *o + t * b);
    out
}
