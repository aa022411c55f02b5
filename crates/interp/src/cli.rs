//! `quintet metrics` and `quintet interp`: the command-line surface of the interpolation crate.

use std::path::PathBuf;

/// Options of `quintet metrics`.
#[derive(Debug, clap::Args)]
pub struct MetricsArgs {
    /// The reference image (EXR or PNG).
    pub reference: PathBuf,
    /// The image to score against the reference (EXR or PNG).
    pub test: PathBuf,
    /// Print the metrics as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Runs `quintet metrics`.
pub fn run_metrics(_args: &MetricsArgs) -> anyhow::Result<()> {
    anyhow::bail!("quintet metrics is not implemented yet")
}
