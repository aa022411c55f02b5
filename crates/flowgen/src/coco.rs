//! SampleCOCOOutline() from MS-COCO's official instances JSON: polygon segmentations and
//! run-length ones, both uncompressed (`{"counts": [..], "size": [h, w]}`) and COCO's
//! compressed string form.

use crate::grid::Size;
use crate::outline::Shape;
use anyhow::{bail, Context};
use serde::Deserialize;
use std::path::Path;

/// The usable object segmentations of an instances file, in file order.
#[derive(Debug)]
pub struct Coco {
    pub annotations: Vec<Segmentation>,
}

/// One annotation's segmentation as stored in the JSON.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum Segmentation {
    /// `[[x0, y0, x1, y1, ...], ...]`
    Polygons(Vec<Vec<f32>>),
    /// `{"counts": ..., "size": [h, w]}`, column-major runs starting with background.
    Rle { counts: Counts, size: [usize; 2] },
}

/// Run lengths, plain or in COCO's compressed string form.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum Counts {
    Plain(Vec<u64>),
    Compressed(String),
}

#[derive(Deserialize)]
struct InstancesFile {
    annotations: Vec<AnnotationRecord>,
}

#[derive(Deserialize)]
struct AnnotationRecord {
    segmentation: Segmentation,
}

impl Coco {
    /// Reads an instances JSON (e.g. `annotations/instances_train2017.json`), keeping only the
    /// segmentations; annotations without area (fewer than 3 points, empty masks) are dropped.
    pub fn open(path: &Path) -> anyhow::Result<Coco> {
        let file = std::fs::File::open(path).with_context(|| format!("--coco: cannot open {}", path.display()))?;
        let parsed: InstancesFile = serde_json::from_reader(std::io::BufReader::new(file)).with_context(|| {
            format!("--coco {}: not a COCO instances file (needs `annotations[].segmentation`)", path.display())
        })?;
        let annotations: Vec<Segmentation> =
            parsed.annotations.into_iter().map(|a| a.segmentation).filter(Segmentation::has_area).collect();
        if annotations.is_empty() {
            bail!("--coco {}: no annotation has a usable segmentation", path.display());
        }
        Ok(Coco { annotations })
    }
}

impl Segmentation {
    fn has_area(&self) -> bool {
        match self {
            Segmentation::Polygons(rings) => rings.iter().any(|r| r.len() >= 6),
            Segmentation::Rle { counts: Counts::Plain(c), size } => {
                size[0] * size[1] > 0 && c.iter().skip(1).step_by(2).any(|&n| n > 0)
            }
            Segmentation::Rle { counts: Counts::Compressed(s), size } => size[0] * size[1] > 0 && s.len() > 1,
        }
    }

    /// The outline as a shape: polygons as they are, masks decoded and cropped to their bounds.
    pub fn shape(&self) -> anyhow::Result<Shape> {
        match self {
            Segmentation::Polygons(rings) => {
                Ok(Shape::Polygons(rings.iter().map(|r| r.chunks_exact(2).map(|p| [p[0], p[1]]).collect()).collect()))
            }
            Segmentation::Rle { counts, size: [h, w] } => {
                let runs = match counts {
                    Counts::Plain(c) => c.clone(),
                    Counts::Compressed(s) => decode_compressed_counts(s)?,
                };
                rle_bitmap(&runs, *h, *w)
            }
        }
    }
}

/// Decodes COCO's compressed RLE string (maskApi.c `rleFrString`): 5-bit groups offset by 48,
/// 0x20 marks continuation, 0x10 in the last group is the sign; counts after the second are
/// stored as differences to the count two places before.
pub fn decode_compressed_counts(s: &str) -> anyhow::Result<Vec<u64>> {
    let bytes = s.as_bytes();
    let mut counts: Vec<i64> = Vec::new();
    let mut p = 0;
    while p < bytes.len() {
        let (mut x, mut k, mut more) = (0i64, 0u32, true);
        while more {
            let Some(&b) = bytes.get(p) else { bail!("compressed RLE string ends inside a number") };
            if !(48..48 + 64).contains(&b) || k > 12 {
                bail!("compressed RLE string has an invalid character at {p}");
            }
            let c = (b - 48) as i64;
            x |= (c & 0x1f) << (5 * k);
            more = c & 0x20 != 0;
            p += 1;
            k += 1;
            if !more && c & 0x10 != 0 {
                x |= -1i64 << (5 * k);
            }
        }
        if counts.len() > 2 {
            x += counts[counts.len() - 2];
        }
        counts.push(x);
    }
    counts.into_iter().map(|c| u64::try_from(c).context("compressed RLE string decodes to a negative run")).collect()
}

/// Decodes column-major runs of an `h × w` mask into a coverage bitmap cropped to the mask's
/// bounding box with a one-pixel zero border.
fn rle_bitmap(runs: &[u64], h: usize, w: usize) -> anyhow::Result<Shape> {
    let total: u64 = runs.iter().sum();
    if total != (h * w) as u64 {
        bail!("RLE counts sum to {total}, but size {h}x{w} has {} pixels", h * w);
    }
    let mut inside = Vec::new();
    let mut pos = 0usize;
    for (i, &n) in runs.iter().enumerate() {
        if i % 2 == 1 {
            inside.push(pos..pos + n as usize);
        }
        pos += n as usize;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for run in &inside {
        for idx in run.clone() {
            let (x, y) = (idx / h, idx % h);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
        }
    }
    let size = Size { w: x1.saturating_sub(x0) + 2, h: y1.saturating_sub(y0) + 2 };
    let mut coverage = vec![0.0f32; size.len()];
    for run in &inside {
        for idx in run.clone() {
            let (x, y) = (idx / h, idx % h);
            coverage[(y - y0 + 1) * size.w + (x - x0 + 1)] = 1.0;
        }
    }
    Ok(Shape::Bitmap { size, coverage })
}
