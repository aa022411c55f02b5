//! `quintet metrics` and `quintet interp`: the command-line surface of the interpolation crate.

use std::path::PathBuf;

use anyhow::Result;

use crate::display::load_display_image;
use crate::metrics::Metrics;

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

/// Runs `quintet metrics`: every metric between two images, EXRs tonemapped first.
pub fn run_metrics(args: &MetricsArgs) -> Result<()> {
    let reference = load_display_image(&args.reference)?;
    let test = load_display_image(&args.test)?;
    let metrics = Metrics::compute(&reference, &test).map_err(|error| {
        error.context(format!("cannot compare {} with {}", args.reference.display(), args.test.display()))
    })?;
    if args.json {
        println!("{}", serde_json::to_string(&metrics)?);
    } else {
        println!("{}", metrics.to_lines());
    }
    Ok(())
}
