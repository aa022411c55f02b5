//! The one table of channels of both products: name, pixel type, meaning and which frames
//! carry it. Writers and readers take names from here; `docs/dataset-format.md`'s tables are
//! [`markdown`] of these (a test compares them) and the Python loader is checked against
//! `quintet contract --json`.
//!
//! Adding a channel: a [`ChannelGroup`] here, put in its product's `TABLE`; the doc's table
//! (the test prints the new one); and the code that computes and writes it.

use serde::Serialize;

/// How a channel's samples are stored in the EXR files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PixelType {
    Half,
    Float,
    Uint,
}

impl PixelType {
    /// Bytes per sample, uncompressed.
    pub fn bytes(self) -> u64 {
        match self {
            PixelType::Half => 2,
            PixelType::Float | PixelType::Uint => 4,
        }
    }

    /// The name the doc and the JSON use.
    pub fn name(self) -> &'static str {
        match self {
            PixelType::Half => "half",
            PixelType::Float => "float",
            PixelType::Uint => "uint",
        }
    }
}

/// Which frames of a sample carry a channel group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Frames {
    /// Every frame.
    Every,
    /// Every frame K, once for each other frame J; `{J}` in the names stands for J.
    EveryOther,
    /// Each of these frames of a flow sample; `{F}` in the names stands for the frame's tag.
    Tagged(&'static [&'static str]),
    /// The sample as a whole (a flow sample's single-frame channels).
    Sample,
}

impl Frames {
    /// The placeholder in the names that a frame's index or tag replaces, if any.
    fn placeholder(self) -> Option<&'static str> {
        match self {
            Frames::EveryOther => Some("{J}"),
            Frames::Tagged(_) => Some("{F}"),
            Frames::Every | Frames::Sample => None,
        }
    }
}

/// Channels stored and read together (`R`, `G`, `B`; a flow's `X`, `Y`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ChannelGroup {
    /// The buffer's name in the readers (the Python loader's item key).
    pub key: &'static str,
    /// The channel names, with the placeholder of [`Frames`] where a frame goes.
    pub names: &'static [&'static str],
    #[serde(rename = "type")]
    pub pixel: PixelType,
    pub frames: Frames,
    /// When the channels are written: `None` always, else the condition.
    pub when: Option<&'static str>,
    /// What the values are, as the doc says it.
    pub meaning: &'static str,
}

impl ChannelGroup {
    /// The names for frame `frame` (an index J or a tag), the placeholder replaced.
    pub fn names_at(&self, frame: impl std::fmt::Display) -> Vec<String> {
        let frame = frame.to_string();
        let placeholder = self.frames.placeholder().expect("names_at on a group without a frame in its names");
        self.names.iter().map(|name| name.replace(placeholder, &frame)).collect()
    }
}

/// The quintuplet's `frame_K.exr` channels.
pub mod quintuplet {
    use super::{ChannelGroup, Frames, PixelType};

    pub const COLOR: ChannelGroup = ChannelGroup {
        key: "color",
        names: &["R", "G", "B"],
        pixel: PixelType::Half,
        frames: Frames::Every,
        when: None,
        meaning: "linear-light colour, denoised when the recipe denoises; never NaN or Inf (values past \
                  the half range are clamped and counted in sample.json)",
    };
    pub const NOISY: ChannelGroup = ChannelGroup {
        key: "noisy",
        names: &["noisy.R", "noisy.G", "noisy.B"],
        pixel: PixelType::Half,
        frames: Frames::Every,
        when: Some("only when the recipe asks to keep it"),
        meaning: "the raw render before denoising",
    };
    pub const ALBEDO: ChannelGroup = ChannelGroup {
        key: "albedo",
        names: &["albedo.R", "albedo.G", "albedo.B"],
        pixel: PixelType::Half,
        frames: Frames::Every,
        when: None,
        meaning: "surface albedo of the first hit, 0 where no surface",
    };
    pub const NORMAL: ChannelGroup = ChannelGroup {
        key: "normal",
        names: &["normal.X", "normal.Y", "normal.Z"],
        pixel: PixelType::Half,
        frames: Frames::Every,
        when: None,
        meaning: "world-space unit shading normal of the first hit, 0 where no surface",
    };
    pub const DEPTH: ChannelGroup = ChannelGroup {
        key: "depth",
        names: &["Z"],
        pixel: PixelType::Float,
        frames: Frames::Every,
        when: None,
        meaning: "camera-space depth: distance along the camera's forward axis, `+inf` where no surface \
                  (environment)",
    };
    pub const ID: ChannelGroup = ChannelGroup {
        key: "id",
        names: &["id"],
        pixel: PixelType::Uint,
        frames: Frames::Every,
        when: None,
        meaning: "which primitive the first hit belongs to (index into sample.json `objects`, which lists \
                  every primitive of the variant's scene), `4294967295` for none",
    };
    pub const SURFACE_CLASS: ChannelGroup = ChannelGroup {
        key: "surface_class",
        names: &["surface_class"],
        pixel: PixelType::Uint,
        frames: Frames::Every,
        when: None,
        meaning: "what kind of surface the first hit is, by how its colour moves (the table of classes \
                  below): 0 environment, 1 opaque, 2 specular, 3 transmissive, 4 emissive",
    };
    pub const FLOW: ChannelGroup = ChannelGroup {
        key: "flow",
        names: &["flow_to_{J}.X", "flow_to_{J}.Y"],
        pixel: PixelType::Float,
        frames: Frames::EveryOther,
        when: None,
        meaning: "motion of the surface point seen at this pixel from frame K to frame J, in pixels, for \
                  every J ≠ K",
    };
    pub const VISIBLE: ChannelGroup = ChannelGroup {
        key: "visible",
        names: &["flow_to_{J}.V"],
        pixel: PixelType::Half,
        frames: Frames::EveryOther,
        when: None,
        meaning: "1 where that surface point is inside frame J and not occluded there, else 0",
    };
    pub const RELIABLE: ChannelGroup = ChannelGroup {
        key: "reliable",
        names: &["flow_to_{J}.reliable"],
        pixel: PixelType::Half,
        frames: Frames::EveryOther,
        when: None,
        meaning: "1 where the flow carries the colour too: the first hit is opaque, emissive or the \
                  environment (`surface_class`) and its direct lighting is the same in frame J (no shadow \
                  or light moves across it), else 0; independent of `V`",
    };

    /// Every channel group of a frame, in the doc's order.
    pub const TABLE: [ChannelGroup; 10] =
        [COLOR, NOISY, ALBEDO, NORMAL, DEPTH, ID, SURFACE_CLASS, FLOW, VISIBLE, RELIABLE];

    /// `flow_to_J.X`, `.Y` and `.V`: the motion to frame `j`.
    pub fn flow_to(j: usize) -> [String; 3] {
        let [x, y] = <[String; 2]>::try_from(FLOW.names_at(j)).expect("two flow channels");
        let [v] = <[String; 1]>::try_from(VISIBLE.names_at(j)).expect("one visibility channel");
        [x, y, v]
    }

    /// `flow_to_J.reliable`: where the motion to frame `j` carries the colour.
    pub fn reliable_to(j: usize) -> String {
        RELIABLE.names_at(j).remove(0)
    }
}

/// The layered synthetic flow set's sample channels (frames 0, t and 1 in one EXR).
pub mod flowset {
    use super::{quintuplet, ChannelGroup, Frames, PixelType};

    /// The tags of a sample's frames, in order.
    pub const FRAME_TAGS: [&str; 3] = ["0", "t", "1"];
    /// The key frames, whose flow towards t a sample carries.
    pub const KEY_FRAME_TAGS: [&str; 2] = ["0", "1"];

    pub const COLOR: ChannelGroup = ChannelGroup {
        key: "color",
        names: &["I{F}.R", "I{F}.G", "I{F}.B"],
        pixel: PixelType::Half,
        frames: Frames::Tagged(&FRAME_TAGS),
        when: None,
        meaning: "colour of frames 0, t, 1",
    };
    pub const ALBEDO: ChannelGroup = ChannelGroup {
        key: "albedo",
        names: &["A{F}.albedo.R", "A{F}.albedo.G", "A{F}.albedo.B"],
        pixel: PixelType::Half,
        frames: Frames::Tagged(&FRAME_TAGS),
        when: None,
        meaning: "albedo",
    };
    pub const DEPTH: ChannelGroup = ChannelGroup {
        key: "depth",
        names: &["A{F}.Z"],
        pixel: PixelType::Float,
        frames: Frames::Tagged(&FRAME_TAGS),
        when: None,
        meaning: "depth (layers added later are in front: smaller Z)",
    };
    pub const NORMAL: ChannelGroup = ChannelGroup {
        key: "normal",
        names: &["A{F}.normal.X", "A{F}.normal.Y", "A{F}.normal.Z"],
        pixel: PixelType::Half,
        frames: Frames::Tagged(&FRAME_TAGS),
        when: Some("when the source images carry them"),
        meaning: "normals",
    };
    pub const FLOW: ChannelGroup = ChannelGroup {
        key: "flow",
        names: &["flow_{F}_to_t.X", "flow_{F}_to_t.Y"],
        pixel: PixelType::Float,
        frames: Frames::Tagged(&KEY_FRAME_TAGS),
        when: None,
        meaning: "flow in pixels: `I0(p) = It(p + flow_0_to_t(p))` (backward warp)",
    };
    pub const MASK: ChannelGroup = ChannelGroup {
        key: "mask",
        names: &["mask_t"],
        pixel: PixelType::Half,
        frames: Frames::Sample,
        when: None,
        meaning: "coverage of the top-most added layer at t (for inspection)",
    };

    /// Every channel group of a sample, in the doc's order.
    pub const TABLE: [ChannelGroup; 6] = [COLOR, ALBEDO, DEPTH, NORMAL, FLOW, MASK];

    /// Each frame's buffers: the quintuplet channels a source frame is read from, and the
    /// sample's channels they become, in the order of a frame's planes (normals last, as they
    /// are optional).
    pub const FRAME_PLANES: [(ChannelGroup, ChannelGroup); 4] = [
        (quintuplet::COLOR, COLOR),
        (quintuplet::ALBEDO, ALBEDO),
        (quintuplet::DEPTH, DEPTH),
        (quintuplet::NORMAL, NORMAL),
    ];
}

/// A product's table as the doc writes it: `| channels | type | meaning |` and a row a group.
pub fn markdown(table: &[ChannelGroup]) -> String {
    let mut out = String::from("| channels | type | meaning |\n|---|---|---|\n");
    for group in table {
        let names = match group.frames {
            Frames::Tagged(tags) => tags.iter().map(|tag| written(&group.names_at(tag))).collect::<Vec<_>>().join(", "),
            Frames::EveryOther => written(&group.names_at("J")),
            Frames::Every | Frames::Sample => written(&group.names.iter().map(|n| n.to_string()).collect::<Vec<_>>()),
        };
        let meaning = match group.when {
            Some(when) => format!("{} ({when})", group.meaning),
            None => group.meaning.to_string(),
        };
        out += &format!("| {names} | {} | {meaning} |\n", group.pixel.name());
    }
    out
}

/// Names as the doc writes them: `noisy.R/G/B` when they share a prefix up to a dot, else each
/// quoted (`R`, `G`, `B`).
fn written(names: &[String]) -> String {
    let prefix = |name: &str| name.rfind('.').map(|dot| name[..=dot].to_string());
    match prefix(&names[0]) {
        Some(first) if names.len() > 1 && names.iter().all(|n| prefix(n).as_ref() == Some(&first)) => {
            let suffixes: Vec<&str> = names.iter().map(|n| &n[first.len()..]).collect();
            format!("`{first}{}`", suffixes.join("/"))
        }
        _ => names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "),
    }
}

/// [`crate::CONVENTIONS`] as a JSON object.
pub fn conventions() -> serde_json::Value {
    crate::CONVENTIONS.iter().map(|&(name, text)| (name.to_string(), serde_json::Value::from(text))).collect()
}

/// The contract as JSON, for `quintet contract --json` and the Python loader's test.
pub fn json() -> serde_json::Value {
    use crate::constants::*;
    serde_json::json!({
        "contract_version": CONTRACT_VERSION,
        "quintuplet": {
            "format": QUINTUPLET_FORMAT,
            "frame_count": FRAME_COUNT,
            "no_id": NO_ID,
            "environment_depth": ENVIRONMENT_DEPTH.to_string(),
            "half_max": HALF_MAX,
            "conventions": conventions(),
            "channels": quintuplet::TABLE,
            "surface_classes": crate::surface_class::json(),
        },
        "flowset": {
            "format": FLOWSET_FORMAT,
            "version": FLOWSET_VERSION,
            "frame_tags": flowset::FRAME_TAGS,
            "channels": flowset::TABLE,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The doc's tables are this table's: on a change, paste the table the failure prints.
    #[test]
    fn the_doc_has_the_contract_tables() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/dataset-format.md");
        let doc = std::fs::read_to_string(path).expect("docs/dataset-format.md");
        for (product, table) in [("quintuplet", &quintuplet::TABLE[..]), ("flowset", &flowset::TABLE[..])] {
            let expected = markdown(table);
            assert!(
                doc.contains(&expected),
                "docs/dataset-format.md lacks the {product} channel table of crates/contract; it should read:\n{expected}"
            );
        }
    }

    #[test]
    fn names_take_their_frame() {
        assert_eq!(quintuplet::flow_to(3), ["flow_to_3.X", "flow_to_3.Y", "flow_to_3.V"]);
        assert_eq!(quintuplet::reliable_to(1), "flow_to_1.reliable");
        assert_eq!(flowset::NORMAL.names_at("t"), ["At.normal.X", "At.normal.Y", "At.normal.Z"]);
        assert_eq!(written(&["R".into(), "G".into(), "B".into()]), "`R`, `G`, `B`");
        assert_eq!(written(&["flow_to_J.X".into(), "flow_to_J.Y".into()]), "`flow_to_J.X/Y`");
    }

    #[test]
    fn the_id_meaning_names_no_id() {
        assert!(quintuplet::ID.meaning.contains(&format!("`{}`", crate::NO_ID)));
    }

    #[test]
    fn source_planes_match_sample_planes() {
        for (source, sample) in flowset::FRAME_PLANES {
            assert_eq!((source.names.len(), source.pixel), (sample.names.len(), sample.pixel), "{}", source.key);
        }
    }
}
