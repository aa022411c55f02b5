//! Tungsten's `instances` primitive (`Instance.cpp`): copies of a few master primitives, each
//! placed by its own rotation and translation.
//!
//! `masters` is a list of primitives (each with its own transform and BSDF); `instances` lists
//! `{"id": master index, "transform": matrix}`. Tungsten keeps only each instance transform's
//! translation and rotation (its scale is dropped), and applies the `instances` primitive's own
//! transform to the translations and its rotation to the copies. A copy is shaded with its
//! master's BSDF but emits the `instances` primitive's `emission` (Tungsten hits the instance,
//! not the master, so a master's own emission is never seen; `power` gives no light, its factor
//! being 0). quintet makes each copy a primitive of its own, so each has its own id.

use glam::{DMat4, DQuat};

use super::super::model::{Primitive, PrimitiveKind};
use super::super::node::{Error, Node};
use super::super::transform;
use super::{whole_number, Loader};

impl Loader {
    /// The copies of an `instances` primitive, in the order of its list.
    pub(super) fn instances(&mut self, node: Node<'_>, name: &str) -> Result<Vec<Primitive>, Error> {
        for key in ["instancesA", "instancesB"] {
            if node.has(key) {
                return Err(node.error_at(key, binary_instances()));
            }
        }
        node.f64_or("ratio", 0.0)?;
        let to_world = node.with("transform", transform::parse)?.unwrap_or(DMat4::IDENTITY);
        let masters = node
            .with("masters", |list| {
                list.each(|master| {
                    if master.str_required("type")? == "instances" {
                        return Err(master.error_at("type", "a master of `instances` cannot itself be `instances`"));
                    }
                    self.primitive(master)
                })
            })?
            .unwrap_or_default();
        let emission = node.with("emission", |e| self.texture(e))?;
        let emission = match node.with("power", |p| self.texture(p))? {
            Some(_) => {
                self.approximate(
                    &node,
                    name,
                    "`power` replaces `emission` and gives no light: Tungsten's power-to-radiance factor for \
                     `instances` is 0",
                );
                None
            }
            None => emission,
        };
        for (i, master) in masters.iter().enumerate() {
            let PrimitiveKind::Surface(surface) = &master.kind else {
                return Err(
                    node.error(format!("master {i} (`{}`) is not a surface: it cannot be instanced", master.name))
                );
            };
            if surface.emission.is_some() && surface.emission != emission {
                self.approximate(
                    &node,
                    name,
                    format!(
                        "master `{}` emits, but Tungsten shows the `instances` primitive's emission on its copies \
                         instead, as quintet does",
                        master.name
                    ),
                );
            }
        }
        let placements = node.with("instances", |list| match list.value {
            super::Value::String(_) => Err(list.error(binary_instances())),
            _ => list.each(|instance| {
                let id = instance.get_or("id", 0, |n| whole_number(n, 0))? as usize;
                if id >= masters.len() {
                    return Err(instance.error_at(
                        "id",
                        format!(
                            "there are {} masters: an id runs from 0 to {}",
                            masters.len(),
                            masters.len().max(1) - 1
                        ),
                    ));
                }
                let m = instance.with("transform", transform::parse)?.unwrap_or(DMat4::IDENTITY);
                Ok((id, m))
            }),
        })?;
        let rotation = rigid_rotation(to_world);
        Ok(placements
            .unwrap_or_default()
            .into_iter()
            .enumerate()
            .map(|(i, (id, m))| {
                let master = &masters[id];
                let position = to_world.transform_point3(m.w_axis.truncate());
                let place = DMat4::from_translation(position) * DMat4::from_quat(rotation * rigid_rotation(m));
                let mut kind = master.kind.clone();
                if let PrimitiveKind::Surface(surface) = &mut kind {
                    surface.emission = emission.clone();
                }
                Primitive { name: format!("{name} #{i} ({})", master.name), to_world: place * master.to_world, kind }
            })
            .collect())
    }
}

/// The rotation Tungsten keeps of a transform: its normalised columns, as a quaternion.
fn rigid_rotation(m: DMat4) -> DQuat {
    DQuat::from_mat3(&transform::extract_rotation(m)).normalize()
}

fn binary_instances() -> &'static str {
    "Tungsten's binary instance files (lossy or LZO-compressed placements) are not read by quintet: list the \
     placements in the scene as `\"instances\": [{\"id\": 0, \"transform\": …}]`"
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::super::super::model::Shape;
    use super::super::load_str;

    #[test]
    fn each_instance_is_its_master_moved_rotated_and_never_scaled() {
        let scene = load_str(
            r#"{"primitives": [{"type": "instances", "name": "trees", "emission": 2,
                "transform": {"position": [0, 10, 0], "scale": 2},
                "masters": [{"type": "sphere", "transform": {"position": [1, 0, 0]}}, {"type": "cube", "emission": 5}],
                "instances": [{"id": 0, "transform": {"position": [3, 0, 0], "rotation": [0, 0, 90], "scale": 7}},
                              {"id": 1}]}]}"#,
        )
        .unwrap();
        assert_eq!(scene.primitives.len(), 2);
        assert_eq!(scene.primitives[0].name, "trees #0 (sphere primitives[0].masters[0])");
        // The sphere's centre: master offset (1, 0, 0) turned 90° about z, at 2 · (3, 0, 0) + (0, 10, 0).
        let centre = scene.primitives[0].to_world.transform_point3(DVec3::ZERO);
        assert!(centre.abs_diff_eq(DVec3::new(6.0, 11.0, 0.0), 1e-9), "{centre}");
        let scale = scene.primitives[0].to_world.transform_vector3(DVec3::X).length();
        assert!((scale - 1.0).abs() < 1e-9, "neither the instance's nor the primitive's scale: {scale}");
        for primitive in &scene.primitives {
            let crate::scene::PrimitiveKind::Surface(surface) = &primitive.kind else { panic!() };
            assert_eq!(surface.emission, Some(crate::scene::Texture::Constant(DVec3::splat(2.0))));
        }
        let crate::scene::PrimitiveKind::Surface(cube) = &scene.primitives[1].kind else { panic!() };
        assert!(matches!(cube.shape, Shape::Cube));
        assert!(scene.approximations.iter().any(|a| a.message.contains("master `cube")), "{:?}", scene.approximations);
    }

    #[test]
    fn binary_instance_files_and_bad_ids_are_errors() {
        for (json, says) in [
            (
                r#"{"type": "instances", "masters": [{"type": "cube"}], "instances": "trees.bin"}"#,
                "binary instance files",
            ),
            (
                r#"{"type": "instances", "masters": [{"type": "cube"}], "instancesA": "a.bin"}"#,
                "primitives[0].instancesA",
            ),
            (r#"{"type": "instances", "masters": [{"type": "cube"}], "instances": [{"id": 1}]}"#, "from 0 to 0"),
            (r#"{"type": "instances", "masters": [{"type": "point"}], "instances": [{"id": 0}]}"#, "not a surface"),
            (r#"{"type": "instances", "masters": [{"type": "instances"}]}"#, "cannot itself be `instances`"),
        ] {
            let err = load_str(&format!(r#"{{"primitives": [{json}]}}"#)).unwrap_err().to_string();
            assert!(err.contains(says), "{says} in {err}");
        }
    }
}
