//! The `quintet` command line: parses arguments and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use quintet::render::Backend;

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
    /// Render each frame in rounds until its estimated error is at most E, instead of at a
    /// fixed spp: E is a display-referred RMS error (ACES and sRGB, values 0–1; 0.01 is 40 dB
    /// PSNR, 0.02 is 34 dB), estimated from two independent halves of the samples after
    /// denoising. Each frame's spp and estimate go into sample.json [default: the recipe's
    /// `target_error`, none]. Mitsuba only.
    #[arg(long, value_name = "E")]
    target_error: Option<f64>,
    /// The most samples per pixel a frame takes with --target-error [default: the recipe's
    /// `max_spp`, 1024].
    #[arg(long)]
    max_spp: Option<u32>,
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
    /// Leave manifest.jsonl, rejected.jsonl and dataset.json to a later `quintet finalize`
    /// (shards running at once: each finalize re-reads the whole dataset). Prints this shard's
    /// counts instead.
    #[arg(long)]
    no_finalize: bool,
    /// Renderer.
    #[arg(long, value_enum, default_value_t = Backend::Mitsuba)]
    backend: Backend,
}

/// Options of `quintet slurm submit`.
#[derive(clap::Args)]
struct SlurmSubmitArgs {
    /// Recipe (JSON; see templates/), reachable at the same path from the compute nodes.
    #[arg(long)]
    recipe: PathBuf,
    /// Output directory on storage every node shares; the scripts and logs go to DIR/slurm/.
    #[arg(long)]
    out: PathBuf,
    /// Array tasks: task I makes shard I of N (`generate --shard I/N`). Keep it when
    /// resubmitting into the same DIR.
    #[arg(long)]
    tasks: u32,
    /// Slurm partition (`#SBATCH --partition`) [default: the cluster's default].
    #[arg(long)]
    partition: Option<String>,
    /// Time limit per task, as Slurm takes it (HH:MM:SS, D-HH:MM:SS, minutes). A task that
    /// runs out loses only the variants in flight; resubmit to finish them.
    #[arg(long, value_name = "HH:MM:SS")]
    time: Option<String>,
    /// Cores per task (`#SBATCH --cpus-per-task`); Mitsuba and OIDN use every core they see.
    #[arg(long)]
    cpus_per_task: Option<u32>,
    /// Memory per node for a task, as Slurm takes it (e.g. 16G).
    #[arg(long)]
    mem: Option<String>,
    /// Renderer workers inside each task (`generate --jobs`).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Another `#SBATCH` option, verbatim, e.g. --sbatch-arg=--account=proj; repeatable.
    #[arg(long = "sbatch-arg", value_name = "OPTION", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
    /// The quintet binary the tasks run, as the nodes see it [default: this binary].
    #[arg(long)]
    quintet: Option<PathBuf>,
    /// Check every accepted sample's checksums when deciding which shards are complete
    /// (reads the whole dataset) instead of trusting sample.json (written last, atomically).
    #[arg(long)]
    verify: bool,
    /// Write DIR/slurm/shards.sbatch and finalize.sbatch, submit nothing.
    #[arg(long)]
    dry_run: bool,
}

/// Options of `quintet view`.
#[derive(clap::Args)]
struct ViewArgs {
    /// The dataset folder, finalized (dataset.json, manifest.jsonl, samples/).
    dataset: PathBuf,
    /// The gallery folder (created if needed; a rerun updates it) [default: DATASET/gallery].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// A `quintet eval` report folder (report.json, pictures/) whose scores and pictures the
    /// pages show [default: DATASET/eval when it holds a report.json].
    #[arg(long, value_name = "DIR")]
    eval: Option<PathBuf>,
}

/// Options of `quintet export`.
#[derive(clap::Args)]
struct ExportArgs {
    /// The dataset folder, finalized (manifest.jsonl, dataset.json, samples/).
    dataset: PathBuf,
    /// The layout to write.
    #[arg(long, value_enum)]
    format: quintet::export::Format,
    /// Output folder, new or empty, or an earlier export of the same options to resume.
    #[arg(long)]
    out: PathBuf,
    /// The most bytes of sample files in one shard (K, M, G, T are powers of 1024); a sample
    /// larger than this gets a shard of its own.
    #[arg(long, value_parser = quintet::export::webdataset::parse_size, default_value = "1G")]
    shard_size: u64,
    /// The most samples in one shard [default: no limit but --shard-size].
    #[arg(long)]
    shard_samples: Option<u64>,
    /// Flow formats: the frame pairs K:J to write, e.g. `2:0,2:4` (frame K's flow to frame J)
    /// [default: every flow each sample carries, all 20 pairs of a quintuplet]. The flow is
    /// frame K's `flow_to_J` unchanged: pixels, x right, y down, forward (the pixel centre p of
    /// frame K is seen at p + flow in frame J), as .flo, KITTI and FlyingThings3D's .pfm expect.
    /// Files: OUT/<split>/<id>/flow_K_to_J.{flo,png,pfm}, listed in OUT/index.json.
    #[arg(long, value_name = "K:J,…")]
    pairs: Option<String>,
}

#[derive(Subcommand)]
enum SlurmCommand {
    /// Write a self-describing sbatch script into DIR/slurm/ (an array over the shards that
    /// are not complete, each task running `quintet generate --shard $SLURM_ARRAY_TASK_ID/N`),
    /// submit it with a finalize job after it (--dependency=afterany), and print the job ids.
    /// Rerun it on the same DIR to resubmit only the shards that are not complete.
    Submit(SlurmSubmitArgs),
    /// Per-shard progress read from the output directory (accepted, rejected, remaining,
    /// failures with their reasons), with the Slurm state of each task where squeue, sacct or
    /// scontrol answer.
    Status {
        /// The output directory given to `submit`.
        out: PathBuf,
        /// Shards [default: as submitted, from DIR/slurm/submit.json].
        #[arg(long)]
        tasks: Option<u32>,
        /// Check accepted samples' checksums (reads the whole dataset).
        #[arg(long)]
        verify: bool,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
}

/// Options of `quintet k8s manifest`.
#[derive(clap::Args)]
struct K8sManifestArgs {
    /// The recipe's path inside the container.
    #[arg(long)]
    recipe: PathBuf,
    /// The dataset's path inside the container, under --mount-path (the shared volume).
    #[arg(long)]
    out: PathBuf,
    /// Where to write job.yaml and finalize-job.yaml on this machine.
    #[arg(long, default_value = ".")]
    dir: PathBuf,
    /// Completions: pod I makes shard I of N.
    #[arg(long)]
    tasks: u32,
    /// Pods at once [default: --tasks].
    #[arg(long)]
    parallelism: Option<u32>,
    /// Container image holding quintet and its Mitsuba environment (you build it; see
    /// docs/cluster.md).
    #[arg(long)]
    image: String,
    /// PersistentVolumeClaim (ReadWriteMany) holding the recipe, scenes and output.
    #[arg(long)]
    volume_claim: String,
    /// Where the claim is mounted in the container.
    #[arg(long, default_value = "/data")]
    mount_path: PathBuf,
    /// The Job's name [default: quintet-<recipe file stem>].
    #[arg(long)]
    name: Option<String>,
    /// The quintet binary inside the image.
    #[arg(long, default_value = "quintet")]
    quintet: String,
    /// CPU request per pod, e.g. 8.
    #[arg(long)]
    cpu: Option<String>,
    /// Memory request per pod, e.g. 16Gi.
    #[arg(long)]
    memory: Option<String>,
    /// Renderer workers per pod (`generate --jobs`).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Pod restarts before the Job fails [default: 3 × tasks].
    #[arg(long)]
    backoff_limit: Option<u32>,
}

#[derive(Subcommand)]
enum K8sCommand {
    /// Write DIR/job.yaml (an Indexed Job: pod I runs `quintet generate --shard
    /// $(JOB_COMPLETION_INDEX)/N` into the shared volume) and DIR/finalize-job.yaml. You supply
    /// the image and the volume claim; nothing is applied.
    Manifest(K8sManifestArgs),
}

/// Options of `quintet study`. With the defaults a study of a shipped scene takes about 9
/// minutes on a 2-core machine, three quarters of it the references of the four frames of the
/// targeted-sampling comparison (`--target-frames 0`: about 2 minutes; see docs/benchmarks.md).
#[derive(clap::Args)]
struct StudyArgs {
    /// The scene file (Tungsten JSON), or a folder holding one.
    #[arg(long)]
    scene: PathBuf,
    /// Output folder: study.json, spp.csv, resolution.csv, methods.csv, error_vs_seconds.png,
    /// seconds_vs_resolution.png, reference.png (created if needed).
    #[arg(long)]
    out: PathBuf,
    /// Resolution of the studied frame, its reference and the sequence. The default is half the
    /// quick recipe's 320x195 each way, so that the reference fits in minutes; colour time
    /// scales with pixels (see --resolutions), about 4× at 320x195.
    #[arg(long, value_parser = quintet::commands::parse_resolution, default_value = "160x98")]
    resolution: (u32, u32),
    /// Samples per pixel of the sweep, comma-separated; each is rendered noisy and denoised
    /// (OIDN "high", guided by the auxiliary buffers) and scored against the reference.
    #[arg(long, value_delimiter = ',', default_value = "1,4,16,64,256,1024")]
    spp: Vec<u32>,
    /// Samples per pixel of the reference, rendered in passes of at most 1024 spp with their own
    /// seeds. Must exceed the sweep's largest; at 4× it, the reference's own noise lowers the
    /// largest's noisy PSNR by about 1 dB (10·log10 1.25).
    #[arg(long, default_value_t = quintet::study::DEFAULT_REFERENCE_SPP)]
    reference_spp: u32,
    /// Resolutions of the time-against-resolution sweep, comma-separated (one aspect, 4× the
    /// pixels per step, from 1/4 to 16× the default resolution's).
    #[arg(long, value_delimiter = ',', value_parser = quintet::commands::parse_resolution,
          default_value = "80x49,160x98,320x195,640x390")]
    resolutions: Vec<(u32, u32)>,
    /// Samples per pixel of the resolution sweep and of the sequence's frames (the quick
    /// recipe's): the key frames the interpolation methods start from.
    #[arg(long, default_value_t = quintet::study::DEFAULT_SEQUENCE_SPP)]
    sequence_spp: u32,
    /// Timed repeats of the auxiliary buffers alone; the median is reported.
    #[arg(long, default_value_t = 3)]
    aux_repeats: u32,
    /// Targeted sampling (`generate --target-error`): the error each frame is rendered to, a
    /// display-referred RMS error (0.01 is 40 dB PSNR). It is set against one spp for every
    /// frame, at the same worst-case error, in core-seconds; and its estimate against the
    /// true error at every round (targeted.csv, fixed.csv, estimate_vs_truth.png).
    #[arg(long, value_name = "E", default_value_t = quintet::study::DEFAULT_TARGET_ERROR)]
    target_error: f64,
    /// The most spp of a targeted frame, and the top of the fixed-spp ladder.
    #[arg(long, default_value_t = quintet::study::DEFAULT_REFERENCE_SPP / 4)]
    max_spp: u32,
    /// Frames of the targeted-sampling comparison: the middle frames of this many variants,
    /// each with its own reference (most of their time); 0 leaves the comparison out.
    #[arg(long, default_value_t = quintet::study::DEFAULT_TARGET_FRAMES)]
    target_frames: u32,
    /// A scene (file, or folder holding one) whose variants give the targeted-sampling
    /// comparison's further frames, the scenes taken in turn; repeatable [default: the studied
    /// scene's further variants]. Frames that differ in how many samples they need are what
    /// targeting exploits.
    #[arg(long = "target-scene")]
    target_scenes: Vec<PathBuf>,
    /// Master seed of the sequence (the variant drawn, as `quintet generate --seed`); the first
    /// variant that passes generate's filters is studied.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write the sequence (EXR frames with exact flows, sample.json) as `quintet generate`
    /// writes a sample, into OUT/sequence/samples/ (the study itself keeps it in memory).
    #[arg(long)]
    keep_sequence: bool,
    /// Renderer of every frame.
    #[arg(long, value_enum, default_value_t = Backend::Mitsuba)]
    backend: Backend,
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
    /// in-between frame's auxiliary buffers), or extrapolate it from the two frames before it.
    Interp(quintet_interp::cli::InterpArgs),
    /// Run every method of a task (--task: interpolation with the in-between frame's buffers,
    /// interpolation from the key frames' motion vectors alone, or extrapolation of frame 4)
    /// and, with --predictions, your model's frames, on every quintuplet of a dataset split and
    /// write DIR/report.json, DIR/report.md (the table) and DIR/pictures/<id>.png.
    Eval(quintet_interp::cli::EvalArgs),
    /// Generate the layered synthetic optical-flow data set (supplementary Algorithm 1) as
    /// files, or stream it to a training job (`--stream`).
    Flowgen(quintet_flowgen::cli::FlowgenArgs),
    /// Measure the speed-for-accuracy trade of one scene on this machine, on the middle frame of
    /// a sequence drawn as `generate` draws one: error against a high-spp reference and seconds
    /// per spp, noisy and denoised; the auxiliary buffers alone against the full render; seconds
    /// against resolution; and every interpolation method's error and cost. Writes CSV, JSON
    /// and PNG plots (error against seconds, one curve per option) into --out.
    Study(StudyArgs),
    /// Write a dataset in another layout. `--format webdataset`: one folder of tar shards per
    /// split (OUT/train/shard-000000.tar …) that the `webdataset` package and `quintet.shards`
    /// read sequentially, from disk, a pipe or object storage; a sample is one key
    /// (`<key>.sample.json`, `<key>.frame_0.exr` … unchanged, checked against sample.json's
    /// sha256 on the way), in manifest order. OUT/index.json lists each split's shards with
    /// their samples and sha256. The same dataset and options give byte-identical files;
    /// rerunning a stopped export keeps its finished shards. `--format flo|kitti|pfm`: the
    /// ground-truth flows of the chosen frame pairs (--pairs) as Middlebury .flo, KITTI 16-bit
    /// PNG (validity from flow_to_J.V) or PFM files, OUT/<split>/<id>/flow_K_to_J.<ext>; flow
    /// is in pixels, x right, y down, from frame K to frame J. See docs/dataset-format.md.
    Export(ExportArgs),
    /// Write a static HTML gallery of a dataset that opens in any browser from file:// (no
    /// server, nothing fetched from outside the folder): DIR/index.html is the overview (the
    /// card: recipe, counts, rejection reasons as a chart, render time per frame, splits, the
    /// eval summary; a grid of thumbnails, 200 a page, filtered by scene and split), and
    /// DIR/samples/<id>/index.html shows one sample: its five frames' colour (sRGB preview
    /// curve), albedo, normal, depth and id, every flow flow_to_J coloured with a colour-wheel
    /// legend and magnitude scale, every visibility mask, and its eval scores and picture where
    /// an eval report covers it. Rerunning updates only the samples whose sample.json or eval
    /// entry changed (recorded in DIR/state.json).
    View(ViewArgs),
    /// Run the shards of a dataset as a Slurm array job on shared storage, and follow them.
    #[command(subcommand)]
    Slurm(SlurmCommand),
    /// The shards of a dataset as a Kubernetes Indexed Job.
    #[command(subcommand)]
    K8s(K8sCommand),
    /// Print the data contract's channel tables (both products) as docs/dataset-format.md has
    /// them, or with --json the whole contract (channels, constants, versions) for other readers
    /// such as the Python loader's tests.
    Contract {
        /// Print JSON instead of the Markdown tables.
        #[arg(long)]
        json: bool,
    },
    /// Estimate a recipe's cost before rendering: core-hours from measured per-frame times
    /// (docs/benchmarks.md) and disk from the data contract's channels. Loads no scene.
    Plan {
        /// Recipe (JSON; see templates/). Without it, the embedded templates/quick.json.
        #[arg(long)]
        recipe: Option<PathBuf>,
        /// Core-seconds one frame of your scene takes at the recipe's resolution and spp
        /// (e.g. `quintet render`'s colour time × cores), replacing the shipped scenes' model.
        #[arg(long)]
        frame_core_seconds: Option<f64>,
        /// Also give the wall time of an array of this many tasks.
        #[arg(long)]
        tasks: Option<u32>,
        /// Cores per task, for the wall time.
        #[arg(long, default_value_t = 1)]
        cpus_per_task: u32,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { scene } => inspect(&scene),
        Command::Generate(args) => generate(args),
        Command::Metrics(args) => quintet_interp::cli::run_metrics(&args),
        Command::Interp(args) => quintet_interp::cli::run_interp(&args),
        Command::Eval(args) => quintet_interp::cli::run_eval(&args),
        Command::Flowgen(args) => {
            keep_freed_memory();
            quintet_flowgen::cli::run(&args)
        }
        Command::Contract { json } => contract(json),
        Command::Study(args) => study(args),
        Command::Export(args) => export(args),
        Command::View(args) => view(args),
        Command::Slurm(command) => slurm(command),
        Command::K8s(K8sCommand::Manifest(args)) => k8s_manifest(args),
        Command::Plan { recipe, frame_core_seconds, tasks, cpus_per_task, json } => {
            plan(recipe.as_deref(), frame_core_seconds, tasks, cpus_per_task, json)
        }
        Command::Finalize { out } => quintet::package::finalize(&out).map(|summary| print_summary(&out, &summary)),
        Command::Render { scene, out, resolution, spp, seed, backend } => {
            render(&quintet::commands::RenderOptions { scene, out, resolution, spp, seed, backend })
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

/// Keeps freed memory in the process instead of handing it back to the kernel, for
/// `flowgen`: a sample allocates and frees full-frame buffers that glibc serves with fresh
/// mappings and unmaps when freed, so every sample paid again for the kernel's page faults and
/// zeroing. Process tuning, so it is the binary's, not the library's.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator settings; it is called before the worker
    // threads start.
    unsafe {
        // 32 MiB is glibc's largest mmap threshold on 64-bit; no buffer of a sample is larger.
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
        // One arena for all threads. A worker's own arena grows in heaps smaller than a sample
        // needs, and whole heaps are unmapped when freed whatever the trim threshold, so the
        // faults came back with small changes in the order of allocations; the few hundred
        // allocations a sample makes do not contend.
        libc::mallopt(libc::M_ARENA_MAX, 1);
    }
}

/// `quintet contract`: the channel tables as Markdown, or the whole contract as JSON.
fn contract(json: bool) -> anyhow::Result<()> {
    use quintet_contract::channels::{flowset, markdown, quintuplet};
    if json {
        emit(&(serde_json::to_string_pretty(&quintet_contract::channels::json())? + "\n"))
    } else {
        emit(&format!(
            "quintuplet frame_K.exr ({}):\n\n{}\nflow set sample ({}/{}):\n\n{}",
            quintet_contract::QUINTUPLET_FORMAT,
            markdown(&quintuplet::TABLE),
            quintet_contract::FLOWSET_FORMAT,
            quintet_contract::FLOWSET_VERSION,
            markdown(&flowset::TABLE)
        ))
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
    let backend = Backend::Mitsuba.approximations(&scene);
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
    println!("variant     {} ({})", report.configuration, report.configuration_note);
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

fn study(args: StudyArgs) -> anyhow::Result<()> {
    let options = quintet::study::StudyOptions {
        resolution: args.resolution,
        spp: args.spp,
        reference_spp: args.reference_spp,
        resolutions: args.resolutions,
        sequence_spp: args.sequence_spp,
        aux_repeats: args.aux_repeats,
        seed: args.seed,
        keep_sequence: args.keep_sequence,
        backend: args.backend,
        target_error: args.target_error,
        target_max_spp: args.max_spp,
        target_frames: args.target_frames,
        target_scenes: args.target_scenes,
        ..quintet::study::StudyOptions::new(args.scene, args.out.clone())
    };
    let study = quintet::study::run(&options, |line| eprintln!("{line}"))?;
    emit(&quintet::study::summary(&study))?;
    emit(&format!("wrote       {}\n", args.out.display()))
}

fn generate(args: GenerateArgs) -> anyhow::Result<()> {
    let mut recipe = quintet::recipe::LoadedRecipe::load(args.recipe.as_deref())?;
    let overrides = quintet::generate::Overrides {
        scenes: args.scenes,
        variants: args.variants,
        resolution: args.resolution,
        spp: args.spp,
        seed: args.seed,
        target_error: args.target_error,
        max_spp: args.max_spp,
    };
    overrides.apply(&mut recipe, &std::env::current_dir()?)?;
    let options = quintet::generate::GenerateOptions {
        out: args.out.clone(),
        jobs: args.jobs,
        shard: args.shard,
        finalize: !args.no_finalize,
        backend: args.backend,
    };
    let summary = quintet::generate::generate(&recipe, &options)?;
    if args.no_finalize {
        let (index, count) = args.shard;
        let _ = emit(&format!(
            "shard       {index}/{count} of {}: {} accepted, {} rejected, of {} in the shard (not finalized)\n",
            args.out.display(),
            summary.accepted,
            summary.rejected,
            summary.planned
        ));
    } else {
        print_summary(&args.out, &summary);
        let _ = emit(&format!(
            "gallery     run `quintet view {}` to browse it (writes {})\n",
            args.out.display(),
            args.out.join("gallery").join("index.html").display()
        ));
    }
    Ok(())
}

fn view(args: ViewArgs) -> anyhow::Result<()> {
    let options = quintet::view::ViewOptions { dataset: args.dataset, out: args.out, eval: args.eval };
    let report = quintet::view::run(&options, |line| eprintln!("{line}"))?;
    let eval = match &report.eval {
        Some(dir) => format!(", eval report {}", dir.display()),
        None => String::new(),
    };
    emit(&format!(
        "gallery     {}: {} sample page(s) written, {} unchanged, {} removed{eval}\n",
        report.index.display(),
        report.written,
        report.kept,
        report.removed
    ))
}

fn export(args: ExportArgs) -> anyhow::Result<()> {
    let options = quintet::export::ExportOptions {
        dataset: args.dataset,
        out: args.out,
        format: args.format,
        shard_limits: quintet::export::webdataset::ShardLimits { bytes: args.shard_size, samples: args.shard_samples },
        pairs: args
            .pairs
            .map(|text| quintet::export::flow::parse_pairs(&text).map_err(|e| anyhow::anyhow!("--pairs: {e}")))
            .transpose()?,
    };
    let summary = quintet::export::export(&options, &mut |line| eprintln!("{line}"))?;
    emit(&summary)
}

fn slurm(command: SlurmCommand) -> anyhow::Result<()> {
    match command {
        SlurmCommand::Submit(args) => {
            let options = quintet::cluster::slurm::SubmitOptions {
                recipe: args.recipe,
                out: args.out,
                tasks: args.tasks,
                jobs: args.jobs,
                partition: args.partition,
                time: args.time,
                cpus_per_task: args.cpus_per_task,
                mem: args.mem,
                sbatch_args: args.sbatch_args,
                quintet: args.quintet,
                dry_run: args.dry_run,
                verify: args.verify,
            };
            emit(&quintet::cluster::slurm::submit(&options)?.report())
        }
        SlurmCommand::Status { out, tasks, verify, json } => {
            let report = quintet::cluster::slurm::status(&out, tasks, verify)?;
            if json {
                emit(&format!("{:#}\n", quintet::cluster::slurm::status_json(&report)))
            } else {
                emit(&report.report())
            }
        }
    }
}

fn k8s_manifest(args: K8sManifestArgs) -> anyhow::Result<()> {
    let name = args.name.unwrap_or_else(|| quintet::cluster::k8s::default_name(&args.recipe));
    let options = quintet::cluster::k8s::ManifestOptions {
        recipe: args.recipe,
        out: args.out,
        dir: args.dir,
        tasks: args.tasks,
        parallelism: args.parallelism,
        image: args.image,
        volume_claim: args.volume_claim,
        mount_path: args.mount_path,
        name,
        quintet: args.quintet,
        cpu: args.cpu,
        memory: args.memory,
        jobs: args.jobs,
        backoff_limit: args.backoff_limit,
    };
    let written = quintet::cluster::k8s::write_manifests(&options)?;
    emit(&format!(
        "wrote       {} and {}\napply       kubectl apply -f {}; after it completes, kubectl apply -f {}\n",
        written.job.display(),
        written.finalize.display(),
        written.job.display(),
        written.finalize.display()
    ))
}

fn plan(
    recipe: Option<&std::path::Path>,
    frame_core_seconds: Option<f64>,
    tasks: Option<u32>,
    cpus_per_task: u32,
    json: bool,
) -> anyhow::Result<()> {
    let recipe = quintet::recipe::LoadedRecipe::load(recipe)?;
    let estimate = quintet::cluster::plan::estimate(&recipe.recipe, frame_core_seconds, tasks, cpus_per_task);
    if json {
        emit(&format!("{:#}\n", serde_json::json!(estimate)))
    } else {
        emit(&estimate.report())
    }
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
