//! Where a backend puts the scene's camera and objects: renderer-neutral geometry that both
//! backends build their descriptions from.

use glam::{DMat3, DMat4};

use crate::scene::{Camera, Scene};

/// The camera's look-at frame: columns left, up, forward, origin (image-left is local +x; Mitsuba's
/// `look_at` matrix, and Blender's with two columns negated).
pub fn camera_to_world(camera: &Camera) -> DMat4 {
    let forward = (camera.look_at - camera.position).normalize();
    let left = camera.up.cross(forward).normalize();
    let up = forward.cross(left);
    DMat4::from_cols(left.extend(0.0), up.extend(0.0), forward.extend(0.0), camera.position.extend(1.0))
}

/// Near and far clip distances that contain the whole scene, whatever its scale (Mitsuba's
/// defaults, 0.01 and 10⁴, would clip scenes modelled in kilometres or micrometres).
pub fn clip_range(scene: &Scene, camera: &Camera) -> (f64, f64) {
    let bounds = scene.bounds();
    let reach = if bounds.is_empty() {
        (camera.look_at - camera.position).length()
    } else {
        let centre = (bounds.min + bounds.max) * 0.5;
        (centre - camera.position).length() + bounds.diagonal()
    };
    let far = 2.0 * reach.max(f64::MIN_POSITIVE);
    (far * 1e-7, far)
}

/// The part of a linear map with its columns normalised (Tungsten's `extractRotation`).
pub fn orthonormal_part(m: DMat3) -> DMat3 {
    DMat3::from_cols(m.x_axis.normalize(), m.y_axis.normalize(), m.z_axis.normalize())
}
