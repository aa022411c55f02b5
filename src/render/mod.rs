//! Rendering: a backend turns a [`Scene`] into raw per-pixel buffers.
//!
//! The Mitsuba 3 backend translates the scene ([`mitsuba::translate`]) and hands the
//! dictionary to a long-lived Python worker, which renders the colour pass and computes the
//! auxiliary buffers from pixel-centre first hits.

pub mod mitsuba;
pub mod python_env;
pub mod variant;
pub mod worker;

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use glam::DVec3;
use serde_json::json;

use crate::frame::FrameBuffers;
use crate::scene::Scene;

/// What to render for one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Request {
    /// The colour pass, if wanted.
    pub color: Option<ColorPass>,
    /// Whether to compute albedo, normal, depth and id.
    pub auxiliary: bool,
    /// Denoise the colour with OIDN, guided by albedo and normal filtered like the colour
    /// (rendered with it; needs the colour pass).
    pub denoise: Option<Denoise>,
    /// Makes the worker crash or hang on this job: for testing crash handling only.
    pub fault: Option<Fault>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Denoise {
    /// OIDN's quality preset: "fast", "balanced" or "high".
    pub quality: &'static str,
    /// Also return the colour before denoising.
    pub keep_noisy: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    Crash,
    Hang,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ColorPass {
    pub spp: u32,
    pub seed: u32,
}

/// Seconds spent per pass, as the worker measured them.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct PassSeconds {
    /// Building the renderer's scene (load_dict).
    pub load: f64,
    pub color: Option<f64>,
    pub auxiliary: Option<f64>,
    pub denoise: Option<f64>,
    /// The whole request seen from Rust: translation, files, worker, reading buffers back.
    pub total: f64,
}

/// A rendered frame and how long each pass took.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub buffers: FrameBuffers,
    pub seconds: PassSeconds,
    /// Pixels whose raw colour had a NaN or infinite channel.
    pub non_finite_pixels: u64,
}

/// From this many samples per pixel the filtered denoising guides count as noise-free for OIDN
/// (`clean_aux`); below it OIDN prefilters them. On the study frame (living-room, 160×98, against
/// a 1024-spp reference) treating them as clean cost 2.3 dB at 1 spp (23.73 against 26.02 dB)
/// and gained 0.6 dB at 16 and 64 spp (31.67 against 31.10, 34.00 against 33.39 dB).
const CLEAN_GUIDES_SPP: u32 = 16;

const WORKER_SOURCE: &str = include_str!("../../python/quintet_worker/mitsuba_worker.py");

/// The Mitsuba 3 backend: a worker process and where its generated assets go.
pub struct Mitsuba {
    worker: worker::Worker,
    pub variant: variant::Variant,
    asset_dir: PathBuf,
    next_job: u64,
    /// Per-request time limit; a worker that exceeds it is stopped.
    pub timeout: Duration,
}

impl Mitsuba {
    /// Sets up the Python environment if needed and starts a worker on the best variant
    /// this machine has (see [`variant::choose`]).
    pub fn start() -> Result<Mitsuba> {
        Mitsuba::start_variant(variant::choose())
    }

    /// Starts a worker on the given variant.
    pub fn start_variant(variant: variant::Variant) -> Result<Mitsuba> {
        let env = python_env::ensure(python_env::MITSUBA_REQUIREMENTS)?;
        let script = env.script("mitsuba_worker.py", WORKER_SOURCE)?;
        let mut command = Command::new(env.python());
        command.arg(&script).arg(&variant.name);
        if let Some(lib) = &variant.libllvm {
            command.env("DRJIT_LIBLLVM_PATH", lib);
        }
        let worker = worker::Worker::start(command, "Mitsuba", Duration::from_secs(300))?;
        let asset_dir = python_env::home().join("assets");
        Ok(Mitsuba { worker, variant, asset_dir, next_job: 0, timeout: Duration::from_secs(3600) })
    }

    /// Mitsuba's version, as the worker reported it.
    pub fn version(&self) -> String {
        self.worker.hello.get("mitsuba").and_then(|v| v.as_str()).unwrap_or("unknown").to_string()
    }

    /// Translates and renders `scene` from its camera.
    pub fn render(&mut self, scene: &Scene, request: Request) -> Result<Rendered> {
        let start = Instant::now();
        let mut translation = mitsuba::translate(scene, &self.asset_dir);
        if request.denoise.is_some() && request.color.is_some() {
            mitsuba::add_denoising_guides(&mut translation.dict);
        }
        for asset in &translation.assets {
            asset.write().with_context(|| format!("cannot write {}", asset.path.display()))?;
        }
        let out_dir = tempfile::tempdir().context("cannot create a temporary directory for the buffers")?;
        self.next_job += 1;
        let camera = &scene.camera;
        let forward: DVec3 = (camera.look_at - camera.position).normalize();
        let job = json!({
            "job": self.next_job,
            "scene": translation.dict,
            "primitive_of_shape": translation.primitive_of_shape,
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
        let reply = self.worker.request(&job, self.timeout)?;
        let (width, height) = camera.resolution;
        if reply["width"] != json!(width) || reply["height"] != json!(height) {
            bail!("the worker rendered {}×{} instead of {width}×{height}", reply["width"], reply["height"]);
        }
        let buffers = FrameBuffers::read_raw(out_dir.path(), width, height, request)?;
        let seconds = PassSeconds {
            load: reply["seconds"]["load"].as_f64().unwrap_or(0.0),
            color: reply["seconds"]["color"].as_f64(),
            auxiliary: reply["seconds"]["aux"].as_f64(),
            denoise: reply["seconds"]["denoise"].as_f64(),
            total: start.elapsed().as_secs_f64(),
        };
        Ok(Rendered { buffers, seconds, non_finite_pixels: reply["non_finite_pixels"].as_u64().unwrap_or(0) })
    }
}
