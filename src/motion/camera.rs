//! The data contract's pinhole camera: `world_to_camera` (x right, y down, z forward, OpenCV) and
//! intrinsics, so that `[u, v, 1]ᵀ ∝ intrinsics · X_cam` are continuous pixel coordinates in which
//! pixel (x, y) covers [x, x+1) × [y, y+1) and depth is `Z = X_cam.z`.

use anyhow::{bail, ensure, Result};
use glam::{DAffine3, DMat4, DVec3, DVec4};

/// A pinhole camera in the contract's convention.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    /// World to camera coordinates (x right, y down, z forward); an affine (rigid) transform.
    pub world_to_camera: DMat4,
    /// Focal lengths in pixels.
    pub fx: f64,
    pub fy: f64,
    /// Principal point in continuous pixel coordinates (the image centre is (W/2, H/2)).
    pub cx: f64,
    pub cy: f64,
    /// Image size in pixels.
    pub width: u32,
    pub height: u32,
}

impl CameraModel {
    /// The camera at `position` looking at `look_at` with `up` (not parallel to the view) and a
    /// horizontal field of view of `fov_x_deg` degrees, with square pixels and the principal point
    /// at the image centre: fx = fy = (W/2) / tan(fov_x/2), cx = W/2, cy = H/2.
    ///
    /// Camera x is `forward × up` (right in the image), camera y is `forward × right` (down), so a
    /// camera at the origin looking along +z with up +y has `world_to_camera = diag(−1, −1, 1, 1)`.
    pub fn look_at(
        position: DVec3,
        look_at: DVec3,
        up: DVec3,
        fov_x_deg: f64,
        width: u32,
        height: u32,
    ) -> Result<CameraModel> {
        ensure!(width > 0 && height > 0, "a camera needs at least one pixel, got {width}×{height}");
        ensure!(
            fov_x_deg > 0.0 && fov_x_deg < 180.0,
            "the horizontal field of view must be in (0°, 180°), got {fov_x_deg}°"
        );
        ensure!(
            position.is_finite() && look_at.is_finite() && up.is_finite(),
            "camera position, look-at point and up must be finite"
        );
        let forward = (look_at - position).normalize_or_zero();
        ensure!(forward != DVec3::ZERO, "the look-at point equals the camera position {position}");
        let right = forward.cross(up).normalize_or_zero();
        ensure!(right != DVec3::ZERO, "the up vector {up} is zero or parallel to the view direction {forward}");
        let down = forward.cross(right);
        // Rows right, down, forward; `+ 0.0` turns the −0 of a zero position into +0 for the JSON.
        let translation = -DVec3::new(right.dot(position), down.dot(position), forward.dot(position)) + 0.0;
        let world_to_camera = DMat4::from_cols(
            DVec4::new(right.x, down.x, forward.x, 0.0),
            DVec4::new(right.y, down.y, forward.y, 0.0),
            DVec4::new(right.z, down.z, forward.z, 0.0),
            translation.extend(1.0),
        );
        let focal = (f64::from(width) / 2.0) / (fov_x_deg.to_radians() / 2.0).tan();
        Ok(CameraModel {
            world_to_camera,
            fx: focal,
            fy: focal,
            cx: f64::from(width) / 2.0,
            cy: f64::from(height) / 2.0,
            width,
            height,
        })
    }

    /// The camera as the frame's EXR header records it (`quintet_contract::exr_write::FrameCamera`).
    pub fn frame_camera(&self) -> quintet_contract::exr_write::FrameCamera {
        quintet_contract::exr_write::FrameCamera {
            world_to_camera: std::array::from_fn(|r| self.world_to_camera.row(r).to_array()),
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            width: self.width,
            height: self.height,
        }
    }

    /// The 3×3 intrinsics matrix, rows first, as `sample.json` writes it.
    pub fn intrinsics(&self) -> [[f64; 3]; 3] {
        [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]]
    }

    /// Continuous pixel coordinates and depth `(u, v, z)` of a world point; `None` when it is not
    /// in front of the camera (z ≤ 0).
    pub fn project(&self, world: DVec3) -> Option<(f64, f64, f64)> {
        self.project_camera_space(self.world_to_camera.transform_point3(world))
    }

    /// [`project`](Self::project) of a point (or a direction) already in camera space.
    pub fn project_camera_space(&self, p: DVec3) -> Option<(f64, f64, f64)> {
        (p.z > 0.0).then(|| (self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy, p.z))
    }

    /// The world point at depth `z` (camera z, not distance) behind pixel coordinates `(u, v)`.
    pub fn unproject(&self, u: f64, v: f64, z: f64) -> DVec3 {
        self.camera_to_world().transform_point3(self.camera_ray(u, v) * z)
    }

    /// The world-space unit direction of the ray through pixel coordinates `(u, v)`.
    pub fn ray_direction(&self, u: f64, v: f64) -> DVec3 {
        self.camera_to_world().transform_vector3(self.camera_ray(u, v)).normalize()
    }

    /// The camera-space ray through `(u, v)`, scaled to z = 1 (so `ray · Z` is the point at depth Z).
    pub(crate) fn camera_ray(&self, u: f64, v: f64) -> DVec3 {
        DVec3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0)
    }

    /// `world_to_camera` as an affine transform (its bottom row is checked by [`Self::validate`]).
    pub(crate) fn world_to_camera_affine(&self) -> DAffine3 {
        DAffine3::from_mat4(self.world_to_camera)
    }

    /// The inverse of `world_to_camera` (non-finite when that is singular; see [`Self::validate`]).
    pub(crate) fn camera_to_world(&self) -> DAffine3 {
        self.world_to_camera_affine().inverse()
    }

    /// Same image size and intrinsics, so equal camera-space points give equal pixels.
    pub(crate) fn same_intrinsics(&self, other: &CameraModel) -> bool {
        (self.fx, self.fy, self.cx, self.cy, self.width, self.height)
            == (other.fx, other.fy, other.cx, other.cy, other.width, other.height)
    }

    /// Checks what the flow computation relies on: at least one pixel, finite non-zero focal
    /// lengths, a finite principal point and an invertible affine `world_to_camera`.
    pub(crate) fn validate(&self) -> Result<()> {
        ensure!(self.width > 0 && self.height > 0, "a camera needs at least one pixel");
        ensure!(
            self.fx.is_finite() && self.fy.is_finite() && self.fx != 0.0 && self.fy != 0.0,
            "focal lengths must be finite and non-zero, got fx = {}, fy = {}",
            self.fx,
            self.fy
        );
        ensure!(self.cx.is_finite() && self.cy.is_finite(), "the principal point must be finite");
        check_affine(&self.world_to_camera, "world_to_camera")?;
        ensure!(try_inverse(&self.world_to_camera_affine()).is_some(), "world_to_camera is not invertible");
        Ok(())
    }
}

/// Accepts a finite matrix whose bottom row is (0, 0, 0, 1) up to round-off: a pose, not a
/// projection.
pub(crate) fn check_affine(m: &DMat4, what: &str) -> Result<()> {
    if !m.is_finite() {
        bail!("{what} is not finite: {m}");
    }
    if !m.row(3).abs_diff_eq(DVec4::W, 1e-9) {
        bail!("{what} is not affine (its bottom row is {}, not (0, 0, 0, 1))", m.row(3));
    }
    Ok(())
}

/// The inverse of an affine transform, `None` when it is singular or the inverse overflows.
pub(crate) fn try_inverse(a: &DAffine3) -> Option<DAffine3> {
    let matrix3 = a.matrix3.try_inverse()?;
    let inverse = DAffine3::from_mat3_translation(matrix3, -(matrix3 * a.translation));
    inverse.is_finite().then_some(inverse)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_matches_the_contract_example_exactly() {
        let camera = CameraModel::look_at(DVec3::ZERO, DVec3::Z, DVec3::Y, 60.0, 1280, 780).unwrap();
        assert_eq!(camera.world_to_camera, DMat4::from_diagonal(DVec4::new(-1.0, -1.0, 1.0, 1.0)));
        let focal = 640.0 / 30f64.to_radians().tan();
        assert_eq!(camera.intrinsics(), [[focal, 0.0, 640.0], [0.0, focal, 390.0], [0.0, 0.0, 1.0]]);
        assert!((focal - 1108.51).abs() < 0.005, "{focal}");
        // No negative zeros in what goes to JSON.
        assert!(camera.world_to_camera.to_cols_array().iter().all(|c| *c != 0.0 || c.is_sign_positive()));
    }

    #[test]
    fn project_unproject_and_ray_direction_agree() {
        let camera =
            CameraModel::look_at(DVec3::new(1.0, 2.0, -3.0), DVec3::new(-0.5, 0.3, 4.0), DVec3::Y, 75.0, 97, 41)
                .unwrap();
        let world = camera.unproject(10.25, 33.5, 7.0);
        let (u, v, z) = camera.project(world).unwrap();
        assert!((u - 10.25).abs() < 1e-9 && (v - 33.5).abs() < 1e-9 && (z - 7.0).abs() < 1e-9);
        let position = camera.camera_to_world().translation;
        let direction = camera.ray_direction(10.25, 33.5);
        assert!((direction.length() - 1.0).abs() < 1e-12);
        assert!((world - position).normalize().abs_diff_eq(direction, 1e-12));
        // The world-space ray through the image centre is the view direction.
        let centre = camera.ray_direction(48.5, 20.5);
        assert!(centre.abs_diff_eq((DVec3::new(-0.5, 0.3, 4.0) - position).normalize(), 1e-12));
        assert_eq!(camera.project(position - direction), None);
    }

    #[test]
    fn look_at_rejects_degenerate_cameras() {
        let err = |r: Result<CameraModel>| r.unwrap_err().to_string();
        assert!(err(CameraModel::look_at(DVec3::ONE, DVec3::ONE, DVec3::Y, 60.0, 8, 8)).contains("equals"));
        assert!(err(CameraModel::look_at(DVec3::ZERO, DVec3::Y, DVec3::Y, 60.0, 8, 8)).contains("parallel"));
        assert!(err(CameraModel::look_at(DVec3::ZERO, DVec3::Z, DVec3::Y, 180.0, 8, 8)).contains("field of view"));
        assert!(err(CameraModel::look_at(DVec3::ZERO, DVec3::Z, DVec3::Y, 60.0, 0, 8)).contains("pixel"));
    }
}
