//! Classical optical flow: coarse-to-fine Lucas–Kanade with iterative warping, forward–backward
//! consistency, projection of key-to-key flow to an intermediate time, and hole filling.
//!
//! It works on images of any channel count, so the same estimator serves colour-only
//! interpolation (tonemapped colour) and auxiliary-buffer interpolation (albedo, normal, depth).

mod consistency;
mod fill;
mod lucas_kanade;
mod project;
mod pyramid;

pub use consistency::forward_backward_visibility;
pub use fill::fill_holes;
pub use lucas_kanade::{estimate_flow, FlowSettings};
pub use project::{project_to_time, KeySide, MidFlow};
