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
//! The cost is in the shadow rays. Most points stay put between two frames, and so do most
//! emitters: then a sample's unshadowed light is the same in both frames and so are the
//! surfaces that never move, so the two sums can differ only by the samples that the moving
//! surfaces shadow in one frame and not in the other. Those are found against a small BVH of
//! the moving surfaces alone, and only they are traced through the rest of the scene. Points
//! on moving primitives and samples of moving emitters are traced in full in both frames.
//! The answer is the one that tracing every ray through one BVH over each frame's scene gives
//! (up to the order of summation).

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

/// A point's direct light in one frame: the sums E0 and E of the module's doc.
#[derive(Debug, Clone, Copy, Default)]
struct Lit {
    unshadowed: f64,
    shadowed: f64,
}

/// One frame J that frame K's masks go to, where something moved.
struct Target {
    frame: usize,
    /// Per primitive, as [`VariantLight::motions`].
    motions: Vec<Option<Motion>>,
    /// Per primitive, whether its pose is the same in both frames.
    emitter_still: Vec<bool>,
}

/// What has been traced from one pixel's point in frame K, shared by its targets.
struct Traced {
    /// Per sample: whether the still surfaces shadow it.
    still: Vec<Option<bool>>,
    /// Per sample: whether frame K's moving surfaces shadow it.
    moving_k: Vec<Option<bool>>,
    /// Per sample: whether its shadow ray passes through the moving surfaces' bounds (in any
    /// frame); when it does not, no moving surface shadows it in any frame.
    near_moving: Vec<Option<bool>>,
    /// The point's light in frame K, traced in full (points that move).
    light: Option<Lit>,
}

impl Traced {
    fn new(samples: usize) -> Traced {
        Traced {
            still: vec![None; samples],
            moving_k: vec![None; samples],
            near_moving: vec![None; samples],
            light: None,
        }
    }

    /// Forgets everything, for the next pixel.
    fn clear(&mut self) {
        self.still.fill(None);
        self.moving_k.fill(None);
        self.near_moving.fill(None);
        self.light = None;
    }
}

/// The light has changed when the shadowed sums differ by more than [`LIGHTING_CHANGE`] of the
/// larger unshadowed sum; no light in either frame is no change.
fn differs(difference: f64, unshadowed_k: f64, unshadowed_j: f64) -> bool {
    difference.abs() > LIGHTING_CHANGE * unshadowed_k.max(unshadowed_j)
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

        let changing: Vec<usize> = to.iter().copied().filter(|&j| self.poses[j] != self.poses[k]).collect();
        let changed = self.changed(k, frame, &classes, &changing)?;
        Ok(to
            .iter()
            .map(|j| match changing.iter().position(|c| c == j) {
                None => by_class.clone(),
                Some(t) => {
                    let changed = changed.iter().skip(t).step_by(changing.len());
                    by_class.iter().zip(changed).map(|(&class, &changed)| if changed { 0.0 } else { class }).collect()
                }
            })
            .collect())
    }

    /// Whether each pixel's light changes towards each frame of `to`, pixel by pixel (the
    /// targets of one pixel together, so that they share what is traced in frame K).
    fn changed(&self, k: usize, frame: &ShadedFrame, classes: &[SurfaceClass], to: &[usize]) -> Result<Vec<bool>> {
        let targets = to
            .iter()
            .map(|&j| {
                let emitter_still = self.poses[k].iter().zip(&self.poses[j]).map(|(a, b)| a == b).collect();
                Ok(Target { frame: j, motions: self.motions(k, j, frame, classes)?, emitter_still })
            })
            .collect::<Result<Vec<_>>>()?;
        let width = frame.geometry.camera.width as usize;
        let points = SurfacePoints::new(&frame.geometry);
        let mut changed = vec![false; frame.geometry.pixel_count() * to.len()];
        if to.is_empty() {
            return Ok(changed);
        }
        changed.par_chunks_mut(width * to.len()).enumerate().for_each(|(y, row)| {
            let mut traced = Traced::new(self.samples[k].len());
            for (x, changed) in row.chunks_mut(to.len()).enumerate() {
                let p = y * width + x;
                let Some((point, normal)) = points.at(frame, classes, p) else { continue };
                traced.clear();
                for (changed, target) in changed.iter_mut().zip(&targets) {
                    let motion = target.motions[frame.geometry.id[p] as usize];
                    *changed = match motion {
                        None => self.still_point_changes(k, target, point, normal, &mut traced),
                        Some(motion) => {
                            let before = *traced.light.get_or_insert_with(|| self.light(k, point, normal));
                            let moved_normal = (motion.normals * normal).normalize_or_zero();
                            let after = self.light(target.frame, motion.points.transform_point3(point), moved_normal);
                            differs(after.shadowed - before.shadowed, before.unshadowed, after.unshadowed)
                        }
                    };
                }
            }
        });
        Ok(changed)
    }

    /// Whether the light of a point that stays put (with its normal) changes from frame K to
    /// the target. A sample of an emitter that stays put too gives the same unshadowed light
    /// in both frames and, as the still surfaces are the same, differs only where the moving
    /// surfaces shadow it in one frame and not in the other; only there is the ray through the
    /// still surfaces traced (once per pixel, in `traced`). Samples of moving emitters are
    /// traced in full in both frames.
    fn still_point_changes(&self, k: usize, target: &Target, point: DVec3, normal: DVec3, traced: &mut Traced) -> bool {
        let (j, epsilon) = (target.frame, self.occluders.epsilon);
        let origin = point + epsilon * normal;
        let (mut unshadowed_k, mut unshadowed_j, mut difference) = (0.0, 0.0, 0.0);
        for (s, (sample_k, sample_j)) in self.samples[k].iter().zip(&self.samples[j]).enumerate() {
            if target.emitter_still[sample_k.emitter] {
                let light = sample_k.unshadowed(point, normal, epsilon);
                if light > 0.0 {
                    unshadowed_k += light;
                    unshadowed_j += light;
                    if !*traced.near_moving[s].get_or_insert_with(|| self.occluders.moving_may_shadow(sample_k, origin))
                    {
                        continue;
                    }
                    let shadowed_k =
                        *traced.moving_k[s].get_or_insert_with(|| self.occluders.moving_shadows(k, sample_k, origin));
                    if shadowed_k != self.occluders.moving_shadows(j, sample_k, origin)
                        && !*traced.still[s].get_or_insert_with(|| self.occluders.still_shadows(sample_k, origin))
                    {
                        difference += if shadowed_k { light } else { -light };
                    }
                }
            } else {
                for (sign, frame, sample, unshadowed) in
                    [(-1.0, k, sample_k, &mut unshadowed_k), (1.0, j, sample_j, &mut unshadowed_j)]
                {
                    let light = sample.unshadowed(point, normal, epsilon);
                    if light > 0.0 {
                        *unshadowed += light;
                        if !self.occluders.shadows(frame, sample, origin) {
                            difference += sign * light;
                        }
                    }
                }
            }
        }
        differs(difference, unshadowed_k, unshadowed_j)
    }

    /// A point's direct light in `frame`, every sample traced through that frame's geometry.
    fn light(&self, frame: usize, point: DVec3, normal: DVec3) -> Lit {
        let epsilon = self.occluders.epsilon;
        let origin = point + epsilon * normal;
        lighting(&self.samples[frame], point, normal, epsilon).fold(Lit::default(), |lit, (_, sample, light)| Lit {
            unshadowed: lit.unshadowed + light,
            shadowed: lit.shadowed + if self.occluders.shadows(frame, sample, origin) { 0.0 } else { light },
        })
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
