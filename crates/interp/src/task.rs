//! The three evaluation settings of `quintet eval`: what a method may read, and which frames
//! it produces.
//!
//! The field scores frame synthesis under different inputs, so one number per method is only
//! comparable within a task: interpolation with the target frame's G-buffers, interpolation
//! from the key frames and their engine motion vectors alone (frame generation in games), and
//! extrapolation of the next frame.

use crate::eval::Frames;
use crate::methods::Method;

/// An evaluation setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Task {
    /// In-between frames from key frames 0 and 4 and the in-between frame's own auxiliary
    /// buffers (G-buffers and motion).
    #[default]
    Interpolate,
    /// In-between frames from key frames 0 and 4 and what they carry (colour, G-buffers, their
    /// motion vectors) only: nothing of the in-between frame.
    KeyMv,
    /// Frame 4 from frames 0–3 and frame 4's auxiliary buffers (never its colour).
    Extrapolate,
}

impl Task {
    /// The name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Task::Interpolate => "interpolate",
            Task::KeyMv => "key-mv",
            Task::Extrapolate => "extrapolate",
        }
    }

    /// The methods that fit the task, cheapest first.
    pub fn methods(self) -> &'static [Method] {
        match self {
            Task::Interpolate => &Method::ALL,
            Task::KeyMv => &[Method::Blend, Method::ColorFlow, Method::KeyMvWarp],
            Task::Extrapolate => &[Method::Repeat, Method::MvExtrapolate, Method::AuxMvNext],
        }
    }

    /// The frames whose colour the methods may read (`report.json`'s `keys`).
    pub fn keys(self) -> Vec<usize> {
        match self {
            Task::Interpolate | Task::KeyMv => vec![0, 4],
            Task::Extrapolate => vec![0, 1, 2, 3],
        }
    }

    /// The frames scored; `--frames` picks them for the interpolation tasks, extrapolation
    /// always predicts frame 4.
    pub fn frames(self, frames: Frames) -> Vec<usize> {
        match self {
            Task::Interpolate | Task::KeyMv => frames.indices(),
            Task::Extrapolate => vec![4],
        }
    }

    /// The two frames the methods take the scored frame's colour from: the keys, or frames 2
    /// and 3 before the extrapolated frame 4. The pictures show them in their top row, and a
    /// pixel is reliable when its motion to both carries the colour ([`crate::regions`]).
    pub fn sources(self) -> [usize; 2] {
        match self {
            Task::Interpolate | Task::KeyMv => [0, 4],
            Task::Extrapolate => [2, 3],
        }
    }

    /// The PSNR ordering the methods are expected to show, best first.
    pub fn expected_ordering(self) -> [Method; 3] {
        match self {
            Task::Interpolate => [Method::AuxMv, Method::ColorFlow, Method::Blend],
            Task::KeyMv => [Method::KeyMvWarp, Method::ColorFlow, Method::Blend],
            Task::Extrapolate => [Method::AuxMvNext, Method::MvExtrapolate, Method::Repeat],
        }
    }
}

impl std::fmt::Display for Task {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
