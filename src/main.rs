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

/// Options of `quintet generate`.
#[derive(clap::Args)]
struct GenerateArgs {
    /// Recipe (JSON; see templates/). Without it, the embedded templates/quick.json.
    #[arg(long)]
    recipe: Option<PathBuf>,
    /// Output directory: samples/, manifest.jsonl, rejected.jsonl, dataset.json.
    #[arg(long, default_value = "out/quick")]
    out: PathBuf,
    /// A scene file, or a folder holding one; repeatable. Replaces the recipe's scenes.
    #[arg(long = "scene")]
    scenes: Vec<PathBuf>,
    /// Static variants per scene [default: the recipe's].
    #[arg(long)]
    variants: Option<u32>,
    /// Image size as WIDTHxHEIGHT [default: the recipe's].
    #[arg(long, value_parser = quintet::commands::parse_resolution)]
    resolution: Option<(u32, u32)>,
    /// Samples per pixel of the colour pass [default: the recipe's].
    #[arg(long)]
    spp: Option<u32>,
    /// Master seed [default: the recipe's].
    #[arg(long)]
    seed: Option<u64>,
    /// Renderer workers at once.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Generate only shard I of N (variants whose global index ≡ I mod N), e.g. 0/4;
    /// shards can run anywhere into the same output, then `quintet finalize` joins them.
    #[arg(long, value_parser = quintet::generate::parse_shard, default_value = "0/1")]
    shard: (u32, u32),
    /// Renderer.
    #[arg(long, value_enum, default_value_t = Backend::Mitsuba)]
    backend: Backend,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Backend {
    /// Mitsuba 3 (through its Python package, in quintet's own environment).
    Mitsuba,
    /// Blender's Cycles (through the `bpy` package, in its own environment; needs CPython 3.11).
    Blender,
}

impl From<Backend> for quintet::render::Backend {
    fn from(backend: Backend) -> Self {
        match backend {
            Backend::Mitsuba => quintet::render::Backend::Mitsuba,
            Backend::Blender => quintet::render::Backend::Blender,
        }
    }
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
    /// Generate a quintuplet dataset: randomized variants of each scene, 5 frames each with
    /// colour, albedo, normal, depth, ids and exact flows, filtered and packaged per the data
    /// contract. Rerunning the same command resumes where it stopped.
    Generate(GenerateArgs),
    /// Rebuild manifest.jsonl, rejected.jsonl and dataset.json of a dataset from its sample
    /// folders (after shards ran elsewhere into the same output).
    Finalize {
        /// The dataset's output directory.
        out: PathBuf,
    },
    /// Every image metric (PSNR, SSIM, SMAPE, FLIP) between a reference and a test image;
    /// EXR colour is tonemapped by the fixed operator first, PNG is taken as it is.
    Metrics(quintet_interp::cli::MetricsArgs),
    /// Interpolate a frame of a quintuplet from two key frames (and, for the aux methods, the
    /// in-between frame's auxiliary buffers).
    Interp(quintet_interp::cli::InterpArgs),
    /// Run every interpolation method on every quintuplet of a dataset split and write
    /// DIR/report.json, DIR/report.md (the table) and DIR/pictures/<id>.png.
    Eval(quintet_interp::cli::EvalArgs),
    /// Generate the layered synthetic optical-flow data set (supplementary Algorithm 1) as
    /// files, or stream it to a training job (`--stream`).
    Flowgen(quintet_flowgen::cli::FlowgenArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { scene } => inspect(&scene),
        Command::Generate(args) => generate(args),
        Command::Metrics(args) => quintet_interp::cli::run_metrics(&args),
        Command::Interp(args) => quintet_interp::cli::run_interp(&args),
        Command::Eval(args) => quintet_interp::cli::run_eval(&args),
        Command::Flowgen(args) => quintet_flowgen::cli::run(&args),
        Command::Finalize { out } => quintet::package::finalize(&out).map(|summary| print_summary(&out, &summary)),
        Command::Render { scene, out, resolution, spp, seed, backend } => {
            render(&quintet::commands::RenderOptions { scene, out, resolution, spp, seed, backend: backend.into() })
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

fn generate(args: GenerateArgs) -> anyhow::Result<()> {
    let mut recipe = quintet::recipe::LoadedRecipe::load(args.recipe.as_deref())?;
    let overrides = quintet::generate::Overrides {
        scenes: args.scenes,
        variants: args.variants,
        resolution: args.resolution,
        spp: args.spp,
        seed: args.seed,
    };
    overrides.apply(&mut recipe, &std::env::current_dir()?)?;
    let options = quintet::generate::GenerateOptions {
        out: args.out.clone(),
        jobs: args.jobs,
        shard: args.shard,
        backend: args.backend.into(),
    };
    let summary = quintet::generate::generate(&recipe, &options)?;
    print_summary(&args.out, &summary);
    Ok(())
}

fn print_summary(out: &std::path::Path, summary: &quintet::package::Summary) {
    let reasons: Vec<String> = summary.rejected_by_reason.iter().map(|(r, n)| format!("{n} {r}")).collect();
    let reasons = if reasons.is_empty() { String::new() } else { format!(" ({})", reasons.join(", ")) };
    let _ = emit(&format!(
        "dataset     {}: {} accepted, {} rejected{reasons}, of {} planned\n",
        out.display(),
        summary.accepted,
        summary.rejected,
        summary.planned
    ));
}
