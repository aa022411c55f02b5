//! `flow_to_J.reliable`: where the flow from frame K to frame J carries the colour as well as
//! the point (`docs/dataset-format.md`, "Surface classes and reliable motion"). The flow moves
//! a first-hit point with its object; that moves its colour only when the colour is the
//! surface's own (not a reflection or what lies behind glass: the `surface_class`) and when the
//! light falling on it stays the same (no shadow or light moves across it).
//!
//! A point's direct light in a frame is summed over fixed emitter samples ([`super::lighting`])
//! twice: unshadowed (E0) and with shadow rays traced against that frame's geometry (E). The
//! pixel's point and normal, moved with their primitive into frame J, are lit again there with
//! frame J's emitters and geometry; the light has changed when the two E differ by more than
//! [`LIGHTING_CHANGE`] of the larger E0.
//!
//! The cost is in the shadow rays, so they are traced once per frame against the surfaces that
//! never move, and per pair of frames only against those that do, except for points on moving
//! primitives and samples of moving emitters, which are traced again in full. This is exact:
//! the answer is the one a single BVH over frame J's scene gives.

use anyhow::{bail, ensure, Result};
use glam::{DAffine3, DMat3, DMat4, DVec2, DVec3};
use quintet_contract::SurfaceClass;
use rayon::prelude::*;

use super::camera::try_inverse;
use super::frame::FrameGeometry;
use super::lighting::{light_samples, lighting, LightSample, Occluders};
use crate::scene::Scene;

/// The direct light at a point has changed between two frames when its shadowed sums differ
/// by more than this fraction of the larger unshadowed sum (5 %, as the contract says).
pub const LIGHTING_CHANGE: f64 = 0.05;

/// One frame's buffers that reliability reads besides its [`FrameGeometry`].
#[derive(Debug, Clone, Copy)]
pub struct ShadedFrame<'a> {
    pub geometry: FrameGeometry<'a>,
    /// World-space unit normal of the first hit, per pixel (either side of the surface; zero or
    /// non-finite is taken as facing the camera).
    pub normal: &'a [[f32; 3]],
    /// [`SurfaceClass`] code of the first hit, per pixel.
    pub surface_class: &'a [u32],
}

/// The light of every frame of one variant: each frame's emitter samples and poses, and the
/// geometry that shadows them. Built once per variant, used for every pair of frames.
pub struct VariantLight {
    samples: Vec<Vec<LightSample>>,
    poses: Vec<Vec<DMat4>>,
    occluders: Occluders,
}

/// A pixel's light in frame K, kept for the pairs from K.
#[derive(Debug, Clone, Copy, Default)]
struct Lit {
    unshadowed: f64,
    shadowed: f64,
}

impl VariantLight {
    /// From the scene of every frame (`Variant::frame_scene`), which list the same primitives.
    pub fn new(scenes: &[Scene]) -> Result<VariantLight> {
        ensure!(!scenes.is_empty(), "a variant needs at least one frame");
        let primitives = scenes[0].primitives.len();
        ensure!(
            scenes.iter().all(|s| s.primitives.len() == primitives),
            "every frame's scene must list the same primitives"
        );
        Ok(VariantLight {
            samples: scenes.iter().map(light_samples).collect(),
            poses: scenes.iter().map(|s| s.primitives.iter().map(|p| p.to_world).collect()).collect(),
            occluders: Occluders::new(scenes),
        })
    }

    /// The `flow_to_J.reliable` mask of frame `k` towards each frame of `to`, row-major, 1 or 0
    /// per pixel of `frame` (frame `k`'s buffers):
    /// - `environment` and `emissive` pixels are 1 (an emitter's colour is its emission, not
    ///   its lighting), `specular` and `transmissive` 0, a pixel without a finite depth is
    ///   decided by its class alone;
    /// - an `opaque` pixel is 1 iff its direct light is unchanged towards J (see the module).
    ///
    /// When no primitive changes its pose between K and J (the camera alone moves), every
    /// point, normal, emitter and shadow is where it was, and the class alone decides.
    ///
    /// The point is the pixel centre's ray at its depth; the normal is turned to the side the
    /// camera sees and moved into J with its primitive (inverse transpose, renormalised).
    ///
    /// Errors: a frame index out of range, buffers of the wrong size or invalid
    /// ([`FrameGeometry`]'s checks), poses other than the scenes', a class code the contract
    /// does not define, or a seen primitive whose frame-K pose is singular while it moves.
    /// Rows are computed in parallel; the result does not depend on the number of threads.
    pub fn reliable(&self, k: usize, frame: &ShadedFrame, to: &[usize]) -> Result<Vec<Vec<f32>>> {
        let frames = self.poses.len();
        ensure!(k < frames && to.iter().all(|&j| j < frames), "frames {k} → {to:?} of a {frames}-frame variant");
        let geometry = &frame.geometry;
        geometry.validate("K")?;
        let pixels = geometry.pixel_count();
        ensure!(
            frame.normal.len() == pixels && frame.surface_class.len() == pixels,
            "frame K: {} normals and {} surface classes for {pixels} pixels",
            frame.normal.len(),
            frame.surface_class.len()
        );
        ensure!(geometry.object_to_world == self.poses[k].as_slice(), "frame K's poses are not its scene's");
        let classes = classes(frame)?;
        let by_class: Vec<f32> = classes.iter().map(|c| f32::from(u8::from(c.motion_carries_colour()))).collect();

        let lit_k = to.iter().any(|&j| self.poses[j] != self.poses[k]).then(|| self.light_frame(k, frame, &classes));
        let Some((lit, still_clear)) = lit_k else { return Ok(vec![by_class; to.len()]) };
        to.iter()
            .map(|&j| {
                if self.poses[j] == self.poses[k] {
                    return Ok(by_class.clone());
                }
                let changed = self.changed_towards(k, j, frame, &classes, &lit, &still_clear)?;
                Ok(by_class.iter().zip(changed).map(|(&class, changed)| if changed { 0.0 } else { class }).collect())
            })
            .collect()
    }

    /// Frame K's light at each lit pixel, and per pixel and sample whether the still surfaces
    /// leave the sample unshadowed (bit `s % 64` of word `s / 64` of the pixel's words).
    fn light_frame(&self, k: usize, frame: &ShadedFrame, classes: &[SurfaceClass]) -> (Vec<Lit>, Vec<u64>) {
        let samples = &self.samples[k];
        let words = words_per_pixel(samples);
        let width = frame.geometry.camera.width as usize;
        let points = SurfacePoints::new(&frame.geometry);
        let mut lit = vec![Lit::default(); frame.geometry.pixel_count()];
        let mut still_clear = vec![0u64; lit.len() * words];
        let rows = lit.par_chunks_mut(width).zip(still_clear.par_chunks_mut(width * words));
        rows.enumerate().for_each(|(y, (lit_row, clear_row))| {
            for (x, lit) in lit_row.iter_mut().enumerate() {
                let p = y * width + x;
                let Some((point, normal)) = points.at(frame, classes, p) else { continue };
                let origin = point + self.occluders.epsilon * normal;
                for (s, sample, light) in lighting(samples, point, normal, self.occluders.epsilon) {
                    lit.unshadowed += light;
                    if !self.occluders.still_shadows(sample, origin) {
                        clear_row[x * words + s / 64] |= 1 << (s % 64);
                        if !self.occluders.moving_shadows(k, sample, origin) {
                            lit.shadowed += light;
                        }
                    }
                }
            }
        });
        (lit, still_clear)
    }

    /// Per pixel of frame K, whether its light in frame J differs from `lit` (frame K's).
    fn changed_towards(
        &self,
        k: usize,
        j: usize,
        frame: &ShadedFrame,
        classes: &[SurfaceClass],
        lit: &[Lit],
        still_clear: &[u64],
    ) -> Result<Vec<bool>> {
        let motions = self.motions(k, j, frame, classes)?;
        let emitter_still: Vec<bool> = self.poses[k].iter().zip(&self.poses[j]).map(|(a, b)| a == b).collect();
        let (samples, epsilon) = (&self.samples[j], self.occluders.epsilon);
        let words = words_per_pixel(samples);
        let width = frame.geometry.camera.width as usize;
        let points = SurfacePoints::new(&frame.geometry);
        let mut changed = vec![false; lit.len()];
        changed.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
            for (x, changed) in row.iter_mut().enumerate() {
                let p = y * width + x;
                let Some((point_k, normal_k)) = points.at(frame, classes, p) else { continue };
                let motion = &motions[frame.geometry.id[p] as usize];
                let (point, normal) = match motion {
                    None => (point_k, normal_k),
                    Some(m) => (m.points.transform_point3(point_k), (m.normals * normal_k).normalize_or_zero()),
                };
                let origin = point + epsilon * normal;
                let clear = &still_clear[p * words..(p + 1) * words];
                let (mut unshadowed, mut shadowed) = (0.0, 0.0);
                for (s, sample, light) in lighting(samples, point, normal, epsilon) {
                    unshadowed += light;
                    // A still point lit by a still emitter: the sample is where it was in K and
                    // so are the still surfaces; only the moving ones are traced again.
                    let visible = if motion.is_none() && emitter_still[sample.emitter] {
                        clear[s / 64] & (1 << (s % 64)) != 0 && !self.occluders.moving_shadows(j, sample, origin)
                    } else {
                        !self.occluders.shadows(j, sample, origin)
                    };
                    if visible {
                        shadowed += light;
                    }
                }
                let before = lit[p];
                *changed = (before.shadowed - shadowed).abs() > LIGHTING_CHANGE * before.unshadowed.max(unshadowed);
            }
        });
        Ok(changed)
    }

    /// How each primitive moves in the world from frame K to frame J: `None` when its pose is
    /// the same (its points stay exactly where they are).
    fn motions(
        &self,
        k: usize,
        j: usize,
        frame: &ShadedFrame,
        classes: &[SurfaceClass],
    ) -> Result<Vec<Option<Motion>>> {
        let motions: Vec<Option<Option<Motion>>> = self.poses[k]
            .iter()
            .zip(&self.poses[j])
            .map(|(pose_k, pose_j)| {
                if pose_k == pose_j {
                    return Some(None);
                }
                let points = DAffine3::from_mat4(*pose_j) * try_inverse(&DAffine3::from_mat4(*pose_k))?;
                Some(Some(Motion { points, normals: points.matrix3.inverse().transpose() }))
            })
            .collect();
        let lit = |p: &usize| classes[*p] == SurfaceClass::Opaque && frame.geometry.depth[*p] != f32::INFINITY;
        if let Some(p) = (0..classes.len()).filter(lit).find(|&p| motions[frame.geometry.id[p] as usize].is_none()) {
            let width = frame.geometry.camera.width as usize;
            bail!(
                "frame K sees primitive {} at pixel ({}, {}) but its pose there is singular, so its motion is undefined",
                frame.geometry.id[p],
                p % width,
                p / width
            );
        }
        Ok(motions.into_iter().map(|m| m.expect("checked above")).collect())
    }
}

/// A primitive's world-space motion between two frames.
#[derive(Debug, Clone, Copy)]
struct Motion {
    points: DAffine3,
    /// The inverse transpose of the linear part.
    normals: DMat3,
}

/// The world-space first-hit points of one frame's pixels.
struct SurfacePoints {
    camera_to_world: DAffine3,
}

impl SurfacePoints {
    fn new(geometry: &FrameGeometry) -> SurfacePoints {
        SurfacePoints { camera_to_world: geometry.camera.camera_to_world() }
    }

    /// The point and unit normal, turned towards the camera, of pixel `p` when its direct light
    /// is checked (an `opaque` pixel with a finite depth); a zero or non-finite normal is
    /// replaced by the direction to the camera.
    fn at(&self, frame: &ShadedFrame, classes: &[SurfaceClass], p: usize) -> Option<(DVec3, DVec3)> {
        let depth = frame.geometry.depth[p];
        if classes[p] != SurfaceClass::Opaque || depth == f32::INFINITY {
            return None;
        }
        let width = frame.geometry.camera.width as usize;
        let centre = DVec2::new((p % width) as f64 + 0.5, (p / width) as f64 + 0.5);
        let ray = frame.geometry.camera.camera_ray(centre.x, centre.y);
        let point = self.camera_to_world.transform_point3(ray * f64::from(depth));
        let towards_camera = -self.camera_to_world.transform_vector3(ray).normalize();
        let normal = DVec3::from(frame.normal[p].map(f64::from)).normalize_or_zero();
        let normal = if normal == DVec3::ZERO { towards_camera } else { normal };
        Some((point, if normal.dot(towards_camera) < 0.0 { -normal } else { normal }))
    }
}

/// 64-bit words per pixel for one bit per sample (at least one, so rows are never empty).
fn words_per_pixel(samples: &[LightSample]) -> usize {
    samples.len().div_ceil(64).max(1)
}

/// The frame's classes, or the first undefined code in row-major order.
fn classes(frame: &ShadedFrame) -> Result<Vec<SurfaceClass>> {
    frame
        .surface_class
        .iter()
        .enumerate()
        .map(|(p, &code)| {
            SurfaceClass::from_code(code).ok_or_else(|| {
                let width = frame.geometry.camera.width as usize;
                anyhow::anyhow!(
                    "frame K: pixel ({}, {}) has surface class {code}, which the contract does not define",
                    p % width,
                    p / width
                )
            })
        })
        .collect()
}
