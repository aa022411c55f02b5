//! Drawing and rendering one variant: the variant is drawn (or rejected by the pre-render
//! filters), then each of its frames is rendered with colour, auxiliary buffers and optional
//! denoising on a worker, which is restarted after a crash or hang and the variant retried up
//! to the recipe's limit. The frames stay in memory for the CPU stage.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::Result;
use quintet_contract::records::{FrameSampling, TargetedSampling};

use super::plan::Planned;
use crate::frame::FrameBuffers;
use crate::recipe::Recipe;
use crate::render::targeted::{self, Target};
use crate::render::{Backend, ColorPass, Denoise, Fault, Renderer, Request};
use crate::variant::{self, BaseScene, Rejection, Variant};

/// A variant's rendered frames on their way to the CPU stage.
pub struct RenderedVariant {
    pub planned: Planned,
    pub variant: Variant,
    pub frames: Vec<FrameBuffers>,
    pub seconds_per_frame: Vec<f64>,
    pub non_finite_pixels: u64,
    /// What the renderer printed, as (frame, line).
    pub renderer_messages: Vec<(usize, String)>,
    /// How each frame was sampled, when rendered to a target error.
    pub sampling: Option<TargetedSampling>,
}

/// How a variant's frames are rendered, beyond the recipe: the renderer to start (and restart
/// after a crash), a fault to inject (tests of crash handling), and where the workers' seconds
/// on jobs are summed.
pub struct Rendering<'a> {
    pub backend: Backend,
    pub fault: Option<Fault>,
    pub renderer_seconds: &'a Mutex<f64>,
}

/// Draws the variant `planned` of `base` and renders its frames on `worker` (started when
/// `None`), restarting a crashed or hung worker and retrying up to the recipe's limit.
/// `Ok(Err(_))` is a rejection.
pub fn draw_and_render(
    recipe: &Recipe,
    base: &BaseScene,
    planned: &Planned,
    rendering: &Rendering,
    worker: &mut Option<Box<dyn Renderer>>,
) -> Result<Result<RenderedVariant, Rejection>> {
    let variant = match variant::draw(base, recipe, planned.seed) {
        Ok(variant) => variant,
        Err(rejection) => return Ok(Err(rejection)),
    };
    let mut last_error = String::new();
    for _attempt in 0..=recipe.worker.retries {
        if worker.is_none() {
            let mut renderer = rendering.backend.start()?;
            renderer.set_timeout(Duration::from_secs_f64(recipe.worker.timeout_s));
            *worker = Some(renderer);
        }
        let renderer = worker.as_deref_mut().expect("started above");
        match render_frames(renderer, recipe, planned, &variant, rendering.fault, rendering.renderer_seconds) {
            Ok(frames) => {
                return Ok(Ok(RenderedVariant {
                    planned: planned.clone(),
                    variant,
                    frames: frames.buffers,
                    seconds_per_frame: frames.seconds,
                    non_finite_pixels: frames.non_finite_pixels,
                    renderer_messages: frames.messages,
                    sampling: frames.sampling,
                }))
            }
            Err(error) => {
                last_error = format!("{error:#}");
                *worker = None; // a failed worker is not trusted again: start a fresh one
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
    sampling: Option<TargetedSampling>,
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
    let target = recipe.target_error.map(|error| Target {
        error,
        max_spp: recipe.max_spp,
        denoise: denoise.map(|d| d.quality),
        keep_noisy: recipe.keep_noisy,
    });
    let mut frames =
        Frames { buffers: Vec::new(), seconds: Vec::new(), non_finite_pixels: 0, messages: Vec::new(), sampling: None };
    let mut sampled = Vec::new();
    for k in 0..variant.frames.len() {
        let start = Instant::now();
        let frame_seed = (planned.seed as u32).wrapping_add(k as u32 * 7919);
        renderer.set_label(format!("{} frame {k}", planned.id));
        let scene = variant.frame_scene(k);
        let (buffers, seconds, non_finite_pixels, messages) = match &target {
            None => {
                let color = Some(ColorPass { spp: recipe.spp, seed: frame_seed });
                let request = Request { color, auxiliary: true, denoise, fault, halves: None };
                let r = renderer.render(&scene, request)?;
                (r.buffers, r.seconds, r.non_finite_pixels, r.messages)
            }
            Some(target) => {
                let t = targeted::render_to_target(renderer, &scene, target, frame_seed, &mut |_, _, _| Ok(()))?;
                let last = t.last();
                let sampling = FrameSampling {
                    spp: last.spp,
                    estimated_error: last.estimated_error,
                    rounds: t.rounds.len() as u32,
                };
                sampled.push(sampling);
                (t.buffers, t.seconds, t.non_finite_pixels, t.messages)
            }
        };
        frames.non_finite_pixels += non_finite_pixels;
        frames.messages.extend(messages.into_iter().map(|line| (k, line)));
        *renderer_seconds.lock().expect("timing lock") += seconds.busy();
        frames.buffers.push(buffers);
        frames.seconds.push(start.elapsed().as_secs_f64());
    }
    frames.sampling = target.map(|t| TargetedSampling { target_error: t.error, max_spp: t.max_spp, frames: sampled });
    Ok(frames)
}

fn quality_name(name: &str) -> &'static str {
    match name {
        "fast" => "fast",
        "balanced" => "balanced",
        _ => "high",
    }
}
