//! `quintet flowgen` as a stand-alone program, for use before or without the main binary
//! (benchmarks, the Python stream test): `cargo run --release -p quintet-flowgen --example flowgen -- --help`.

use clap::Parser;

/// The layered synthetic optical-flow data set generator (same options as `quintet flowgen`).
#[derive(Parser)]
#[command(name = "flowgen")]
struct Cli {
    #[command(flatten)]
    args: quintet_flowgen::cli::FlowgenArgs,
}

fn main() -> anyhow::Result<()> {
    quintet_flowgen::cli::run(&Cli::parse().args)
}
