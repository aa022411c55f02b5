//! Packaging a variant: the sample's metadata (`sample.json`: poses, cameras, what was drawn,
//! how it was rendered, its statistics) next to its frames, and the rejection record of a
//! variant that was not kept. The files themselves are written by [`crate::package`].
//! [`write_sample_to`] needs no run state, for `quintet study --keep-sequence`.

use std::path::Path;

use glam::DMat4;
use serde_json::Value;

use anyhow::Result;

use quintet_contract::records;
use quintet_contract::{RejectionRecord, SampleRecord};

use super::cpu::FilteredVariant;
use super::plan::Planned;
use super::Shared;
use crate::package::{self, StagedSample};
use crate::recipe::{Recipe, Split};
use crate::variant::{BaseScene, Rejection};

/// Writes a variant's rejection record.
pub(super) fn write_rejection(shared: &Shared, planned: &Planned, rejection: &Rejection) -> Result<()> {
    let scene = &shared.scenes[planned.scene].0.scene.name;
    let record = RejectionRecord {
        contract_version: quintet_contract::CONTRACT_VERSION,
        details: rejection.details.clone(),
        id: planned.id.clone(),
        reason: rejection.reason.to_string(),
        scene: scene.clone(),
        seed: planned.seed,
        variant: planned.variant,
    };
    package::write_rejection(&shared.out, &record)
}

/// Writes an accepted sample, its frames and its `sample.json`, into its temporary folder
/// ([`package::stage_sample`]), where the self-check reads it before it is moved into place.
pub(super) fn stage_sample(shared: &Shared, filtered: &FilteredVariant) -> Result<StagedSample> {
    let (base, split) = &shared.scenes[filtered.rendered.planned.scene];
    let origin = SampleOrigin { recipe: &shared.recipe, renderer: &shared.renderer, base, split: *split };
    let rendered = &filtered.rendered;
    package::stage_sample(&shared.out, &rendered.planned.id, &rendered.frames, sample_meta(&origin, filtered))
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

fn matrix_rows(m: &DMat4) -> records::Matrix4 {
    [0, 1, 2, 3].map(|r| m.row(r).to_array())
}

/// `sample.json` but its `files` and `stats.clamped_pixels`, which
/// [`package::write_sample`] fills in as it writes the frames.
fn sample_meta(origin: &SampleOrigin, filtered: &FilteredVariant) -> SampleRecord {
    let FilteredVariant { rendered, cameras, environment, max_flow } = filtered;
    let SampleOrigin { recipe, renderer, base, split } = origin;
    let planned = &rendered.planned;
    let variant = &rendered.variant;
    let frames = variant
        .frames
        .iter()
        .zip(cameras)
        .enumerate()
        .map(|(k, (pose, camera))| records::FrameRecord {
            camera: records::CameraRecord {
                fov_x_deg: pose.camera.fov_x_deg,
                intrinsics: camera.intrinsics(),
                look_at: pose.camera.look_at.to_array(),
                position: pose.camera.position.to_array(),
                up: pose.camera.up.to_array(),
                world_to_camera: matrix_rows(&camera.world_to_camera),
            },
            index: k,
            object_to_world: variant
                .objects
                .iter()
                .zip(&pose.object_to_world)
                .map(|(object, m)| (object.name.clone(), matrix_rows(m)))
                .collect(),
            time: pose.time,
        })
        .collect();
    let renderer = |key: &str| renderer[key].as_str().unwrap_or_default().to_string();
    SampleRecord {
        camera_path: variant.camera_path.name().into(),
        contract_version: quintet_contract::CONTRACT_VERSION,
        files: Default::default(),
        format: quintet_contract::QUINTUPLET_FORMAT.into(),
        frames,
        id: planned.id.clone(),
        objects: variant
            .objects
            .iter()
            .map(|o| records::ObjectRecord { moving: o.moving, name: o.name.clone(), source: o.source.into() })
            .collect(),
        randomization: variant.randomization.clone(),
        render: records::RenderRecord {
            backend: renderer("backend"),
            backend_version: renderer("backend_version"),
            denoiser: recipe.denoise.then(|| format!("oidn 2.5.1 ({})", recipe.denoise_quality)),
            renderer_messages: rendered
                .renderer_messages
                .iter()
                .map(|(frame, message)| records::RendererMessage { frame: *frame, message: message.clone() })
                .collect(),
            seconds_per_frame: rendered.seconds_per_frame.clone(),
            spp: match &rendered.sampling {
                Some(targeted) => targeted.frames.iter().map(|f| f.spp).max().unwrap_or(0),
                None => recipe.spp,
            },
            targeted: rendered.sampling.clone(),
            variant: renderer("variant"),
        },
        resolution: recipe.resolution,
        scene: base.scene.name.clone(),
        seed: planned.seed,
        split: split.name().into(),
        self_check: None,
        stats: records::SampleStats {
            clamped_pixels: 0,
            environment_fraction: environment.iter().sum::<f64>() / environment.len().max(1) as f64,
            // As f64, as it was written when this was a JSON map (its shortest f64 digits).
            max_flow_px: f64::from(*max_flow),
        },
        variant: planned.variant,
    }
}
