//! Frame interpolation of rendered quintuplets, and image metrics.

pub mod cli;
