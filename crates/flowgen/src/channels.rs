//! The output channels of a sample (the file contract), in one canonical order shared by the
//! EXR writer (which sorts them, as EXR requires) and the stream.

use crate::appearance::PLANE_NAMES;
use crate::compose::Composite;

/// Storage type of a channel in the EXR files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    Half,
    Float,
}

impl Storage {
    /// The value as output: NaN becomes 0 and values past the type's range are clamped (±65504
    /// for half). A last guard: the generator itself produces only finite values. Plain
    /// comparisons and selects, so that loops over it vectorize.
    #[inline(always)]
    pub fn sanitize(self, v: f32) -> f32 {
        let limit = self.limit();
        let clamped = if v < -limit { -limit } else { v };
        let clamped = if clamped > limit { limit } else { clamped };
        if v.is_nan() {
            0.0
        } else {
            clamped
        }
    }

    /// The largest magnitude the type holds.
    pub fn limit(self) -> f32 {
        match self {
            Storage::Half => 65504.0,
            Storage::Float => f32::MAX,
        }
    }
}

/// One output channel: its name, storage type and pixels.
pub struct Channel<'a> {
    pub name: String,
    pub storage: Storage,
    pub pixels: &'a [f32],
}

/// The channels of a composite: per frame (0, t, 1) `I*.R/G/B`, `A*.albedo.R/G/B`, `A*.Z` and,
/// when present, `A*.normal.X/Y/Z`; then `flow_0_to_t.X/Y`, `flow_1_to_t.X/Y` and `mask_t`.
pub fn channels(c: &Composite) -> Vec<Channel<'_>> {
    let mut out = Vec::new();
    for (frame, tag) in c.frames.iter().zip(["0", "t", "1"]) {
        for (plane, name) in frame.iter().zip(PLANE_NAMES) {
            let (name, storage) = match name {
                "R" | "G" | "B" => (format!("I{tag}.{name}"), Storage::Half),
                "Z" => (format!("A{tag}.Z"), Storage::Float),
                _ => (format!("A{tag}.{name}"), Storage::Half),
            };
            out.push(Channel { name, storage, pixels: plane });
        }
    }
    for (flow, tag) in [(&c.flow_0_to_t, "0"), (&c.flow_1_to_t, "1")] {
        out.push(Channel { name: format!("flow_{tag}_to_t.X"), storage: Storage::Float, pixels: &flow.x });
        out.push(Channel { name: format!("flow_{tag}_to_t.Y"), storage: Storage::Float, pixels: &flow.y });
    }
    out.push(Channel { name: "mask_t".into(), storage: Storage::Half, pixels: &c.mask_t });
    out
}

/// The channel names and storage of samples with or without normals, in canonical order.
pub fn layout(has_normals: bool) -> Vec<(String, Storage)> {
    let planes = if has_normals { PLANE_NAMES.len() } else { crate::appearance::PLANES_WITHOUT_NORMALS };
    let composite = Composite {
        size: crate::grid::Size { w: 0, h: 0 },
        frames: std::array::from_fn(|_| vec![Vec::new(); planes]),
        flow_0_to_t: crate::grid::Flow::zeros(0),
        flow_1_to_t: crate::grid::Flow::zeros(0),
        mask_t: Vec::new(),
        top: None,
    };
    channels(&composite).into_iter().map(|c| (c.name, c.storage)).collect()
}
