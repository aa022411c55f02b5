//! Tungsten's `skydome` as the parameters of the Hosek–Wilkie sky both renderers have
//! (Mitsuba's `sunsky`, Cycles' Sky Texture): Tungsten's sun is the primitive's transform
//! applied to +Y, its sky has no solar disc, and its model (like theirs) is defined for a sun
//! above the horizon and a turbidity from 1 to 10. What falls outside is brought inside here,
//! once for both backends, each time with a warning.

use glam::{DMat4, DVec3};

/// The lowest sun the backends are given: sin(0.5°) above the horizon.
const LOWEST_SUN: f64 = 0.008_726_535;

/// The sky to render: the direction towards the sun (scene axes, y up) and the turbidity, with
/// what had to change to get there.
pub struct Sky {
    pub sun: DVec3,
    pub turbidity: f64,
    pub changes: Vec<String>,
}

impl Sky {
    pub fn new(to_world: DMat4, turbidity: f64, temperature: f64, gamma_scale: f64) -> Sky {
        let mut changes = Vec::new();
        if gamma_scale != 1.0 {
            changes.push(format!(
                "`gamma_scale` {gamma_scale} (which widens the glow around the sun) is not rendered: the sky is the model's own"
            ));
        }
        if temperature != 5777.0 {
            changes.push(format!(
                "the sun's `temperature` {temperature} K is not rendered: the renderer's sky is the Sun's (5777 K)"
            ));
        }
        let mut sun = to_world.transform_vector3(DVec3::Y).normalize_or(DVec3::Y);
        if sun.y < LOWEST_SUN {
            changes.push(
                "the sun is below the horizon, where Tungsten's sky model has no data (the cube root of a \
                 negative elevation): rendered with the sun at the horizon"
                    .into(),
            );
            let flat = DVec3::new(sun.x, 0.0, sun.z).normalize_or(DVec3::X);
            sun = (flat * (1.0 - LOWEST_SUN * LOWEST_SUN).sqrt() + DVec3::Y * LOWEST_SUN).normalize();
        }
        let clamped = turbidity.clamp(1.0, 10.0);
        if clamped != turbidity {
            changes.push(format!("turbidity {turbidity} is clamped to {clamped}: the model's range is 1 to 10"));
        }
        Sky { sun, turbidity: clamped, changes }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suns_below_the_horizon_and_turbidities_out_of_range_are_brought_in() {
        let below = Sky::new(DMat4::from_rotation_x(2.5), 40.0, 5777.0, 1.0);
        assert!(below.sun.y > 0.0 && below.sun.y < 0.01 && below.sun.is_normalized());
        assert_eq!(below.turbidity, 10.0);
        assert_eq!(below.changes.len(), 2);
        let zenith = Sky::new(DMat4::IDENTITY, 3.0, 5777.0, 1.0);
        assert_eq!((zenith.sun, zenith.turbidity), (DVec3::Y, 3.0));
        assert!(zenith.changes.is_empty());
    }
}
