//! One job for a worker: the protocol both backends' workers speak (`python/quintet_worker/
//! job_loop.py`). The job carries the backend's own scene description; the worker writes raw
//! buffers, read back here into the renderer-neutral [`Rendered`].

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use glam::DVec3;
use serde_json::json;

use super::{worker, Fault, PassSeconds, Rendered, Request};
use crate::frame::FrameBuffers;
use crate::scene::Scene;

/// The job loop both workers import from their own folder.
pub const JOB_LOOP_SOURCE: &str = include_str!("../../python/quintet_worker/job_loop.py");

/// From this many samples per pixel the filtered denoising guides count as noise-free for OIDN
/// (`clean_aux`); below it OIDN prefilters them. On the study frame (living-room, 160×98, against
/// a 1024-spp reference) treating them as clean cost 2.3 dB at 1 spp (23.73 against 26.02 dB)
/// and gained 0.6 dB at 16 and 64 spp (31.67 against 31.10, 34.00 against 33.39 dB).
const CLEAN_GUIDES_SPP: u32 = 16;

/// Sends one job (the backend's scene description plus the request) to a worker and reads
/// the buffers it wrote back; `seconds.total` counts from `start`.
pub fn run_job(
    worker: &mut worker::Worker,
    (job_id, timeout, start, label): (u64, Duration, Instant, &str),
    scene_description: serde_json::Value,
    extra: serde_json::Value,
    scene: &Scene,
    request: Request,
) -> Result<(Rendered, tempfile::TempDir)> {
    let out_dir = tempfile::tempdir().context("cannot create a temporary directory for the buffers")?;
    let camera = &scene.camera;
    let forward: DVec3 = (camera.look_at - camera.position).normalize();
    let mut job = json!({
        "job": job_id,
        "scene": scene_description,
        "camera": {"position": camera.position.to_array(), "forward": forward.to_array()},
        "color": request.color.map(|c| json!({"spp": c.spp, "seed": c.seed})),
        "aux": request.auxiliary || request.denoise.is_some(),
        "denoise": request.denoise.map(|d| json!({
            "quality": d.quality,
            "keep_noisy": d.keep_noisy,
            "clean_guides": request.color.is_some_and(|c| c.spp >= CLEAN_GUIDES_SPP),
        })),
        "fault": request.fault.map(|f| match f {
            Fault::Crash => "crash",
            Fault::Hang => "hang",
        }),
        "out_dir": out_dir.path(),
    });
    if let (Some(job), Some(extra)) = (job.as_object_mut(), extra.as_object()) {
        job.extend(extra.clone());
    }
    let worker::Reply { body: reply, messages } = worker.request(&job, timeout, label)?;
    let (width, height) = camera.resolution;
    if reply["width"] != json!(width) || reply["height"] != json!(height) {
        bail!("the worker rendered {}×{} instead of {width}×{height}", reply["width"], reply["height"]);
    }
    let buffers = read_raw(out_dir.path(), width, height, request)?;
    let seconds = PassSeconds {
        load: reply["seconds"]["load"].as_f64().unwrap_or(0.0),
        color: reply["seconds"]["color"].as_f64(),
        auxiliary: reply["seconds"]["aux"].as_f64(),
        denoise: reply["seconds"]["denoise"].as_f64(),
        total: start.elapsed().as_secs_f64(),
    };
    let non_finite_pixels = reply["non_finite_pixels"].as_u64().unwrap_or(0);
    let rendered = Rendered { buffers, seconds, non_finite_pixels, messages };
    Ok((rendered, out_dir))
}

/// Reads the raw little-endian arrays a worker wrote into `dir` for `request` (`id.u32` and
/// `class.u32` as the bits they are).
fn read_raw(dir: &Path, width: u32, height: u32, request: Request) -> Result<FrameBuffers> {
    let n = width as usize * height as usize;
    let floats = |name: &str, per_pixel: usize| -> Result<Vec<f32>> {
        let path = dir.join(name);
        let bytes = std::fs::read(&path).with_context(|| format!("the worker wrote no {}", path.display()))?;
        if bytes.len() != n * per_pixel * 4 {
            bail!("{} has {} bytes, expected {} for {width}×{height}", path.display(), bytes.len(), n * per_pixel * 4);
        }
        Ok(bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect())
    };
    let rgb = |name: &str| -> Result<Vec<[f32; 3]>> {
        Ok(floats(name, 3)?.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    };
    let uints = |name: &str| -> Result<Vec<u32>> { Ok(floats(name, 1)?.into_iter().map(f32::to_bits).collect()) };
    let mut frame = FrameBuffers { width, height, ..FrameBuffers::default() };
    if request.color.is_some() {
        frame.color = Some(rgb("color.f32")?);
    }
    if request.denoise.is_some_and(|d| d.keep_noisy) {
        frame.noisy = Some(rgb("noisy.f32")?);
    }
    if request.auxiliary || request.denoise.is_some() {
        frame.albedo = Some(rgb("albedo.f32")?);
        frame.normal = Some(rgb("normal.f32")?);
        frame.depth = Some(floats("depth.f32", 1)?);
        frame.id = Some(uints("id.u32")?);
        frame.surface_class = Some(uints("class.u32")?);
    }
    Ok(frame)
}
