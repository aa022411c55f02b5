//! `quintet plan --recipe R`: what a recipe costs before anything renders — core-hours from
//! measured per-frame times, and disk from the data contract's channels. The measurements and
//! their machine are in `docs/benchmarks.md`; `docs/cluster.md` explains the model. It is an
//! estimate for quintet's own shipped scenes: heavier scenes (Bitterli's) cost more per sample,
//! which `--frame-core-seconds` (a measured frame of your scene) accounts for.

use std::fmt::Write as _;

use serde::Serialize;

use quintet_contract::channels::{quintuplet, Frames};

use crate::recipe::Recipe;

/// Colour pass, core-seconds per sample per pixel: `docs/benchmarks.md`, "Disk and CPU time per
/// frame" (P1): the quick recipe's first variants (15 frames of 320×195) took 399.99 core-s at
/// 64 spp and 123.31 at 16 spp (user + sys, the worker included), so the 48 spp between cost
/// (399.99 − 123.31) / (48 × 15 × 62 400).
pub const COLOUR_CORE_SECONDS_PER_SPP_PIXEL: f64 = (399.99 - 123.31) / (48.0 * 15.0 * 62_400.0);

/// Everything else per frame, core-seconds per pixel: the same 16-spp run's core-seconds per
/// frame less its colour at that rate (scene build, auxiliary buffers, denoising, flows, masks,
/// self-check, packaging, drawing variants), per pixel.
pub const OTHER_CORE_SECONDS_PER_PIXEL: f64 =
    (123.31 / 15.0 - 16.0 * COLOUR_CORE_SECONDS_PER_SPP_PIXEL * 62_400.0) / 62_400.0;

/// The paper's Tungsten frame: 178 CPU-core minutes at 1280×780 and 1024 spp (supplementary
/// document), for comparison.
pub const TUNGSTEN_CORE_MINUTES_PER_PAPER_FRAME: f64 = 178.0;

/// Share of the raw channel bytes that ZIP-compressed EXR frames take on disk: the same 16-spp
/// run's 15 frames took 35 904 876 bytes for 15 × 78 × 320 × 195 raw (P1).
pub const ZIP_RATIO: f64 = 35_904_876.0 / (15.0 * 78.0 * 320.0 * 195.0);

/// The preview PNG per sample (its tiles are at most 256 pixels wide whatever the resolution):
/// the same run's mean.
pub const PREVIEW_BYTES_PER_SAMPLE: f64 = 825_417.0 / 3.0;

/// Share of planned variants kept by the whole quick recipe: all of them (G1: 9 of 9).
pub const QUICK_ACCEPTANCE: f64 = 1.0;

/// Raw bytes per pixel of one frame of `recipe`: every channel group of the data contract's
/// frame ([`quintet_contract::channels::quintuplet::TABLE`]) at its type's size, the per-flow
/// ones once for each other frame, `noisy.*` only where the recipe keeps it.
pub fn raw_bytes_per_pixel(recipe: &Recipe) -> u64 {
    let others = u64::from(recipe.frames.saturating_sub(1));
    quintuplet::TABLE
        .iter()
        .filter(|group| group.key != quintuplet::NOISY.key || (recipe.keep_noisy && recipe.denoise))
        .map(|group| {
            let copies = if group.frames == Frames::EveryOther { others } else { 1 };
            group.pixel.bytes() * group.names.len() as u64 * copies
        })
        .sum()
}

/// What `plan` estimates.
#[derive(Debug, Clone, Serialize)]
pub struct Estimate {
    pub name: String,
    pub scenes: usize,
    pub variants: u64,
    pub frames: u64,
    pub resolution: [u32; 2],
    pub spp: u32,
    pub colour_core_seconds_per_frame: f64,
    pub other_core_seconds_per_frame: f64,
    /// Set when `--frame-core-seconds` replaced the model.
    pub measured_core_seconds_per_frame: Option<f64>,
    pub core_hours: f64,
    pub tungsten_core_hours: f64,
    pub raw_bytes_per_frame: u64,
    pub disk_bytes_per_sample: f64,
    /// Every planned variant kept (an upper bound), and at the quick dataset's acceptance.
    pub disk_bytes_all_kept: f64,
    pub disk_bytes_expected: f64,
    pub tasks: Option<u32>,
    pub cores_per_task: u32,
}

/// Estimates `recipe`'s cost. `frame_core_seconds` replaces the per-frame model by a
/// measurement; `tasks` and `cores_per_task` give the wall time of an array of that size.
pub fn estimate(recipe: &Recipe, frame_core_seconds: Option<f64>, tasks: Option<u32>, cores_per_task: u32) -> Estimate {
    let scenes = recipe.train_scenes.len() + recipe.eval_scenes.len();
    let variants = scenes as u64 * u64::from(recipe.variants_per_scene);
    let frames = variants * u64::from(recipe.frames);
    let pixels = f64::from(recipe.resolution[0]) * f64::from(recipe.resolution[1]);
    let colour = COLOUR_CORE_SECONDS_PER_SPP_PIXEL * f64::from(recipe.spp) * pixels;
    let other = OTHER_CORE_SECONDS_PER_PIXEL * pixels;
    let per_frame = frame_core_seconds.unwrap_or(colour + other);
    let paper_pixels = 1280.0 * 780.0;
    let tungsten_per_frame =
        TUNGSTEN_CORE_MINUTES_PER_PAPER_FRAME * 60.0 * (f64::from(recipe.spp) / 1024.0) * (pixels / paper_pixels);
    let raw = raw_bytes_per_pixel(recipe) * pixels as u64;
    let per_sample = f64::from(recipe.frames) * raw as f64 * ZIP_RATIO + PREVIEW_BYTES_PER_SAMPLE;
    Estimate {
        name: recipe.name.clone(),
        scenes,
        variants,
        frames,
        resolution: recipe.resolution,
        spp: recipe.spp,
        colour_core_seconds_per_frame: colour,
        other_core_seconds_per_frame: other,
        measured_core_seconds_per_frame: frame_core_seconds,
        core_hours: frames as f64 * per_frame / 3600.0,
        tungsten_core_hours: frames as f64 * tungsten_per_frame / 3600.0,
        raw_bytes_per_frame: raw,
        disk_bytes_per_sample: per_sample,
        disk_bytes_all_kept: per_sample * variants as f64,
        disk_bytes_expected: per_sample * variants as f64 * QUICK_ACCEPTANCE,
        tasks,
        cores_per_task: cores_per_task.max(1),
    }
}

fn bytes(n: f64) -> String {
    let units = ["B", "KB", "MB", "GB", "TB", "PB"];
    let mut value = n;
    let mut unit = 0;
    while value >= 1000.0 && unit + 1 < units.len() {
        value /= 1000.0;
        unit += 1;
    }
    format!("{value:.1} {}", units[unit])
}

/// Hours with the precision that matters: 6204, 12.5, 0.031.
fn hours(h: f64) -> String {
    if h >= 100.0 {
        format!("{h:.0}")
    } else if h >= 1.0 {
        format!("{h:.1}")
    } else {
        format!("{h:.3}")
    }
}

impl Estimate {
    /// The lines `quintet plan` prints.
    pub fn report(&self) -> String {
        let mut text = String::new();
        let per_frame = self
            .measured_core_seconds_per_frame
            .unwrap_or(self.colour_core_seconds_per_frame + self.other_core_seconds_per_frame);
        let _ = writeln!(
            text,
            "recipe      {}: {} scenes × {} = {} variants, {} frames at {}×{}, {} spp",
            self.name,
            self.scenes,
            if self.scenes == 0 { 0 } else { self.variants / self.scenes as u64 },
            self.variants,
            self.frames,
            self.resolution[0],
            self.resolution[1],
            self.spp
        );
        match self.measured_core_seconds_per_frame {
            Some(s) => {
                let _ = writeln!(text, "per frame   {s:.1} core-s (measured, --frame-core-seconds)");
            }
            None => {
                let _ = writeln!(
                    text,
                    "per frame   {:.1} core-s = colour {:.1} + rest {:.1} (Mitsuba llvm_ad_rgb, shipped scenes, docs/benchmarks.md)",
                    per_frame, self.colour_core_seconds_per_frame, self.other_core_seconds_per_frame
                );
            }
        }
        let _ = writeln!(
            text,
            "compute     {} core-hours ({:.1} core-years); at the paper's Tungsten cost (178 core-min per 1280×780, 1024 spp frame) {} core-hours",
            hours(self.core_hours),
            self.core_hours / (24.0 * 365.0),
            hours(self.tungsten_core_hours)
        );
        if let Some(tasks) = self.tasks {
            let wall = self.core_hours / (f64::from(tasks) * f64::from(self.cores_per_task));
            let _ = writeln!(
                text,
                "array       {tasks} tasks × {} cores: {} h wall each ({:.2} variants per task), if all run at once",
                self.cores_per_task,
                hours(wall),
                self.variants as f64 / f64::from(tasks)
            );
        }
        let _ = writeln!(
            text,
            "disk        {} per frame raw, {} per sample on disk (ZIP {:.0} % of raw, preview); {} if every variant is kept, {} at the quick dataset's {:.0} % acceptance",
            bytes(self.raw_bytes_per_frame as f64),
            bytes(self.disk_bytes_per_sample),
            ZIP_RATIO * 100.0,
            bytes(self.disk_bytes_all_kept),
            bytes(self.disk_bytes_expected),
            QUICK_ACCEPTANCE * 100.0
        );
        let _ = writeln!(
            text,
            "assumes     every planned variant is rendered (post-render rejections cost a render); cost linear in spp and pixels; the shipped scenes' complexity"
        );
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_per_pixel_follow_the_contract() {
        let recipe = Recipe::default();
        // 9 halves (colour, albedo, normal), Z, id, surface_class, and to each of the 4 other
        // frames a flow (X, Y float) with its visibility and reliability (half).
        assert_eq!(raw_bytes_per_pixel(&recipe), 18 + 4 + 4 + 4 + 4 * 12);
        let noisy = Recipe { keep_noisy: true, ..Recipe::default() };
        assert_eq!(raw_bytes_per_pixel(&noisy), 78 + 6);
    }

    #[test]
    fn the_estimate_scales_with_the_recipe() {
        let small = Recipe { train_scenes: vec!["a".into()], variants_per_scene: 2, spp: 16, ..Recipe::default() };
        let big = Recipe { spp: 32, ..small.clone() };
        let (a, b) = (estimate(&small, None, None, 1), estimate(&big, None, None, 1));
        assert_eq!(a.frames, 10);
        assert!((b.colour_core_seconds_per_frame / a.colour_core_seconds_per_frame - 2.0).abs() < 1e-12);
        assert!(b.core_hours > a.core_hours);
        let measured = estimate(&small, Some(36.0), Some(2), 4);
        assert!((measured.core_hours - 0.1).abs() < 1e-12);
    }
}
