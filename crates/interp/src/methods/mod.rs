//! Interpolation methods: frame K's colour from two key frames (and frame K's own buffers).
//!
//! Cheapest first: [`Method::Blend`], [`Method::ColorFlow`], [`Method::AuxMv`],
//! [`Method::AuxFlow`]. Every method is deterministic, runs on the rayon pool, and reports its
//! wall time.

mod aux;
mod aux_blend;
mod blend;
mod color_flow;
mod features;
mod mid_warp;

use std::time::Instant;

use anyhow::{ensure, Result};
use serde::Serialize;

use crate::image::Image;
use crate::quintuplet::{Quintuplet, FRAME_COUNT};

/// An interpolation method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Time-weighted average of the key frames (the plain average at the midpoint).
    Blend,
    /// Optical flow estimated from the key frames' colour alone, projected to frame K.
    ColorFlow,
    /// Frame K's rendered motion to the keys, blended by auxiliary-buffer agreement.
    AuxMv,
    /// Like aux-mv, with the motion estimated from the auxiliary buffers instead.
    AuxFlow,
}

impl Method {
    /// Every method, cheapest first.
    pub const ALL: [Method; 4] = [Method::Blend, Method::ColorFlow, Method::AuxMv, Method::AuxFlow];

    /// The method's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Blend => "blend",
            Method::ColorFlow => "color-flow",
            Method::AuxMv => "aux-mv",
            Method::AuxFlow => "aux-flow",
        }
    }

    /// Interpolates frame `k` of `quintuplet` from the key frames `keys`; returns the linear
    /// colour and the wall time in seconds of the interpolation itself.
    pub fn run(self, quintuplet: &Quintuplet, keys: [usize; 2], k: usize) -> Result<(Image, f64)> {
        let t = time_between(keys, k)?;
        let inputs = Inputs { quintuplet, keys, k, t };
        let start = Instant::now();
        let color = match self {
            Method::Blend => blend::run(&inputs),
            Method::ColorFlow => color_flow::run(&inputs),
            Method::AuxMv => aux::run_rendered(&inputs)?,
            Method::AuxFlow => aux::run_estimated(&inputs),
        };
        Ok((color, start.elapsed().as_secs_f64()))
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What every method gets: the frames, which are keys, which is wanted, and when it lies.
struct Inputs<'a> {
    quintuplet: &'a Quintuplet,
    keys: [usize; 2],
    k: usize,
    /// Position of frame K between key a (0) and key b (1).
    t: f32,
}

/// `t` of frame `k` between `keys`; fails unless all are frames and `k` lies strictly between.
fn time_between(keys: [usize; 2], k: usize) -> Result<f32> {
    let [a, b] = keys;
    ensure!(
        a < FRAME_COUNT && b < FRAME_COUNT && k < FRAME_COUNT,
        "frames are numbered 0..{FRAME_COUNT}, got keys {a},{b} and frame {k}"
    );
    ensure!(a.min(b) < k && k < a.max(b), "frame {k} must lie strictly between the key frames {a} and {b}");
    Ok((k as f32 - a as f32) / (b as f32 - a as f32))
}

#[cfg(test)]
mod tests {
    use super::time_between;

    #[test]
    fn time_is_the_fraction_between_keys() {
        assert_eq!(time_between([0, 4], 1).unwrap(), 0.25);
        assert_eq!(time_between([4, 0], 1).unwrap(), 0.75);
        assert!(time_between([0, 4], 4).unwrap_err().to_string().contains("strictly between"));
        assert!(time_between([0, 5], 2).is_err());
    }
}
