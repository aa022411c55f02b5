//! Tungsten's media (`MediumFactory.cpp`) with their phase functions
//! (`PhaseFunctionFactory.cpp`) and transmittances (`TransmittanceFactory.cpp`).
//!
//! Every medium reads `phase_function` (default isotropic), `transmittance` (default
//! exponential, i.e. Beer–Lambert) and `max_bounces` (default 1024, scattering events inside
//! the medium). quintet renders `homogeneous` media exactly: σa and σs times `density`, with
//! Henyey–Greenstein, isotropic or Rayleigh phase. The heterogeneous media and the
//! non-exponential transmittances are refused ([`super::refused`]).

use glam::DVec3;

use super::super::model::{Medium, Phase};
use super::super::node::{Error, Node};
use super::{unsupported_type, Loader};

/// Tungsten's default cap on scattering events inside one medium.
const TUNGSTEN_MAX_BOUNCES: f64 = 1024.0;

impl Loader {
    pub(super) fn medium(&mut self, node: Node<'_>) -> Result<Medium, Error> {
        let kind = node.str_required("type")?;
        if kind != "homogeneous" {
            return Err(unsupported_type(&node, "medium", &kind, "homogeneous"));
        }
        node.with("transmittance", |t| {
            let kind = t.str_required("type")?;
            match kind.as_str() {
                "exponential" => Ok(()),
                other => Err(unsupported_type(&t, "transmittance", other, "exponential")),
            }
        })?;
        let name = node.get_or("name", String::new(), |n| n.as_str().map(str::to_owned))?;
        let max_bounces = node.f64_or("max_bounces", TUNGSTEN_MAX_BOUNCES)?;
        if max_bounces != TUNGSTEN_MAX_BOUNCES {
            self.approximate(
                &node,
                &format!("medium `{name}`"),
                format!(
                    "`max_bounces` {max_bounces} (scattering events inside this medium) is not rendered: paths are \
                     limited by the integrator's `max_bounces` only"
                ),
            );
        }
        let density = node.f64_or("density", 1.0)?;
        let phase = node.with("phase_function", phase)?.unwrap_or(Phase::HenyeyGreenstein { g: 0.0 });
        Ok(Medium {
            name,
            sigma_a: node.vec3_or("sigma_a", DVec3::ZERO)? * density,
            sigma_s: node.vec3_or("sigma_s", DVec3::ZERO)? * density,
            phase,
        })
    }
}

fn phase(node: Node<'_>) -> Result<Phase, Error> {
    match node.str_required("type")?.as_str() {
        "isotropic" => Ok(Phase::HenyeyGreenstein { g: 0.0 }),
        "henyey_greenstein" => Ok(Phase::HenyeyGreenstein { g: node.f64_or("g", 0.0)? }),
        "rayleigh" => Ok(Phase::Rayleigh),
        other => Err(unsupported_type(&node, "phase function", other, "isotropic, henyey_greenstein, rayleigh")),
    }
}

#[cfg(test)]
mod tests {
    use super::super::load_str;
    use super::*;

    fn cornell_with(medium: &str) -> String {
        // Tungsten's adaptive sampling off, so that only the medium's warnings remain.
        format!(
            r#"{{"media": [{medium}], "primitives": [{{"type": "sphere", "int_medium": "m", "emission": 1}}],
                "renderer": {{"adaptive_sampling": false}}}}"#
        )
    }

    #[test]
    fn homogeneous_media_read_every_phase_function() {
        for (phase, expected) in [
            (r#"{"type": "isotropic"}"#, Phase::HenyeyGreenstein { g: 0.0 }),
            (r#"{"type": "henyey_greenstein", "g": 0.4}"#, Phase::HenyeyGreenstein { g: 0.4 }),
            (r#"{"type": "rayleigh"}"#, Phase::Rayleigh),
        ] {
            let json = cornell_with(&format!(
                r#"{{"name": "m", "type": "homogeneous", "sigma_s": 0.5, "density": 2, "phase_function": {phase},
                    "transmittance": {{"type": "exponential"}}, "max_bounces": 1024}}"#
            ));
            let scene = load_str(&json).unwrap();
            assert_eq!(scene.media[0].phase, expected);
            assert_eq!(scene.media[0].sigma_s, DVec3::splat(1.0));
            assert!(scene.approximations.is_empty(), "{:?}", scene.approximations);
        }
        let scene = load_str(&cornell_with(r#"{"name": "m", "type": "homogeneous", "max_bounces": 128}"#)).unwrap();
        assert!(
            scene.approximations.iter().any(|a| a.message.contains("`max_bounces` 128")),
            "{:?}",
            scene.approximations
        );
    }

    #[test]
    fn heterogeneous_media_and_other_transmittances_are_refused_with_the_reason() {
        for (medium, path, says) in [
            (r#"{"name": "m", "type": "atmosphere"}"#, "media[0].type", "medium type `atmosphere` is not supported"),
            (r#"{"name": "m", "type": "exponential"}"#, "media[0].type", "medium type `exponential` is not supported"),
            (r#"{"name": "m", "type": "voxel", "grid": {"type": "vdb"}}"#, "media[0].type", "OpenVDB"),
            (
                r#"{"name": "m", "type": "homogeneous", "transmittance": {"type": "pulse"}}"#,
                "media[0].transmittance.type",
                "transmittance type `pulse` is not supported by quintet: Mitsuba 3 and Cycles attenuate",
            ),
            (
                r#"{"name": "m", "type": "homogeneous", "phase_function": {"type": "mie"}}"#,
                "media[0].phase_function.type",
                "unknown phase function type `mie`",
            ),
        ] {
            let err = load_str(&cornell_with(medium)).unwrap_err().to_string();
            assert!(err.contains(path) && err.contains(says), "{says} at {path} in {err}");
        }
    }
}
