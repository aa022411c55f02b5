//! The Mitsuba 3 backend: [`translate`] turns a scene into a `load_dict` dictionary, and
//! [`Mitsuba`] runs it in a long-lived worker (`python/quintet_worker/mitsuba_worker.py`, with
//! its plugins for Tungsten's BSDFs that Mitsuba lacks) on the variant this machine affords.

pub mod mitsuba_variant;
mod translate;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use serde_json::json;

pub use translate::{add_denoising_guides, ply_bytes, sampler, translate, Translation};

use self::mitsuba_variant::MitsubaVariant;
use super::job::{run_denoise_job, run_job, JOB_LOOP_SOURCE};
use super::{python_env, worker, Backend, Guided, PassSeconds, Rendered, Renderer, Request};
use crate::scene::Scene;

const WORKER_SOURCE: &str = include_str!("../../../python/quintet_worker/mitsuba_worker.py");
/// Tungsten's layered BSDFs (coats, plastics) as Mitsuba plugins, imported by the Mitsuba worker.
const TUNGSTEN_BSDFS_SOURCE: &str = include_str!("../../../python/quintet_worker/tungsten_bsdfs.py");
/// The Mitsuba plugin for Tungsten's `diffuse_transmission`, which the Mitsuba worker imports.
const DIFFTRANS_SOURCE: &str = include_str!("../../../python/quintet_worker/difftrans.py");

/// The Mitsuba 3 backend: a worker process and where its generated assets go.
pub struct Mitsuba {
    worker: worker::Worker,
    pub mitsuba_variant: MitsubaVariant,
    asset_dir: PathBuf,
    next_job: u64,
    /// Per-request time limit; a worker that exceeds it is stopped.
    pub timeout: Duration,
    /// What the renderer's messages are labelled with on stderr.
    pub label: String,
}

impl Mitsuba {
    /// Sets up the Python environment if needed and starts a worker on the best variant
    /// this machine has (see [`mitsuba_variant::choose`]).
    pub fn start() -> Result<Mitsuba> {
        Mitsuba::start_mitsuba_variant(mitsuba_variant::choose())
    }

    /// Starts a worker on the given variant.
    pub fn start_mitsuba_variant(mitsuba_variant: MitsubaVariant) -> Result<Mitsuba> {
        let env = python_env::ensure(python_env::MITSUBA_REQUIREMENTS)?;
        env.script("job_loop.py", JOB_LOOP_SOURCE)?;
        env.script("tungsten_bsdfs.py", TUNGSTEN_BSDFS_SOURCE)?;
        env.script("difftrans.py", DIFFTRANS_SOURCE)?;
        let script = env.script("mitsuba_worker.py", WORKER_SOURCE)?;
        let mut command = Command::new(env.python());
        command.arg(&script).arg(&mitsuba_variant.name);
        if let Some(lib) = &mitsuba_variant.libllvm {
            command.env("DRJIT_LIBLLVM_PATH", lib);
        }
        let worker = worker::Worker::start(command, "Mitsuba", Duration::from_secs(300))?;
        let asset_dir = python_env::home().join("assets");
        Ok(Mitsuba {
            worker,
            mitsuba_variant,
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
        let mut translation = translate(scene, &self.asset_dir, &self.mitsuba_variant.name);
        if (request.denoise.is_some() || request.halves.is_some()) && request.color.is_some() {
            add_denoising_guides(&mut translation.dict);
        }
        if let Some(color) = request.color {
            let kind = sampler(scene.render.stratified, color.spp);
            translation.dict["sensor"]["sampler"] = json!({"type": kind, "sample_count": color.spp});
        }
        for asset in &translation.assets {
            asset.write().with_context(|| format!("cannot write {}", asset.path.display()))?;
        }
        self.next_job += 1;
        let extra = json!({
            "primitive_of_shape": translation.primitive_of_shape,
            "class_of_shape": translation.class_of_shape,
        });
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

impl Renderer for Mitsuba {
    fn backend(&self) -> Backend {
        Backend::Mitsuba
    }

    fn render(&mut self, scene: &Scene, request: Request) -> Result<Rendered> {
        Mitsuba::render(self, scene, request)
    }

    fn set_timeout(&mut self, timeout: Duration) {
        self.timeout = timeout;
    }

    fn set_label(&mut self, label: String) {
        self.label = label;
    }

    fn version(&self) -> String {
        Mitsuba::version(self)
    }

    fn configuration(&self) -> (String, String) {
        (self.mitsuba_variant.name.clone(), self.mitsuba_variant.note.clone())
    }

    fn denoise(
        &mut self,
        size: (u32, u32),
        images: &[Guided],
        quality: &'static str,
        clean_guides: bool,
    ) -> Result<(Vec<Vec<[f32; 3]>>, PassSeconds)> {
        self.next_job += 1;
        let job = (self.next_job, self.timeout, Instant::now(), self.label.as_str());
        run_denoise_job(&mut self.worker, job, size, images, (quality, clean_guides))
    }
}

/// What this backend renders only approximately for `scene`, one line per object, with the
/// variant this machine would choose.
pub fn approximations(scene: &Scene) -> Vec<String> {
    translate(scene, Path::new(""), &mitsuba_variant::choose().name).approximations
}
