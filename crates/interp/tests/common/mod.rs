//! What the interp crate's test binaries share: a tiny dataset of synthetic quintuplets.

// Each test binary compiles this module and uses a part of it.
#![allow(dead_code)]

use std::path::Path;

use quintet_contract::{sample_path, ManifestEntry};
use quintet_interp::quintuplet::Quintuplet;
use quintet_interp::synthetic::Scene;

/// Writes `samples/<id>/frame_*.exr` (the occluding planes at 160×96 moving at `speed`) and a
/// manifest line for each (id, split, speed).
pub fn dataset(dir: &Path, samples: &[(&str, &str, f32)]) {
    dataset_of(dir, samples, |speed| Scene::occluding_planes(160, 96, speed).quintuplet());
}

/// [`dataset`] with each sample's quintuplet made by `make` from its speed.
pub fn dataset_of(dir: &Path, samples: &[(&str, &str, f32)], make: impl Fn(f32) -> Quintuplet) {
    let mut manifest = String::new();
    for (id, split, speed) in samples {
        let sample = dir.join("samples").join(id);
        std::fs::create_dir_all(&sample).unwrap();
        make(*speed).save(&sample).unwrap();
        manifest.push_str(
            &(serde_json::to_string(&ManifestEntry {
                camera_path: "move_camera".into(),
                contract_version: quintet_contract::CONTRACT_VERSION,
                id: id.to_string(),
                path: sample_path(id),
                scene: "planes".into(),
                split: split.to_string(),
                variant: 0,
            })
            .unwrap()
                + "\n"),
        );
    }
    std::fs::write(dir.join("manifest.jsonl"), manifest).unwrap();
}
