//! What one rendered frame contributes to the motion computation, and the checks that make the
//! per-pixel arithmetic safe (no panics, no NaN) on anything a caller can pass.

use anyhow::{bail, ensure, Context, Result};
use glam::DMat4;

use super::camera::{check_affine, CameraModel};

/// What one frame contributes: its camera, depth and id buffers (row-major, row 0 at the top,
/// `width × height` each) and each primitive's pose.
#[derive(Debug, Clone, Copy)]
pub struct FrameGeometry<'a> {
    pub camera: CameraModel,
    /// Camera-space depth `Z = X_cam.z` of the first hit through each pixel centre, `+inf` where
    /// the pixel sees the environment.
    pub depth: &'a [f32],
    /// The primitive of the first hit, [`quintet_contract::NO_ID`] for none (ignored where depth is `+inf`).
    pub id: &'a [u32],
    /// Object-to-world pose of every primitive in this frame, indexed by primitive id.
    pub object_to_world: &'a [DMat4],
}

impl FrameGeometry<'_> {
    pub(crate) fn pixel_count(&self) -> usize {
        self.camera.width as usize * self.camera.height as usize
    }

    /// Checks the camera, the buffer sizes, the poses, that every depth is `+inf` or finite and
    /// non-negative, and that every surface pixel names a primitive that has a pose. Reports the
    /// first offending pixel in row-major order, so the message does not depend on threads.
    pub(crate) fn validate(&self, name: &str) -> Result<()> {
        self.camera.validate().with_context(|| format!("frame {name}'s camera"))?;
        let (width, pixels) = (self.camera.width as usize, self.pixel_count());
        ensure!(
            self.depth.len() == pixels && self.id.len() == pixels,
            "frame {name}: {} depth and {} id values for {}×{} pixels",
            self.depth.len(),
            self.id.len(),
            self.camera.width,
            self.camera.height
        );
        for (i, pose) in self.object_to_world.iter().enumerate() {
            check_affine(pose, &format!("frame {name}: object_to_world of primitive {i}"))?;
        }
        let primitives = self.object_to_world.len();
        let bad = self
            .depth
            .iter()
            .zip(self.id)
            .position(|(&z, &id)| z != f32::INFINITY && !(z >= 0.0 && z.is_finite() && (id as usize) < primitives));
        if let Some(p) = bad {
            bail!(
                "frame {name}: pixel ({}, {}) has depth {} and id {}; a surface pixel needs a finite depth ≥ 0 \
                 and one of the {primitives} primitive ids",
                p % width,
                p / width,
                self.depth[p],
                self.id[p]
            );
        }
        Ok(())
    }
}
