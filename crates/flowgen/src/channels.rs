//! The output channels of a sample (the contract's `flowset` table), in one canonical order
//! shared by the EXR writer (which sorts them, as EXR requires) and the stream.

use quintet_contract::channels::flowset::{FLOW, FRAME_PLANES, FRAME_TAGS, KEY_FRAME_TAGS, MASK};
use quintet_contract::{PixelType, HALF_MAX};

use crate::compose::Composite;

/// Storage type of a channel in the EXR files: the contract's pixel types the flow set uses,
/// which are the ones the encoder writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    Half,
    Float,
}

impl Storage {
    /// The storage of a contract pixel type. The flow set's table has no uint channel (a test
    /// holds it to that), so none reaches here.
    pub fn of(pixel: PixelType) -> Storage {
        match pixel {
            PixelType::Half => Storage::Half,
            PixelType::Float => Storage::Float,
            PixelType::Uint => panic!("the flow set's channels are half or float; the encoder writes no uint"),
        }
    }

    /// The contract's name of this type.
    pub fn pixel_type(self) -> PixelType {
        match self {
            Storage::Half => PixelType::Half,
            Storage::Float => PixelType::Float,
        }
    }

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
            Storage::Half => HALF_MAX,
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
    for (frame, tag) in c.frames.iter().zip(FRAME_TAGS) {
        let names = FRAME_PLANES
            .iter()
            .flat_map(|(_, group)| group.names_at(tag).into_iter().map(|name| (name, Storage::of(group.pixel))));
        for (plane, (name, storage)) in frame.iter().zip(names) {
            out.push(Channel { name, storage, pixels: plane });
        }
    }
    for (flow, tag) in [&c.flow_0_to_t, &c.flow_1_to_t].into_iter().zip(KEY_FRAME_TAGS) {
        let [x, y] = <[String; 2]>::try_from(FLOW.names_at(tag)).expect("a flow is X and Y");
        out.push(Channel { name: x, storage: Storage::of(FLOW.pixel), pixels: &flow.x });
        out.push(Channel { name: y, storage: Storage::of(FLOW.pixel), pixels: &flow.y });
    }
    out.push(Channel { name: MASK.names[0].into(), storage: Storage::of(MASK.pixel), pixels: &c.mask_t });
    out
}

/// The channel names and storage of samples with or without normals, in canonical order.
pub fn layout(has_normals: bool) -> Vec<(String, Storage)> {
    let planes =
        if has_normals { crate::appearance::PLANES_WITH_NORMALS } else { crate::appearance::PLANES_WITHOUT_NORMALS };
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_flow_set_channel_has_a_storage() {
        for group in quintet_contract::channels::flowset::TABLE {
            assert_eq!(Storage::of(group.pixel).pixel_type(), group.pixel, "{}", group.key);
        }
    }
}
