//! A frame's colour rendered to a target error instead of at a fixed spp.
//!
//! The colour is rendered in rounds on a doubling ladder of spp (8, 16, 32, …: the first round
//! [`FIRST_HALF_SPP`] twice), each round's samples split over two independent halves with their
//! own seeds. A round goes straight to the lowest rung that could meet the target if the error
//! fell as fast as noise does (as 1/√spp): the denoised error falls no faster, so a rung it
//! skips would not have stopped the frame (but for the estimate's own noise). After each round both halves are denoised (when the colour is) and compared in
//! display space, with the tonemapping every metric uses (ACES, sRGB, values 0–1). For two
//! independent estimates of one image the mean squared difference is twice the variance of
//! each, and the whole (both halves: twice the samples) has about half that variance. So half
//! the halves' RMS difference estimates the whole image's remaining RMS error. A frame stops at
//! the first round whose estimate is at most the target, or at the cap; its colour is the
//! whole accumulation, denoised.
//!
//! The estimate sees the noise, not the denoiser's bias (the denoiser blurs both halves
//! alike) nor the renderer's. `quintet study` measures how well it tracks the true error,
//! against a high-spp reference, and what the rounds save against one spp for every frame.

use anyhow::{ensure, Context, Result};
use quintet_interp::tonemap::aces_srgb_value;
use serde::Serialize;

use super::job::CLEAN_GUIDES_SPP;
use super::{ColorPass, Guided, PassSeconds, Renderer, Request};
use crate::frame::FrameBuffers;
use crate::scene::Scene;

/// Samples per pixel of each half in the first round.
pub const FIRST_HALF_SPP: u32 = 4;
/// Pass `p` of a frame is seeded `frame seed + (p + 1) × PASS_SEED_STRIDE` (mod 2³²): an odd
/// stride far from the 7919 between frames' seeds, so that no two passes of a sample share one.
const PASS_SEED_STRIDE: u32 = 0x9E37_79B9;

/// What a frame is rendered to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The display-referred RMS error to reach (0.01 is a PSNR of 40 dB).
    pub error: f64,
    /// The most samples per pixel a frame may take, both halves together (at least 2).
    pub max_spp: u32,
    /// The denoiser's quality preset, when the colour is denoised.
    pub denoise: Option<&'static str>,
    /// Also return the colour before denoising.
    pub keep_noisy: bool,
}

/// What one round left: the frame's samples per pixel so far and the estimate of its error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Round {
    pub spp: u32,
    pub estimated_error: f64,
}

/// A frame rendered to its target.
#[derive(Debug, Clone)]
pub struct Targeted {
    /// The colour (denoised when the target says so, the noisy one too when kept) and the
    /// auxiliary buffers.
    pub buffers: FrameBuffers,
    /// Every round, the last one's `spp` and `estimated_error` being the frame's.
    pub rounds: Vec<Round>,
    /// All its jobs' seconds summed.
    pub seconds: PassSeconds,
    pub non_finite_pixels: u64,
    /// What the renderer printed.
    pub messages: Vec<String>,
}

impl Targeted {
    pub fn last(&self) -> Round {
        *self.rounds.last().expect("a targeted frame has at least one round")
    }
}

/// The two halves accumulated so far: spp-weighted running means of colour and guides.
#[derive(Debug, Clone)]
pub struct Accumulation {
    pub size: (u32, u32),
    halves: [Guided; 2],
    spp: [u32; 2],
}

impl Accumulation {
    fn new(size: (u32, u32)) -> Accumulation {
        Accumulation { size, halves: Default::default(), spp: [0; 2] }
    }

    /// Adds `image`, rendered at `spp`, to half `half`; non-finite values count as 0 (as the
    /// contract's colour does), and their pixels are returned.
    fn add(&mut self, half: usize, mut image: Guided, spp: u32) -> u64 {
        let mut non_finite = 0;
        for pixel in &mut image.color {
            if !pixel.iter().all(|v| v.is_finite()) {
                non_finite += 1;
                pixel.iter_mut().filter(|v| !v.is_finite()).for_each(|v| *v = 0.0);
            }
        }
        let total = self.spp[half] + spp;
        let weight = spp as f32 / total as f32;
        let target = &mut self.halves[half];
        if target.color.is_empty() {
            *target = image;
        } else {
            blend(target.color.as_flattened_mut(), image.color.as_flattened(), weight);
            blend(target.guides.as_flattened_mut(), image.guides.as_flattened(), weight);
        }
        self.spp[half] = total;
        non_finite
    }

    /// Samples per pixel over both halves.
    pub fn spp(&self) -> u32 {
        self.spp[0] + self.spp[1]
    }

    /// Both halves together: the frame's colour so far, before denoising.
    pub fn whole(&self) -> Guided {
        let mut whole = self.halves[0].clone();
        let weight = self.spp[1] as f32 / self.spp().max(1) as f32;
        blend(whole.color.as_flattened_mut(), self.halves[1].color.as_flattened(), weight);
        blend(whole.guides.as_flattened_mut(), self.halves[1].guides.as_flattened(), weight);
        whole
    }

    /// The whole accumulation as `denoise` would leave it (noisy when it is `None`).
    pub fn finished(&self, renderer: &mut dyn Renderer, denoise: Option<&'static str>) -> Result<Finished> {
        let whole = self.whole();
        let Some(quality) = denoise else {
            return Ok(Finished { color: whole.color, noisy: None, seconds: PassSeconds::default() });
        };
        let clean = self.spp() >= CLEAN_GUIDES_SPP;
        let (mut denoised, seconds) = renderer.denoise(self.size, std::slice::from_ref(&whole), quality, clean)?;
        let color = denoised.pop().context("the denoiser returned no image")?;
        Ok(Finished { color, noisy: Some(whole.color), seconds })
    }
}

/// An accumulation made into the frame's colour.
pub struct Finished {
    pub color: Vec<[f32; 3]>,
    /// The colour before denoising, when it was denoised.
    pub noisy: Option<Vec<[f32; 3]>>,
    pub seconds: PassSeconds,
}

/// `target += (value − target) × weight`, elementwise.
fn blend(target: &mut [f32], values: &[f32], weight: f32) {
    for (t, v) in target.iter_mut().zip(values) {
        *t += (v - *t) * weight;
    }
}

/// The display-referred RMS difference of two linear images, halved: the estimated RMS error
/// of their mean (see the module's header).
pub fn estimated_error(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    rms_difference(a, b) / 2.0
}

/// The RMS difference of two linear images in display space (ACES, sRGB), over every channel.
pub fn rms_difference(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let (a, b) = (a.as_flattened(), b.as_flattened());
    if a.is_empty() {
        return 0.0;
    }
    let sum: f64 = a.iter().zip(b).map(|(x, y)| f64::from(aces_srgb_value(*x) - aces_srgb_value(*y)).powi(2)).sum();
    (sum / a.len() as f64).sqrt()
}

/// Renders `scene`'s colour to `target` and its auxiliary buffers, on `renderer`.
/// `frame_seed` seeds the passes. `observe` sees each round as it ends, with the accumulation
/// (`quintet study` scores it against its reference there); `generate` observes nothing.
pub fn render_to_target(
    renderer: &mut dyn Renderer,
    scene: &Scene,
    target: &Target,
    frame_seed: u32,
    observe: &mut dyn FnMut(&mut dyn Renderer, &Round, &Accumulation) -> Result<()>,
) -> Result<Targeted> {
    ensure!(target.max_spp >= 2, "the most samples per pixel ({}) must be at least 2, one per half", target.max_spp);
    ensure!(
        target.error.is_finite() && target.error > 0.0,
        "the target error ({}) must be a positive number (a display-referred RMS error: 0.01 is 40 dB PSNR)",
        target.error
    );
    let size = scene.camera.resolution;
    let mut accumulation = Accumulation::new(size);
    let mut rounds = Vec::new();
    let mut seconds = PassSeconds::default();
    let (mut aux, mut non_finite_pixels, mut messages) = (None, 0, Vec::new());
    let seed = |pass: u32| frame_seed.wrapping_add((pass + 1).wrapping_mul(PASS_SEED_STRIDE));
    let mut half_spp = FIRST_HALF_SPP.min(target.max_spp / 2);
    while half_spp > 0 {
        let pass = 2 * rounds.len() as u32;
        let request = Request {
            color: Some(ColorPass { spp: half_spp, seed: seed(pass) }),
            auxiliary: aux.is_none(),
            halves: Some([seed(pass), seed(pass + 1)]),
            ..Request::default()
        };
        let rendered = renderer.render(scene, request)?;
        seconds.add(&rendered.seconds);
        messages.extend(rendered.messages);
        if aux.is_none() {
            aux = Some(rendered.buffers);
        }
        let [a, b] = rendered.halves.context("the renderer returned no halves")?;
        non_finite_pixels += accumulation.add(0, a, half_spp) + accumulation.add(1, b, half_spp);
        let estimated_error = estimate(renderer, &accumulation, target.denoise, &mut seconds)?;
        let round = Round { spp: accumulation.spp(), estimated_error };
        rounds.push(round);
        observe(renderer, &round, &accumulation)?;
        if estimated_error <= target.error {
            break;
        }
        half_spp = (next_rung(accumulation.spp(), estimated_error, target) - accumulation.spp()) / 2;
    }
    let finished = accumulation.finished(renderer, target.denoise)?;
    seconds.add(&finished.seconds);
    let mut buffers = aux.context("no round was rendered")?;
    buffers.color = Some(finished.color);
    buffers.noisy = finished.noisy.filter(|_| target.keep_noisy);
    Ok(Targeted { buffers, rounds, seconds, non_finite_pixels, messages })
}

/// The spp of the next round's end: the lowest rung above `spp` on its doubling ladder from
/// which an error falling as 1/√spp from `estimated_error` would meet the target, or the cap.
fn next_rung(spp: u32, estimated_error: f64, target: &Target) -> u32 {
    let needed = f64::from(spp) * (estimated_error / target.error).powi(2);
    let mut rung = u64::from(spp) * 2;
    while (rung as f64) < needed && rung < u64::from(target.max_spp) {
        rung *= 2;
    }
    rung.min(u64::from(target.max_spp)) as u32
}

/// The estimate of the whole accumulation's error: its halves compared after denoising (when
/// the colour is denoised), each half's guides counted clean from [`CLEAN_GUIDES_SPP`].
fn estimate(
    renderer: &mut dyn Renderer,
    accumulation: &Accumulation,
    denoise: Option<&'static str>,
    seconds: &mut PassSeconds,
) -> Result<f64> {
    let [a, b] = &accumulation.halves;
    let Some(quality) = denoise else {
        return Ok(estimated_error(&a.color, &b.color));
    };
    let clean = accumulation.spp[0].min(accumulation.spp[1]) >= CLEAN_GUIDES_SPP;
    let (denoised, s) = renderer.denoise(accumulation.size, &accumulation.halves, quality, clean)?;
    seconds.add(&s);
    let [da, db] = denoised.as_slice() else { anyhow::bail!("the denoiser returned {} images, not 2", denoised.len()) };
    Ok(estimated_error(da, db))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(value: f32, n: usize) -> Guided {
        Guided { color: vec![[value; 3]; n], guides: vec![[value; 6]; n] }
    }

    #[test]
    fn halves_are_spp_weighted_running_means() {
        let mut acc = Accumulation::new((2, 1));
        acc.add(0, image(1.0, 2), 4);
        acc.add(0, image(4.0, 2), 8); // (1·4 + 4·8) / 12 = 3
        acc.add(1, image(0.0, 2), 12);
        assert_eq!(acc.spp(), 24);
        assert!((acc.halves[0].color[0][0] - 3.0).abs() < 1e-6);
        assert!((acc.whole().color[1][2] - 1.5).abs() < 1e-6);
        assert!((acc.whole().guides[0][5] - 1.5).abs() < 1e-6);
    }

    #[test]
    fn a_round_skips_the_rungs_that_noise_alone_could_not_reach() {
        let target = Target { error: 0.01, max_spp: 1024, denoise: None, keep_noisy: false };
        assert_eq!(next_rung(8, 0.0101, &target), 16, "just above: the next rung");
        assert_eq!(next_rung(8, 0.0148, &target), 32, "needs 17.5 spp at least");
        assert_eq!(next_rung(8, 0.2, &target), 1024, "capped");
        assert_eq!(next_rung(768, 0.02, &target), 1024, "capped off the ladder");
        assert_eq!(next_rung(1024, 0.02, &target), 1024, "at the cap: no further round");
        assert_eq!(next_rung(8, f64::INFINITY, &target), 1024);
    }

    #[test]
    fn non_finite_values_count_as_zero() {
        let mut acc = Accumulation::new((2, 1));
        let mut bad = image(1.0, 2);
        bad.color[1] = [f32::NAN, 1.0, f32::INFINITY];
        assert_eq!(acc.add(0, bad, 4), 1);
        assert_eq!(acc.halves[0].color[1], [0.0, 1.0, 0.0]);
    }

    #[test]
    fn the_estimate_is_half_the_display_rms_difference() {
        assert_eq!(estimated_error(&[[0.5; 3]], &[[0.5; 3]]), 0.0);
        let (a, b) = (vec![[1.0f32; 3]; 4], vec![[0.0f32; 3]; 4]);
        let expected = f64::from(aces_srgb_value(1.0)) / 2.0;
        assert!((estimated_error(&a, &b) - expected).abs() < 1e-9);
        // Infinite and NaN values are tonemapped like every metric's: no NaN comes out.
        assert!(estimated_error(&[[f32::NAN, f32::INFINITY, 0.0]], &[[0.0; 3]]).is_finite());
        assert_eq!(estimated_error(&[], &[]), 0.0);
    }

    /// Independent noise of variance σ² in each half: the estimate is about the RMS error of
    /// their mean (σ/√2 in display space, where the tonemap is nearly linear at small values).
    #[test]
    fn the_estimate_tracks_the_error_of_the_mean() {
        let n = 20_000;
        let mut state = 12345u64;
        let mut noise = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) as f32 * 0.02
        };
        let truth = 0.2f32;
        let a: Vec<[f32; 3]> = (0..n).map(|_| [truth + noise(); 3]).collect();
        let b: Vec<[f32; 3]> = (0..n).map(|_| [truth + noise(); 3]).collect();
        let mean: Vec<[f32; 3]> = a.iter().zip(&b).map(|(x, y)| [0.5 * (x[0] + y[0]); 3]).collect();
        let error = rms_difference(&mean, &vec![[truth; 3]; n]);
        let ratio = estimated_error(&a, &b) / error;
        assert!((ratio - 1.0).abs() < 0.05, "estimate / error = {ratio}");
    }
}
