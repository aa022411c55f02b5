//! `quintet eval`: every method of a task ([`Task`]: interpolation with the in-between frame's
//! buffers, interpolation from the keys' motion vectors only, or extrapolation of frame 4), and
//! a user's predictions, on every quintuplet of a dataset split, scored against the rendered
//! frames, overall and split by region ([`crate::regions`]), written as `report.json`,
//! `report.md` and one picture per sample.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context, Result};
use serde_json::{json, Value};

use crate::candidate::Candidate;
use crate::extra_metrics::{ExtraMetrics, Job, Scored};
use crate::image::Image;
use crate::methods::Method;
use crate::metrics::{psnr_json, psnr_text, Metrics};
use crate::predictions::Predictions;
use crate::quintuplet::Quintuplet;
use crate::regions::{self, RegionErrors, RegionMap};
use crate::task::Task;
use crate::tonemap::{aces_srgb, TONEMAP_NAME};

/// The key frames every in-between frame is interpolated from.
pub const KEYS: [usize; 2] = [0, 4];

/// The split value that selects every sample of the manifest.
pub const ALL_SPLITS: &str = "all";

/// Which in-between frames are interpolated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Frames {
    /// Frame 2 only.
    Middle,
    /// Frames 1, 2 and 3.
    All,
}

impl Frames {
    /// The frame numbers.
    pub fn indices(self) -> Vec<usize> {
        match self {
            Frames::Middle => vec![2],
            Frames::All => vec![1, 2, 3],
        }
    }
}

/// What to evaluate and where to write the report.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// The dataset directory (holding `manifest.jsonl`).
    pub dataset: PathBuf,
    /// The report directory (created if needed).
    pub out: PathBuf,
    /// The evaluation setting; fixes which methods fit and which frames are scored.
    pub task: Task,
    /// The methods, each fitting `task`; evaluated and reported cheapest first whatever the
    /// order given; empty: every method of the task.
    pub methods: Vec<Method>,
    /// A split name of the manifest, or [`ALL_SPLITS`].
    pub split: String,
    /// The in-between frames (ignored by [`Task::Extrapolate`], which scores frame 4).
    pub frames: Frames,
    /// Also LPIPS and VMAF, through the Python helper of [`crate::extra_metrics`] (sets up its
    /// venv on first use).
    pub extra_metrics: bool,
    /// A folder of predicted frames ([`crate::predictions`]), scored after the methods.
    pub predictions: Option<PathBuf>,
}

pub use quintet_contract::ManifestEntry;

/// Mean scores of one method over every evaluated frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Mean PSNR over the frames with finite PSNR; `inf` when every frame was exact.
    pub psnr: f64,
    /// How many frames had infinite PSNR (identical images) and were left out of the mean.
    pub psnr_infinite: usize,
    /// Mean SSIM.
    pub ssim: f64,
    /// Mean ꟻLIP.
    pub flip: f64,
    /// Mean SMAPE.
    pub smape: f64,
    /// Mean wall time of the interpolation, seconds per frame; `None` for predictions.
    pub seconds_per_frame: Option<f64>,
    /// Mean LPIPS (AlexNet), with `extra_metrics`.
    pub lpips: Option<f64>,
    /// Median VMAF over sequences (frame triplets), with `extra_metrics`.
    pub vmaf: Option<f64>,
    /// The error by region pooled over the frames that have the channels for it; `None` when
    /// none has.
    pub regions: Option<RegionErrors>,
}

/// What [`run`] wrote.
#[derive(Debug, Clone)]
pub struct Report {
    /// The task evaluated.
    pub task: Task,
    /// The methods, cheapest first, then the predictions, with their summaries.
    pub methods: Vec<(Candidate, Summary)>,
    /// Samples evaluated.
    pub samples: usize,
    /// The frames scored of every sample.
    pub frames: Vec<usize>,
    /// The Markdown report (also written to `report.md`).
    pub markdown: String,
    /// Its section on the error by region ([`regions::markdown`]), or the sentence saying why
    /// there is none.
    pub by_region: String,
}

/// Reads `DATASET/manifest.jsonl`, each line through the contract: a line of a newer contract
/// version is refused, one without a version (written before the field) is read.
pub fn read_manifest(dataset: &Path) -> Result<Vec<ManifestEntry>> {
    let path = dataset.join("manifest.jsonl");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!("cannot read {}; is {} a quintet dataset (see `quintet generate`)?", path.display(), dataset.display())
    })?;
    text.lines()
        .enumerate()
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(number, line)| {
            quintet_contract::records::parse(line.as_bytes(), &format!("{} line {}", path.display(), number + 1))
        })
        .collect()
}

/// The entries of `split` ([`ALL_SPLITS`]: every entry); fails when there are none, naming the
/// splits the manifest has.
pub fn select_split(entries: Vec<ManifestEntry>, split: &str, manifest: &Path) -> Result<Vec<ManifestEntry>> {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for entry in &entries {
        *counts.entry(entry.split.clone()).or_default() += 1;
    }
    let selected: Vec<_> = entries.into_iter().filter(|e| split == ALL_SPLITS || e.split == split).collect();
    if selected.is_empty() {
        if counts.is_empty() {
            bail!("{} lists no samples", manifest.display());
        }
        let present: Vec<String> = counts.iter().map(|(name, n)| format!("{name} ({n})")).collect();
        bail!(
            "split `{split}` has no samples in {}; splits present: {} (or `--split {ALL_SPLITS}`)",
            manifest.display(),
            present.join(", ")
        );
    }
    Ok(selected)
}

/// The methods cheapest first, each once.
pub fn cheapest_first(methods: &[Method]) -> Vec<Method> {
    Method::EVERY.into_iter().filter(|m| methods.contains(m)).collect()
}

/// `options.methods`, or the task's when empty; fails naming the task's methods if one does not
/// fit (e.g. aux-mv reads the in-between frame's buffers, which key-mv forbids).
fn task_methods(options: &EvalOptions) -> Result<Vec<Method>> {
    let task = options.task;
    if options.methods.is_empty() {
        return Ok(task.methods().to_vec());
    }
    if let Some(misfit) = options.methods.iter().find(|m| !task.methods().contains(m)) {
        let fitting: Vec<&str> = task.methods().iter().map(|m| m.name()).collect();
        bail!("method {misfit} does not fit task {task}; its methods are {}", fitting.join(", "));
    }
    Ok(cheapest_first(&options.methods))
}

/// One candidate's scores on one frame.
#[derive(Debug, Clone, Copy)]
struct Score {
    metrics: Metrics,
    seconds: Option<f64>,
    /// `None` where the frame lacks the channels of the split.
    regions: Option<RegionErrors>,
}

/// Runs the evaluation and writes `report.json`, `report.md` and `pictures/<id>.png` under
/// `options.out`; `progress` gets one line per sample.
pub fn run(options: &EvalOptions, mut progress: impl FnMut(&str)) -> Result<Report> {
    let manifest = options.dataset.join("manifest.jsonl");
    let entries = select_split(read_manifest(&options.dataset)?, &options.split, &manifest)?;
    let task = options.task;
    ensure!(
        !(options.extra_metrics && task == Task::Extrapolate),
        "--extra-metrics scores frame k within the rendered frames k-1, k, k+1; task extrapolate predicts \
         frame 4, which has no frame after it"
    );
    let frames = task.frames(options.frames);
    let sources = task.sources();
    let mut methods: Vec<Candidate> = task_methods(options)?.into_iter().map(Candidate::Method).collect();
    if let Some(dir) = &options.predictions {
        progress(&format!("eval: checking the predictions in {}", dir.display()));
        methods.push(Candidate::Predictions(Predictions::check(dir, &options.dataset, &entries, &frames)?));
    }
    ensure!(!methods.is_empty(), "no methods to evaluate");
    let pictures = options.out.join("pictures");
    std::fs::create_dir_all(&pictures).with_context(|| format!("cannot create {}", pictures.display()))?;
    // Set up (once) and check the extra metrics before the long part, so a missing package
    // fails at once.
    let extra = if options.extra_metrics {
        progress("eval: extra metrics (LPIPS, VMAF): checking their Python environment (set up once)");
        Some(ExtraMetrics::start()?)
    } else {
        None
    };
    let mut job = extra.as_ref().map(|_| Job::new()).transpose()?;

    // scores[method][n]: every (sample, frame) in order.
    let mut scores: Vec<Vec<Score>> = vec![Vec::new(); methods.len()];
    let mut per_sample = Vec::new();
    let mut split_frames = 0;
    for (number, entry) in entries.iter().enumerate() {
        let dir = options.dataset.join(&entry.path);
        let quintuplet =
            Quintuplet::load(&dir).with_context(|| format!("sample {} of {}", entry.id, manifest.display()))?;
        let keys_display = sources.map(|k| aces_srgb(&quintuplet.frame(k).color));
        // The tonemapped rendered frames each sequence's reference triplet needs, as PNGs.
        let mut reference_pngs: BTreeMap<usize, PathBuf> = BTreeMap::new();
        if let Some(job) = job.as_mut() {
            for k in frames.iter().flat_map(|&k| [k - 1, k, k + 1]) {
                if let std::collections::btree_map::Entry::Vacant(slot) = reference_pngs.entry(k) {
                    slot.insert(job.image(&aces_srgb(&quintuplet.frame(k).color))?);
                }
            }
        }
        let mut rows = Vec::new();
        let mut frame_reports = Vec::new();
        let mut sample_scores: Vec<Vec<Score>> = vec![Vec::new(); methods.len()];
        for &k in &frames {
            let reference = aces_srgb(&quintuplet.frame(k).color);
            let map = RegionMap::of(&quintuplet, k, sources);
            split_frames += usize::from(map.is_some());
            let mut results = Vec::new();
            let mut frame_methods = serde_json::Map::new();
            let mut test_pngs = Vec::new();
            for (m, method) in methods.iter().enumerate() {
                let (display, seconds) = method
                    .display_frame(&quintuplet, &entry.id, k)
                    .with_context(|| format!("{method} on frame {k} of sample {}", entry.id))?;
                if let Some(job) = job.as_mut() {
                    test_pngs.push((method.name(), job.image(&display)?));
                }
                let metrics = Metrics::compute(&reference, &display)?;
                ensure!(
                    [metrics.psnr, metrics.ssim, metrics.smape, metrics.flip].iter().all(|v| !v.is_nan()),
                    "{method} on frame {k} of sample {}: a metric is NaN ({metrics:?})",
                    entry.id
                );
                let regions = map.as_ref().map(|map| RegionErrors::measure(map, &reference, &display));
                let score = Score { metrics, seconds, regions };
                scores[m].push(score);
                sample_scores[m].push(score);
                frame_methods.insert(method.name().to_owned(), score_json(&score));
                let error = error_map(&reference, &display);
                results.push((display, error));
            }
            frame_reports.push(json!({"frame": k, "methods": frame_methods}));
            if let Some(job) = job.as_mut() {
                let tests: Vec<(&str, &Path)> = test_pngs.iter().map(|(m, p)| (*m, p.as_path())).collect();
                job.sequence(
                    &sequence_id(&entry.id, k),
                    [k - 1, k, k + 1].map(|f| reference_pngs[&f].as_path()),
                    &tests,
                );
            }
            rows.push((reference, results));
        }
        write_picture(&pictures.join(format!("{}.png", entry.id)), &keys_display, &rows)?;
        let means: Vec<Summary> = sample_scores.iter().map(|s| summarize(s)).collect();
        per_sample.push(json!({
            "id": entry.id,
            "scene": entry.scene,
            "split": entry.split,
            "methods": methods_json(&methods, &means),
            "frames": frame_reports,
        }));
        let line: Vec<String> =
            methods.iter().zip(&means).map(|(m, s)| format!("{m} {} dB", psnr_text(s.psnr, 2))).collect();
        progress(&format!("eval [{}/{}] {}: {}", number + 1, entries.len(), entry.id, line.join(", ")));
    }

    let mut summaries: Vec<Summary> = scores.iter().map(|s| summarize(s)).collect();
    let scored = match (&extra, &job) {
        (Some(extra), Some(job)) => {
            progress(&format!(
                "eval: extra metrics: LPIPS and VMAF of {} sequence(s) × {} method(s)",
                job.len(),
                methods.len()
            ));
            let scored = extra.score(job)?;
            merge_extra(&scored, &methods, &entries, &frames, &mut summaries, &mut per_sample)?;
            Some(scored)
        }
        _ => None,
    };
    let evaluated = entries.len() * frames.len();
    let mut report_json = json!({
        "dataset": options.dataset.display().to_string(),
        "split": options.split,
        "keys": task.keys(),
        "methods": methods_json(&methods, &summaries),
        "psnr_mean": "mean over the frames with finite PSNR: frames where a method's result equals the reference \
                      (PSNR inf) are left out and counted in psnr_infinite_frames; \"inf\" only if every frame was",
        "evaluated_frames": evaluated,
        "tonemap": TONEMAP_NAME,
        "samples": entries.len(),
        "frames": frames,
        "per_sample": per_sample,
    });
    if let Some(scored) = &scored {
        report_json["extra_metrics"] = extra_settings_json(scored);
    }
    if split_frames > 0 {
        report_json["regions"] = regions::regions_json(split_frames, sources);
    }
    // The default task leaves the report as it was before tasks existed.
    if task != Task::Interpolate {
        report_json["task"] = json!(task.name());
    }
    let json_path = options.out.join("report.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(&report_json)? + "\n")
        .with_context(|| format!("cannot write {}", json_path.display()))?;

    let with_summaries: Vec<(Candidate, Summary)> = methods.into_iter().zip(summaries).collect();
    let split: Vec<(&str, RegionErrors)> =
        with_summaries.iter().filter_map(|(c, s)| Some((c.name(), s.regions?))).collect();
    let by_region = regions::markdown(&split, split_frames, evaluated, sources);
    // The split comes last, so the report before it reads as it did before the split.
    let markdown = markdown(options, &with_summaries, entries.len(), &frames, scored.as_ref()) + "\n" + &by_region;
    let md_path = options.out.join("report.md");
    std::fs::write(&md_path, &markdown).with_context(|| format!("cannot write {}", md_path.display()))?;
    Ok(Report { task, methods: with_summaries, samples: entries.len(), frames, markdown, by_region })
}

/// Means over frames; PSNR over the finite values only; the errors by region pooled.
fn summarize(scores: &[Score]) -> Summary {
    let mean =
        |values: Vec<f64>| if values.is_empty() { 0.0 } else { values.iter().sum::<f64>() / values.len() as f64 };
    let finite: Vec<f64> = scores.iter().map(|s| s.metrics.psnr).filter(|p| p.is_finite()).collect();
    let psnr_infinite = scores.len() - finite.len();
    let psnr = if finite.is_empty() { f64::INFINITY } else { mean(finite) };
    Summary {
        psnr,
        psnr_infinite,
        ssim: mean(scores.iter().map(|s| s.metrics.ssim).collect()),
        flip: mean(scores.iter().map(|s| s.metrics.flip).collect()),
        smape: mean(scores.iter().map(|s| s.metrics.smape).collect()),
        seconds_per_frame: scores.iter().map(|s| s.seconds).collect::<Option<Vec<f64>>>().map(mean),
        lpips: None,
        vmaf: None,
        regions: scores.iter().filter_map(|s| s.regions).reduce(|mut pooled, frame| {
            pooled.add(&frame);
            pooled
        }),
    }
}

/// The id of the sequence of frame `k` of a sample, in the extra metrics' job.
fn sequence_id(sample: &str, frame: usize) -> String {
    format!("{sample}/{frame}")
}

/// Puts the helper's summaries into `summaries` and its per-sequence scores into each frame of
/// `per_sample`.
fn merge_extra(
    scored: &Scored,
    methods: &[Candidate],
    entries: &[ManifestEntry],
    frames: &[usize],
    summaries: &mut [Summary],
    per_sample: &mut [Value],
) -> Result<()> {
    for (method, summary) in methods.iter().zip(summaries.iter_mut()) {
        let extra = scored.summary.get(method.name()).with_context(|| format!("no extra metrics for {method}"))?;
        summary.lpips = Some(extra.lpips);
        summary.vmaf = Some(extra.vmaf);
    }
    for (entry, sample) in entries.iter().zip(per_sample.iter_mut()) {
        for (j, &k) in frames.iter().enumerate() {
            let id = sequence_id(&entry.id, k);
            let scores = scored.sequences.get(&id).with_context(|| format!("no extra metrics for {id}"))?;
            for method in methods {
                let s = scores.get(method.name()).with_context(|| format!("no extra metrics for {method} on {id}"))?;
                let slot = &mut sample["frames"][j]["methods"][method.name()];
                slot["lpips"] = json!(s.lpips);
                slot["vmaf"] = json!(s.vmaf);
            }
        }
    }
    Ok(())
}

/// `report.json`'s `extra_metrics`: versions, models, and how each is computed and aggregated.
fn extra_settings_json(scored: &Scored) -> Value {
    let mut settings = scored.settings.clone();
    settings["images"] = json!(format!("8-bit PNG of the colour tonemapped by {TONEMAP_NAME}"));
    settings["sequence"] =
        json!("per interpolated frame k of a sample: the rendered frames k-1, k, k+1 against k-1, the method's k, k+1");
    settings
}

/// Seconds, or null where there are none (predictions); `regions` where the frame is split.
fn score_json(score: &Score) -> Value {
    let m = &score.metrics;
    let mut value =
        json!({"psnr": psnr_json(m.psnr), "ssim": m.ssim, "flip": m.flip, "smape": m.smape, "seconds": score.seconds});
    if let Some(errors) = &score.regions {
        value["regions"] = regions::summary_json(errors);
    }
    value
}

fn methods_json(methods: &[Candidate], summaries: &[Summary]) -> Value {
    let map: serde_json::Map<String, Value> = methods
        .iter()
        .zip(summaries)
        .map(|(method, s)| {
            let value = json!({
                "psnr": psnr_json(s.psnr),
                "psnr_infinite_frames": s.psnr_infinite,
                "ssim": s.ssim,
                "flip": s.flip,
                "smape": s.smape,
                "seconds_per_frame": s.seconds_per_frame,
            });
            let mut value = value;
            if let (Some(lpips), Some(vmaf)) = (s.lpips, s.vmaf) {
                value["lpips"] = json!(lpips);
                value["vmaf"] = json!(vmaf);
            }
            if let Some(errors) = &s.regions {
                value["regions"] = regions::summary_json(errors);
            }
            (method.name().to_owned(), value)
        })
        .collect();
    Value::Object(map)
}

/// The report: the table, cheapest method first, and what ordering the numbers show.
fn markdown(
    options: &EvalOptions,
    methods: &[(Candidate, Summary)],
    samples: usize,
    frames: &[usize],
    extra: Option<&Scored>,
) -> String {
    let frame_list: Vec<String> = frames.iter().map(usize::to_string).collect();
    let mut text = String::new();
    let task = options.task;
    let (title, prefix, inputs) = match task {
        Task::Interpolate => {
            ("Interpolation", String::new(), format!("interpolated from key frames {} and {}", KEYS[0], KEYS[1]))
        }
        Task::KeyMv => (
            "Interpolation from the key frames' motion vectors",
            format!("Task `{task}`. "),
            format!(
                "interpolated from key frames {} and {} and what they carry (colour, auxiliary buffers, their \
                 motion vectors) alone, nothing of the in-between frames",
                KEYS[0], KEYS[1]
            ),
        ),
        Task::Extrapolate => (
            "Extrapolation",
            format!("Task `{task}`. "),
            "extrapolated from frames 0–3 and its own auxiliary buffers (not its colour)".to_owned(),
        ),
    };
    let _ = writeln!(text, "# {title} of {}\n", options.dataset.display());
    let _ = writeln!(
        text,
        "{prefix}Split `{}`: {samples} sample{}; frame{} {} {inputs}. Metrics on colour \
         tonemapped by {TONEMAP_NAME}; means over every evaluated frame (PSNR: over the frames with finite \
         PSNR). Methods cheapest first, then any predictions.\n",
        options.split,
        if samples == 1 { "" } else { "s" },
        if frames.len() == 1 { "" } else { "s" },
        frame_list.join(", "),
    );
    text.push_str(&table(methods));
    text.push('\n');
    for (candidate, _) in methods {
        if let Candidate::Predictions(predictions) = candidate {
            let _ = writeln!(
                text,
                "{candidate}: the frames read from {} (made elsewhere, so not timed: —).\n",
                predictions.dir().display()
            );
        }
    }
    if let Some(scored) = extra {
        text.push_str(&extra_sentence(&scored.settings));
        text.push_str("\n\n");
    }
    for (method, summary) in methods.iter().filter(|(_, s)| s.psnr_infinite > 0) {
        let _ = writeln!(
            text,
            "{method}: {} frame(s) matched the reference exactly (PSNR inf) and are left out of its mean PSNR.\n",
            summary.psnr_infinite
        );
    }
    text.push_str(&task_ordering_sentence(task, methods));
    text.push_str("\n\n");
    let (top, row) = match task {
        Task::Interpolate | Task::KeyMv => ("the key frames", "in-between frame"),
        Task::Extrapolate => ("frames 2 and 3", "extrapolated frame"),
    };
    let _ = writeln!(
        text,
        "Pictures (`pictures/<id>.png`): the top row holds {top}; then one row per {row}: \
         the rendered reference, then for each method (in the table's order) its result and its error map \
         (|result − reference| × 4 on tonemapped colour)."
    );
    text
}

/// What the LPIPS and VMAF columns are, with versions and models.
fn extra_sentence(settings: &Value) -> String {
    let text = |value: &Value| value.as_str().unwrap_or("unknown").to_owned();
    let (lpips, vmaf) = (&settings["lpips"], &settings["vmaf"]);
    format!(
        "LPIPS: {} ({} with its linear layers; jax {}, flax {}), on 8-bit tonemapped colour scaled to [-1, 1], \
         mean over frames. VMAF: libvmaf {} model {} (ffmpeg {} from {}), per in-between frame k the triplet of \
         frames k-1, k, k+1 scored and frame k's score taken, median over these sequences.",
        text(&lpips["package"]),
        text(&lpips["net"]),
        text(&settings["versions"]["jax"]),
        text(&settings["versions"]["flax"]),
        text(&vmaf["libvmaf"]),
        text(&vmaf["model"]),
        text(&vmaf["ffmpeg"]),
        text(&vmaf["package"]),
    )
}

/// The Markdown table alone; with LPIPS and VMAF columns when every method has them.
pub fn table(methods: &[(Candidate, Summary)]) -> String {
    let extra = !methods.is_empty() && methods.iter().all(|(_, s)| s.lpips.is_some() && s.vmaf.is_some());
    let mut text = String::from("| method | PSNR (dB) ↑ | SSIM ↑ | ꟻLIP ↓ | SMAPE ↓ |");
    text.push_str(if extra { " LPIPS ↓ | VMAF ↑ | seconds per frame |\n" } else { " seconds per frame |\n" });
    text.push_str(if extra {
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n"
    } else {
        "| --- | ---: | ---: | ---: | ---: | ---: |\n"
    });
    for (method, s) in methods {
        let _ =
            write!(text, "| {method} | {} | {:.4} | {:.4} | {:.4} |", psnr_text(s.psnr, 2), s.ssim, s.flip, s.smape);
        if let (true, Some(lpips), Some(vmaf)) = (extra, s.lpips, s.vmaf) {
            let _ = write!(text, " {lpips:.4} | {vmaf:.2} |");
        }
        let seconds = s.seconds_per_frame.map_or("—".to_owned(), |seconds| format!("{seconds:.4}"));
        let _ = writeln!(text, " {seconds} |");
    }
    text
}

/// States the PSNR ordering found and whether the expected aux-mv > color-flow > blend holds.
pub fn ordering_sentence(methods: &[(Candidate, Summary)]) -> String {
    task_ordering_sentence(Task::Interpolate, methods)
}

/// States the PSNR ordering found and whether the task's expected ordering
/// ([`Task::expected_ordering`]) holds.
pub fn task_ordering_sentence(task: Task, methods: &[(Candidate, Summary)]) -> String {
    let mut ranked: Vec<&(Candidate, Summary)> = methods.iter().collect();
    ranked.sort_by(|a, b| b.1.psnr.total_cmp(&a.1.psnr));
    let mut text = String::from("By mean PSNR, ");
    if let [(only, _)] = ranked.as_slice() {
        let _ = write!(text, "only {only} was evaluated.");
    } else {
        for (i, pair) in ranked.windows(2).enumerate() {
            let ((better, a), (worse, b)) = (pair[0], pair[1]);
            let difference = a.psnr - b.psnr;
            let gap =
                if difference.is_nan() { "an undefined margin".to_owned() } else { format!("{difference:.2} dB") };
            if i == 0 {
                let _ = write!(text, "{better} beats {worse} by {gap} PSNR");
            } else {
                let _ = write!(text, ", which beats {worse} by {gap}");
            }
        }
        text.push('.');
    }
    let expected = task.expected_ordering();
    let [first, second, third] = expected.map(Method::name);
    let ordering = format!("{first} > {second} > {third}");
    let psnr_of = |m: Method| methods.iter().find(|(n, _)| *n == Candidate::Method(m)).map(|(_, s)| s.psnr);
    let found: Vec<Option<f64>> = expected.iter().map(|&m| psnr_of(m)).collect();
    if found.iter().any(Option::is_none) {
        let missing: Vec<&str> =
            expected.iter().zip(&found).filter(|(_, f)| f.is_none()).map(|(m, _)| m.name()).collect();
        let _ =
            write!(text, " The expected ordering {ordering} cannot be checked: {} not evaluated.", missing.join(", "));
    } else {
        let [best, middle, last] = [found[0].unwrap(), found[1].unwrap(), found[2].unwrap()];
        let margins = format!(
            "{first} − {second} = {} dB, {second} − {third} = {} dB",
            format_margin(best - middle),
            format_margin(middle - last)
        );
        if best > middle && middle > last {
            let _ = write!(text, " The expected ordering {ordering} holds ({margins}).");
        } else {
            let mut broken = Vec::new();
            if best <= middle {
                broken.push(format!("{first} does not beat {second}"));
            }
            if middle <= last {
                broken.push(format!("{second} does not beat {third}"));
            }
            if best <= last {
                broken.push(format!("{first} does not beat {third}"));
            }
            let _ = write!(text, " The expected ordering {ordering} does NOT hold: {} ({margins}).", broken.join("; "));
        }
    }
    text
}

fn format_margin(difference: f64) -> String {
    if difference.is_nan() {
        "undefined".to_owned()
    } else {
        format!("{difference:.2}")
    }
}

/// |a − b| × 4 per channel, clamped to [0, 1]; both display-referred.
fn error_map(reference: &Image, test: &Image) -> Image {
    let mut out = reference.clone();
    out.data_mut().iter_mut().zip(test.data()).for_each(|(r, t)| *r = ((*r - t).abs() * 4.0).clamp(0.0, 1.0));
    out
}

/// Tiles wider than this are shrunk by a whole factor (box filter) in the pictures.
const MAX_TILE_WIDTH: usize = 480;
const GAP: usize = 2;

/// The grid: key frames on top, then per frame the reference and each method's result and
/// error map; all display-referred RGB of one size.
fn write_picture(path: &Path, keys: &[Image; 2], rows: &[(Image, Vec<(Image, Image)>)]) -> Result<()> {
    let (width, height) = (keys[0].width(), keys[0].height());
    let factor = width.div_ceil(MAX_TILE_WIDTH).max(1);
    let (tw, th) = (width.div_ceil(factor), height.div_ceil(factor));
    let columns = 1 + 2 * rows.first().map_or(0, |(_, results)| results.len());
    let columns = columns.max(2);
    let (pw, ph) = (columns * tw + (columns - 1) * GAP, (1 + rows.len()) * th + rows.len() * GAP);
    let mut picture = image::RgbImage::from_pixel(pw as u32, ph as u32, image::Rgb([40, 40, 40]));
    let mut place = |tile: &Image, column: usize, row: usize| {
        let (x0, y0) = (column * (tw + GAP), row * (th + GAP));
        for ty in 0..th {
            for tx in 0..tw {
                let mut sum = [0.0f32; 3];
                let mut n = 0.0;
                for y in ty * factor..((ty + 1) * factor).min(height) {
                    for x in tx * factor..((tx + 1) * factor).min(width) {
                        let p = tile.pixel(x, y);
                        (0..3).for_each(|c| sum[c] += p[c]);
                        n += 1.0;
                    }
                }
                let code = sum.map(|s| ((s / n).clamp(0.0, 1.0) * 255.0).round() as u8);
                picture.put_pixel((x0 + tx) as u32, (y0 + ty) as u32, image::Rgb(code));
            }
        }
    };
    place(&keys[0], 0, 0);
    place(&keys[1], 1, 0);
    for (r, (reference, results)) in rows.iter().enumerate() {
        place(reference, 0, r + 1);
        for (m, (result, error)) in results.iter().enumerate() {
            place(result, 1 + 2 * m, r + 1);
            place(error, 2 + 2 * m, r + 1);
        }
    }
    picture.save(path).with_context(|| format!("cannot write {}", path.display()))
}
