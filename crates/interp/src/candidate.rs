//! What `quintet eval` scores: a built-in interpolation method, or a user's predicted frames.
//!
//! Both give frame K of a sample as display-referred colour, so that the metrics, the table and
//! the pictures treat them alike; only the methods are timed.

use anyhow::Result;

use crate::eval::KEYS;
use crate::image::Image;
use crate::methods::Method;
use crate::predictions::{self, Predictions};
use crate::quintuplet::Quintuplet;
use crate::tonemap::aces_srgb;

/// One row of a report.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Candidate {
    /// A method of [`crate::methods`], run on the key frames [`KEYS`].
    Method(Method),
    /// Frames read from a folder ([`crate::predictions`]).
    Predictions(Predictions),
}

impl Candidate {
    /// The name in reports.
    pub fn name(&self) -> &'static str {
        match self {
            Candidate::Method(method) => method.name(),
            Candidate::Predictions(_) => predictions::NAME,
        }
    }

    /// Frame `k` of the sample `id` (loaded as `quintuplet`) as display-referred RGB, and the
    /// seconds its interpolation took; `None` for predictions, which were made elsewhere.
    pub fn display_frame(&self, quintuplet: &Quintuplet, id: &str, k: usize) -> Result<(Image, Option<f64>)> {
        match self {
            Candidate::Method(method) => {
                let (color, seconds) = method.run(quintuplet, KEYS, k)?;
                Ok((aces_srgb(&color), Some(seconds)))
            }
            Candidate::Predictions(predictions) => {
                Ok((predictions.load(id, k, (quintuplet.width(), quintuplet.height()))?, None))
            }
        }
    }
}

impl From<Method> for Candidate {
    fn from(method: Method) -> Self {
        Candidate::Method(method)
    }
}

impl std::fmt::Display for Candidate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
