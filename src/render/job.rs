//! One job for a worker: the protocol both backends' workers speak (`python/quintet_worker/
//! job_loop.py`). The job carries the backend's own scene description; the worker writes raw
//! buffers, read back here into the renderer-neutral [`Rendered`].

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{bail, ensure, Context, Result};
use glam::DVec3;
use serde_json::json;

use super::{worker, Fault, Guided, PassSeconds, Rendered, Request};
use crate::frame::FrameBuffers;
use crate::scene::Scene;

/// The job loop both workers import from their own folder.
pub const JOB_LOOP_SOURCE: &str = include_str!("../../python/quintet_worker/job_loop.py");

/// From this many samples per pixel the filtered denoising guides count as noise-free for OIDN
/// (`clean_aux`); below it OIDN prefilters them. On the study frame (living-room, 160×98, against
/// a 1024-spp reference) treating them as clean cost 2.3 dB at 1 spp (23.73 against 26.02 dB)
/// and gained 0.6 dB at 16 and 64 spp (31.67 against 31.10, 34.00 against 33.39 dB).
pub const CLEAN_GUIDES_SPP: u32 = 16;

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
        "color": request.color.map(|c| json!({"spp": c.spp, "seed": c.seed, "halves": request.halves})),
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
    let halves = match request.halves {
        Some(_) if request.color.is_some() => {
            let half = |i: usize| -> Result<Guided> {
                let raw = Raw { dir: out_dir.path(), width, height };
                Ok(Guided {
                    color: raw.rgb(&format!("half_{i}.f32"))?,
                    guides: raw.guides(&format!("guides_{i}.f32"))?,
                })
            };
            Some([half(0)?, half(1)?])
        }
        _ => None,
    };
    let seconds = pass_seconds(&reply, start);
    let non_finite_pixels = reply["non_finite_pixels"].as_u64().unwrap_or(0);
    let rendered = Rendered { buffers, seconds, non_finite_pixels, messages, halves };
    Ok((rendered, out_dir))
}

/// Sends `images` to a worker to be denoised (`python/quintet_worker/mitsuba_worker.py`'s
/// denoising job) and reads them back.
pub fn run_denoise_job(
    worker: &mut worker::Worker,
    (job_id, timeout, start, label): (u64, Duration, Instant, &str),
    (width, height): (u32, u32),
    images: &[Guided],
    (quality, clean_guides): (&'static str, bool),
) -> Result<(Vec<Vec<[f32; 3]>>, PassSeconds)> {
    let out_dir = tempfile::tempdir().context("cannot create a temporary directory for the images")?;
    let n = width as usize * height as usize;
    for (i, image) in images.iter().enumerate() {
        ensure!(
            image.color.len() == n && image.guides.len() == n,
            "image {i} to denoise has {} pixels and {} guides, expected {n} for {width}×{height}",
            image.color.len(),
            image.guides.len()
        );
        let write = |name: String, values: &[f32]| -> Result<()> {
            let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            let path = out_dir.path().join(name);
            std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))
        };
        write(format!("input_{i}.f32"), image.color.as_flattened())?;
        write(format!("guides_{i}.f32"), image.guides.as_flattened())?;
    }
    let job = json!({
        "job": job_id,
        "denoise_images": {
            "width": width, "height": height, "count": images.len(),
            "quality": quality, "clean_guides": clean_guides,
        },
        "out_dir": out_dir.path(),
    });
    let reply = worker.request(&job, timeout, label)?.body;
    let raw = Raw { dir: out_dir.path(), width, height };
    let denoised = (0..images.len()).map(|i| raw.rgb(&format!("denoised_{i}.f32"))).collect::<Result<_>>()?;
    Ok((denoised, pass_seconds(&reply, start)))
}

/// The seconds a worker's reply gives, `total` counting from `start`.
fn pass_seconds(reply: &serde_json::Value, start: Instant) -> PassSeconds {
    PassSeconds {
        load: reply["seconds"]["load"].as_f64().unwrap_or(0.0),
        color: reply["seconds"]["color"].as_f64(),
        auxiliary: reply["seconds"]["aux"].as_f64(),
        denoise: reply["seconds"]["denoise"].as_f64(),
        total: start.elapsed().as_secs_f64(),
        cpu: reply["cpu_seconds"].as_f64().unwrap_or(0.0),
    }
}

/// The raw little-endian arrays of `width`×`height` pixels a worker wrote into `dir`.
struct Raw<'a> {
    dir: &'a Path,
    width: u32,
    height: u32,
}

impl Raw<'_> {
    fn floats(&self, name: &str, per_pixel: usize) -> Result<Vec<f32>> {
        let (width, height) = (self.width, self.height);
        let expected = width as usize * height as usize * per_pixel * 4;
        let path = self.dir.join(name);
        let bytes = std::fs::read(&path).with_context(|| format!("the worker wrote no {}", path.display()))?;
        if bytes.len() != expected {
            bail!("{} has {} bytes, expected {expected} for {width}×{height}", path.display(), bytes.len());
        }
        Ok(bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect())
    }

    fn rgb(&self, name: &str) -> Result<Vec<[f32; 3]>> {
        Ok(self.floats(name, 3)?.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }

    fn guides(&self, name: &str) -> Result<Vec<[f32; 6]>> {
        Ok(self.floats(name, 6)?.chunks_exact(6).map(|c| c.try_into().expect("6 floats")).collect())
    }

    /// `id.u32` and `class.u32`, as the bits they are.
    fn uints(&self, name: &str) -> Result<Vec<u32>> {
        Ok(self.floats(name, 1)?.into_iter().map(f32::to_bits).collect())
    }
}

/// Reads the buffers a worker wrote into `dir` for `request`.
fn read_raw(dir: &Path, width: u32, height: u32, request: Request) -> Result<FrameBuffers> {
    let raw = Raw { dir, width, height };
    let mut frame = FrameBuffers { width, height, ..FrameBuffers::default() };
    if request.color.is_some() && request.halves.is_none() {
        frame.color = Some(raw.rgb("color.f32")?);
        if request.denoise.is_some_and(|d| d.keep_noisy) {
            frame.noisy = Some(raw.rgb("noisy.f32")?);
        }
    }
    if request.auxiliary || request.denoise.is_some() {
        frame.albedo = Some(raw.rgb("albedo.f32")?);
        frame.normal = Some(raw.rgb("normal.f32")?);
        frame.depth = Some(raw.floats("depth.f32", 1)?);
        frame.id = Some(raw.uints("id.u32")?);
        frame.surface_class = Some(raw.uints("class.u32")?);
    }
    Ok(frame)
}
