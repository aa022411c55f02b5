//! SampleStaticCGImage() from a quintuplet data set written by `quintet generate`:
//! `DIR/samples/<id>/frame_K.exr` with half `R,G,B`, `albedo.R/G/B`, optional `normal.X/Y/Z`
//! and float `Z` (where `+inf` marks the environment).

use crate::appearance::{plane_names, Appearance, DEPTH, PLANES_WITHOUT_NORMALS, PLANES_WITH_NORMALS};
use crate::grid::Size;
use anyhow::{bail, Context};
use quintet_contract::channels::quintuplet::NORMAL;
use quintet_contract::exr_read::ExrChannels;
use quintet_contract::is_frame_file;
use std::path::{Path, PathBuf};

/// The frames of a source data set, in sorted path order (draws index into this list).
#[derive(Debug, Clone)]
pub struct Dataset {
    pub root: PathBuf,
    /// Frame paths relative to `root`, sorted.
    pub frames: Vec<PathBuf>,
    /// Whether the frames carry normals (decided by the first frame; all must agree).
    pub has_normals: bool,
}

impl Dataset {
    /// Lists `root/samples/*/frame_*.exr` and inspects the first frame's channels.
    pub fn open(root: &Path) -> anyhow::Result<Dataset> {
        let samples = root.join("samples");
        let entries = std::fs::read_dir(&samples).with_context(|| {
            format!(
                "--source {}: cannot list {} (expected a data set written by `quintet generate`)",
                root.display(),
                samples.display()
            )
        })?;
        let mut frames = Vec::new();
        for entry in entries {
            let dir = entry?.path();
            if !dir.is_dir() {
                continue;
            }
            for file in std::fs::read_dir(&dir).with_context(|| format!("cannot list {}", dir.display()))? {
                let path = file?.path();
                let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
                if is_frame_file(name) {
                    frames.push(path.strip_prefix(root).expect("listed under root").to_path_buf());
                }
            }
        }
        frames.sort();
        let Some(first) = frames.first() else {
            bail!("--source {}: no frames found at samples/<id>/frame_K.exr; pass a data set written by `quintet generate`", root.display());
        };
        let meta = exr::meta::MetaData::read_from_file(root.join(first), false)
            .with_context(|| format!("--source: cannot read the EXR header of {}", root.join(first).display()))?;
        let has_normals = meta.headers[0].channels.list.iter().any(|c| c.name.to_string() == NORMAL.names[0]);
        Ok(Dataset { root: root.to_path_buf(), frames, has_normals })
    }

    /// Loads frame `i`, mapping non-finite or farther-than-`environment_depth` depth to
    /// `environment_depth` and resizing (bilinear, aspect kept) when smaller than `min_size`
    /// in either dimension, so that a `min_size` crop always fits.
    pub fn load(&self, i: usize, min_size: Size, environment_depth: f32) -> anyhow::Result<Appearance> {
        let path = self.root.join(&self.frames[i]);
        let mut image = read_frame(&path, self.has_normals)?;
        let channels = image.channels;
        for pixel in image.data.chunks_exact_mut(channels) {
            let z = &mut pixel[DEPTH];
            if !z.is_finite() || *z > environment_depth {
                *z = environment_depth;
            }
            *z = z.max(0.0);
            for v in pixel.iter_mut().filter(|v| !v.is_finite()) {
                *v = 0.0;
            }
        }
        if image.size.w < min_size.w || image.size.h < min_size.h {
            let scale = (min_size.w as f64 / image.size.w as f64).max(min_size.h as f64 / image.size.h as f64);
            let size = Size {
                w: ((image.size.w as f64 * scale).ceil() as usize).max(min_size.w),
                h: ((image.size.h as f64 * scale).ceil() as usize).max(min_size.h),
            };
            image = image.resized(size);
        }
        Ok(image)
    }
}

/// Reads the planes of one source frame, through the contract's one reader (with its guards
/// against malformed files).
fn read_frame(path: &Path, with_normals: bool) -> anyhow::Result<Appearance> {
    let file = ExrChannels::read(path).context("--source")?;
    let size = Size { w: file.width(), h: file.height() };
    let count = if with_normals { PLANES_WITH_NORMALS } else { PLANES_WITHOUT_NORMALS };
    let planes = plane_names()
        .take(count)
        .map(|name| {
            let values = file.float(name).with_context(|| {
                let needed: Vec<&str> = plane_names().collect();
                format!("--source: needs {}, the normals only when the first frame has them", needed.join(", "))
            })?;
            Ok(values.to_vec())
        })
        .collect::<anyhow::Result<Vec<Vec<f32>>>>()?;
    Ok(Appearance::from_planes(size, &planes))
}
