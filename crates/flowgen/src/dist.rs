//! The random draws of the algorithm: the per-sample generator and the distributions it samples.
//!
//! Everything is drawn from one ChaCha8 stream per sample, keyed by (seed, index), so a sample
//! never depends on other samples, threads or time.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The random stream of one sample.
pub type SampleRng = ChaCha8Rng;

/// The stream of sample `index` of the data set with seed `seed`.
pub fn sample_rng(seed: u64, index: u64) -> SampleRng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&index.to_le_bytes());
    key[16..24].copy_from_slice(b"flowgen1");
    ChaCha8Rng::from_seed(key)
}

/// Uniform on `[lo, hi)`.
pub fn uniform(rng: &mut SampleRng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Standard normal, by the Box–Muller transform.
pub fn normal(rng: &mut SampleRng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Gamma(shape, scale), by Marsaglia and Tsang's method (boosted for shape < 1).
pub fn gamma(rng: &mut SampleRng, shape: f64, scale: f64) -> f64 {
    if shape < 1.0 {
        let u = 1.0 - rng.random::<f64>();
        return gamma(rng, shape + 1.0, scale) * u.powf(1.0 / shape);
    }
    let d = shape - 1.0 / 3.0;
    let c = 1.0 / (9.0 * d).sqrt();
    loop {
        let x = normal(rng);
        let v = (1.0 + c * x).powi(3);
        if v <= 0.0 {
            continue;
        }
        let u = 1.0 - rng.random::<f64>();
        if u.ln() < 0.5 * x * x + d - d * v + d * v.ln() {
            return d * v * scale;
        }
    }
}

/// A uniformly random direction, as a unit vector.
pub fn direction(rng: &mut SampleRng) -> [f64; 2] {
    let angle = uniform(rng, 0.0, std::f64::consts::TAU);
    [angle.cos(), angle.sin()]
}

/// Uniform on the integers `min..=max`.
pub fn int(rng: &mut SampleRng, min: u32, max: u32) -> u32 {
    rng.random_range(min..=max)
}

/// Uniform index into a collection of `len > 0` items.
pub fn index(rng: &mut SampleRng, len: usize) -> usize {
    rng.random_range(0..len)
}

/// True with probability `p`.
pub fn bernoulli(rng: &mut SampleRng, p: f64) -> bool {
    rng.random::<f64>() < p
}
