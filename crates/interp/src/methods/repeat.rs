//! `repeat`: the next frame is the last one, the baseline every extrapolation must beat.

use super::Inputs;
use crate::image::Image;

/// The colour of the latest input frame (key b).
pub(super) fn run(inputs: &Inputs) -> Image {
    inputs.quintuplet.frame(inputs.keys[1]).color.clone()
}
