//! `quintet study`: the speed-for-accuracy trade of one scene on this machine.
//!
//! Everything is measured on one frame: the middle frame of a five-frame sequence drawn from
//! the scene exactly as `quintet generate` draws a variant (the embedded quick recipe, the
//! study's resolution and seed). That frame is rendered
//!
//! * as a high-spp reference (in passes of at most [`REFERENCE_PASS_SPP`] spp, averaged);
//! * at each spp of the sweep, noisy and OIDN-denoised, scored against the reference;
//! * as its auxiliary buffers alone, against the full render;
//! * at a range of resolutions, colour, auxiliary buffers and denoising timed apart;
//! * with the middle frames of further variants, rendered to a target error and at one spp
//!   for all ([`targeted`]);
//!
//! and every interpolation method rebuilds it from frames 0 and 4 of the sequence, scored
//! against the same reference, so that a method's error can be set against what the same
//! seconds of rendering buy. Results go to `study.json`, `spp.csv`, `resolution.csv`,
//! `methods.csv`, `targeted.csv`, `fixed.csv` and three plots.
//!
//! The sequence is made by `quintet generate`'s own stages in memory
//! ([`generate::make_variant`]: drawing, rendering, the filters and the exact flows), and its
//! frames are taken as their EXR files would read back
//! ([`crate::frame::FrameBuffers::read_back`]: half channels rounded to half), so that the
//! methods see what they would see in a generated dataset without one being written.
//!
//! Timings are the worker's own per-pass seconds (scene build excluded and recorded apart);
//! every configuration is rendered once untimed first, so that kernel compilation is not
//! counted. Everything but the timings is deterministic.

pub mod plot;
pub mod targeted;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, ensure, Context, Result};
use plotters::chart::SeriesLabelPosition;
use quintet_interp::image::Image;
use quintet_interp::methods::Method;
use quintet_interp::metrics::Metrics;
use quintet_interp::quintuplet::Quintuplet;
use quintet_interp::tonemap::{aces_srgb, TONEMAP_NAME};
use serde_json::{json, Value};

use crate::generate::{self, FilteredVariant, Overrides, Planned, SampleOrigin};
use crate::motion::{self, CameraModel, FrameGeometry};
use crate::recipe::LoadedRecipe;
use crate::recipe::Recipe;
use crate::render::targeted::{self as targeted_render, Target};
use crate::render::{Backend, ColorPass, Denoise, Renderer, Request};
use crate::scene::Scene;
use crate::variant::{self, BaseScene};

/// Default study resolution: half the quick recipe's 320×195 each way (same aspect), so that
/// the 4096-spp reference and the sweep fit in minutes on 2 cores; colour time scales with
/// pixels (the resolution sweep shows how), so the numbers carry over to 320×195 at 4×.
pub const DEFAULT_RESOLUTION: (u32, u32) = (160, 98);
/// Default spp of the sweep.
pub const DEFAULT_SPP: [u32; 6] = [1, 4, 16, 64, 256, 1024];
/// Default spp of the reference: four times the sweep's largest.
pub const DEFAULT_REFERENCE_SPP: u32 = 4096;
/// Default resolutions of the time-against-resolution sweep.
pub const DEFAULT_RESOLUTIONS: [(u32, u32); 4] = [(80, 49), (160, 98), (320, 195), (640, 390)];
/// Default spp of the resolution sweep and of the sequence's frames (the quick recipe's).
pub const DEFAULT_SEQUENCE_SPP: u32 = 16;
/// The reference is rendered in passes of at most this many spp (bounded memory, progress).
pub const REFERENCE_PASS_SPP: u32 = 1024;
/// The frame that is studied and interpolated, and the key frames it is interpolated from.
pub const MIDDLE: usize = 2;
pub const KEYS: [usize; 2] = [0, 4];
/// Default target of the targeted-sampling comparison: 40 dB, about the denoised 1024 spp of
/// the shipped study's frame (by the true error; the estimate, blind to the denoiser's blur,
/// reaches it sooner).
pub const DEFAULT_TARGET_ERROR: f64 = 0.01;
/// Default frames of the targeted-sampling comparison.
pub const DEFAULT_TARGET_FRAMES: u32 = 4;
/// Variants tried until one passes generate's filters.
const VARIANT_TRIES: u32 = 8;
/// The OIDN preset of every denoised render (the quick recipe's).
const DENOISE_QUALITY: &str = "high";
/// Seeds of the reference passes start here, apart from the sweep's seeds (0, 1, …).
const REFERENCE_SEED: u32 = 1_000_000;

/// What to study and where to write it.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    /// The scene file (Tungsten JSON), or a folder holding one.
    pub scene: PathBuf,
    /// Output folder (created if needed).
    pub out: PathBuf,
    /// Resolution of the spp sweep, the reference and the sequence.
    pub resolution: (u32, u32),
    /// Spp of the sweep, each rendered noisy and denoised.
    pub spp: Vec<u32>,
    /// Spp of the reference.
    pub reference_spp: u32,
    /// Resolutions of the time-against-resolution sweep.
    pub resolutions: Vec<(u32, u32)>,
    /// Spp of the resolution sweep and of the sequence's frames.
    pub sequence_spp: u32,
    /// Timed repeats of the auxiliary-buffers-only render (the median is reported).
    pub aux_repeats: u32,
    /// The recipe's master seed for the sequence (the variant drawn).
    pub seed: u64,
    /// Also write the sequence as `quintet generate` writes a sample, into `out/sequence`.
    pub keep_sequence: bool,
    /// The renderer of every frame.
    pub backend: Backend,
    /// Targeted sampling's error (see [`targeted`]).
    pub target_error: f64,
    /// The most spp of a targeted frame, and the top of the fixed ladder.
    pub target_max_spp: u32,
    /// Frames (variants' middle frames) of the targeted-sampling comparison; 0 leaves it out.
    pub target_frames: u32,
    /// Scenes whose variants give the comparison's further frames, in turn; empty: the
    /// studied scene's further variants.
    pub target_scenes: Vec<PathBuf>,
}

impl StudyOptions {
    /// The defaults for `scene` into `out`.
    pub fn new(scene: PathBuf, out: PathBuf) -> StudyOptions {
        StudyOptions {
            scene,
            out,
            resolution: DEFAULT_RESOLUTION,
            spp: DEFAULT_SPP.to_vec(),
            reference_spp: DEFAULT_REFERENCE_SPP,
            resolutions: DEFAULT_RESOLUTIONS.to_vec(),
            sequence_spp: DEFAULT_SEQUENCE_SPP,
            aux_repeats: 3,
            seed: 1,
            keep_sequence: false,
            backend: Backend::Mitsuba,
            target_error: DEFAULT_TARGET_ERROR,
            target_max_spp: DEFAULT_REFERENCE_SPP / 4,
            target_frames: DEFAULT_TARGET_FRAMES,
            target_scenes: Vec::new(),
        }
    }

    fn validate(&self) -> Result<()> {
        ensure!(!self.spp.is_empty(), "--spp needs at least one value");
        ensure!(self.spp.iter().all(|&s| s > 0), "--spp values must be at least 1");
        ensure!(self.reference_spp > 0, "--reference-spp must be at least 1");
        let largest = self.spp.iter().copied().max().unwrap_or(0);
        ensure!(
            self.reference_spp > largest,
            "--reference-spp {} must exceed the sweep's largest spp {largest} (4× or more is advisable)",
            self.reference_spp
        );
        ensure!(self.sequence_spp > 0, "--sequence-spp must be at least 1");
        ensure!(self.aux_repeats > 0, "--aux-repeats must be at least 1");
        ensure!(self.reference_spp >= 2, "--reference-spp must be at least 2 (it is rendered in two halves or more)");
        if self.target_frames > 0 {
            ensure!(
                self.target_error > 0.0 && self.target_error < 1.0,
                "--target-error {} must be above 0 and below 1 (a display-referred RMS error: 0.02 is 34 dB)",
                self.target_error
            );
            ensure!(self.target_max_spp >= 2, "--max-spp must be at least 2");
            ensure!(
                self.backend != Backend::Blender,
                "targeted sampling: {}; or leave it out with --target-frames 0",
                crate::render::blender::UNTARGETED
            );
        }
        Ok(())
    }
}

/// One metric set as JSON, PSNR `"inf"` when infinite.
fn metrics_json(m: &Metrics) -> Value {
    json!({"psnr": psnr_value(m.psnr), "ssim": m.ssim, "flip": m.flip, "smape": m.smape})
}

fn psnr_value(psnr: f64) -> Value {
    if psnr.is_infinite() {
        json!("inf")
    } else {
        json!(psnr)
    }
}

/// A number for a CSV cell: `inf`/`-inf` for infinities (never NaN: metrics are checked).
fn cell(value: f64) -> String {
    if value.is_infinite() {
        if value > 0.0 { "inf" } else { "-inf" }.to_string()
    } else {
        format!("{value:.6}")
    }
}

/// One option (noisy or denoised) at one spp.
#[derive(Debug, Clone, Copy)]
pub struct SppRow {
    pub spp: u32,
    pub denoised: bool,
    /// What the option costs per frame: colour, plus auxiliary buffers and denoising when
    /// denoised (the scene build excluded).
    pub seconds: f64,
    pub color_seconds: f64,
    pub auxiliary_seconds: f64,
    pub denoise_seconds: f64,
    pub load_seconds: f64,
    pub metrics: Metrics,
}

/// One resolution of the resolution sweep.
#[derive(Debug, Clone, Copy)]
pub struct ResolutionRow {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub color_seconds: f64,
    pub auxiliary_seconds: f64,
    pub denoise_seconds: f64,
    pub load_seconds: f64,
}

/// One interpolation method on the middle frame.
#[derive(Debug, Clone, Copy)]
pub struct MethodRow {
    pub method: Method,
    /// Against the high-spp reference.
    pub metrics: Metrics,
    /// Against the sequence's own rendering of the middle frame (as `quintet eval` scores).
    pub metrics_vs_rendered: Metrics,
    pub method_seconds: f64,
    /// The middle frame's auxiliary buffers, for the methods that read them.
    pub auxiliary_seconds: f64,
    /// The exact motion from the middle frame to the keys, for aux-mv.
    pub motion_seconds: f64,
}

impl MethodRow {
    /// What interpolating the frame costs beyond the key frames.
    pub fn seconds(&self) -> f64 {
        self.method_seconds + self.auxiliary_seconds + self.motion_seconds
    }
}

/// Everything the study measured.
#[derive(Debug, Clone)]
pub struct Study {
    pub json: Value,
    pub spp: Vec<SppRow>,
    pub resolutions: Vec<ResolutionRow>,
    pub methods: Vec<MethodRow>,
    /// Median seconds of the middle frame's auxiliary buffers alone.
    pub auxiliary_seconds: f64,
    /// Targeted sampling against a fixed spp, unless left out.
    pub targeted: Option<targeted::TargetedStudy>,
    pub wall_seconds: f64,
}

/// A progress reporter: prefixes each line with the elapsed time.
struct Progress<'a> {
    start: Instant,
    sink: &'a mut dyn FnMut(&str),
}

impl Progress<'_> {
    fn say(&mut self, text: &str) {
        let line = format!("study [{:7.1} s] {text}", self.start.elapsed().as_secs_f64());
        (self.sink)(&line);
    }
}

/// Runs the study and writes its files into `options.out`; `progress` gets one line per step.
pub fn run(options: &StudyOptions, mut progress: impl FnMut(&str)) -> Result<Study> {
    options.validate()?;
    let mut progress = Progress { start: Instant::now(), sink: &mut progress };
    std::fs::create_dir_all(&options.out).with_context(|| format!("cannot create {}", options.out.display()))?;
    let scene_path = crate::recipe::scene_file(&options.scene)?;
    let (w, h) = options.resolution;

    // The sequence, made as `quintet generate` makes a variant, in memory.
    progress.say(&format!(
        "rendering a 5-frame sequence of {} at {w}×{h}, {} spp",
        scene_path.display(),
        options.sequence_spp
    ));
    let sequence = make_sequence(options, &scene_path, &mut progress)?;
    let rendered = &sequence.filtered.rendered;
    let drawn = &rendered.variant;
    let scene_name = sequence.base.scene.name.clone();
    let middle = drawn.frame_scene(MIDDLE);

    progress.say(&format!("starting the {} worker", options.backend.name()));
    let mut renderer = options.backend.start()?;
    let renderer_info = json!({
        "backend": options.backend.name(),
        "variant": renderer.configuration().0,
        "version": renderer.version(),
    });
    let denoise = Some(Denoise { quality: DENOISE_QUALITY, keep_noisy: true });

    // Compile the kernels at this resolution before anything is timed.
    progress.say("warming up (kernel compilation, not timed)");
    warm_up(renderer.as_mut(), &middle)?;

    // The reference.
    let reference = Reference::render(renderer.as_mut(), &middle, options.reference_spp, &mut progress)?;
    let reference_display = display(&reference.linear, w, h)?;
    let reference_seconds = reference.seconds;
    let passes = reference.passes;

    // The spp sweep.
    let mut spp_rows = Vec::new();
    for (index, &spp) in options.spp.iter().enumerate() {
        progress.say(&format!("spp {spp}: colour, auxiliary buffers, denoising"));
        let color = ColorPass { spp, seed: index as u32 };
        let rendered =
            renderer.render(&middle, Request { color: Some(color), auxiliary: true, denoise, ..Request::default() })?;
        let s = rendered.seconds;
        let (color_s, aux_s, denoise_s) =
            (s.color.unwrap_or(0.0), s.auxiliary.unwrap_or(0.0), s.denoise.unwrap_or(0.0));
        let noisy = rendered.buffers.noisy.as_deref().context("the worker returned no noisy colour")?;
        let clean = rendered.buffers.color.as_deref().context("the worker returned no denoised colour")?;
        for (denoised, pixels, seconds) in [(false, noisy, color_s), (true, clean, color_s + aux_s + denoise_s)] {
            let metrics = score(&reference_display, &display(pixels, w, h)?)?;
            spp_rows.push(SppRow {
                spp,
                denoised,
                seconds,
                color_seconds: color_s,
                auxiliary_seconds: aux_s,
                denoise_seconds: denoise_s,
                load_seconds: s.load,
                metrics,
            });
        }
    }

    // The auxiliary buffers alone.
    let mut aux_times = Vec::new();
    for repeat in 0..options.aux_repeats {
        progress.say(&format!("auxiliary buffers alone, {}/{}", repeat + 1, options.aux_repeats));
        let rendered = renderer.render(&middle, Request { auxiliary: true, ..Request::default() })?;
        aux_times.push(rendered.seconds.auxiliary.unwrap_or(0.0));
    }
    let auxiliary_seconds = median(&mut aux_times);

    // Time against resolution.
    let mut resolution_rows = Vec::new();
    for &(rw, rh) in &options.resolutions {
        let mut scene = middle.clone();
        scene.camera.resolution = (rw, rh);
        progress.say(&format!("resolution {rw}×{rh}: warm-up, then {} spp timed", options.sequence_spp));
        warm_up(renderer.as_mut(), &scene)?;
        let color = ColorPass { spp: options.sequence_spp, seed: 0 };
        let request = Request { color: Some(color), auxiliary: true, denoise, ..Request::default() };
        let s = renderer.render(&scene, request)?.seconds;
        resolution_rows.push(ResolutionRow {
            width: rw,
            height: rh,
            spp: options.sequence_spp,
            color_seconds: s.color.unwrap_or(0.0),
            auxiliary_seconds: s.auxiliary.unwrap_or(0.0),
            denoise_seconds: s.denoise.unwrap_or(0.0),
            load_seconds: s.load,
        });
    }
    // Targeted sampling against a fixed spp.
    let targeted = if options.target_frames > 0 {
        let mut frames = vec![targeted::StudiedFrame {
            scene_name: scene_name.clone(),
            variant: sequence.variant,
            scene: middle.clone(),
            reference: &reference,
        }];
        let others = other_frames(options, &sequence, &mut progress)?;
        let mut references = Vec::new();
        for (name, variant, scene) in &others {
            progress.say(&format!("reference of {name} variant {variant}'s middle frame (targeted sampling)"));
            references.push(Reference::render(renderer.as_mut(), scene, options.reference_spp, &mut progress)?);
        }
        let studied = others.into_iter().zip(&references);
        frames.extend(studied.map(|((scene_name, variant, scene), reference)| targeted::StudiedFrame {
            scene_name,
            variant,
            scene,
            reference,
        }));
        let target = Target {
            error: options.target_error,
            max_spp: options.target_max_spp,
            denoise: Some(DENOISE_QUALITY),
            keep_noisy: false,
        };
        Some(targeted::run(renderer.as_mut(), &frames, target, &mut |line| progress.say(line))?)
    } else {
        None
    };
    drop(renderer);

    // The interpolation methods on the sequence.
    progress.say("interpolation methods on the middle frame");
    let frames = rendered.frames.iter().enumerate().map(|(k, frame)| frame.read_back(k));
    let quintuplet = Quintuplet::new(frames.collect::<Result<_>>()?)?;
    let rendered_middle = aces_srgb(&quintuplet.frame(MIDDLE).color);
    let motion_seconds = time_motion(&quintuplet, &drawn.frames, options.resolution)?;
    let mut method_rows = Vec::new();
    for method in Method::ALL {
        let (color, method_seconds) = method.run(&quintuplet, KEYS, MIDDLE)?;
        let result = aces_srgb(&color);
        let (auxiliary, motion) = match method {
            // The other tasks' methods are not in Method::ALL; their arms say what of the
            // predicted frame they would need rendered.
            Method::Blend | Method::ColorFlow | Method::KeyMvWarp | Method::Repeat | Method::MvExtrapolate => {
                (0.0, 0.0)
            }
            Method::AuxMv | Method::AuxMvNext => (auxiliary_seconds, motion_seconds),
            Method::AuxFlow => (auxiliary_seconds, 0.0),
        };
        method_rows.push(MethodRow {
            method,
            metrics: score(&reference_display, &result)?,
            metrics_vs_rendered: score(&rendered_middle, &result)?,
            method_seconds,
            auxiliary_seconds: auxiliary,
            motion_seconds: motion,
        });
    }
    let sequence_seconds = &rendered.seconds_per_frame;

    let wall_seconds = progress.start.elapsed().as_secs_f64();
    let json = study_json(StudyJson {
        options,
        scene_path: &scene_path,
        scene_name: &scene_name,
        renderer: renderer_info,
        sample_id: &rendered.planned.id,
        variant_seed: rendered.planned.seed,
        camera_path: drawn.camera_path.name(),
        reference_seconds,
        passes,
        spp: &spp_rows,
        auxiliary_seconds,
        aux_times: &aux_times,
        resolutions: &resolution_rows,
        methods: &method_rows,
        sequence_seconds,
        targeted: targeted.as_ref(),
        wall_seconds,
    });
    let study = Study {
        json,
        spp: spp_rows,
        resolutions: resolution_rows,
        methods: method_rows,
        auxiliary_seconds,
        targeted,
        wall_seconds,
    };
    progress.say("writing study.json, spp.csv, resolution.csv, methods.csv and the plots");
    write_outputs(&options.out, &study, &reference_display)?;
    Ok(study)
}

/// The studied sequence: a variant that passed generate's filters, its frames with their
/// exact flows, and the scene it was drawn from.
struct Sequence {
    /// The quick recipe with the study's scene, resolution, spp and seed.
    recipe: Recipe,
    base: BaseScene,
    /// `--target-scene`'s scenes, loaded as the recipe loads its scenes.
    target_scenes: Vec<BaseScene>,
    /// The variant's index.
    variant: u32,
    filtered: FilteredVariant,
}

/// Makes the sequence as `quintet generate` makes a variant ([`generate::make_variant`]: the
/// quick recipe with the study's scene, resolution, spp and seed), in memory, trying further
/// variants until one passes the filters. With `--keep-sequence` it is also written as a
/// sample into `out/sequence`.
fn make_sequence(options: &StudyOptions, scene: &Path, progress: &mut Progress) -> Result<Sequence> {
    let mut recipe = LoadedRecipe::load(None)?;
    let mut scenes = vec![scene.to_path_buf()];
    for path in &options.target_scenes {
        let file = crate::recipe::scene_file(path)?;
        if !scenes.contains(&file) {
            scenes.push(file);
        }
    }
    let overrides = Overrides {
        scenes,
        variants: Some(VARIANT_TRIES),
        resolution: Some(options.resolution),
        spp: Some(options.sequence_spp),
        seed: Some(options.seed),
        ..Overrides::default()
    };
    overrides.apply(&mut recipe, &std::env::current_dir()?)?;
    let mut loaded = generate::load_scenes(&recipe)?.into_iter();
    let (base, split) = loaded.next().context("the recipe has no scene")?;
    let target_scenes = loaded.map(|(scene, _)| scene).collect();
    let recipe = recipe.recipe;
    let mut worker = None;
    for v in 0..VARIANT_TRIES {
        let planned = Planned::new(0, &base.scene.name, recipe.seed, v);
        match generate::make_variant(&recipe, &base, &planned, options.backend, &mut worker)? {
            Ok(filtered) => {
                if options.keep_sequence {
                    let renderer = generate::renderer_record(options.backend);
                    let origin = SampleOrigin { recipe: &recipe, renderer: &renderer, base: &base, split };
                    generate::write_sample_to(&options.out.join("sequence"), &origin, &filtered)?;
                }
                return Ok(Sequence { recipe, base, target_scenes, variant: v, filtered });
            }
            Err(rejection) => progress.say(&format!(
                "variant {v} was rejected ({}: {}); trying the next",
                rejection.reason, rejection.details
            )),
        }
    }
    bail!("none of {VARIANT_TRIES} variants of {} passed generate's filters; try another --seed", scene.display())
}

/// The further frames of the targeted-sampling comparison, `target_frames − 1` of them (the
/// sequence's own frame is the first): the middle frames of `--target-scene`'s scenes in turn,
/// else of the studied scene's variants after the sequence's, each scene's variants in order,
/// those that fail the pre-render filters skipped. Each comes with its scene's name and variant.
fn other_frames(
    options: &StudyOptions,
    sequence: &Sequence,
    progress: &mut Progress,
) -> Result<Vec<(String, u32, Scene)>> {
    let wanted = options.target_frames as usize - 1;
    let mut sources: Vec<(&BaseScene, u32)> = if sequence.target_scenes.is_empty() {
        vec![(&sequence.base, sequence.variant + 1)]
    } else {
        sequence.target_scenes.iter().map(|base| (base, 0)).collect()
    };
    let (count, most_tries) = (sources.len(), wanted + VARIANT_TRIES as usize * sources.len());
    let mut frames = Vec::new();
    for tries in 0.. {
        if frames.len() == wanted {
            break;
        }
        ensure!(
            tries < most_tries,
            "only {} of {wanted} further variants passed the pre-render filters; lower --target-frames",
            frames.len()
        );
        let (base, next) = &mut sources[tries % count];
        let (name, v) = (&base.scene.name, *next);
        *next += 1;
        let planned = Planned::new(0, name, sequence.recipe.seed, v);
        match variant::draw(base, &sequence.recipe, planned.seed) {
            Ok(drawn) => frames.push((name.clone(), v, drawn.frame_scene(MIDDLE))),
            Err(rejection) => {
                progress.say(&format!("{name} variant {v} was rejected ({}); trying the next", rejection.reason))
            }
        }
    }
    Ok(frames)
}

/// The high-spp reference of a frame: passes of at most [`REFERENCE_PASS_SPP`] spp, two at the
/// least, averaged; the two halves of the passes compared give its own error.
pub struct Reference {
    /// Linear RGB.
    pub linear: Vec<[f32; 3]>,
    /// The estimated display RMS error of the reference itself ([`targeted_render::estimated_error`]).
    pub own_error: Option<f64>,
    pub seconds: f64,
    pub passes: u32,
}

impl Reference {
    fn render(renderer: &mut dyn Renderer, scene: &Scene, spp: u32, progress: &mut Progress) -> Result<Reference> {
        let passes = spp.div_ceil(REFERENCE_PASS_SPP).max(2);
        let n = scene.camera.resolution.0 as usize * scene.camera.resolution.1 as usize;
        // The spp-weighted sums of the even and the odd passes.
        let mut halves = [vec![0.0f64; n * 3], vec![0.0f64; n * 3]];
        let (mut half_spp, mut seconds) = ([0u32; 2], 0.0);
        for pass in 0..passes {
            let pass_spp = spp / passes + u32::from(pass < spp % passes);
            progress.say(&format!("reference pass {}/{passes}: {pass_spp} spp", pass + 1));
            let color = ColorPass { spp: pass_spp, seed: REFERENCE_SEED + pass };
            let rendered = renderer.render(scene, Request { color: Some(color), ..Request::default() })?;
            seconds += rendered.seconds.color.unwrap_or(0.0);
            let pixels = rendered.buffers.color.context("the worker returned no colour")?;
            let half = pass as usize % 2;
            for (s, v) in halves[half].iter_mut().zip(pixels.iter().flatten()) {
                *s += f64::from(*v) * f64::from(pass_spp);
            }
            half_spp[half] += pass_spp;
        }
        let mean = |sums: &[f64], count: u32| -> Vec<[f32; 3]> {
            let count = f64::from(count.max(1));
            sums.chunks_exact(3)
                .map(|c| [(c[0] / count) as f32, (c[1] / count) as f32, (c[2] / count) as f32])
                .collect()
        };
        let both: Vec<f64> = halves[0].iter().zip(&halves[1]).map(|(a, b)| a + b).collect();
        let own_error = (half_spp[1] > 0)
            .then(|| targeted_render::estimated_error(&mean(&halves[0], half_spp[0]), &mean(&halves[1], half_spp[1])));
        Ok(Reference { linear: mean(&both, spp), own_error, seconds, passes })
    }

    /// The display RMS error of `color` against the reference, the reference's own error taken
    /// out in quadrature.
    pub fn true_error(&self, color: &[[f32; 3]]) -> f64 {
        let measured = targeted_render::rms_difference(color, &self.linear);
        let own = self.own_error.unwrap_or(0.0);
        (measured * measured - own * own).max(0.0).sqrt()
    }
}

/// One untimed render of every pass, so that the timed ones find their kernels compiled.
fn warm_up(renderer: &mut dyn Renderer, scene: &Scene) -> Result<()> {
    let denoise = Some(Denoise { quality: DENOISE_QUALITY, keep_noisy: true });
    let color = Some(ColorPass { spp: 1, seed: 0 });
    renderer.render(scene, Request { color, auxiliary: true, denoise, ..Request::default() })?;
    renderer.render(scene, Request { auxiliary: true, ..Request::default() })?;
    Ok(())
}

/// Times the exact motion from the middle frame to both keys (what aux-mv reads), computed
/// from the sequence's depth and id buffers as `quintet generate` computes it.
fn time_motion(quintuplet: &Quintuplet, poses: &[variant::FramePose], (w, h): (u32, u32)) -> Result<f64> {
    let cameras: Vec<CameraModel> = poses
        .iter()
        .map(|p| CameraModel::look_at(p.camera.position, p.camera.look_at, p.camera.up, p.camera.fov_x_deg, w, h))
        .collect::<Result<_>>()?;
    let geometry = |i: usize| FrameGeometry {
        camera: cameras[i],
        depth: quintuplet.frame(i).depth.data(),
        id: &quintuplet.frame(i).id,
        object_to_world: &poses[i].object_to_world,
    };
    let start = Instant::now();
    for key in KEYS {
        motion::flow(&geometry(MIDDLE), &geometry(key))?;
    }
    Ok(start.elapsed().as_secs_f64())
}

/// Linear RGB pixels as a display image (the fixed tonemapping operator).
fn display(pixels: &[[f32; 3]], w: u32, h: u32) -> Result<Image> {
    let linear = Image::from_vec(w as usize, h as usize, 3, pixels.iter().flatten().copied().collect())?;
    Ok(aces_srgb(&linear))
}

/// Every metric, refusing NaN.
fn score(reference: &Image, test: &Image) -> Result<Metrics> {
    let metrics = Metrics::compute(reference, test)?;
    ensure!(
        [metrics.psnr, metrics.ssim, metrics.flip, metrics.smape].iter().all(|v| !v.is_nan()),
        "a metric is NaN: {metrics:?}"
    );
    Ok(metrics)
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    match values.len() {
        0 => 0.0,
        n if n % 2 == 1 => values[n / 2],
        n => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

struct StudyJson<'a> {
    options: &'a StudyOptions,
    scene_path: &'a Path,
    scene_name: &'a str,
    renderer: Value,
    /// The sequence's sample id, its variant seed and camera path.
    sample_id: &'a str,
    variant_seed: u64,
    camera_path: &'a str,
    reference_seconds: f64,
    passes: u32,
    spp: &'a [SppRow],
    auxiliary_seconds: f64,
    aux_times: &'a [f64],
    resolutions: &'a [ResolutionRow],
    methods: &'a [MethodRow],
    sequence_seconds: &'a [f64],
    targeted: Option<&'a targeted::TargetedStudy>,
    wall_seconds: f64,
}

fn study_json(s: StudyJson) -> Value {
    let o = s.options;
    let spp: Vec<Value> = s
        .spp
        .iter()
        .map(|r| {
            json!({
                "spp": r.spp,
                "option": if r.denoised { "denoised" } else { "noisy" },
                "seconds": r.seconds,
                "color_seconds": r.color_seconds,
                "auxiliary_seconds": r.auxiliary_seconds,
                "denoise_seconds": r.denoise_seconds,
                "load_seconds": r.load_seconds,
                "metrics": metrics_json(&r.metrics),
            })
        })
        .collect();
    let full_render: Vec<Value> = s
        .spp
        .iter()
        .filter(|r| r.denoised)
        .map(|r| {
            let full = r.color_seconds + s.auxiliary_seconds + r.denoise_seconds;
            json!({"spp": r.spp, "full_render_seconds": full, "auxiliary_share": s.auxiliary_seconds / full.max(1e-12)})
        })
        .collect();
    let resolutions: Vec<Value> = s
        .resolutions
        .iter()
        .map(|r| {
            json!({
                "width": r.width, "height": r.height, "pixels": r.width * r.height, "spp": r.spp,
                "color_seconds": r.color_seconds, "auxiliary_seconds": r.auxiliary_seconds,
                "denoise_seconds": r.denoise_seconds, "load_seconds": r.load_seconds,
            })
        })
        .collect();
    let methods: Vec<Value> = s
        .methods
        .iter()
        .map(|m| {
            json!({
                "method": m.method.name(),
                "metrics": metrics_json(&m.metrics),
                "metrics_vs_rendered": metrics_json(&m.metrics_vs_rendered),
                "seconds": m.seconds(),
                "method_seconds": m.method_seconds,
                "auxiliary_seconds": m.auxiliary_seconds,
                "motion_seconds": m.motion_seconds,
            })
        })
        .collect();
    json!({
        "format": "quintet-study/1",
        "generator": {"name": "quintet", "version": env!("CARGO_PKG_VERSION")},
        "machine": machine_info(),
        "date": today(),
        "renderer": s.renderer,
        "tonemap": TONEMAP_NAME,
        "wall_seconds": s.wall_seconds,
        "scene": {"path": s.scene_path.display().to_string(), "name": s.scene_name},
        "settings": {
            "resolution": [o.resolution.0, o.resolution.1],
            "spp": o.spp,
            "reference_spp": o.reference_spp,
            "resolutions": o.resolutions.iter().map(|&(w, h)| [w, h]).collect::<Vec<_>>(),
            "sequence_spp": o.sequence_spp,
            "aux_repeats": o.aux_repeats,
            "seed": o.seed,
            "denoise_quality": DENOISE_QUALITY,
        },
        "frame": {
            "what": "the middle frame (2) of a sequence drawn as `quintet generate` draws a variant \
                     (quick recipe, the study's resolution, spp and seed)",
            "sample": s.sample_id,
            "variant_seed": s.variant_seed,
            "camera_path": s.camera_path,
        },
        "timing": "seconds as the worker measured each pass, the scene build (load) excluded and \
                   recorded apart; every configuration rendered once untimed first (kernel compilation)",
        "reference": {"spp": o.reference_spp, "passes": s.passes, "color_seconds": s.reference_seconds},
        "spp_sweep": spp,
        "auxiliary": {
            "seconds_median": s.auxiliary_seconds,
            "seconds": s.aux_times,
            "against_full_render": full_render,
        },
        "resolution_sweep": resolutions,
        "interpolation": {
            "keys": KEYS,
            "frame": MIDDLE,
            "key_frame_spp": o.sequence_spp,
            "sequence_seconds_per_frame": s.sequence_seconds,
            "cost": "method seconds, plus the middle frame's auxiliary buffers for aux-mv and aux-flow, \
                     plus the exact motion to the keys for aux-mv; the key frames are not counted",
            "methods": methods,
        },
        "targeted_sampling": s.targeted.map(targeted::to_json),
    })
}

/// `nproc`, the CPU model and the OS, for the record.
fn machine_info() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find_map(|l| l.strip_prefix("model name").map(|r| r.trim_start_matches([' ', '\t', ':']).to_string()))
        })
        .unwrap_or_else(|| "unknown".to_string());
    json!({
        "nproc": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "cpu": cpu,
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
    })
}

/// Today's date (UTC) as YYYY-MM-DD.
fn today() -> String {
    let days =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() / 86_400) as i64;
    civil_date(days)
}

/// The proleptic Gregorian date `days` after 1970-01-01 (Howard Hinnant's algorithm).
fn civil_date(days: i64) -> String {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}")
}

/// `study.json`, the CSV tables, the reference as PNG, and the plots.
fn write_outputs(out: &Path, study: &Study, reference: &Image) -> Result<()> {
    let write = |name: &str, text: String| -> Result<()> {
        let path = out.join(name);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
    };
    write("study.json", serde_json::to_string_pretty(&study.json)? + "\n")?;
    write("spp.csv", spp_csv(&study.spp))?;
    write("resolution.csv", resolution_csv(&study.resolutions))?;
    write("methods.csv", methods_csv(&study.methods))?;
    save_display(&out.join("reference.png"), reference)?;
    plot::write_png(
        &out.join("error_vs_seconds.png"),
        &format!("Error against render seconds per frame (reference {} spp)", study.json["reference"]["spp"]),
        &error_panels(study),
        (1400, 560),
    )?;
    plot::write_png(
        &out.join("seconds_vs_resolution.png"),
        "Seconds against resolution",
        &[resolution_panel(study)],
        (800, 560),
    )?;
    if let Some(t) = &study.targeted {
        write("targeted.csv", targeted::rounds_csv(t))?;
        write("fixed.csv", targeted::fixed_csv(t))?;
        plot::write_png(
            &out.join("estimate_vs_truth.png"),
            "Targeted sampling: the estimated error against the true error",
            &[targeted::estimate_panel(t)],
            (800, 640),
        )?;
    }
    Ok(())
}

fn save_display(path: &Path, image: &Image) -> Result<()> {
    let bytes: Vec<u8> = image.data().iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect();
    let png = image::RgbImage::from_raw(image.width() as u32, image.height() as u32, bytes)
        .context("the image has the wrong size")?;
    png.save(path).with_context(|| format!("cannot write {}", path.display()))
}

/// `spp.csv`: one row per (spp, option).
pub fn spp_csv(rows: &[SppRow]) -> String {
    let mut text = String::from(
        "spp,option,seconds,color_seconds,auxiliary_seconds,denoise_seconds,load_seconds,psnr,ssim,flip,smape\n",
    );
    for r in rows {
        let m = &r.metrics;
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.spp,
            if r.denoised { "denoised" } else { "noisy" },
            cell(r.seconds),
            cell(r.color_seconds),
            cell(r.auxiliary_seconds),
            cell(r.denoise_seconds),
            cell(r.load_seconds),
            cell(m.psnr),
            cell(m.ssim),
            cell(m.flip),
            cell(m.smape)
        );
    }
    text
}

/// `resolution.csv`: one row per resolution.
pub fn resolution_csv(rows: &[ResolutionRow]) -> String {
    let mut text =
        String::from("width,height,pixels,spp,color_seconds,auxiliary_seconds,denoise_seconds,load_seconds\n");
    for r in rows {
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{},{}",
            r.width,
            r.height,
            r.width * r.height,
            r.spp,
            cell(r.color_seconds),
            cell(r.auxiliary_seconds),
            cell(r.denoise_seconds),
            cell(r.load_seconds)
        );
    }
    text
}

/// `methods.csv`: one row per interpolation method.
pub fn methods_csv(rows: &[MethodRow]) -> String {
    let mut text = String::from(
        "method,seconds,method_seconds,auxiliary_seconds,motion_seconds,psnr,ssim,flip,smape,\
         psnr_vs_rendered,ssim_vs_rendered,flip_vs_rendered,smape_vs_rendered\n",
    );
    for r in rows {
        let (m, v) = (&r.metrics, &r.metrics_vs_rendered);
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.method.name(),
            cell(r.seconds()),
            cell(r.method_seconds),
            cell(r.auxiliary_seconds),
            cell(r.motion_seconds),
            cell(m.psnr),
            cell(m.ssim),
            cell(m.flip),
            cell(m.smape),
            cell(v.psnr),
            cell(v.ssim),
            cell(v.flip),
            cell(v.smape)
        );
    }
    text
}

/// The two panels of `error_vs_seconds.png`: PSNR and ꟻLIP against seconds, one curve per
/// option, the methods as markers.
pub fn error_panels(study: &Study) -> Vec<plot::Panel> {
    let metric_panel = |title: &str, y_title: &str, log_y: bool, legend, value: fn(&Metrics) -> f64| {
        let curve = |denoised: bool, label: &str| {
            let rows: Vec<&SppRow> = study.spp.iter().filter(|r| r.denoised == denoised).collect();
            plot::Curve {
                label: label.to_string(),
                points: rows.iter().map(|r| (r.seconds, value(&r.metrics))).collect(),
                point_labels: rows.iter().map(|r| r.spp.to_string()).collect(),
            }
        };
        let curves = vec![curve(false, "noisy (label: spp)"), curve(true, "denoised (label: spp)")];
        let markers: Vec<plot::Marker> = study
            .methods
            .iter()
            .map(|m| plot::Marker { label: format!("interp {}", m.method), x: m.seconds(), y: value(&m.metrics) })
            .collect();
        let xs = curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)).chain(markers.iter().map(|m| m.x));
        let ys = curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)).chain(markers.iter().map(|m| m.y));
        plot::Panel {
            title: title.to_string(),
            x: axis("seconds per frame", plot::spans_decades(xs)),
            y: axis(y_title, log_y && plot::spans_decades(ys)),
            curves,
            markers,
            legend,
        }
    };
    vec![
        metric_panel("PSNR (higher is better)", "PSNR (dB)", false, SeriesLabelPosition::LowerRight, |m| m.psnr),
        metric_panel("FLIP (lower is better)", "FLIP", true, SeriesLabelPosition::UpperRight, |m| m.flip),
    ]
}

/// An axis titled `title`, "(log)" added when it is logarithmic.
fn axis(title: &str, log: bool) -> plot::Axis {
    plot::Axis { title: if log { format!("{title} (log)") } else { title.to_string() }, log }
}

/// The panel of `seconds_vs_resolution.png`.
pub fn resolution_panel(study: &Study) -> plot::Panel {
    let curve = |label: &str, value: fn(&ResolutionRow) -> f64, labelled: bool| plot::Curve {
        label: label.to_string(),
        points: study.resolutions.iter().map(|r| (f64::from(r.width * r.height), value(r))).collect(),
        point_labels: if labelled {
            study.resolutions.iter().map(|r| format!("{}x{}", r.width, r.height)).collect()
        } else {
            Vec::new()
        },
    };
    let spp = study.resolutions.first().map_or(0, |r| r.spp);
    let curves = vec![
        curve(&format!("colour, {spp} spp (label: resolution)"), |r| r.color_seconds, true),
        curve("auxiliary buffers", |r| r.auxiliary_seconds, false),
        curve("denoising (OIDN)", |r| r.denoise_seconds, false),
    ];
    let xs = study.resolutions.iter().map(|r| f64::from(r.width * r.height));
    let ys = curves.iter().flat_map(|c| c.points.iter().map(|p| p.1));
    plot::Panel {
        title: format!("colour at {spp} spp, auxiliary buffers, denoising"),
        x: axis("pixels", plot::spans_decades(xs)),
        y: axis("seconds", plot::spans_decades(ys)),
        curves,
        markers: Vec::new(),
        legend: SeriesLabelPosition::UpperLeft,
    }
}

/// The study in a few lines, for the terminal.
pub fn summary(study: &Study) -> String {
    let mut text = String::from("spp   option    seconds   PSNR dB   FLIP\n");
    for r in &study.spp {
        let _ = writeln!(
            text,
            "{:<5} {:<9} {:>8.3} {:>9} {:>7.4}",
            r.spp,
            if r.denoised { "denoised" } else { "noisy" },
            r.seconds,
            format_psnr(r.metrics.psnr),
            r.metrics.flip
        );
    }
    let _ = writeln!(text, "auxiliary buffers alone: {:.3} s (median)", study.auxiliary_seconds);
    text.push_str("pixels     colour s  aux s   denoise s\n");
    for r in &study.resolutions {
        let _ = writeln!(
            text,
            "{:<10} {:>8.3} {:>7.3} {:>9.3}",
            format!("{}x{}", r.width, r.height),
            r.color_seconds,
            r.auxiliary_seconds,
            r.denoise_seconds
        );
    }
    text.push_str("method      seconds   PSNR dB   FLIP    (against the reference)\n");
    for m in &study.methods {
        let _ = writeln!(
            text,
            "{:<11} {:>7.3} {:>9} {:>7.4}",
            m.method.name(),
            m.seconds(),
            format_psnr(m.metrics.psnr),
            m.metrics.flip
        );
    }
    if let Some(t) = &study.targeted {
        text.push_str(&targeted::summary(t));
    }
    let _ = writeln!(text, "wall time {:.1} s", study.wall_seconds);
    text
}

fn format_psnr(psnr: f64) -> String {
    if psnr.is_infinite() {
        "inf".to_string()
    } else {
        format!("{psnr:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_are_civil() {
        assert_eq!(civil_date(0), "1970-01-01");
        assert_eq!(civil_date(19_782), "2024-02-29");
        assert_eq!(civil_date(20_000), "2024-10-04");
    }

    #[test]
    fn cells_and_medians() {
        assert_eq!(cell(f64::INFINITY), "inf");
        assert_eq!(cell(1.5), "1.500000");
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0]), 2.5);
    }

    #[test]
    fn options_are_checked() {
        let mut options = StudyOptions::new("s".into(), "o".into());
        assert!(options.validate().is_ok());
        options.reference_spp = 1024;
        assert!(options.validate().unwrap_err().to_string().contains("must exceed"));
        options.spp.clear();
        assert!(options.validate().is_err());
    }

    #[test]
    fn infinite_psnr_is_written_as_inf() {
        let perfect = Metrics { psnr: f64::INFINITY, ssim: 1.0, smape: 0.0, flip: 0.0 };
        let row = SppRow {
            spp: 1,
            denoised: false,
            seconds: 0.1,
            color_seconds: 0.1,
            auxiliary_seconds: 0.0,
            denoise_seconds: 0.0,
            load_seconds: 0.0,
            metrics: perfect,
        };
        let csv = spp_csv(&[row]);
        assert!(csv.lines().nth(1).unwrap().contains(",inf,"), "{csv}");
        assert_eq!(metrics_json(&perfect)["psnr"], "inf");
    }
}
