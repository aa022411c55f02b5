//! The worker pool: long-lived renderer workers draw and render variants off one queue while
//! a packager runs each rendered variant's CPU stage, so rendering and the CPU-side work
//! overlap. Ctrl-C stops handing out work; SIGTERM (Slurm's scancel, time limits,
//! preemption) is recorded in the shard's status and stops at once. Faults can be injected
//! per variant (`QUINTET_INJECT_FAULT`) to test crash and hang handling, and the self-check.

use std::collections::VecDeque;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

use anyhow::{bail, Result};

use super::cpu::{finish, Outcome};
use super::packaging::write_rejection;
use super::plan::Planned;
use super::render::{draw_and_render, RenderedVariant, Rendering};
use super::Shared;
use crate::progress::Progress;
use crate::render::{Fault, Renderer};

/// The renderer faults of `QUINTET_INJECT_FAULT` (`ID=crash`, `ID=hang`, comma-separated).
pub(super) fn injected_faults() -> Vec<(String, Fault)> {
    injected(|kind| match kind {
        "crash" => Some(Fault::Crash),
        "hang" => Some(Fault::Hang),
        _ => None,
    })
}

/// A sample spoilt on purpose between packaging and its self-check, to test that the check
/// catches it: `QUINTET_INJECT_FAULT=ID=corrupt_depth` or `ID=corrupt_file`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Corruption {
    /// Frame 2's depth is written 1 % too far (its checksums agree: only the ray casts see it).
    Depth,
    /// A byte of `frame_2.exr` is flipped after it was written and its checksum recorded.
    File,
}

/// The corruptions of `QUINTET_INJECT_FAULT`.
pub(super) fn injected_corruptions() -> Vec<(String, Corruption)> {
    injected(|kind| match kind {
        "corrupt_depth" => Some(Corruption::Depth),
        "corrupt_file" => Some(Corruption::File),
        _ => None,
    })
}

/// The `ID=KIND` items of `QUINTET_INJECT_FAULT` whose kind `parse` knows.
fn injected<T>(parse: impl Fn(&str) -> Option<T>) -> Vec<(String, T)> {
    let Ok(spec) = std::env::var("QUINTET_INJECT_FAULT") else { return Vec::new() };
    spec.split(',')
        .filter_map(|item| {
            let (id, kind) = item.split_once('=')?;
            Some((id.to_string(), parse(kind)?))
        })
        .collect()
}

/// The worker pool and the packager, on a tokio runtime; Ctrl-C stops handing out work.
pub(super) fn run(shared: Arc<Shared>, queue: VecDeque<Planned>, jobs: usize) -> Result<()> {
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
            let fault = shared_now.faults.iter().find(|(id, _)| *id == planned.id).map(|(_, f)| *f);
            let rendering =
                Rendering { backend: shared_now.backend, fault, renderer_seconds: &shared_now.renderer_seconds };
            let base = &shared_now.scenes[planned.scene].0;
            let result = draw_and_render(&shared_now.recipe, base, &planned, &rendering, &mut slot);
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
