//! The Blender backend: [`translate`] turns a scene into a description for `bpy`, and
//! [`Blender`] renders it with Cycles in a long-lived worker
//! (`python/quintet_worker/blender_worker.py`).

mod translate;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use glam::DMat4;
use serde_json::json;

pub use translate::*;

use super::job::{run_job, JOB_LOOP_SOURCE};
use super::{python_env, worker, Backend, Guided, PassSeconds, Rendered, Renderer, Request};
use crate::scene::Scene;

const BLENDER_WORKER_SOURCE: &str = include_str!("../../../python/quintet_worker/blender_worker.py");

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
        if request.halves.is_some() {
            bail!("{UNTARGETED}");
        }
        let start = Instant::now();
        let translation = translate(scene, &self.asset_dir);
        for asset in &translation.assets {
            asset.write().with_context(|| format!("cannot write {}", asset.path.display()))?;
        }
        let mut description = translation.description;
        if let Some((previous, next)) = motion {
            for object in description["objects"].as_array_mut().into_iter().flatten() {
                let id = object["id"].as_u64().unwrap_or(0) as usize;
                let pose = |m: DMat4| {
                    let m = object_matrix(scene, id, m);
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

impl Renderer for Blender {
    fn backend(&self) -> Backend {
        Backend::Blender
    }

    fn render(&mut self, scene: &Scene, request: Request) -> Result<Rendered> {
        Blender::render(self, scene, request)
    }

    fn set_timeout(&mut self, timeout: Duration) {
        self.timeout = timeout;
    }

    fn set_label(&mut self, label: String) {
        self.label = label;
    }

    fn version(&self) -> String {
        Blender::version(self)
    }

    fn configuration(&self) -> (String, String) {
        (
            format!("cycles-{}", self.device().to_lowercase()),
            "Cycles on the GPU when one is present, else the CPU".into(),
        )
    }

    fn denoise(
        &mut self,
        _: (u32, u32),
        _: &[Guided],
        _: &'static str,
        _: bool,
    ) -> Result<(Vec<Vec<[f32; 3]>>, PassSeconds)> {
        bail!("{UNTARGETED}")
    }
}

/// Why the Blender backend renders no colour to a target error.
pub const UNTARGETED: &str =
    "the Blender backend cannot denoise an accumulated image (its denoiser runs inside Cycles' \
     render), so it renders no colour to a target error: use the Mitsuba backend, or a fixed `spp`";

/// What this backend renders only approximately for `scene`, one line per object.
pub fn approximations(scene: &Scene) -> Vec<String> {
    translate(scene, Path::new("")).approximations
}
