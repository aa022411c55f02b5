//! A user's predicted in-between frames, which `quintet eval --predictions DIR` scores beside
//! the built-in methods under the name [`NAME`].
//!
//! The layout is [`LAYOUT`]: one file per sample of the evaluated split and in-between frame,
//! each of its sample's size; other files in DIR are ignored. An EXR holds linear colour, the
//! colour space of the dataset's `color` frames, and goes through the same fixed tonemap as a
//! built-in method's result, so a prediction equal to a method's output scores what that method
//! scores. A PNG is display-referred and compared as it is, as `quintet metrics` compares PNGs:
//! to be comparable it must hold the colour tonemapped by [`crate::tonemap`].
//!
//! Every file is checked before the evaluation starts and every problem is listed in one error,
//! so that a user's export script is fixed in one round rather than one file at a time.

use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context, Result};

use crate::display::{load_display_image, read_linear_color};
use crate::eval::ManifestEntry;
use crate::exr_io::read_size;
use crate::image::Image;
use crate::tonemap::aces_srgb;

/// The predictions' name in reports (`report.json`'s `methods.predictions`).
pub const NAME: &str = "predictions";

/// Where a prediction lies and what it holds.
pub const LAYOUT: &str = "DIR/<sample id>/frame_<k>.exr (linear colour in half or float R, G, B, as the \
                          dataset's frames) or DIR/<sample id>/frame_<k>.png (8-bit sRGB, compared as it is)";

/// A folder of predictions, checked against the samples and frames of one evaluation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Predictions {
    dir: PathBuf,
}

impl Predictions {
    /// Checks that `dir` holds a usable prediction of every frame in `frames` of every sample
    /// in `entries` (of the dataset `dataset`): present as exactly one of `.exr` and `.png`,
    /// readable, of the sample's size, without NaN or infinite values. Fails once, listing
    /// every file that is not.
    pub fn check(dir: &Path, dataset: &Path, entries: &[ManifestEntry], frames: &[usize]) -> Result<Self> {
        ensure!(dir.is_dir(), "--predictions {}: not a folder; expected {LAYOUT}", dir.display());
        let predictions = Self { dir: dir.to_path_buf() };
        let mut problems = Vec::new();
        for entry in entries {
            for &k in frames {
                let reference = dataset.join(&entry.path).join(format!("frame_{k}.exr"));
                let size = read_size(&reference).with_context(|| format!("sample {} of the dataset", entry.id))?;
                if let Err(problem) = predictions.load(&entry.id, k, size) {
                    problems.push(format!("{problem:#}"));
                }
            }
        }
        if !problems.is_empty() {
            let frame_list: Vec<String> = frames.iter().map(usize::to_string).collect();
            bail!(
                "--predictions {}: {} of the {} predicted frames are missing or unusable (expected one file per \
                 sample evaluated and frame {}, each the sample's size, as {LAYOUT}):\n  {}",
                dir.display(),
                problems.len(),
                entries.len() * frames.len(),
                frame_list.join(", "),
                problems.join("\n  ")
            );
        }
        Ok(predictions)
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Frame `k` of sample `id` as display-referred RGB, the values the metrics compare; fails
    /// naming the file and what is wrong with it.
    pub fn load(&self, id: &str, k: usize, (width, height): (usize, usize)) -> Result<Image> {
        let stem = self.dir.join(id).join(format!("frame_{k}"));
        let (exr, png) = (stem.with_extension("exr"), stem.with_extension("png"));
        let (image, path) = match (exr.is_file(), png.is_file()) {
            (false, false) => bail!("{}.exr (or .png): missing", stem.display()),
            (true, true) => bail!("{}.exr and .png: both exist, keep one", stem.display()),
            (true, false) => (finite_display(&exr)?, exr),
            (false, true) => (load_display_image(&png)?, png),
        };
        ensure!(
            (image.width(), image.height()) == (width, height),
            "{}: {}x{}, expected {width}x{height} (the size of sample {id})",
            path.display(),
            image.width(),
            image.height()
        );
        Ok(image)
    }
}

/// An EXR prediction tonemapped as a method's result is; refused when a value is NaN or
/// infinite, which the tonemap would silently turn into black or white.
fn finite_display(path: &Path) -> Result<Image> {
    let linear = read_linear_color(path)?;
    let bad = linear.data().iter().filter(|v| !v.is_finite()).count();
    if let Some(first) = linear.data().iter().position(|v| !v.is_finite()) {
        let pixel = first / 3;
        bail!(
            "{}: {bad} colour value(s) are NaN or infinite, the first at pixel ({}, {})",
            path.display(),
            pixel % linear.width(),
            pixel / linear.width()
        );
    }
    Ok(aces_srgb(&linear))
}
