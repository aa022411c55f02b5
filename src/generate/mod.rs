//! `quintet generate`: plan the variants of a recipe (one deterministic shard of them), draw
//! and filter each, render its frames on a pool of long-lived renderer workers, compute the
//! exact flows, filter again and package — rendering and the CPU-side work overlapped.
//! Rerunning resumes: finished and rejected variants are skipped.
//!
//! One job per file: [`plan`] (what to render, the variant ids and shards), `pool` (the
//! workers, their queue and signals), `render` (drawing and rendering one variant), `cpu` (the
//! post-render filters and flows), `packaging` (the sample's metadata and rejection records)
//! and [`status`] (the shard's status file). This file holds the run's shared state and
//! strings the stages together.
//!
//! Drawing, rendering, filtering and the flows write nothing, so that [`make_variant`] can run
//! them for one variant in memory: `quintet study` makes its sequence with it, exactly as
//! `generate` makes a sample, without a dataset on disk.

mod cpu;
mod packaging;
pub mod plan;
mod pool;
mod render;
mod self_check;
pub mod status;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use serde_json::{json, Value};

use crate::package::{self, Summary};
use crate::recipe::{LoadedRecipe, Recipe, Split};
use crate::render::{Backend, Fault, Renderer};
use crate::variant::{BaseScene, Rejection};

pub use cpu::{filter_and_flow, FilteredVariant};
pub use packaging::{write_sample_to, SampleOrigin};
pub use plan::{in_shard, load_scenes, parse_shard, variant_ids, Overrides, Planned};
pub use render::{draw_and_render, RenderedVariant, Rendering};
pub use status::ShardStatusWriter;

/// The renderer as `plan.json` and every `sample.json` record it.
pub fn renderer_record(backend: Backend) -> Value {
    let variant = backend.expected_configuration();
    json!({"backend": backend.name(), "backend_version": backend.pinned_version(), "variant": variant})
}

/// Makes one variant in memory, as `generate` makes it but writing nothing: draws it, renders
/// its frames on `worker` (started when `None`, restarted after a crash) and runs the CPU
/// stage's filters and flows. `Ok(Err(_))` is a rejection. `generate` runs the same two
/// stages, [`draw_and_render`] on a worker and [`filter_and_flow`] in the packager, so that one
/// variant's CPU stage overlaps the next one's rendering.
pub fn make_variant(
    recipe: &Recipe,
    base: &BaseScene,
    planned: &Planned,
    backend: Backend,
    worker: &mut Option<Box<dyn Renderer>>,
) -> Result<Result<FilteredVariant, Rejection>> {
    let renderer_seconds = Mutex::new(0.0);
    let rendering = Rendering { backend, fault: None, renderer_seconds: &renderer_seconds };
    match draw_and_render(recipe, base, planned, &rendering, worker)? {
        Ok(rendered) => filter_and_flow(recipe, rendered),
        Err(rejection) => Ok(Err(rejection)),
    }
}

/// Options of `quintet generate` beyond the recipe.
#[derive(Debug, Clone)]
pub struct GenerateOptions {
    pub out: PathBuf,
    /// Renderer workers running at once.
    pub jobs: usize,
    /// This run's shard `(index, count)`: variants whose global index ≡ index (mod count).
    pub shard: (u32, u32),
    /// Rebuild manifest.jsonl, rejected.jsonl and dataset.json at the end. Shards running at
    /// once into one output leave it to one `quintet finalize` after them all (each finalize
    /// re-reads the whole dataset).
    pub finalize: bool,
    /// The renderer.
    pub backend: Backend,
}

struct Shared {
    recipe: Recipe,
    scenes: Vec<(BaseScene, Split)>,
    out: PathBuf,
    renderer: Value,
    backend: Backend,
    /// Variant ids with an injected fault (tests of crash handling): `QUINTET_INJECT_FAULT`.
    faults: Vec<(String, Fault)>,
    /// Variant ids whose sample is spoilt before its self-check (its tests), the same way.
    corruptions: Vec<(String, pool::Corruption)>,
    /// The self-checks' count and seconds, for the run's summary line.
    self_check_time: Mutex<Timing>,
    cancelled: AtomicBool,
    /// Seconds the renderer workers spent on jobs (scene build, colour, auxiliary, denoise).
    renderer_seconds: Mutex<f64>,
    /// `shards/<I>-of-<N>.json`, marked `terminated` on SIGTERM.
    status: ShardStatusWriter,
}

/// How many times something ran and the seconds it took in all.
#[derive(Debug, Clone, Copy, Default)]
struct Timing {
    count: u64,
    seconds: f64,
}

impl Timing {
    fn add(&mut self, seconds: f64) {
        self.count += 1;
        self.seconds += seconds;
    }
}

/// Generates (this shard of) the dataset and finalizes it (unless `options.finalize` is off).
/// The shard's state is recorded in `shards/<I>-of-<N>.json` (see [`status`]).
/// Without finalizing, the summary counts only this shard's planned variants and what exists on
/// disk for them.
pub fn generate(recipe: &LoadedRecipe, options: &GenerateOptions) -> Result<Summary> {
    let (shard, shards) = options.shard;
    if recipe.recipe.target_error.is_some() && options.backend == Backend::Blender {
        bail!("--target-error (the recipe's `target_error`): {}", crate::render::blender::UNTARGETED);
    }
    if shards == 0 || shard >= shards {
        bail!("--shard {shard}/{shards}: the index must be below the count (e.g. 0/4 … 3/4)");
    }
    std::fs::create_dir_all(&options.out).with_context(|| format!("cannot create {}", options.out.display()))?;
    let status = ShardStatusWriter::start(&options.out, options.shard);
    let result = generate_shard(recipe, options, &status);
    status.finish(&result);
    result
}

fn generate_shard(recipe: &LoadedRecipe, options: &GenerateOptions, status: &ShardStatusWriter) -> Result<Summary> {
    let (shard, shards) = options.shard;
    let jobs = options.jobs.max(1);

    let scenes = plan::load_scenes(recipe)?;
    let backend = options.backend;
    let configuration = backend.expected_configuration();
    let renderer = renderer_record(backend);
    let planned_total = plan::write_plan_file(&options.out, recipe, &scenes, &renderer, backend)?;

    let (queue, in_this_shard) = plan::shard_queue(&scenes, recipe, &options.out, options.shard)?;
    let todo = queue.len();
    status.planned(in_this_shard.len() as u64, todo as u64);
    eprintln!(
        "quintet: {todo} variant(s) to make in shard {shard}/{shards} ({planned_total} planned in all) with {jobs} worker(s), {}",
        configuration
    );
    let shared = Arc::new(Shared {
        recipe: recipe.recipe.clone(),
        scenes,
        out: options.out.clone(),
        renderer,
        backend,
        faults: pool::injected_faults(),
        corruptions: pool::injected_corruptions(),
        self_check_time: Mutex::new(Timing::default()),
        cancelled: AtomicBool::new(false),
        renderer_seconds: Mutex::new(0.0),
        status: status.clone(),
    });
    let start = Instant::now();
    if todo > 0 {
        pool::run(shared.clone(), queue, jobs)?;
        let wall = start.elapsed().as_secs_f64();
        let busy = *shared.renderer_seconds.lock().expect("timing lock");
        let outside = 100.0 * (1.0 - busy / (wall * jobs as f64)).max(0.0);
        eprintln!(
            "quintet: {todo} variant(s) in {wall:.1} s wall; renderer busy {busy:.1} s over {jobs} worker(s): \
             {outside:.1}% of worker time outside the renderer"
        );
        let checks = *shared.self_check_time.lock().expect("timing lock");
        if checks.count > 0 {
            eprintln!(
                "quintet: self-check of {} sample(s): {:.3} s per sample",
                checks.count,
                checks.seconds / checks.count as f64
            );
        }
    }
    if shared.cancelled.load(Ordering::SeqCst) {
        bail!("stopped by Ctrl-C; completed samples are kept: rerun the same command to resume");
    }
    if options.finalize {
        return package::finalize(&options.out);
    }
    let mut summary = Summary {
        planned: in_this_shard.len() as u64,
        accepted: 0,
        rejected: 0,
        rejected_by_reason: Default::default(),
    };
    for id in &in_this_shard {
        match package::rejection_reason(&options.out, id) {
            Some(reason) => {
                summary.rejected += 1;
                *summary.rejected_by_reason.entry(reason).or_default() += 1;
            }
            None if package::samples_dir(&options.out).join(id).join("sample.json").is_file() => summary.accepted += 1,
            None => {}
        }
    }
    Ok(summary)
}
