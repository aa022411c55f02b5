//! Frame synthesis methods: frame K's colour from two key frames (and frame K's own buffers),
//! or, extrapolating, from the two frames before K (and frame K's buffers).
//!
//! Interpolation, cheapest first: [`Method::Blend`], [`Method::ColorFlow`], [`Method::AuxMv`],
//! [`Method::AuxFlow`] ([`Method::ALL`]); from the keys' motion vectors only:
//! [`Method::KeyMvWarp`]; extrapolation: [`Method::Repeat`], [`Method::MvExtrapolate`],
//! [`Method::AuxMvNext`]. Which fit which evaluation is [`crate::task::Task::methods`]. Every
//! method is deterministic, runs on the rayon pool, and reports its wall time.

mod aux;
mod aux_blend;
mod aux_next;
mod blend;
mod color_flow;
mod features;
mod key_mv;
mod mid_warp;
mod mv_extrapolate;
mod repeat;

use std::time::Instant;

use anyhow::{ensure, Result};
use serde::Serialize;

use crate::image::Image;
use crate::quintuplet::{Quintuplet, FRAME_COUNT};

/// A frame synthesis method.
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
    /// Like color-flow, with the keys' rendered motion to each other instead of estimated flow.
    KeyMvWarp,
    /// Extrapolation: frame K−1 as it is.
    Repeat,
    /// Extrapolation: frame K−1 forward-splatted along its motion from K−2, continued.
    MvExtrapolate,
    /// Extrapolation: frame K's rendered motion to K−1 and K−2, blended by aux agreement.
    AuxMvNext,
}

impl Method {
    /// Every interpolation method (the `interpolate` task's), cheapest first.
    pub const ALL: [Method; 4] = [Method::Blend, Method::ColorFlow, Method::AuxMv, Method::AuxFlow];

    /// Every method of every task, the report order: interpolation cheapest first, then
    /// key-mv-warp, then extrapolation cheapest first.
    pub const EVERY: [Method; 8] = [
        Method::Blend,
        Method::ColorFlow,
        Method::AuxMv,
        Method::AuxFlow,
        Method::KeyMvWarp,
        Method::Repeat,
        Method::MvExtrapolate,
        Method::AuxMvNext,
    ];

    /// The method's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Blend => "blend",
            Method::ColorFlow => "color-flow",
            Method::AuxMv => "aux-mv",
            Method::AuxFlow => "aux-flow",
            Method::KeyMvWarp => "key-mv-warp",
            Method::Repeat => "repeat",
            Method::MvExtrapolate => "mv-extrapolate",
            Method::AuxMvNext => "aux-mv-next",
        }
    }

    /// Whether the method predicts frame K from the two frames before it rather than from keys
    /// on both sides.
    pub fn extrapolates(self) -> bool {
        matches!(self, Method::Repeat | Method::MvExtrapolate | Method::AuxMvNext)
    }

    /// Interpolates frame `k` of `quintuplet` from the key frames `keys` (extrapolating
    /// methods ignore `keys` and read frames `k - 2` and `k - 1`); returns the linear colour
    /// and the wall time in seconds of the synthesis itself.
    pub fn run(self, quintuplet: &Quintuplet, keys: [usize; 2], k: usize) -> Result<(Image, f64)> {
        let (keys, t) = if self.extrapolates() { (previous_two(k)?, 2.0) } else { (keys, time_between(keys, k)?) };
        let inputs = Inputs { quintuplet, keys, k, t };
        let start = Instant::now();
        let color = match self {
            Method::Blend => blend::run(&inputs),
            Method::ColorFlow => color_flow::run(&inputs),
            Method::AuxMv => aux::run_rendered(&inputs)?,
            Method::AuxFlow => aux::run_estimated(&inputs),
            Method::KeyMvWarp => key_mv::run(&inputs)?,
            Method::Repeat => repeat::run(&inputs),
            Method::MvExtrapolate => mv_extrapolate::run(&inputs)?,
            Method::AuxMvNext => aux_next::run(&inputs)?,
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
    /// Position of frame K between key a (0) and key b (1); 2 when extrapolating.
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

/// Frames `k - 2` and `k - 1`, what an extrapolating method reads besides frame K's buffers.
fn previous_two(k: usize) -> Result<[usize; 2]> {
    ensure!(
        (2..FRAME_COUNT).contains(&k),
        "extrapolation predicts frame 2..{FRAME_COUNT} from the two before it, got {k}"
    );
    Ok([k - 2, k - 1])
}

#[cfg(test)]
mod tests {
    use super::{previous_two, time_between};

    #[test]
    fn extrapolation_reads_the_two_frames_before() {
        assert_eq!(previous_two(4).unwrap(), [2, 3]);
        assert!(previous_two(1).is_err() && previous_two(5).is_err());
    }

    #[test]
    fn time_is_the_fraction_between_keys() {
        assert_eq!(time_between([0, 4], 1).unwrap(), 0.25);
        assert_eq!(time_between([4, 0], 1).unwrap(), 0.75);
        assert!(time_between([0, 4], 4).unwrap_err().to_string().contains("strictly between"));
        assert!(time_between([0, 5], 2).is_err());
    }
}
