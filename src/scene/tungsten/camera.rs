//! Tungsten's cameras (`CameraFactory.cpp`): `pinhole` and `thinlens` are read; the panoramic
//! `equirectangular` and `cubemap` are refused ([`super::refused`]).
//!
//! A thin lens's `aperture` is a texture over the lens square [−size, size]² that Tungsten
//! samples (default `disk`, the inscribed circle); both backends sample a circle of radius
//! `aperture_size`, which is exact for the disk and an approximation, said with the area it
//! differs by, for any other shape (a `blade` polygon, a constant's full square, a bitmap).

use std::f64::consts::{PI, TAU};

use glam::{DMat4, DVec3};

use super::super::model::{Camera, Lens};
use super::super::node::{Error, Node};
use super::super::transform;
use super::{unsupported_type, whole_number, Loader, Value};

impl Loader {
    pub(super) fn camera(&mut self, node: Node<'_>) -> Result<Camera, Error> {
        let kind = node.get_or("type", "pinhole".to_string(), |n| n.as_str().map(str::to_owned))?;
        let lens = match kind.as_str() {
            "pinhole" => Lens::Pinhole,
            "thinlens" => {
                node.with("aperture", |a| self.aperture(a))?;
                let cateye = node.f64_or("cateye", 0.0)?;
                if cateye != 0.0 {
                    self.approximate(
                        &node,
                        "camera",
                        format!("cat-eye vignetting (`cateye` {cateye}) is not rendered"),
                    );
                }
                Lens::ThinLens {
                    focus_distance: node.f64_or("focus_distance", 1.0)?,
                    aperture_radius: node.f64_or("aperture_size", 0.001)?,
                }
            }
            other => return Err(unsupported_type(&node, "camera", other, "pinhole, thinlens")),
        };
        let fov_x_deg = node.get_or("fov", 60.0, |n| {
            let fov = n.as_finite()?;
            if fov > 0.0 && fov < 180.0 {
                Ok(fov)
            } else {
                Err(n.error("the field of view must lie strictly between 0 and 180 degrees"))
            }
        })?;
        let resolution = node.get_or("resolution", (1000, 563), |n| {
            let [w, h] = n.as_vector::<2>()?;
            let ok = |v: f64| (1.0..=65536.0).contains(&v) && v.fract() == 0.0;
            if ok(w) && ok(h) {
                Ok((w as u32, h as u32))
            } else {
                Err(n.error("the resolution must be whole numbers from 1 to 65536"))
            }
        })?;
        let m = node.with("transform", transform::parse)?.unwrap_or(DMat4::IDENTITY);
        let position = m.transform_point3(DVec3::ZERO);
        let forward = m.transform_vector3(DVec3::Z).normalize_or_zero();
        let up = m.transform_vector3(DVec3::Y).normalize_or_zero();
        if forward == DVec3::ZERO || up == DVec3::ZERO || forward.cross(up).length_squared() < 1e-12 {
            return Err(
                node.error_at("transform", "the camera transform is degenerate: no view direction or up vector")
            );
        }
        let look_at =
            node.with("transform", |t| t.with("look_at", |l| l.as_vec3()))?.flatten().unwrap_or(position + forward);
        Ok(Camera { position, look_at, up, fov_x_deg, resolution, lens })
    }

    /// Reads a thin lens's `aperture` and says how the rendered circle differs from it.
    fn aperture(&mut self, node: Node<'_>) -> Result<(), Error> {
        let shape = match node.value {
            Value::Object(_) => node.str_required("type")?,
            Value::String(_) => "bitmap".to_string(),
            _ => "constant".to_string(),
        };
        let difference = match shape.as_str() {
            "disk" => {
                node.vec3_or("value", DVec3::ONE)?;
                return Ok(());
            }
            "blade" => {
                let blades = node.get_or("blades", 6, |n| whole_number(n, 3))?;
                node.f64_or("angle", 0.5 * PI / f64::from(blades))?;
                node.vec3_or("value", DVec3::ONE)?;
                let polygon = 0.5 * f64::from(blades) * (TAU / f64::from(blades)).sin();
                format!(
                    "a {blades}-bladed aperture is rendered as the circle around it (the polygon has {:.1} % of its area)",
                    100.0 * polygon / PI
                )
            }
            "constant" => {
                self.texture(node)?;
                format!(
                    "a constant aperture (Tungsten's whole lens square) is rendered as the circle inside it ({:.1} % of \
                     its area)",
                    100.0 * PI / 4.0
                )
            }
            other => {
                self.texture(node)?;
                format!("a `{other}` aperture is rendered as a circle of radius `aperture_size`")
            }
        };
        self.approximate(&node, "camera", format!("{difference}: the bokeh's shape differs"));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::model::Scene;
    use super::super::load;

    fn load_json(json: &str) -> anyhow::Result<Scene> {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("scene.json");
        std::fs::write(&file, json).unwrap();
        load(&file)
    }

    #[test]
    fn panoramic_cameras_are_refused_with_the_reason() {
        for kind in ["equirectangular", "cubemap"] {
            let err = load_json(&format!(r#"{{"camera": {{"type": "{kind}"}}}}"#)).unwrap_err().to_string();
            assert!(
                err.contains("camera.type") && err.contains(&format!("camera type `{kind}` is not supported")),
                "{err}"
            );
            assert!(err.contains("pinhole or thin-lens projection") && err.contains("Use a `pinhole`"), "{err}");
        }
    }

    #[test]
    fn a_disk_aperture_is_exact_and_other_shapes_are_said() {
        let scene = load_json(r#"{"camera": {"type": "thinlens", "aperture": {"type": "disk"}}}"#).unwrap();
        assert!(!scene.approximations.iter().any(|a| a.message.contains("aperture")), "{:?}", scene.approximations);
        let scene =
            load_json(r#"{"camera": {"type": "thinlens", "aperture": {"type": "blade", "blades": 6}}}"#).unwrap();
        let said: Vec<&str> = scene.approximations.iter().map(|a| a.message.as_str()).collect();
        assert!(said.iter().any(|m| m.contains("6-bladed aperture") && m.contains("82.7 %")), "{said:?}");
        let scene = load_json(r#"{"camera": {"type": "thinlens", "aperture": 1, "cateye": 0.5}}"#).unwrap();
        let said: Vec<&str> = scene.approximations.iter().map(|a| a.message.as_str()).collect();
        assert!(said.iter().any(|m| m.contains("constant aperture") && m.contains("78.5 %")), "{said:?}");
        assert!(said.iter().any(|m| m.contains("cat-eye")), "{said:?}");
    }
}
