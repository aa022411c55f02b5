//! Frame interpolation of rendered quintuplets, and image metrics.
//!
//! The crate answers one question of the data set: how much better is interpolating the
//! in-between frame with its rendered auxiliary buffers than from colour alone? It reads
//! quintuplets ([`quintuplet::Quintuplet`]), runs interpolation [`methods::Method`]s and
//! scores the results with [`metrics::Metrics`] on colour mapped by [`tonemap`].

pub mod candidate;
pub mod cli;
pub mod display;
pub mod eval;
pub mod exr_io;
pub mod extra_metrics;
pub mod flow;
pub mod image;
pub mod methods;
pub mod metrics;
pub mod predictions;
pub mod quintuplet;
pub mod regions;
pub mod synthetic;
pub mod task;
pub mod tonemap;
pub mod warp;
