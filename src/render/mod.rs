//! Rendering: a backend turns a [`Scene`] into raw per-pixel buffers.
//!
//! Each backend translates the renderer-neutral scene into its renderer's description
//! ([`mitsuba::translate`], [`blender::translate`]) and hands it to a long-lived Python worker
//! of its own, which renders the colour pass and computes the auxiliary buffers from
//! pixel-centre first hits. Both workers speak the same protocol and write the same raw
//! buffers, so [`Renderer`] drives either.

pub mod asset;
pub mod blender;
pub mod fibres;
pub mod mitsuba;
pub mod python_env;
pub mod variant;
pub mod worker;

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use glam::{DMat4, DVec3};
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
    /// What the renderer printed while it worked on this frame (its warnings), line by line.
    pub messages: Vec<String>,
}

/// From this many samples per pixel the filtered denoising guides count as noise-free for OIDN
/// (`clean_aux`); below it OIDN prefilters them. On the study frame (living-room, 160×98, against
/// a 1024-spp reference) treating them as clean cost 2.3 dB at 1 spp (23.73 against 26.02 dB)
/// and gained 0.6 dB at 16 and 64 spp (31.67 against 31.10, 34.00 against 33.39 dB).
const CLEAN_GUIDES_SPP: u32 = 16;

const WORKER_SOURCE: &str = include_str!("../../python/quintet_worker/mitsuba_worker.py");
const BLENDER_WORKER_SOURCE: &str = include_str!("../../python/quintet_worker/blender_worker.py");
/// The job loop both workers import from their own folder.
const JOB_LOOP_SOURCE: &str = include_str!("../../python/quintet_worker/job_loop.py");
/// Tungsten's layered BSDFs (coats, plastics) as Mitsuba plugins, imported by the Mitsuba worker.
const TUNGSTEN_BSDFS_SOURCE: &str = include_str!("../../python/quintet_worker/tungsten_bsdfs.py");
/// The Mitsuba plugin for Tungsten's `diffuse_transmission`, which the Mitsuba worker imports.
const DIFFTRANS_SOURCE: &str = include_str!("../../python/quintet_worker/difftrans.py");

/// Which renderer draws the frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Mitsuba 3 (`python/requirements-mitsuba.txt`).
    #[default]
    Mitsuba,
    /// Blender's Cycles through the `bpy` module (`python/requirements-blender.txt`).
    Blender,
}

impl Backend {
    pub fn name(self) -> &'static str {
        match self {
            Backend::Mitsuba => "mitsuba",
            Backend::Blender => "blender",
        }
    }

    /// The pinned renderer version, from the embedded requirements.
    pub fn pinned_version(self) -> String {
        let (requirements, package) = match self {
            Backend::Mitsuba => (python_env::MITSUBA_REQUIREMENTS, "mitsuba=="),
            Backend::Blender => (python_env::BLENDER_REQUIREMENTS, "bpy=="),
        };
        requirements.lines().find_map(|l| l.trim().strip_prefix(package)).unwrap_or("unknown").to_string()
    }

    /// What the backend renders only approximately for `scene`, one line per object.
    pub fn approximations(self, scene: &Scene) -> Vec<String> {
        match self {
            Backend::Mitsuba => {
                mitsuba::translate(scene, std::path::Path::new(""), &variant::choose().name).approximations
            }
            Backend::Blender => blender::translate(scene, std::path::Path::new("")).approximations,
        }
    }
}

/// A running backend: either renderer behind the same `render`.
pub enum Renderer {
    Mitsuba(Mitsuba),
    Blender(Blender),
}

impl Renderer {
    /// Sets up the backend's Python environment if needed and starts its worker.
    pub fn start(backend: Backend) -> Result<Renderer> {
        Ok(match backend {
            Backend::Mitsuba => Renderer::Mitsuba(Mitsuba::start()?),
            Backend::Blender => Renderer::Blender(Blender::start()?),
        })
    }

    pub fn backend(&self) -> Backend {
        match self {
            Renderer::Mitsuba(_) => Backend::Mitsuba,
            Renderer::Blender(_) => Backend::Blender,
        }
    }

    /// Translates and renders `scene` from its camera.
    pub fn render(&mut self, scene: &Scene, request: Request) -> Result<Rendered> {
        match self {
            Renderer::Mitsuba(m) => m.render(scene, request),
            Renderer::Blender(b) => b.render(scene, request),
        }
    }

    /// The per-request time limit.
    pub fn set_timeout(&mut self, timeout: Duration) {
        match self {
            Renderer::Mitsuba(m) => m.timeout = timeout,
            Renderer::Blender(b) => b.timeout = timeout,
        }
    }

    /// What the renderer's messages of the next requests are labelled with on stderr (a sample
    /// id and frame, say).
    pub fn set_label(&mut self, label: impl Into<String>) {
        match self {
            Renderer::Mitsuba(m) => m.label = label.into(),
            Renderer::Blender(b) => b.label = label.into(),
        }
    }

    /// The renderer's version, as its worker reported it.
    pub fn version(&self) -> String {
        match self {
            Renderer::Mitsuba(m) => m.version(),
            Renderer::Blender(b) => b.version(),
        }
    }

    /// How it renders (Mitsuba's variant, Cycles' device) and why.
    pub fn configuration(&self) -> (String, String) {
        match self {
            Renderer::Mitsuba(m) => (m.variant.name.clone(), m.variant.note.clone()),
            Renderer::Blender(b) => (
                format!("cycles-{}", b.device().to_lowercase()),
                "Cycles on the GPU when one is present, else the CPU".into(),
            ),
        }
    }
}

/// Sends one job (the backend's scene description plus the request) to a worker and reads
/// the buffers it wrote back; `seconds.total` counts from `start`.
fn run_job(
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
    let buffers = FrameBuffers::read_raw(out_dir.path(), width, height, request)?;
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

/// The Blender backend: a `bpy` worker rendering with Cycles.
pub struct Blender {
    worker: worker::Worker,
    asset_dir: PathBuf,
    next_job: u64,
    /// Per-request time limit; a worker that exceeds it is stopped.
    pub timeout: Duration,
    /// What the renderer's messages are labelled with on stderr.
    pub label: String,
}

impl Blender {
    /// Sets up the `bpy` environment if needed (a 374 MB wheel, once) and starts a worker.
    pub fn start() -> Result<Blender> {
        let env = python_env::ensure(python_env::BLENDER_REQUIREMENTS)?;
        env.script("job_loop.py", JOB_LOOP_SOURCE)?;
        let script = env.script("blender_worker.py", BLENDER_WORKER_SOURCE)?;
        let mut command = Command::new(env.python());
        command.arg(&script);
        let worker = worker::Worker::start(command, "Blender", Duration::from_secs(300))?;
        let asset_dir = python_env::home().join("assets");
        Ok(Blender { worker, asset_dir, next_job: 0, timeout: Duration::from_secs(3600), label: String::new() })
    }

    /// Blender's version, as the worker reported it.
    pub fn version(&self) -> String {
        self.worker.hello.get("blender").and_then(|v| v.as_str()).unwrap_or("unknown").to_string()
    }

    /// The Cycles device the worker chose: "CPU" or the GPU backend's name.
    pub fn device(&self) -> String {
        self.worker.hello.get("device").and_then(|v| v.as_str()).unwrap_or("CPU").to_string()
    }

    /// Translates and renders `scene` from its camera.
    pub fn render(&mut self, scene: &Scene, request: Request) -> Result<Rendered> {
        self.render_job(scene, request, None).map(|(rendered, _)| rendered)
    }

    /// As [`Blender::render`], and also Cycles' own Vector pass for objects that move from
    /// `previous[i]` through their pose in `scene` to `next[i]` (object to world per
    /// primitive, the camera still): (R, G) = previous − current, (B, A) = current − next, in
    /// pixels with y up, row 0 at the top. For checking the conversion to the contract's flow.
    pub fn render_with_vector_pass(
        &mut self,
        scene: &Scene,
        previous: &[DMat4],
        next: &[DMat4],
        request: Request,
    ) -> Result<(Rendered, Vec<[f32; 4]>)> {
        let (rendered, vector) = self.render_job(scene, request, Some((previous, next)))?;
        Ok((rendered, vector.expect("asked for")))
    }

    fn render_job(
        &mut self,
        scene: &Scene,
        request: Request,
        motion: Option<(&[DMat4], &[DMat4])>,
    ) -> Result<(Rendered, Option<Vec<[f32; 4]>>)> {
        let start = Instant::now();
        let translation = blender::translate(scene, &self.asset_dir);
        for asset in &translation.assets {
            asset.write().with_context(|| format!("cannot write {}", asset.path.display()))?;
        }
        let mut description = translation.description;
        if let Some((previous, next)) = motion {
            for object in description["objects"].as_array_mut().into_iter().flatten() {
                let id = object["id"].as_u64().unwrap_or(0) as usize;
                let pose = |m: DMat4| {
                    let m = blender::object_matrix(scene, id, m);
                    json!((0..4).map(|r| m.row(r).to_array()).collect::<Vec<_>>())
                };
                object["motion"] = json!({"previous": pose(previous[id]), "next": pose(next[id])});
            }
        }
        self.next_job += 1;
        let extra = json!({"vector": motion.is_some()});
        let (rendered, out_dir) = run_job(
            &mut self.worker,
            (self.next_job, self.timeout, start, &self.label),
            description,
            extra,
            scene,
            request,
        )?;
        let vector = match motion {
            None => None,
            Some(_) => {
                let bytes =
                    std::fs::read(out_dir.path().join("vector.f32")).context("the worker wrote no vector.f32")?;
                let floats: Vec<f32> =
                    bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect();
                Some(floats.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect())
            }
        };
        Ok((rendered, vector))
    }
}

/// The Mitsuba 3 backend: a worker process and where its generated assets go.
pub struct Mitsuba {
    worker: worker::Worker,
    pub variant: variant::Variant,
    asset_dir: PathBuf,
    next_job: u64,
    /// Per-request time limit; a worker that exceeds it is stopped.
    pub timeout: Duration,
    /// What the renderer's messages are labelled with on stderr.
    pub label: String,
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
        env.script("job_loop.py", JOB_LOOP_SOURCE)?;
        env.script("tungsten_bsdfs.py", TUNGSTEN_BSDFS_SOURCE)?;
        env.script("difftrans.py", DIFFTRANS_SOURCE)?;
        let script = env.script("mitsuba_worker.py", WORKER_SOURCE)?;
        let mut command = Command::new(env.python());
        command.arg(&script).arg(&variant.name);
        if let Some(lib) = &variant.libllvm {
            command.env("DRJIT_LIBLLVM_PATH", lib);
        }
        let worker = worker::Worker::start(command, "Mitsuba", Duration::from_secs(300))?;
        let asset_dir = python_env::home().join("assets");
        Ok(Mitsuba {
            worker,
            variant,
            asset_dir,
            next_job: 0,
            timeout: Duration::from_secs(3600),
            label: String::new(),
        })
    }

    /// Mitsuba's version, as the worker reported it.
    pub fn version(&self) -> String {
        self.worker.hello.get("mitsuba").and_then(|v| v.as_str()).unwrap_or("unknown").to_string()
    }

    /// Translates and renders `scene` from its camera.
    pub fn render(&mut self, scene: &Scene, request: Request) -> Result<Rendered> {
        let start = Instant::now();
        let mut translation = mitsuba::translate(scene, &self.asset_dir, &self.variant.name);
        if request.denoise.is_some() && request.color.is_some() {
            mitsuba::add_denoising_guides(&mut translation.dict);
        }
        if let Some(color) = request.color {
            let kind = mitsuba::sampler(scene.render.stratified, color.spp);
            translation.dict["sensor"]["sampler"] = json!({"type": kind, "sample_count": color.spp});
        }
        for asset in &translation.assets {
            asset.write().with_context(|| format!("cannot write {}", asset.path.display()))?;
        }
        self.next_job += 1;
        let extra = json!({"primitive_of_shape": translation.primitive_of_shape});
        let (rendered, _out_dir) = run_job(
            &mut self.worker,
            (self.next_job, self.timeout, start, &self.label),
            translation.dict,
            extra,
            scene,
            request,
        )?;
        Ok(rendered)
    }
}
