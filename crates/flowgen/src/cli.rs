//! `quintet flowgen`: the command-line surface of the flow-set generator.

use std::path::PathBuf;

/// Options of `quintet flowgen`.
#[derive(Debug, clap::Args)]
pub struct FlowgenArgs {
    /// Output directory (gets `flowset.json` and `samples/<n>.exr`).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of samples to generate.
    #[arg(long)]
    pub count: u64,
}

/// Runs `quintet flowgen`.
pub fn run(_args: &FlowgenArgs) -> anyhow::Result<()> {
    anyhow::bail!("quintet flowgen is not implemented yet")
}
