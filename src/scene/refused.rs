//! The types Tungsten's factories register that quintet refuses, each with why and what to do
//! instead (the table in `docs/tungsten-format.md`, §11). The loader looks a type up here before
//! calling it unknown, so that a scene using one of them is told that the type is Tungsten's,
//! that quintet does not support it, why, and what to do.

/// One refused type of one of Tungsten's factories.
#[derive(Debug)]
pub struct Refusal {
    /// The factory, in Tungsten's words: `primitive`, `texture`, `medium`, `transmittance`,
    /// `camera`.
    pub factory: &'static str,
    pub name: &'static str,
    pub why: &'static str,
    pub instead: &'static str,
}

impl Refusal {
    /// The error text: `Tungsten's FACTORY type `NAME` is not supported by quintet: WHY. INSTEAD`.
    pub fn message(&self) -> String {
        format!(
            "Tungsten's {} type `{}` is not supported by quintet: {}. {}",
            self.factory, self.name, self.why, self.instead
        )
    }
}

/// Every refused type.
pub const REFUSED: &[Refusal] = &[
    Refusal {
        factory: "primitive",
        name: "minecraft_map",
        why: "it is a Minecraft world (region files and a resource pack) that Tungsten turns into voxels itself; \
              neither backend reads one",
        instead: "Export the map to a mesh (an `.obj`) and load it as a `mesh`.",
    },
    Refusal {
        factory: "texture",
        name: "ies",
        why: "it is an IES photometric profile that Tungsten evaluates over emission directions; neither backend is \
              given a goniometric emitter",
        instead: "Give a constant `emission` instead.",
    },
    procedural("disk"),
    procedural("blade"),
    heterogeneous("atmosphere"),
    heterogeneous("exponential"),
    Refusal {
        factory: "medium",
        name: "voxel",
        why: "its density comes from a voxel grid (an OpenVDB file, Tungsten's grid type `vdb`), and quintet renders \
              homogeneous media only",
        instead: HOMOGENEOUS_INSTEAD,
    },
    non_exponential("double_exponential"),
    non_exponential("quadratic"),
    non_exponential("linear"),
    non_exponential("erlang"),
    non_exponential("davis"),
    non_exponential("davis_weinstein"),
    non_exponential("pulse"),
    non_exponential("interpolated"),
    projection("equirectangular"),
    projection("cubemap"),
];

const HOMOGENEOUS_INSTEAD: &str = "Replace it with a `homogeneous` medium of similar density, or remove it.";

/// A procedural texture (`disk`, `blade`) anywhere but a thin-lens aperture.
const fn procedural(name: &'static str) -> Refusal {
    Refusal {
        factory: "texture",
        name,
        why: "it is a procedural shape Tungsten draws itself, which quintet reads only as a thin-lens `aperture`; \
              Mitsuba 3 and Cycles have no such texture to pass it to",
        instead: "Bake it into a bitmap and give the image's file name.",
    }
}

/// A medium whose density varies (`atmosphere`: a planet's shell; `exponential`: a falloff along
/// a direction).
const fn heterogeneous(name: &'static str) -> Refusal {
    Refusal {
        factory: "medium",
        name,
        why: "its density varies through space, and quintet renders homogeneous media only (neither backend is \
              given a density grid)",
        instead: HOMOGENEOUS_INSTEAD,
    }
}

/// A medium transmittance other than Beer–Lambert's (Tungsten's non-exponential media).
const fn non_exponential(name: &'static str) -> Refusal {
    Refusal {
        factory: "transmittance",
        name,
        why: "Mitsuba 3 and Cycles attenuate light exponentially (Beer–Lambert) in every medium",
        instead: "Remove `transmittance` (Tungsten's default is `exponential`).",
    }
}

/// A camera that is not a perspective projection.
const fn projection(name: &'static str) -> Refusal {
    Refusal {
        factory: "camera",
        name,
        why: "quintet's data contract (camera intrinsics, depth along the view axis, exact flows between frames) \
              assumes a pinhole or thin-lens projection",
        instead: "Use a `pinhole` or `thinlens` camera.",
    }
}

/// The refusal of `name` in `factory`, if quintet refuses it.
pub fn find(factory: &str, name: &str) -> Option<&'static Refusal> {
    REFUSED.iter().find(|r| r.factory == factory && r.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_type_is_refused_once_with_a_reason_and_a_remedy() {
        for (i, r) in REFUSED.iter().enumerate() {
            assert!(REFUSED[..i].iter().all(|o| (o.factory, o.name) != (r.factory, r.name)), "{r:?} twice");
            let text = r.message();
            assert!(text.contains(&format!("`{}`", r.name)) && text.contains("not supported"), "{text}");
            assert!(!r.why.is_empty() && r.instead.ends_with('.'), "{r:?}");
        }
        assert!(find("camera", "cubemap").is_some() && find("camera", "pinhole").is_none());
    }
}
