//! Rendering: a backend turns a [`Scene`] into raw per-pixel buffers.
//!
//! Each backend translates the renderer-neutral scene into its renderer's description
//! ([`mitsuba::translate`], [`blender::translate`]) and hands it to a long-lived Python worker
//! of its own, which renders the colour pass and computes the auxiliary buffers from
//! pixel-centre first hits. Both workers speak the same protocol and write the same raw
//! buffers ([`job`]), so the [`Renderer`] trait drives either.

pub mod asset;
pub mod blender;
pub mod fibres;
pub mod job;
pub mod mitsuba;
pub mod placement;
pub mod python_env;
pub mod sky;
pub mod targeted;
pub mod worker;

pub use blender::Blender;
pub use mitsuba::Mitsuba;

use std::time::Duration;

use anyhow::Result;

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
    /// Render the colour as two independent images of the pass's spp each, seeds
    /// `halves[0]` and `halves[1]` (the pass's own seed unused), each with its filtered
    /// denoising guides, in place of one colour: what [`targeted`] accumulates and compares.
    /// `denoise` is then not applied (the caller denoises what it accumulated).
    pub halves: Option<[u32; 2]>,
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
    /// CPU seconds of the worker process over the job, every thread of the renderer's pool
    /// counted: the job's core-seconds.
    pub cpu: f64,
}

impl PassSeconds {
    /// The seconds the worker was busy on the job: its passes (scene build, colour, auxiliary
    /// buffers, denoising).
    pub fn busy(&self) -> f64 {
        self.load + self.color.unwrap_or(0.0) + self.auxiliary.unwrap_or(0.0) + self.denoise.unwrap_or(0.0)
    }

    /// Adds another job's seconds, pass by pass (a pass neither job had stays `None`).
    pub fn add(&mut self, other: &PassSeconds) {
        let plus = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (None, None) => None,
            _ => Some(a.unwrap_or(0.0) + b.unwrap_or(0.0)),
        };
        self.load += other.load;
        self.color = plus(self.color, other.color);
        self.auxiliary = plus(self.auxiliary, other.auxiliary);
        self.denoise = plus(self.denoise, other.denoise);
        self.total += other.total;
        self.cpu += other.cpu;
    }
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
    /// The two independent colour images a request with `halves` asked for.
    pub halves: Option<[Guided; 2]>,
}

/// A linear colour image with its denoising guides, filtered like the colour: what OIDN takes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Guided {
    pub color: Vec<[f32; 3]>,
    /// Albedo then normal, per pixel.
    pub guides: Vec<[f32; 6]>,
}

/// Which renderer draws the frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Mitsuba 3 (through its Python package, in quintet's own environment).
    #[default]
    Mitsuba,
    /// Blender's Cycles (through the `bpy` package, in its own environment; needs CPython 3.11).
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
            Backend::Mitsuba => mitsuba::approximations(scene),
            Backend::Blender => blender::approximations(scene),
        }
    }

    /// How the backend will render on this machine, known before a worker starts: Mitsuba's
    /// variant, or Cycles.
    pub fn expected_configuration(self) -> String {
        match self {
            Backend::Mitsuba => mitsuba::mitsuba_variant::choose().name,
            Backend::Blender => "cycles".to_string(),
        }
    }

    /// Sets up the backend's Python environment if needed and starts its worker.
    pub fn start(self) -> Result<Box<dyn Renderer>> {
        Ok(match self {
            Backend::Mitsuba => Box::new(Mitsuba::start()?),
            Backend::Blender => Box::new(Blender::start()?),
        })
    }
}

/// A running renderer: a backend's worker behind the one interface `generate`, `render` and
/// `study` drive. A backend is a module that implements it (its translation of the
/// renderer-neutral [`Scene`], its worker, its facts such as Mitsuba's variants) and shares
/// nothing with the other backends but [`job`], [`placement`] and the scene model.
pub trait Renderer: Send {
    /// Which backend this is.
    fn backend(&self) -> Backend;
    /// Translates and renders `scene` from its camera.
    fn render(&mut self, scene: &Scene, request: Request) -> Result<Rendered>;
    /// The per-request time limit; a worker that exceeds it is stopped.
    fn set_timeout(&mut self, timeout: Duration);
    /// What the renderer's messages of the next requests are labelled with on stderr (a sample
    /// id and frame, say).
    fn set_label(&mut self, label: String);
    /// The renderer's version, as its worker reported it.
    fn version(&self) -> String;
    /// How it renders (Mitsuba's variant, Cycles' device) and why.
    fn configuration(&self) -> (String, String);
    /// Denoises `images` (of `size` pixels each) with the backend's denoiser at `quality`,
    /// treating their guides as noise-free when `clean_guides`; also returns the job's seconds.
    fn denoise(
        &mut self,
        size: (u32, u32),
        images: &[Guided],
        quality: &'static str,
        clean_guides: bool,
    ) -> Result<(Vec<Vec<[f32; 3]>>, PassSeconds)>;
}
