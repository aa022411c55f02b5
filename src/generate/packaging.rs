//! Packaging a variant: the sample's metadata (`sample.json`: poses, cameras, what was drawn,
//! how it was rendered, its statistics) next to its frames, and the rejection record of a
//! variant that was not kept. The files themselves are written by [`crate::package`].
//! [`write_sample_to`] needs no run state, for `quintet study --keep-sequence`.

use std::path::Path;

use glam::DMat4;
use serde_json::{json, Value};

use anyhow::Result;

use quintet_contract::RejectionRecord;

use super::cpu::FilteredVariant;
use super::plan::Planned;
use super::Shared;
use crate::package;
use crate::recipe::{Recipe, Split};
use crate::variant::{BaseScene, Rejection};

/// Writes a variant's rejection record.
pub(super) fn write_rejection(shared: &Shared, planned: &Planned, rejection: &Rejection) -> Result<()> {
    let scene = &shared.scenes[planned.scene].0.scene.name;
    let record = RejectionRecord {
        details: rejection.details.clone(),
        id: planned.id.clone(),
        reason: rejection.reason.to_string(),
        scene: scene.clone(),
        seed: planned.seed,
        variant: planned.variant,
    };
    package::write_rejection(&shared.out, &record)
}

/// Writes an accepted sample: its frames and its `sample.json`.
pub(super) fn write_sample(shared: &Shared, filtered: &FilteredVariant) -> Result<u64> {
    let (base, split) = &shared.scenes[filtered.rendered.planned.scene];
    let origin = SampleOrigin { recipe: &shared.recipe, renderer: &shared.renderer, base, split: *split };
    write_sample_to(&shared.out, &origin, filtered)
}

/// Where a sample came from, for its `sample.json`: the recipe, the renderer (as
/// [`super::renderer_record`] describes it) and the scene.
pub struct SampleOrigin<'a> {
    pub recipe: &'a Recipe,
    pub renderer: &'a Value,
    pub base: &'a BaseScene,
    pub split: Split,
}

/// Writes an accepted sample into dataset folder `out` (`samples/<id>`), as `generate` does.
/// Returns the pixels clamped to the half range.
pub fn write_sample_to(out: &Path, origin: &SampleOrigin, filtered: &FilteredVariant) -> Result<u64> {
    let rendered = &filtered.rendered;
    package::write_sample(out, &rendered.planned.id, &rendered.frames, sample_meta(origin, filtered))
}

fn matrix_rows(m: &DMat4) -> Value {
    json!((0..4).map(|r| m.row(r).to_array()).collect::<Vec<_>>())
}

fn sample_meta(origin: &SampleOrigin, filtered: &FilteredVariant) -> Value {
    let FilteredVariant { rendered, cameras, environment, max_flow } = filtered;
    let SampleOrigin { recipe, renderer, base, split } = origin;
    let planned = &rendered.planned;
    let variant = &rendered.variant;
    let names: Vec<&str> = variant.objects.iter().map(|o| o.name.as_str()).collect();
    let frames: Vec<Value> = variant
        .frames
        .iter()
        .zip(cameras)
        .enumerate()
        .map(|(k, (pose, camera))| {
            let objects: serde_json::Map<String, Value> =
                names.iter().zip(&pose.object_to_world).map(|(name, m)| (name.to_string(), matrix_rows(m))).collect();
            json!({
                "index": k,
                "time": pose.time,
                "camera": {
                    "position": pose.camera.position.to_array(),
                    "look_at": pose.camera.look_at.to_array(),
                    "up": pose.camera.up.to_array(),
                    "fov_x_deg": pose.camera.fov_x_deg,
                    "world_to_camera": matrix_rows(&camera.world_to_camera),
                    "intrinsics": camera.intrinsics(),
                },
                "object_to_world": objects,
            })
        })
        .collect();
    json!({
        "format": quintet_contract::QUINTUPLET_FORMAT,
        "id": planned.id,
        "scene": base.scene.name,
        "variant": planned.variant,
        "split": split.name(),
        "seed": planned.seed,
        "resolution": recipe.resolution,
        "camera_path": variant.camera_path.name(),
        "frames": frames,
        "objects": variant.objects.iter().map(|o| json!({"name": o.name, "source": o.source, "moving": o.moving})).collect::<Vec<_>>(),
        "randomization": variant.randomization,
        "render": {
            "backend": renderer["backend"],
            "backend_version": renderer["backend_version"],
            "variant": renderer["variant"],
            "spp": recipe.spp,
            "denoiser": if recipe.denoise { json!(format!("oidn 2.5.1 ({})", recipe.denoise_quality)) } else { Value::Null },
            "seconds_per_frame": rendered.seconds_per_frame,
            "renderer_messages": rendered.renderer_messages.iter()
                .map(|(frame, message)| json!({"frame": frame, "message": message}))
                .collect::<Vec<_>>(),
        },
        "stats": {
            "environment_fraction": environment.iter().sum::<f64>() / environment.len().max(1) as f64,
            "max_flow_px": max_flow,
        },
    })
}
