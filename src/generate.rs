//! `quintet generate`: plan the variants of a recipe (one deterministic shard of them), draw
//! and filter each, render its frames on a pool of long-lived renderer workers, compute the
//! exact flows, filter again and package — rendering and the CPU-side work overlapped.
//! Rerunning resumes: finished and rejected variants are skipped.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use glam::DMat4;
use serde_json::{json, Value};

use quintet_contract::records;
use quintet_contract::{RejectionRecord, SampleRecord, NO_ID};

use crate::frame::{FlowBuffer, FrameBuffers};
use crate::motion::{self, CameraModel, FrameGeometry};
use crate::package::{self, Summary};
use crate::progress::Progress;
use crate::recipe::{LoadedRecipe, Recipe, Split};
use crate::render::{Backend, ColorPass, Denoise, Fault, Renderer, Request};
use crate::variant::{self, BaseScene, Rejection, Variant};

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

/// One variant to make.
#[derive(Debug, Clone)]
struct Planned {
    scene: usize,
    variant: u32,
    id: String,
    seed: u64,
}

/// A variant's rendered frames on their way to packaging.
struct RenderedVariant {
    planned: Planned,
    variant: Variant,
    frames: Vec<FrameBuffers>,
    seconds_per_frame: Vec<f64>,
    non_finite_pixels: u64,
    /// What the renderer printed, as (frame, line).
    renderer_messages: Vec<(usize, String)>,
}

/// Where a finished variant went.
enum Outcome {
    Accepted,
    Rejected(&'static str),
}

struct Shared {
    recipe: Recipe,
    scenes: Vec<(BaseScene, Split)>,
    out: PathBuf,
    renderer: Value,
    backend: Backend,
    /// Variant ids with an injected fault (tests of crash handling): `QUINTET_INJECT_FAULT`.
    faults: Vec<(String, Fault)>,
    cancelled: AtomicBool,
    /// Seconds the renderer workers spent on jobs (scene build, colour, auxiliary, denoise).
    renderer_seconds: Mutex<f64>,
    /// `shards/<I>-of-<N>.json`, marked `terminated` on SIGTERM.
    status: crate::cluster::ShardStatusWriter,
}

/// The sample ids of a recipe in their global order (scene by scene, variant by variant):
/// `<scene>-<vvvv>`. Variant `global` belongs to shard `global mod N`.
pub fn variant_ids(scene_names: &[String], variants_per_scene: u32) -> Vec<String> {
    scene_names.iter().flat_map(|name| (0..variants_per_scene).map(move |v| format!("{name}-{v:04}"))).collect()
}

/// Whether the variant with global index `global` belongs to `shard` = (index, count).
pub fn in_shard(global: u64, (index, count): (u32, u32)) -> bool {
    global % u64::from(count) == u64::from(index)
}

/// Generates (this shard of) the dataset and finalizes it (unless `options.finalize` is off).
/// The shard's state is recorded in `shards/<I>-of-<N>.json` (see [`crate::cluster::shard_status`]).
/// Without finalizing, the summary counts only this shard's planned variants and what exists on
/// disk for them.
pub fn generate(recipe: &LoadedRecipe, options: &GenerateOptions) -> Result<Summary> {
    let (shard, shards) = options.shard;
    if shards == 0 || shard >= shards {
        bail!("--shard {shard}/{shards}: the index must be below the count (e.g. 0/4 … 3/4)");
    }
    std::fs::create_dir_all(&options.out).with_context(|| format!("cannot create {}", options.out.display()))?;
    let status = crate::cluster::ShardStatusWriter::start(&options.out, options.shard);
    let result = generate_shard(recipe, options, &status);
    status.finish(&result);
    result
}

fn generate_shard(
    recipe: &LoadedRecipe,
    options: &GenerateOptions,
    status: &crate::cluster::ShardStatusWriter,
) -> Result<Summary> {
    let (shard, shards) = options.shard;
    let jobs = options.jobs.max(1);

    let mut scenes = Vec::new();
    for (path, split) in recipe.scenes()? {
        let mut scene = crate::scene::load(&path)?;
        scene.camera.resolution = (recipe.recipe.resolution[0], recipe.recipe.resolution[1]);
        scenes.push((BaseScene::new(scene), split));
    }
    if scenes.is_empty() {
        bail!("the recipe names no scenes (`train_scenes`, `eval_scenes`, or --scene)");
    }
    let mut names: Vec<&str> = scenes.iter().map(|(s, _)| s.scene.name.as_str()).collect();
    names.sort();
    if let Some(pair) = names.windows(2).find(|w| w[0] == w[1]) {
        bail!("two scenes are both named `{}`; sample ids must be unique (rename a folder)", pair[0]);
    }

    let backend = options.backend;
    let configuration = backend.expected_configuration();
    let renderer =
        json!({"backend": backend.name(), "backend_version": backend.pinned_version(), "variant": configuration});
    let split = json!({
        "train": scenes.iter().filter(|(_, s)| *s == Split::Train).map(|(b, _)| b.scene.name.clone()).collect::<Vec<_>>(),
        "eval": scenes.iter().filter(|(_, s)| *s == Split::Eval).map(|(b, _)| b.scene.name.clone()).collect::<Vec<_>>(),
    });
    let planned_total = scenes.len() as u64 * u64::from(recipe.recipe.variants_per_scene);
    // What each scene asks for that quintet or the backend ignores or approximates.
    let scene_warnings: serde_json::Map<String, Value> = scenes
        .iter()
        .map(|(base, _)| {
            let scene = &base.scene;
            let loader = scene.approximations.iter().map(|a| format!("{}: {}", a.object, a.message));
            let lines: Vec<String> = loader.chain(backend.approximations(scene)).collect();
            (scene.name.clone(), json!(lines))
        })
        .collect();
    let plan = json!({"recipe": recipe.recipe, "planned": planned_total, "renderer": renderer, "split": split,
                      "scene_warnings": scene_warnings});
    package::write_atomic(&package::plan_file(&options.out), &serde_json::to_vec_pretty(&plan)?)?;

    let mut queue = VecDeque::new();
    let mut global = 0u64;
    let mut in_this_shard = Vec::new();
    for (index, (base, _)) in scenes.iter().enumerate() {
        for v in 0..recipe.recipe.variants_per_scene {
            let id = format!("{}-{v:04}", base.scene.name);
            if in_shard(global, options.shard) {
                // Only this shard's leftovers: other shards may be writing theirs right now.
                package::remove_leftover(&options.out, &id)?;
                if !package::is_done(&options.out, &id)? {
                    let seed = variant::variant_seed(recipe.recipe.seed, &base.scene.name, v);
                    queue.push_back(Planned { scene: index, variant: v, id: id.clone(), seed });
                }
                in_this_shard.push(id);
            }
            global += 1;
        }
    }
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
        faults: injected_faults(),
        cancelled: AtomicBool::new(false),
        renderer_seconds: Mutex::new(0.0),
        status: status.clone(),
    });
    let start = Instant::now();
    if todo > 0 {
        run(shared.clone(), queue, jobs)?;
        let wall = start.elapsed().as_secs_f64();
        let busy = *shared.renderer_seconds.lock().expect("timing lock");
        let outside = 100.0 * (1.0 - busy / (wall * jobs as f64)).max(0.0);
        eprintln!(
            "quintet: {todo} variant(s) in {wall:.1} s wall; renderer busy {busy:.1} s over {jobs} worker(s): \
             {outside:.1}% of worker time outside the renderer"
        );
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

fn injected_faults() -> Vec<(String, Fault)> {
    let Ok(spec) = std::env::var("QUINTET_INJECT_FAULT") else { return Vec::new() };
    spec.split(',')
        .filter_map(|item| {
            let (id, kind) = item.split_once('=')?;
            let fault = match kind {
                "crash" => Fault::Crash,
                "hang" => Fault::Hang,
                _ => return None,
            };
            Some((id.to_string(), fault))
        })
        .collect()
}

/// The worker pool and the packager, on a tokio runtime; Ctrl-C stops handing out work.
fn run(shared: Arc<Shared>, queue: VecDeque<Planned>, jobs: usize) -> Result<()> {
    let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    runtime.block_on(async move {
        let progress = Progress::start(queue.len() as u64);
        let queue = Arc::new(Mutex::new(queue));
        let (to_packager, mut packaging) = tokio::sync::mpsc::channel::<RenderedVariant>(jobs);
        let mut workers = tokio::task::JoinSet::new();
        for _ in 0..jobs {
            let (queue, shared, to_packager, progress) =
                (queue.clone(), shared.clone(), to_packager.clone(), progress.clone());
            workers.spawn(async move { render_loop(queue, shared, to_packager, progress).await });
        }
        drop(to_packager);
        let packager = {
            let (shared, progress) = (shared.clone(), progress.clone());
            tokio::spawn(async move {
                let mut failures = Vec::new();
                while let Some(rendered) = packaging.recv().await {
                    let shared = shared.clone();
                    let id = rendered.planned.id.clone();
                    match tokio::task::spawn_blocking(move || finish(&shared, rendered)).await {
                        Ok(Ok(Outcome::Accepted)) => progress.finished(&id, None),
                        Ok(Ok(Outcome::Rejected(reason))) => progress.finished(&id, Some(reason)),
                        Ok(Err(error)) => {
                            progress.finished(&id, Some("failed"));
                            failures.push(format!("{id}: {error:#}"));
                        }
                        Err(panic) => {
                            progress.finished(&id, Some("failed"));
                            failures.push(format!("{id}: {panic}"));
                        }
                    }
                }
                failures
            })
        };
        let cancel = {
            let shared = shared.clone();
            tokio::spawn(async move {
                if tokio::signal::ctrl_c().await.is_ok() {
                    shared.cancelled.store(true, Ordering::SeqCst);
                    eprintln!("\nquintet: stopping after the variants in flight (Ctrl-C again to stop at once)");
                    if tokio::signal::ctrl_c().await.is_ok() {
                        std::process::exit(130);
                    }
                }
            })
        };
        // Slurm's scancel, time limit and preemption send SIGTERM (then SIGKILL): record it in
        // the shard's status and stop at once; completed samples are on disk already.
        let terminate = {
            let shared = shared.clone();
            tokio::spawn(async move {
                #[cfg(unix)]
                if let Ok(mut signal) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                    if signal.recv().await.is_some() {
                        shared.status.terminated("SIGTERM (scancel, a time limit or preemption)");
                        eprintln!("\nquintet: SIGTERM: stopping; completed samples are kept, rerun to resume");
                        std::process::exit(143);
                    }
                }
            })
        };
        let mut errors = Vec::new();
        while let Some(result) = workers.join_next().await {
            if let Err(error) = result.map_err(anyhow::Error::from).and_then(|r| r) {
                errors.push(format!("{error:#}"));
            }
        }
        errors.extend(packager.await?);
        cancel.abort();
        terminate.abort();
        progress.finish();
        if !errors.is_empty() {
            bail!("{} variant(s) failed outside the renderer:\n{}", errors.len(), errors.join("\n"));
        }
        Ok(())
    })
}

/// One worker slot: takes variants off the queue, draws them, renders their frames, and hands
/// them to the packager. Rejections before rendering are written here.
async fn render_loop(
    queue: Arc<Mutex<VecDeque<Planned>>>,
    shared: Arc<Shared>,
    to_packager: tokio::sync::mpsc::Sender<RenderedVariant>,
    progress: Progress,
) -> Result<()> {
    let mut backend: Option<Box<dyn Renderer>> = None;
    loop {
        if shared.cancelled.load(Ordering::SeqCst) {
            return Ok(());
        }
        let Some(planned) = queue.lock().expect("queue lock").pop_front() else { return Ok(()) };
        let shared_now = shared.clone();
        let (slot, result) = tokio::task::spawn_blocking(move || {
            let mut slot = backend;
            let result = draw_and_render(&shared_now, &planned, &mut slot);
            (slot, result.map(|r| (planned, r)))
        })
        .await?;
        backend = slot;
        match result? {
            (_, Ok(rendered)) => {
                if to_packager.send(rendered).await.is_err() {
                    bail!("the packager stopped");
                }
            }
            (planned, Err(rejection)) => {
                write_rejection(&shared, &planned, &rejection)?;
                progress.finished(&planned.id, Some(rejection.reason));
            }
        }
    }
}

fn write_rejection(shared: &Shared, planned: &Planned, rejection: &Rejection) -> Result<()> {
    let scene = &shared.scenes[planned.scene].0.scene.name;
    let record = RejectionRecord {
        contract_version: quintet_contract::CONTRACT_VERSION,
        details: rejection.details.clone(),
        id: planned.id.clone(),
        reason: rejection.reason.to_string(),
        scene: scene.clone(),
        seed: planned.seed,
        variant: planned.variant,
    };
    package::write_rejection(&shared.out, &record)
}

/// Draws the variant and renders its frames, restarting a crashed or hung worker and
/// retrying up to the recipe's limit. `Ok(Err(_))` is a rejection.
fn draw_and_render(
    shared: &Shared,
    planned: &Planned,
    backend: &mut Option<Box<dyn Renderer>>,
) -> Result<Result<RenderedVariant, Rejection>> {
    let recipe = &shared.recipe;
    let variant = match variant::draw(&shared.scenes[planned.scene].0, recipe, planned.seed) {
        Ok(variant) => variant,
        Err(rejection) => return Ok(Err(rejection)),
    };
    let fault = shared.faults.iter().find(|(id, _)| *id == planned.id).map(|(_, f)| *f);
    let mut last_error = String::new();
    for _attempt in 0..=recipe.worker.retries {
        if backend.is_none() {
            let mut renderer = shared.backend.start()?;
            renderer.set_timeout(Duration::from_secs_f64(recipe.worker.timeout_s));
            *backend = Some(renderer);
        }
        let renderer = backend.as_deref_mut().expect("started above");
        match render_frames(renderer, recipe, planned, &variant, fault, &shared.renderer_seconds) {
            Ok(frames) => {
                return Ok(Ok(RenderedVariant {
                    planned: planned.clone(),
                    variant,
                    frames: frames.buffers,
                    seconds_per_frame: frames.seconds,
                    non_finite_pixels: frames.non_finite_pixels,
                    renderer_messages: frames.messages,
                }))
            }
            Err(error) => {
                last_error = format!("{error:#}");
                *backend = None; // a failed worker is not trusted again: start a fresh one
            }
        }
    }
    Ok(Err(Rejection { reason: "render_failed", details: last_error }))
}

/// A variant's frames as the renderer gave them.
struct Frames {
    buffers: Vec<FrameBuffers>,
    seconds: Vec<f64>,
    non_finite_pixels: u64,
    /// What the renderer printed, as (frame, line).
    messages: Vec<(usize, String)>,
}

fn render_frames(
    renderer: &mut dyn Renderer,
    recipe: &Recipe,
    planned: &Planned,
    variant: &Variant,
    fault: Option<Fault>,
    renderer_seconds: &Mutex<f64>,
) -> Result<Frames> {
    let denoise = recipe
        .denoise
        .then(|| Denoise { quality: quality_name(&recipe.denoise_quality), keep_noisy: recipe.keep_noisy });
    let mut frames = Frames { buffers: Vec::new(), seconds: Vec::new(), non_finite_pixels: 0, messages: Vec::new() };
    for k in 0..variant.frames.len() {
        let start = Instant::now();
        let frame_seed = (planned.seed as u32).wrapping_add(k as u32 * 7919);
        let request =
            Request { color: Some(ColorPass { spp: recipe.spp, seed: frame_seed }), auxiliary: true, denoise, fault };
        renderer.set_label(format!("{} frame {k}", planned.id));
        let rendered = renderer.render(&variant.frame_scene(k), request)?;
        frames.non_finite_pixels += rendered.non_finite_pixels;
        frames.messages.extend(rendered.messages.into_iter().map(|line| (k, line)));
        let s = rendered.seconds;
        *renderer_seconds.lock().expect("timing lock") +=
            s.load + s.color.unwrap_or(0.0) + s.auxiliary.unwrap_or(0.0) + s.denoise.unwrap_or(0.0);
        frames.buffers.push(rendered.buffers);
        frames.seconds.push(start.elapsed().as_secs_f64());
    }
    Ok(frames)
}

fn quality_name(name: &str) -> &'static str {
    match name {
        "fast" => "fast",
        "balanced" => "balanced",
        _ => "high",
    }
}

/// The CPU side of a rendered variant: flows between every pair of frames, the post-render
/// filters, and the sample on disk (or its rejection).
fn finish(shared: &Shared, mut rendered: RenderedVariant) -> Result<Outcome> {
    let recipe = &shared.recipe;
    let planned = rendered.planned.clone();
    let reject = |reason: &'static str, details: String| -> Result<Outcome> {
        write_rejection(shared, &planned, &Rejection { reason, details })?;
        Ok(Outcome::Rejected(reason))
    };
    if rendered.non_finite_pixels > 0 {
        return reject("non_finite_color", format!("{} pixels had NaN or infinite colour", rendered.non_finite_pixels));
    }
    if let Some((k, luminance)) = rendered
        .frames
        .iter()
        .map(|f| f.color.as_deref().map_or(0.0, mean_luminance))
        .enumerate()
        .find(|(_, l)| *l < recipe.filters.min_mean_luminance)
    {
        return reject(
            "black_frame",
            format!(
                "frame {k} has mean luminance {luminance:.3e} (filters.min_mean_luminance {:e})",
                recipe.filters.min_mean_luminance
            ),
        );
    }
    let (w, h) = (recipe.resolution[0], recipe.resolution[1]);
    let cameras: Vec<CameraModel> = rendered
        .variant
        .frames
        .iter()
        .map(|f| CameraModel::look_at(f.camera.position, f.camera.look_at, f.camera.up, f.camera.fov_x_deg, w, h))
        .collect::<Result<_>>()?;
    let environment: Vec<f64> = rendered
        .frames
        .iter()
        .map(|f| {
            f.id.as_ref().map_or(0.0, |id| id.iter().filter(|&&i| i == NO_ID).count() as f64 / id.len().max(1) as f64)
        })
        .collect();
    if let Some(&worst) = environment.iter().max_by(|a, b| a.total_cmp(b)) {
        if worst > recipe.filters.max_environment_fraction {
            return reject(
                "mostly_environment",
                format!("a frame sees the environment in {:.1}% of its pixels", worst * 100.0),
            );
        }
    }
    let geometry = |i: usize| FrameGeometry {
        camera: cameras[i],
        depth: rendered.frames[i].depth.as_deref().expect("auxiliary buffers were rendered"),
        id: rendered.frames[i].id.as_deref().expect("auxiliary buffers were rendered"),
        object_to_world: &rendered.variant.frames[i].object_to_world,
    };
    let count = rendered.frames.len();
    let mut flows: Vec<Vec<FlowBuffer>> = Vec::with_capacity(count);
    let mut max_flow = 0.0f32;
    for k in 0..count {
        let mut to_others = Vec::with_capacity(count - 1);
        for j in (0..count).filter(|&j| j != k) {
            let flow = motion::flow(&geometry(k), &geometry(j))?;
            max_flow = flow.xy.iter().map(|f| f[0].hypot(f[1])).filter(|m| m.is_finite()).fold(max_flow, f32::max);
            to_others.push(FlowBuffer { to: j as u32, xy: flow.xy, visible: flow.visible });
        }
        flows.push(to_others);
    }
    let last = rendered.frames.len() - 1;
    let end_to_end = flows[0].iter().find(|f| f.to as usize == last).expect("flow to the last frame");
    let motion = end_to_end
        .xy
        .iter()
        .zip(&end_to_end.visible)
        .filter(|(_, &v)| v > 0.5)
        .map(|(f, _)| f[0].hypot(f[1]))
        .fold(0.0f32, f32::max);
    if f64::from(motion) < recipe.filters.min_motion_px {
        return reject(
            "no_motion",
            format!("the largest visible motion from the first to the last frame is {motion:.3} px"),
        );
    }
    for (frame, flows) in rendered.frames.iter_mut().zip(flows) {
        frame.flows = flows;
    }
    let meta = sample_meta(shared, &rendered, &cameras, &environment, max_flow);
    package::write_sample(&shared.out, &planned.id, &rendered.frames, meta)?;
    Ok(Outcome::Accepted)
}

/// Rec. 709 luminance of linear RGB, averaged over the image.
fn mean_luminance(color: &[[f32; 3]]) -> f64 {
    let sum: f64 =
        color.iter().map(|[r, g, b]| 0.2126 * f64::from(*r) + 0.7152 * f64::from(*g) + 0.0722 * f64::from(*b)).sum();
    sum / color.len().max(1) as f64
}

fn matrix_rows(m: &DMat4) -> records::Matrix4 {
    [0, 1, 2, 3].map(|r| m.row(r).to_array())
}

/// `sample.json` but its `files` and `stats.clamped_pixels`, which
/// [`package::write_sample`] fills in as it writes the frames.
fn sample_meta(
    shared: &Shared,
    rendered: &RenderedVariant,
    cameras: &[CameraModel],
    environment: &[f64],
    max_flow: f32,
) -> SampleRecord {
    let planned = &rendered.planned;
    let (base, split) = &shared.scenes[planned.scene];
    let variant = &rendered.variant;
    let frames = variant
        .frames
        .iter()
        .zip(cameras)
        .enumerate()
        .map(|(k, (pose, camera))| records::FrameRecord {
            camera: records::CameraRecord {
                fov_x_deg: pose.camera.fov_x_deg,
                intrinsics: camera.intrinsics(),
                look_at: pose.camera.look_at.to_array(),
                position: pose.camera.position.to_array(),
                up: pose.camera.up.to_array(),
                world_to_camera: matrix_rows(&camera.world_to_camera),
            },
            index: k,
            object_to_world: variant
                .objects
                .iter()
                .zip(&pose.object_to_world)
                .map(|(object, m)| (object.name.clone(), matrix_rows(m)))
                .collect(),
            time: pose.time,
        })
        .collect();
    let recipe = &shared.recipe;
    let renderer = |key: &str| shared.renderer[key].as_str().unwrap_or_default().to_string();
    SampleRecord {
        camera_path: variant.camera_path.name().into(),
        contract_version: quintet_contract::CONTRACT_VERSION,
        files: Default::default(),
        format: quintet_contract::QUINTUPLET_FORMAT.into(),
        frames,
        id: planned.id.clone(),
        objects: variant
            .objects
            .iter()
            .map(|o| records::ObjectRecord { moving: o.moving, name: o.name.clone(), source: o.source.into() })
            .collect(),
        randomization: variant.randomization.clone(),
        render: records::RenderRecord {
            backend: renderer("backend"),
            backend_version: renderer("backend_version"),
            denoiser: recipe.denoise.then(|| format!("oidn 2.5.1 ({})", recipe.denoise_quality)),
            renderer_messages: rendered
                .renderer_messages
                .iter()
                .map(|(frame, message)| records::RendererMessage { frame: *frame, message: message.clone() })
                .collect(),
            seconds_per_frame: rendered.seconds_per_frame.clone(),
            spp: recipe.spp,
            variant: renderer("variant"),
        },
        resolution: recipe.resolution,
        scene: base.scene.name.clone(),
        seed: planned.seed,
        split: split.name().into(),
        stats: records::SampleStats {
            clamped_pixels: 0,
            environment_fraction: environment.iter().sum::<f64>() / environment.len().max(1) as f64,
            // As f64, as it was written when this was a JSON map (its shortest f64 digits).
            max_flow_px: f64::from(max_flow),
        },
        variant: planned.variant,
    }
}

/// Applies `--shard I/N` text.
pub fn parse_shard(text: &str) -> Result<(u32, u32), String> {
    let (i, n) = text.split_once('/').ok_or_else(|| format!("`{text}` is not I/N, e.g. 0/4"))?;
    match (i.trim().parse::<u32>(), n.trim().parse::<u32>()) {
        (Ok(i), Ok(n)) if n > 0 && i < n => Ok((i, n)),
        _ => Err(format!("`{text}`: I and N must be whole numbers with I < N, e.g. 0/4")),
    }
}

/// The recipe with the command line's overrides applied.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    pub scenes: Vec<PathBuf>,
    pub variants: Option<u32>,
    pub resolution: Option<(u32, u32)>,
    pub spp: Option<u32>,
    pub seed: Option<u64>,
}

impl Overrides {
    pub fn apply(&self, recipe: &mut LoadedRecipe, cwd: &Path) -> Result<()> {
        if !self.scenes.is_empty() {
            let r = &mut recipe.recipe;
            r.train_scenes = self.scenes.iter().map(|p| cwd.join(p)).collect();
            r.eval_scenes.clear();
            r.scenes_dir = None;
        }
        let r = &mut recipe.recipe;
        if let Some(v) = self.variants {
            r.variants_per_scene = v;
        }
        if let Some((w, h)) = self.resolution {
            r.resolution = [w, h];
        }
        if let Some(spp) = self.spp {
            r.spp = spp;
        }
        if let Some(seed) = self.seed {
            r.seed = seed;
        }
        r.validate()
    }
}
