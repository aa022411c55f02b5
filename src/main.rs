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

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Backend {
    /// Mitsuba 3 (through its Python package, in quintet's own environment).
    Mitsuba,
}

#[derive(Subcommand)]
enum Command {
    /// Load a Tungsten scene (meshes and textures included) and print what it contains:
    /// primitives, triangles, BSDFs and emitters by type, the camera, and every approximation.
    Inspect {
        /// The scene file (Tungsten JSON).
        scene: PathBuf,
    },
    /// Render a scene's own camera: `DIR/frame.exr` (linear colour, albedo, normal, depth, id
    /// under the data contract's channel names) and `DIR/frame.png` (a tonemapped preview).
    Render {
        /// The scene file (Tungsten JSON).
        scene: PathBuf,
        /// Output directory (created if needed).
        #[arg(long)]
        out: PathBuf,
        /// Image size as WIDTHxHEIGHT, e.g. 320x195 [default: the scene camera's].
        #[arg(long, value_parser = quintet::commands::parse_resolution)]
        resolution: Option<(u32, u32)>,
        /// Samples per pixel of the colour pass [default: the scene's `renderer.spp`].
        #[arg(long)]
        spp: Option<u32>,
        /// Seed of the colour pass's sampler.
        #[arg(long, default_value_t = 0)]
        seed: u32,
        /// Renderer.
        #[arg(long, value_enum, default_value_t = Backend::Mitsuba)]
        backend: Backend,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { scene } => inspect(&scene),
        Command::Render { scene, out, resolution, spp, seed, backend: Backend::Mitsuba } => {
            render(&quintet::commands::RenderOptions { scene, out, resolution, spp, seed })
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

/// Prints `text` to stdout; a closed pipe (`quintet inspect … | head`) is not an error.
fn emit(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(error) if error.kind() != std::io::ErrorKind::BrokenPipe => Err(error.into()),
        _ => Ok(()),
    }
}

fn inspect(scene: &std::path::Path) -> anyhow::Result<()> {
    let scene = quintet::scene::load(scene)?;
    let mut text = quintet::inspect::summary(&scene);
    let backend = quintet::render::mitsuba::translate(&scene, std::path::Path::new("")).approximations;
    text.push_str(&format!("mitsuba approximations {}\n", backend.len()));
    for line in backend {
        text.push_str(&format!("  - {line}\n"));
    }
    emit(&text)
}

fn render(options: &quintet::commands::RenderOptions) -> anyhow::Result<()> {
    let report = quintet::commands::render(options, |step| eprintln!("quintet: {step}"))?;
    for line in
        report.scene.approximations.iter().map(|a| format!("{}: {}", a.object, a.message)).chain(report.approximations)
    {
        eprintln!("warning: {}: {line}", report.scene.name);
    }
    let seconds = |s: Option<f64>| s.map_or("-".to_string(), |s| format!("{s:.3} s"));
    println!("variant     {} ({})", report.variant, report.variant_note);
    println!(
        "colour      {} at {} spp (scene build {:.3} s)",
        seconds(report.color_seconds.color),
        report.spp,
        report.color_seconds.load
    );
    println!("auxiliary   {} (albedo, normal, depth, id)", seconds(report.auxiliary_seconds.auxiliary));
    if report.stats.clamped_pixels > 0 {
        println!("clamped     {} pixels beyond the half range", report.stats.clamped_pixels);
    }
    println!("wrote       {} and {}", report.exr.display(), report.png.display());
    Ok(())
}
