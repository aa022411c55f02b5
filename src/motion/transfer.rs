//! The per-primitive maps from frame K's camera space to frame J's, composed once per flow so the
//! per-pixel work is one affine transform and one projection, all in f64.

use anyhow::{bail, Result};
use glam::DAffine3;

use super::camera::try_inverse;
use super::frame::FrameGeometry;

/// How a camera-space point (or direction) of frame K becomes one of frame J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Transfer {
    /// Nothing changes relative to the camera (bit-equal cameras and poses): the flow is exactly
    /// zero, with no round-off from composing a matrix with its inverse.
    Identity,
    /// `X_J = T · X_K`; for the environment only the linear part is used (directions).
    Affine(DAffine3),
}

/// The transfers of one K → J pair: one for the environment (rotation only) and one per primitive.
#[derive(Debug)]
pub(crate) struct Transfers {
    pub environment: Transfer,
    /// `None` for a primitive whose frame-K pose is singular (its points have no object
    /// coordinates); [`Transfers::new`] fails if frame K sees such a primitive.
    pub primitives: Vec<Option<Transfer>>,
}

impl Transfers {
    /// Composes `T_i = world_to_camera_J · object_to_world_J[i] · object_to_world_K[i]⁻¹ ·
    /// camera_to_world_K` for every primitive, and `R_J · R_K⁻¹` for the environment. Both frames
    /// must already be validated and list the same number of primitives.
    pub fn new(from: &FrameGeometry, to: &FrameGeometry) -> Result<Transfers> {
        let (camera_k, camera_j) = (&from.camera, &to.camera);
        let same_intrinsics = camera_k.same_intrinsics(camera_j);
        let same_camera = same_intrinsics && camera_k.world_to_camera == camera_j.world_to_camera;
        let world_to_camera_j = camera_j.world_to_camera_affine();
        let camera_to_world_k = camera_k.camera_to_world();

        let rotation_k = camera_k.world_to_camera_affine().matrix3;
        let environment = if same_intrinsics && rotation_k == world_to_camera_j.matrix3 {
            Transfer::Identity
        } else {
            let rotation = world_to_camera_j.matrix3 * camera_to_world_k.matrix3;
            Transfer::Affine(DAffine3::from_mat3(rotation))
        };

        let primitives = from
            .object_to_world
            .iter()
            .zip(to.object_to_world)
            .map(|(pose_k, pose_j)| {
                if same_camera && pose_k == pose_j {
                    return Some(Transfer::Identity);
                }
                let world_to_object_k = try_inverse(&DAffine3::from_mat4(*pose_k))?;
                let motion = DAffine3::from_mat4(*pose_j) * world_to_object_k;
                let transfer = world_to_camera_j * motion * camera_to_world_k;
                transfer.is_finite().then_some(Transfer::Affine(transfer))
            })
            .collect::<Vec<_>>();

        // Only a primitive that frame K shows needs a defined motion; most flows have none undefined.
        if primitives.iter().any(Option::is_none) {
            let undefined = |p: &usize| from.depth[*p] != f32::INFINITY && primitives[from.id[*p] as usize].is_none();
            if let Some(p) = (0..from.pixel_count()).find(undefined) {
                let width = from.camera.width as usize;
                bail!(
                    "frame K sees primitive {} at pixel ({}, {}) but its pose there is singular (or its motion \
                     overflows), so the motion of its points is undefined",
                    from.id[p],
                    p % width,
                    p / width
                );
            }
        }
        Ok(Transfers { environment, primitives })
    }

    /// The transfer of a pixel of frame K with this depth and id (environment for `+inf` depth).
    pub fn for_pixel(&self, depth: f32, id: u32) -> Transfer {
        if depth == f32::INFINITY {
            self.environment
        } else {
            self.primitives[id as usize].expect("checked in Transfers::new")
        }
    }
}
