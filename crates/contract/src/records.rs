//! The JSON lines of a dataset's listings, written and read through these types:
//! `manifest.jsonl` (a [`ManifestEntry`] a line) and `rejected.jsonl` (a [`RejectionRecord`] a
//! line, also each `rejected/<id>.json`). Fields are in alphabetical order, the order the
//! lines had when they were assembled as JSON maps, so that files stay byte-identical.

use serde::{Deserialize, Serialize};

/// One accepted quintuplet: a line of `manifest.jsonl`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// `move_camera`, `move_look_at` or `move_both`.
    pub camera_path: String,
    /// Sample id, e.g. `kitchen-0042`.
    pub id: String,
    /// Sample folder relative to the dataset, e.g. `samples/kitchen-0042` ([`sample_path`]).
    pub path: String,
    /// Scene name.
    pub scene: String,
    /// `train` or `eval`.
    pub split: String,
    /// Variant index within the scene.
    pub variant: u32,
}

/// One rejected variant: a line of `rejected.jsonl`, and the file `rejected/<id>.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RejectionRecord {
    /// What the filter that refused it found, in words.
    pub details: String,
    /// The variant's sample id, e.g. `kitchen-0042`.
    pub id: String,
    /// A stable reason code, e.g. `camera_path_crosses_surface`.
    pub reason: String,
    /// Scene name.
    pub scene: String,
    /// The variant's seed.
    pub seed: u64,
    /// Variant index within the scene.
    pub variant: u32,
}

/// The folder of sample `id` relative to the dataset: `samples/<id>`.
pub fn sample_path(id: &str) -> String {
    format!("samples/{id}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lines as the generator wrote them before these types: same bytes.
    #[test]
    fn lines_keep_their_bytes() {
        let line = r#"{"camera_path":"move_camera","id":"kitchen-0000","path":"samples/kitchen-0000","scene":"kitchen","split":"train","variant":0}"#;
        let entry: ManifestEntry = serde_json::from_str(line).unwrap();
        assert_eq!(entry.path, sample_path(&entry.id));
        assert_eq!(serde_json::to_string(&entry).unwrap(), line);
        let line = r#"{"details":"the camera path crosses a surface","id":"study-0003","reason":"camera_path_crosses_surface","scene":"study","seed":12,"variant":3}"#;
        let record: RejectionRecord = serde_json::from_str(line).unwrap();
        assert_eq!(serde_json::to_string(&record).unwrap(), line);
    }
}
