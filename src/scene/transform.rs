//! Tungsten's transforms: a row-major 16-number matrix, or an object of `position`, `scale`,
//! `rotation` (degrees, Tungsten's `Mat4f::rotYXZ`), `look_at`/`up` and explicit axes.
//! See `docs/tungsten-format.md` §2 for the rules this follows.

use glam::{DMat3, DMat4, DVec3};

use super::json::Value;
use super::node::{Error, Node};

/// Reads a `transform` value into an object-to-world matrix.
pub fn parse(node: Node<'_>) -> Result<DMat4, Error> {
    match node.value {
        Value::Array(items) if items.len() == 16 => {
            let m = node.as_vector::<16>()?;
            Ok(DMat4::from_cols_array(&m).transpose())
        }
        Value::Array(items) => Err(node.error(format!("a matrix needs 16 numbers (row-major), found {}", items.len()))),
        Value::Object(_) => parse_object(node),
        _ => Err(node.error("expected a transform: an object (position, rotation, scale, …) or 16 numbers")),
    }
}

/// Which axes the object names explicitly, as Tungsten tracks them.
#[derive(Clone, Copy)]
struct Explicit {
    x: bool,
    y: bool,
    z: bool,
}

fn parse_object(node: Node<'_>) -> Result<DMat4, Error> {
    for key in node.keys() {
        if !["position", "scale", "rotation", "look_at", "up", "x_axis", "y_axis", "z_axis"].contains(&key) {
            return Err(node.error(format!(
                "unknown transform key `{key}` (known: position, scale, rotation, look_at, up, x_axis, y_axis, z_axis)"
            )));
        }
    }
    let position = node.vec3_or("position", DVec3::ZERO)?;
    let axis = |key: &str| node.with(key, |n| n.as_vec3());
    // Explicit axes override `up` and `look_at`, as in Tungsten.
    let x_axis = axis("x_axis")?;
    let y_axis = axis("y_axis")?.or(axis("up")?);
    let z_axis = axis("z_axis")?.or(axis("look_at")?.map(|target| target - position));
    let explicit = Explicit { x: x_axis.is_some(), y: y_axis.is_some(), z: z_axis.is_some() };
    let (x, y, z) = (x_axis.unwrap_or(DVec3::X), y_axis.unwrap_or(DVec3::Y), z_axis.unwrap_or(DVec3::Z));
    for (name, axis, is_explicit) in [("x", x, explicit.x), ("y", y, explicit.y), ("z", z, explicit.z)] {
        if is_explicit && (axis.length_squared() == 0.0 || !axis.is_finite()) {
            let what =
                if name == "z" { "`look_at` equals `position` (or `z_axis` is zero)" } else { "an axis is zero" };
            return Err(node.error(format!("{what}: the {name} axis has no direction")));
        }
    }
    let basis = orthonormal_basis(x, y, z, explicit);
    let scale = node.vec3_or("scale", DVec3::ONE)?;
    let rotation = node.vec3_or("rotation", DVec3::ZERO)?;
    let linear = rot_yxz_degrees(rotation) * basis * DMat3::from_diagonal(scale);
    Ok(DMat4::from_cols(
        linear.x_axis.extend(0.0),
        linear.y_axis.extend(0.0),
        linear.z_axis.extend(0.0),
        position.extend(1.0),
    ))
}

/// Tungsten's Gram–Schmidt over the axes in an order set by which are explicit, then made
/// right-handed by flipping the first implicit axis (or z when all are explicit).
fn orthonormal_basis(x: DVec3, y: DVec3, z: DVec3, explicit: Explicit) -> DMat3 {
    let (mut x, mut y, mut z) = (x, y, z);
    match (explicit.x, explicit.y, explicit.z) {
        (true, false, false) => gram_schmidt(&mut x, &mut z, &mut y),
        (false, true, false) => gram_schmidt(&mut y, &mut z, &mut x),
        (true, true, false) => gram_schmidt(&mut y, &mut x, &mut z),
        (true, false, true) => gram_schmidt(&mut z, &mut x, &mut y),
        _ => gram_schmidt(&mut z, &mut y, &mut x),
    }
    if x.cross(y).dot(z) < 0.0 {
        if !explicit.x {
            x = -x;
        } else if !explicit.y {
            y = -y;
        } else {
            z = -z;
        }
    }
    DMat3::from_cols(x, y, z)
}

fn gram_schmidt(a: &mut DVec3, b: &mut DVec3, c: &mut DVec3) {
    *a = a.normalize();
    *b -= *a * a.dot(*b);
    if b.length_squared() < 1e-5 {
        let e = if a.x.abs() > a.y.abs() { DVec3::Y } else { DVec3::X };
        *b = a.cross(e).normalize();
    } else {
        *b = b.normalize();
    }
    *c -= *a * a.dot(*c);
    *c -= *b * b.dot(*c);
    if c.length_squared() < 1e-5 {
        *c = a.cross(*b);
    } else {
        *c = c.normalize();
    }
}

/// The rotation part of `m` as Tungsten's `Mat4f::extractRotation` takes it: the columns of its
/// 3×3 normalised (a zero column stays the unit axis).
pub fn extract_rotation(m: DMat4) -> DMat3 {
    let linear = DMat3::from_mat4(m);
    DMat3::from_cols(
        linear.x_axis.normalize_or(DVec3::X),
        linear.y_axis.normalize_or(DVec3::Y),
        linear.z_axis.normalize_or(DVec3::Z),
    )
}

/// Tungsten's `Mat4f::rotYXZ` for angles in degrees: Ry(−ry) · Rx(rx) · Rz(rz) in
/// column-vector terms (the y angle's sign is flipped).
pub fn rot_yxz_degrees(angles: DVec3) -> DMat3 {
    let r = angles * (std::f64::consts::PI / 180.0);
    DMat3::from_rotation_y(-r.y) * DMat3::from_rotation_x(r.x) * DMat3::from_rotation_z(r.z)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::super::json;
    use super::*;

    fn transform(text: &str) -> Result<DMat4, Error> {
        let value = json::parse(text).unwrap();
        parse(Node::root(&value, Path::new("t.json"), &super::super::node::ReadKeys::default()))
    }

    fn close(a: DVec3, b: DVec3) -> bool {
        (a - b).length() < 1e-12
    }

    /// The 3×3 that Tungsten's `Mat4f::rotYXZ` writes out element by element.
    fn tungsten_rot_yxz(rx: f64, ry: f64, rz: f64) -> DMat3 {
        let (sx, cx) = rx.to_radians().sin_cos();
        let (sy, cy) = ry.to_radians().sin_cos();
        let (sz, cz) = rz.to_radians().sin_cos();
        DMat3::from_cols_array(&[
            cy * cz - sy * sx * sz,
            cx * sz,
            sy * cz + cy * sx * sz,
            -cy * sz - sy * sx * cz,
            cx * cz,
            -sy * sz + cy * sx * cz,
            -sy * cx,
            -sx,
            cy * cx,
        ])
    }

    #[test]
    fn rotation_matches_tungsten_element_by_element() {
        for (rx, ry, rz) in
            [(30.0, 0.0, 0.0), (0.0, 40.0, 0.0), (0.0, 0.0, 50.0), (10.0, -75.0, 123.0), (0.0, 46.1511, 180.0)]
        {
            let ours = rot_yxz_degrees(DVec3::new(rx, ry, rz));
            let theirs = tungsten_rot_yxz(rx, ry, rz);
            assert!(ours.abs_diff_eq(theirs, 1e-12), "{rx} {ry} {rz}: {ours} vs {theirs}");
        }
        assert!(close(rot_yxz_degrees(DVec3::new(90.0, 0.0, 0.0)) * DVec3::Y, DVec3::Z));
        // The y sign flip: +90° about y takes +x to +z (a plain Ry would take it to −z).
        assert!(close(rot_yxz_degrees(DVec3::new(0.0, 90.0, 0.0)) * DVec3::X, DVec3::Z));
    }

    #[test]
    fn object_form_is_translate_rotate_scale() {
        let m = transform(r#"{"position": [1, 2, 3], "scale": [2, 3, 4], "rotation": [0, 0, 90]}"#).unwrap();
        // S then Rz(90°) then T: local +x (scaled to 2) turns to +y.
        assert!(close(m.transform_point3(DVec3::X), DVec3::new(1.0, 4.0, 3.0)));
        assert!(close(m.transform_point3(DVec3::ZERO), DVec3::new(1.0, 2.0, 3.0)));
        let scalar = transform(r#"{"scale": 35.5}"#).unwrap();
        assert!(close(scalar.transform_vector3(DVec3::ONE), DVec3::splat(35.5)));
        assert_eq!(transform("{}").unwrap(), DMat4::IDENTITY);
    }

    #[test]
    fn matrix_form_is_row_major() {
        let m = transform("[1,0,0,5, 0,1,0,6, 0,0,1,7, 0,0,0,1]").unwrap();
        assert!(close(m.transform_point3(DVec3::ZERO), DVec3::new(5.0, 6.0, 7.0)));
        assert!(transform("[1, 2, 3]").unwrap_err().to_string().contains("16 numbers"));
    }

    #[test]
    fn look_at_points_local_z_at_the_target() {
        let m = transform(r#"{"position": [0, 1, 5], "look_at": [0, 1, 0], "up": [0, 1, 0]}"#).unwrap();
        assert!(close(m.transform_vector3(DVec3::Z), DVec3::NEG_Z));
        assert!(close(m.transform_vector3(DVec3::Y), DVec3::Y));
        // Right-handed: local x = y × z, which is image-left for a camera.
        assert!(close(m.transform_vector3(DVec3::X), DVec3::NEG_X));
    }

    #[test]
    fn up_parallel_to_view_still_gives_a_basis() {
        let m = transform(r#"{"position": [0, 0, 0], "look_at": [0, 5, 0], "up": [0, 1, 0]}"#).unwrap();
        let basis = DMat3::from_mat4(m);
        assert!(basis.to_cols_array().iter().all(|v| v.is_finite()));
        assert!((basis.determinant() - 1.0).abs() < 1e-9);
        assert!(close(basis * DVec3::Z, DVec3::Y));
    }

    #[test]
    fn look_at_equal_to_position_is_an_error() {
        let err = transform(r#"{"position": [1, 1, 1], "look_at": [1, 1, 1]}"#).unwrap_err().to_string();
        assert!(err.contains("`look_at` equals `position`"), "{err}");
        let err = transform(r#"{"positon": [1, 1, 1]}"#).unwrap_err().to_string();
        assert!(err.contains("unknown transform key `positon`"), "{err}");
    }
}
