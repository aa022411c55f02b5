//! The `surface_class` channel's codes: what kind of surface the first hit through a pixel is,
//! by how its colour moves. Geometric motion (the `flow_to_J` channels) carries the colour of
//! an opaque diffuse or glossy surface, of an emitter and of the environment; it does not carry
//! a reflection in a mirror or metal, nor what is seen through glass. Those are the pixels
//! where interpolators fail, so the contract names them (and `flow_to_J.reliable` is 0 there).

use serde::Serialize;

/// A first hit's kind, stored as its [`code`](SurfaceClass::code) in the `surface_class`
/// channel (uint).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceClass {
    /// No surface: the environment (depth `+inf`).
    Environment = 0,
    /// Diffuse or glossy and opaque: the colour is the surface's own.
    Opaque = 1,
    /// A specular reflector (mirror, smooth or moderately rough metal): the colour is a
    /// reflection of the surroundings.
    Specular = 2,
    /// Lets light through (glass, thin sheets, pass-through, diffuse transmission, fibres
    /// that transmit, cut-outs): the colour is mostly what lies behind.
    Transmissive = 3,
    /// An emitting surface: the colour is its emission.
    Emissive = 4,
}

impl SurfaceClass {
    /// Every class, by code.
    pub const ALL: [SurfaceClass; 5] = [
        SurfaceClass::Environment,
        SurfaceClass::Opaque,
        SurfaceClass::Specular,
        SurfaceClass::Transmissive,
        SurfaceClass::Emissive,
    ];

    /// The value in the `surface_class` channel.
    pub fn code(self) -> u32 {
        self as u32
    }

    /// The class of a channel value; `None` for a code the contract does not define.
    pub fn from_code(code: u32) -> Option<SurfaceClass> {
        SurfaceClass::ALL.get(code as usize).copied()
    }

    /// Its name in the doc, the JSON and the reports.
    pub fn name(self) -> &'static str {
        match self {
            SurfaceClass::Environment => "environment",
            SurfaceClass::Opaque => "opaque",
            SurfaceClass::Specular => "specular",
            SurfaceClass::Transmissive => "transmissive",
            SurfaceClass::Emissive => "emissive",
        }
    }

    /// What it means, as the doc says it.
    pub fn meaning(self) -> &'static str {
        match self {
            SurfaceClass::Environment => "no surface: the environment",
            SurfaceClass::Opaque => "diffuse or glossy opaque surface: the colour is its own",
            SurfaceClass::Specular => "specular reflector (mirror, metal): the colour is a reflection",
            SurfaceClass::Transmissive => "glass, thin sheet, pass-through, cut-out: the colour is what lies behind",
            SurfaceClass::Emissive => "an emitter: the colour is its emission",
        }
    }

    /// Whether the first hit's geometric motion carries the colour seen at the pixel (before
    /// any change of lighting): false for reflections and transmission.
    pub fn motion_carries_colour(self) -> bool {
        !matches!(self, SurfaceClass::Specular | SurfaceClass::Transmissive)
    }
}

/// The classes as the doc's table writes them: `| code | class | meaning |`.
pub fn markdown() -> String {
    let mut out = String::from("| code | class | meaning |\n|---|---|---|\n");
    for class in SurfaceClass::ALL {
        out += &format!("| {} | `{}` | {} |\n", class.code(), class.name(), class.meaning());
    }
    out
}

/// The classes as JSON, for `quintet contract --json`: `[{code, name, meaning}, …]`.
pub fn json() -> serde_json::Value {
    SurfaceClass::ALL
        .iter()
        .map(|c| serde_json::json!({"code": c.code(), "name": c.name(), "meaning": c.meaning()}))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_unknown_codes_are_none() {
        for class in SurfaceClass::ALL {
            assert_eq!(SurfaceClass::from_code(class.code()), Some(class));
        }
        assert_eq!(SurfaceClass::from_code(5), None);
        assert_eq!(SurfaceClass::from_code(u32::MAX), None);
    }

    #[test]
    fn the_doc_has_the_class_table() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/dataset-format.md");
        let doc = std::fs::read_to_string(path).expect("docs/dataset-format.md");
        let expected = markdown();
        assert!(
            doc.contains(&expected),
            "docs/dataset-format.md lacks the surface class table; it should read:\n{expected}"
        );
    }
}
