//! The study's targeted sampling: what rendering each frame to a target error
//! ([`crate::render::targeted`], `generate --target-error`) saves against one spp for every
//! frame at the same worst-case error, and how well its estimate tracks the true error.
//!
//! The frames are the middle frames of several variants of the scene, drawn as `generate`
//! draws them (materials, lights and environments differ, and so do the samples each frame
//! needs); the first is the study's own frame. Each has a high-spp reference. Then
//!
//! * each frame is rendered to the target, and at every round its accumulation, denoised, is
//!   scored against the reference: the estimate beside the truth;
//! * every frame is rendered at one spp for all, up the same doubling ladder (8, 16, …), until
//!   the worst frame's true error is at most the worst of the targeted frames';
//!
//! and the two are compared in core-seconds: the worker's CPU time over the jobs (scene builds,
//! colour, auxiliary buffers, denoising), every thread counted. The true error is the display
//! RMS difference from the reference with the reference's own noise taken out in quadrature
//! (its passes split in two and compared as the estimate compares halves). Every spp and kind
//! of job is rendered once untimed before it is timed, so that no kernel compilation counts.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::time::Duration;

use anyhow::Result;
use serde_json::{json, Value};

use plotters::chart::SeriesLabelPosition;

use super::{cell, plot, Reference};
use crate::render::targeted::{self, Target};
use crate::render::{ColorPass, Denoise, Guided, PassSeconds, Rendered, Renderer, Request};
use crate::scene::Scene;

/// Seeds of the fixed-spp renders start here, apart from the sweep's and the reference's.
const FIXED_SEED: u32 = 2_000_000;
/// Seeds of the targeted frames: frame f's passes start from `TARGETED_SEED + 7919 f`.
const TARGETED_SEED: u32 = 3_000_000;

/// One studied frame.
#[derive(Debug, Clone)]
pub struct FrameStudy {
    /// The scene and variant it is the middle frame of.
    pub scene: String,
    pub variant: u32,
    /// Its reference's own estimated error.
    pub reference_error: Option<f64>,
    pub rounds: Vec<RoundRow>,
    /// The targeted render's core-seconds and wall seconds (the worker's, per pass, summed).
    pub core_seconds: f64,
    pub seconds: f64,
    /// At each spp of the ladder that was rendered.
    pub fixed: Vec<FixedRow>,
}

impl FrameStudy {
    /// The targeted render's true error: its last round's.
    pub fn true_error(&self) -> f64 {
        self.rounds.last().map_or(f64::INFINITY, |r| r.true_error)
    }

    pub fn spp(&self) -> u32 {
        self.rounds.last().map_or(0, |r| r.spp)
    }
}

/// A round of a targeted frame.
#[derive(Debug, Clone, Copy)]
pub struct RoundRow {
    pub spp: u32,
    pub estimated_error: f64,
    pub true_error: f64,
}

/// A frame at one fixed spp.
#[derive(Debug, Clone, Copy)]
pub struct FixedRow {
    pub spp: u32,
    pub true_error: f64,
    pub core_seconds: f64,
    pub seconds: f64,
}

/// The section's result.
#[derive(Debug, Clone)]
pub struct TargetedStudy {
    pub target: Target,
    pub frames: Vec<FrameStudy>,
}

impl TargetedStudy {
    /// The worst true error over the targeted frames.
    pub fn worst_true_error(&self) -> f64 {
        self.frames.iter().map(FrameStudy::true_error).fold(0.0, f64::max)
    }

    pub fn targeted_core_seconds(&self) -> f64 {
        self.frames.iter().map(|f| f.core_seconds).sum()
    }

    /// The ladder's spp, with every frame's worst true error and the core-seconds of them all.
    pub fn fixed_ladder(&self) -> Vec<(u32, f64, f64)> {
        let spps: BTreeSet<u32> = self.frames.iter().flat_map(|f| f.fixed.iter().map(|r| r.spp)).collect();
        spps.into_iter()
            .map(|spp| {
                let rows = self.frames.iter().filter_map(|f| f.fixed.iter().find(|r| r.spp == spp));
                let (worst, core) = rows.fold((0.0f64, 0.0), |(w, c), r| (w.max(r.true_error), c + r.core_seconds));
                (spp, worst, core)
            })
            .collect()
    }

    /// The smallest fixed spp whose worst frame is at most the targeted frames' worst, and the
    /// core-seconds of every frame at it; `None` when no spp of the ladder got there.
    pub fn fixed_match(&self) -> Option<(u32, f64, f64)> {
        let worst = self.worst_true_error();
        self.fixed_ladder().into_iter().find(|&(_, w, _)| w <= worst)
    }

    /// The ladder's spp just below the match: the most the fixed spp that suffices could save.
    pub fn fixed_below_match(&self) -> Option<(u32, f64, f64)> {
        let (spp, _, _) = self.fixed_match()?;
        self.fixed_ladder().into_iter().rfind(|&(s, _, _)| s < spp)
    }
}

/// The frames to study, each with its reference and the scene and variant it comes from.
pub struct StudiedFrame<'a> {
    pub scene_name: String,
    pub variant: u32,
    pub scene: Scene,
    pub reference: &'a Reference,
}

/// Renders every frame to `target`, then up the fixed ladder, on `renderer`.
pub fn run(
    renderer: &mut dyn Renderer,
    frames: &[StudiedFrame],
    target: Target,
    progress: &mut dyn FnMut(&str),
) -> Result<TargetedStudy> {
    let mut warm = Warmed { inner: renderer, frame: 0, seen: BTreeSet::new() };
    let mut studies = Vec::new();
    for (f, frame) in frames.iter().enumerate() {
        progress(&format!(
            "targeted sampling, frame {}/{} ({} variant {}): rounds to error {}",
            f + 1,
            frames.len(),
            frame.scene_name,
            frame.variant,
            target.error
        ));
        warm.frame = f;
        let mut rounds = Vec::new();
        let reference = &frame.reference;
        let mut score = |renderer: &mut dyn Renderer, round: &targeted::Round, acc: &targeted::Accumulation| {
            let finished = acc.finished(renderer, target.denoise)?;
            let true_error = reference.true_error(&finished.color);
            rounds.push(RoundRow { spp: round.spp, estimated_error: round.estimated_error, true_error });
            Ok(())
        };
        let seed = TARGETED_SEED.wrapping_add(7919 * f as u32);
        let rendered = targeted::render_to_target(&mut warm, &frame.scene, &target, seed, &mut score)?;
        let s = rendered.seconds;
        studies.push(FrameStudy {
            scene: frame.scene_name.clone(),
            variant: frame.variant,
            reference_error: reference.own_error,
            rounds,
            core_seconds: s.cpu,
            seconds: s.busy(),
            fixed: Vec::new(),
        });
    }
    let mut study = TargetedStudy { target, frames: studies };
    let worst = study.worst_true_error();
    let denoise = target.denoise.map(|quality| Denoise { quality, keep_noisy: false });
    let mut spp = 2 * targeted::FIRST_HALF_SPP;
    for step in 0.. {
        if spp > target.max_spp {
            break;
        }
        progress(&format!("fixed {spp} spp for every frame (until the worst is at most {worst:.5})"));
        let mut ladder_worst = 0.0f64;
        for (f, (frame, frame_study)) in frames.iter().zip(&mut study.frames).enumerate() {
            warm.frame = f;
            let color = Some(ColorPass { spp, seed: FIXED_SEED + step });
            let rendered =
                warm.render(&frame.scene, Request { color, auxiliary: true, denoise, ..Request::default() })?;
            let true_error = frame.reference.true_error(rendered.buffers.color.as_deref().unwrap_or_default());
            ladder_worst = ladder_worst.max(true_error);
            let s = rendered.seconds;
            frame_study.fixed.push(FixedRow { spp, true_error, core_seconds: s.cpu, seconds: s.busy() });
        }
        if ladder_worst <= worst {
            break;
        }
        spp *= 2;
    }
    Ok(study)
}

/// A renderer that renders every new kind of request (frame, spp, halves, passes) once
/// untimed before the one it returns, so that kernel compilation is never in a timing: the
/// kernels differ between frames (their materials) and between spp.
struct Warmed<'a> {
    inner: &'a mut dyn Renderer,
    /// The frame of the requests to come, set by the caller.
    frame: usize,
    seen: BTreeSet<(usize, u32, bool, bool, bool)>,
}

impl Renderer for Warmed<'_> {
    fn backend(&self) -> crate::render::Backend {
        self.inner.backend()
    }

    fn render(&mut self, scene: &Scene, request: Request) -> Result<Rendered> {
        let spp = request.color.map_or(0, |c| c.spp);
        let key = (self.frame, spp, request.halves.is_some(), request.auxiliary, request.denoise.is_some());
        if self.seen.insert(key) {
            self.inner.render(scene, request)?;
        }
        self.inner.render(scene, request)
    }

    fn set_timeout(&mut self, timeout: Duration) {
        self.inner.set_timeout(timeout);
    }

    fn set_label(&mut self, label: String) {
        self.inner.set_label(label);
    }

    fn version(&self) -> String {
        self.inner.version()
    }

    fn configuration(&self) -> (String, String) {
        self.inner.configuration()
    }

    fn denoise(
        &mut self,
        size: (u32, u32),
        images: &[Guided],
        quality: &'static str,
        clean_guides: bool,
    ) -> Result<(Vec<Vec<[f32; 3]>>, PassSeconds)> {
        self.inner.denoise(size, images, quality, clean_guides)
    }
}

/// The section as `study.json` has it.
pub fn to_json(study: &TargetedStudy) -> Value {
    let frames: Vec<Value> = study
        .frames
        .iter()
        .map(|f| {
            json!({
                "scene": f.scene,
                "variant": f.variant,
                "reference_error": f.reference_error,
                "spp": f.spp(),
                "true_error": f.true_error(),
                "core_seconds": f.core_seconds,
                "seconds": f.seconds,
                "rounds": f.rounds.iter().map(|r| json!({
                    "spp": r.spp, "estimated_error": r.estimated_error, "true_error": r.true_error,
                })).collect::<Vec<_>>(),
                "fixed": f.fixed.iter().map(|r| json!({
                    "spp": r.spp, "true_error": r.true_error, "core_seconds": r.core_seconds, "seconds": r.seconds,
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    let entry = |m: Option<(u32, f64, f64)>| {
        m.map(|(spp, worst, core)| json!({"spp": spp, "worst_true_error": worst, "core_seconds": core}))
    };
    let targeted_core = study.targeted_core_seconds();
    json!({
        "what": "each frame rendered to the target error in rounds (generate --target-error), against one spp for \
                 every frame up a doubling ladder until the worst frame's true error is at most the targeted \
                 frames' worst; core-seconds are the worker's CPU time over the jobs, every thread counted",
        "target_error": study.target.error,
        "max_spp": study.target.max_spp,
        "denoise_quality": study.target.denoise,
        "frames": frames,
        "targeted": {"worst_true_error": study.worst_true_error(), "core_seconds": targeted_core},
        "fixed_match": entry(study.fixed_match()),
        "fixed_below_match": entry(study.fixed_below_match()),
        "saving": study.fixed_match().map(|(_, _, core)| core / targeted_core.max(1e-12)),
        "estimate_over_truth": estimate_over_truth(study),
    })
}

/// The median and range of estimate ÷ truth over every round of every frame.
pub fn estimate_over_truth(study: &TargetedStudy) -> Value {
    let mut ratios: Vec<f64> = study
        .frames
        .iter()
        .flat_map(|f| f.rounds.iter())
        .filter(|r| r.true_error > 0.0)
        .map(|r| r.estimated_error / r.true_error)
        .collect();
    if ratios.is_empty() {
        return Value::Null;
    }
    ratios.sort_by(f64::total_cmp);
    json!({"median": super::median(&mut ratios), "min": ratios[0], "max": ratios[ratios.len() - 1], "rounds": ratios.len()})
}

/// `targeted.csv`: one row per round of each frame.
pub fn rounds_csv(study: &TargetedStudy) -> String {
    let mut text = String::from("frame,scene,variant,round,spp,estimated_error,true_error\n");
    for (f, frame) in study.frames.iter().enumerate() {
        for (r, round) in frame.rounds.iter().enumerate() {
            let _ = writeln!(
                text,
                "{f},{},{},{r},{},{},{}",
                frame.scene,
                frame.variant,
                round.spp,
                cell(round.estimated_error),
                cell(round.true_error)
            );
        }
    }
    text
}

/// `fixed.csv`: one row per frame and spp of the ladder, then the targeted renders as `targeted`.
pub fn fixed_csv(study: &TargetedStudy) -> String {
    let mut text = String::from("frame,scene,variant,sampling,spp,true_error,core_seconds,seconds\n");
    for (f, frame) in study.frames.iter().enumerate() {
        let _ = writeln!(
            text,
            "{f},{},{},targeted,{},{},{},{}",
            frame.scene,
            frame.variant,
            frame.spp(),
            cell(frame.true_error()),
            cell(frame.core_seconds),
            cell(frame.seconds)
        );
        for row in &frame.fixed {
            let _ = writeln!(
                text,
                "{f},{},{},fixed,{},{},{},{}",
                frame.scene,
                frame.variant,
                row.spp,
                cell(row.true_error),
                cell(row.core_seconds),
                cell(row.seconds)
            );
        }
    }
    text
}

/// The section in a few lines, for the terminal.
pub fn summary(study: &TargetedStudy) -> String {
    let mut text = format!(
        "targeted sampling to error {} (max {} spp), {} frames:\n",
        study.target.error,
        study.target.max_spp,
        study.frames.len()
    );
    let spps: Vec<String> = study.frames.iter().map(|f| f.spp().to_string()).collect();
    let _ = writeln!(
        text,
        "  targeted: spp {}; worst true error {:.5}; {:.2} core-s",
        spps.join(", "),
        study.worst_true_error(),
        study.targeted_core_seconds()
    );
    match study.fixed_match() {
        Some((spp, worst, core)) => {
            let _ = writeln!(
                text,
                "  fixed:    {spp} spp for every frame; worst true error {worst:.5}; {core:.2} core-s ({:.2}× the targeted)",
                core / study.targeted_core_seconds().max(1e-12)
            );
        }
        None => {
            let _ = writeln!(text, "  fixed:    no spp up to {} reaches the targeted worst case", study.target.max_spp);
        }
    }
    if let Some((spp, worst, core)) = study.fixed_below_match() {
        let _ = writeln!(
            text,
            "            {spp} spp, the rung below, falls short: worst true error {worst:.5}; {core:.2} core-s ({:.2}×)",
            core / study.targeted_core_seconds().max(1e-12)
        );
    }
    if let Some(ratio) = estimate_over_truth(study).get("median").and_then(Value::as_f64) {
        let _ = writeln!(text, "  estimate / true error over all rounds: median {ratio:.2}");
    }
    text
}

/// The panel of `estimate_vs_truth.png`: each frame's rounds as (true, estimated) error, with
/// the line where the estimate is the truth.
pub fn estimate_panel(study: &TargetedStudy) -> plot::Panel {
    let mut curves: Vec<plot::Curve> = study
        .frames
        .iter()
        .map(|f| plot::Curve {
            label: format!("{} {} (label: spp)", f.scene, f.variant),
            points: f.rounds.iter().map(|r| (r.true_error, r.estimated_error)).collect(),
            point_labels: f.rounds.iter().map(|r| r.spp.to_string()).collect(),
        })
        .collect();
    let values: Vec<f64> =
        curves.iter().flat_map(|c| c.points.iter().flat_map(|p| [p.0, p.1])).filter(|v| *v > 0.0).collect();
    let (low, high) = values.iter().fold((f64::INFINITY, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
    if low < high {
        curves.push(plot::Curve {
            label: "estimate = truth".into(),
            points: vec![(low, low), (high, high)],
            point_labels: Vec::new(),
        });
    }
    let target = plot::Marker {
        label: format!("target {}", study.target.error),
        x: low.min(study.target.error),
        y: study.target.error,
    };
    plot::Panel {
        title: format!("{} frames, every round (denoised)", study.frames.len()),
        x: plot::Axis { title: "true error, display RMS (log)".into(), log: true },
        y: plot::Axis { title: "estimated error, display RMS (log)".into(), log: true },
        curves,
        markers: vec![target],
        legend: SeriesLabelPosition::UpperLeft,
    }
}
