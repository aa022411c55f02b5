//! The layered synthetic optical-flow data set (supplementary Algorithm 1).

pub mod cli;
