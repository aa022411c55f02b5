//! The `quintet` command line: parses arguments and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "quintet", version, about = "Synthetic training data for frame interpolation of rendered content")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Load a Tungsten scene (meshes and textures included) and print what it contains:
    /// primitives, triangles, BSDFs and emitters by type, the camera, and every approximation.
    Inspect {
        /// The scene file (Tungsten JSON).
        scene: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { scene } => quintet::scene::load(&scene).map(|s| print!("{}", quintet::inspect::summary(&s))),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}
