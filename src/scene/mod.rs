//! Scenes: Tungsten files in, a renderer-neutral [`Scene`] out.

pub mod cylinder;
pub mod fiber;
pub mod json;
pub mod mesh;
pub mod metals;
pub mod model;
pub mod node;
pub mod refused;
pub mod surface_class;
pub mod transform;
pub mod tungsten;

pub use model::*;
pub use tungsten::load;
