//! Exact ground-truth motion between rendered frames: flow and visibility from one frame to
//! another, computed from each frame's camera, depth and id buffers and every primitive's pose
//! (the data contract's `flow_to_J.X/Y/V`, `docs/dataset-format.md`), and where that motion
//! carries the colour too (`flow_to_J.reliable`: the surface class and the direct light).
//!
//! Nothing here is estimated: the point seen through a pixel centre is rebuilt from its depth,
//! moved rigidly with its primitive and projected by the other camera, in f64. Visibility compares
//! the moved point's depth with the other frame's depth buffer around where it lands.

mod camera;
mod flow;
mod frame;
mod lighting;
mod reliability;
mod transfer;

#[cfg(test)]
mod tests;

pub use camera::CameraModel;
pub use flow::{flow, Flow, DEPTH_TOLERANCE, MAX_FLOW_PX};
pub use frame::FrameGeometry;
pub use lighting::{AREA_SAMPLES, ENVIRONMENT_DIRECTIONS};
pub use reliability::{ShadedFrame, VariantLight, LIGHTING_CHANGE};
