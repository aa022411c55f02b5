//! Ground-truth flow and visibility from frame K to frame J: every pixel's first-hit point is
//! moved rigidly with its primitive and projected by frame J's camera.

use anyhow::{ensure, Result};
use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::camera::CameraModel;
use super::frame::FrameGeometry;
use super::transfer::{Transfer, Transfers};

/// Relative depth tolerance of the occlusion test: frame J sees a point at depth z when one of its
/// depths around the landing point is at least z · (1 − 1%). The 2×2 neighbourhood already covers
/// the depth change across a pixel (2–3% per pixel on grazing floors at 96×64), so this only has to
/// absorb f32 depth storage and the curvature of a surface between pixel centres; surfaces closer
/// than 1% of the depth in front of a point are not taken as occluders.
pub const DEPTH_TOLERANCE: f64 = 0.01;

/// Flows longer than this (in pixels) are shortened to it, keeping their direction. Only points far
/// outside frame J (V = 0) are affected; it keeps such flows finite in f32.
pub const MAX_FLOW_PX: f64 = 1e6;

/// Points with z ≤ `BEHIND_EPSILON · max(|x|, |y|, |z|)` in frame J's camera are projected as if at
/// that z, which puts them at least `fx · 10⁶` pixels off-centre in the direction of their offset.
const BEHIND_EPSILON: f64 = 1e-6;

/// Flow and visibility of every pixel of frame K towards frame J, row-major like the buffers.
#[derive(Debug, Clone, PartialEq)]
pub struct Flow {
    /// `flow_to_J.X`, `flow_to_J.Y` in pixels: `p + xy[p]` is where frame J sees the point of `p`.
    pub xy: Vec<[f32; 2]>,
    /// `flow_to_J.V`: 1 where frame J sees that point (in frame, in front, not occluded), else 0.
    pub visible: Vec<f32>,
}

/// Flow and visibility from frame `from` (K) to frame `to` (J); both must have the same resolution.
///
/// For a surface pixel p with depth Z and id i, the point `Z · ray(p_centre)` of K's camera is moved
/// by `T_i = world_to_camera_J · object_to_world_J[i] · object_to_world_K[i]⁻¹ · camera_to_world_K`
/// (composed once per primitive, in f64) and projected by J's intrinsics to (u, v, z); the flow is
/// (u, v) − p_centre. Bit-equal cameras and poses give exactly zero flow.
///
/// `V = 1` iff z > 0, (u, v) lies in [0, W) × [0, H) and frame J does not show something clearly in
/// front: one of the four depths of the landing point's bilinear (2×2) neighbourhood is ≥
/// z · (1 − [`DEPTH_TOLERANCE`]).
///
/// Points behind frame J's camera (z ≤ 0) get V = 0 and a finite flow: they are projected as if
/// just in front of the camera plane (see `BEHIND_EPSILON`), i.e. far off-frame in the direction of
/// their offset from the optical axis, and like every flow the length is capped at [`MAX_FLOW_PX`].
/// A point exactly at J's camera centre has no direction and gets flow 0, V = 0.
///
/// Environment pixels (Z = +inf) move as directions: d = ray(p_centre) is rotated by `R_J · R_K⁻¹`
/// (no translation) and projected the same way. The contract says V is 1 when that direction is
/// inside frame J; this reads it as also requiring that frame J sees the environment there (some
/// depth of the 2×2 neighbourhood is +inf), which is the same occlusion rule at z = +inf: a
/// direction hidden behind a surface in J is not visible.
///
/// Errors: different resolutions, buffers of the wrong size, a NaN, negative or non-finite depth
/// other than +inf, an id with no pose, a non-affine or singular camera, different primitive
/// counts, or a primitive seen in K whose K pose is singular. Output never holds NaN or Inf. Rows
/// are computed in parallel; the result does not depend on the number of threads.
pub fn flow(from: &FrameGeometry, to: &FrameGeometry) -> Result<Flow> {
    let (width, height) = (from.camera.width, from.camera.height);
    ensure!(
        (width, height) == (to.camera.width, to.camera.height),
        "flow needs frames of one resolution, got {width}×{height} and {}×{}",
        to.camera.width,
        to.camera.height
    );
    ensure!(
        from.object_to_world.len() == to.object_to_world.len(),
        "the frames list {} and {} primitive poses; every frame needs one per primitive",
        from.object_to_world.len(),
        to.object_to_world.len()
    );
    from.validate("K")?;
    to.validate("J")?;
    let transfers = Transfers::new(from, to)?;

    let width = width as usize;
    let mut xy = vec![[0.0; 2]; from.pixel_count()];
    let mut visible = vec![0.0; from.pixel_count()];
    xy.par_chunks_mut(width).zip(visible.par_chunks_mut(width)).enumerate().for_each(|(y, (xy_row, v_row))| {
        for (x, (xy, v)) in xy_row.iter_mut().zip(v_row).enumerate() {
            let p = y * width + x;
            let centre = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            let transfer = transfers.for_pixel(from.depth[p], from.id[p]);
            let landing = land(&from.camera, &to.camera, transfer, centre, f64::from(from.depth[p]));
            let flow = cap_length(landing.pixel - centre);
            *xy = [flow.x as f32, flow.y as f32];
            *v = f32::from(u8::from(landing.in_front && sees(to, landing.pixel, landing.depth)));
        }
    });
    Ok(Flow { xy, visible })
}

/// Where a pixel's point lands in frame J.
#[derive(Debug, Clone, Copy)]
struct Landing {
    /// Continuous pixel coordinates in J (finite, possibly far outside the frame).
    pixel: DVec2,
    /// The point's depth in J, `+inf` for the environment.
    depth: f64,
    /// z > 0 in J's camera.
    in_front: bool,
}

/// Moves the point seen through `centre` at depth `depth` (`+inf`: the environment direction) of
/// camera K into camera J and projects it.
fn land(camera_k: &CameraModel, camera_j: &CameraModel, transfer: Transfer, centre: DVec2, depth: f64) -> Landing {
    let ray = camera_k.camera_ray(centre.x, centre.y);
    let environment = depth == f64::INFINITY;
    match transfer {
        Transfer::Identity => Landing { pixel: centre, depth, in_front: depth > 0.0 },
        Transfer::Affine(t) => {
            let point = if environment { t.transform_vector3(ray) } else { t.transform_point3(ray * depth) };
            let depth = if environment { depth } else { point.z };
            match project(camera_j, point) {
                Some((pixel, in_front)) => Landing { pixel, depth, in_front },
                None => Landing { pixel: centre, depth, in_front: false },
            }
        }
    }
}

/// Projects a camera-space point (or direction) of camera J to finite pixel coordinates and
/// whether it is in front (z > 0); `None` for the camera centre itself (or when the point or an
/// absurd focal length overflows).
/// The point is first scaled to max(|x|, |y|, |z|) = 1, which leaves its projection unchanged and
/// rules out overflow.
fn project(camera: &CameraModel, point: DVec3) -> Option<(DVec2, bool)> {
    let largest = point.abs().max_element();
    if !(largest > 0.0 && largest.is_finite()) {
        return None;
    }
    let unit = point / largest;
    let z = unit.z.max(BEHIND_EPSILON);
    let pixel = DVec2::new(camera.fx * unit.x / z + camera.cx, camera.fy * unit.y / z + camera.cy);
    pixel.is_finite().then_some((pixel, unit.z > 0.0))
}

fn cap_length(flow: DVec2) -> DVec2 {
    let length = flow.length();
    if length > MAX_FLOW_PX {
        flow * (MAX_FLOW_PX / length)
    } else {
        flow
    }
}

/// Frame J sees a point landing at `pixel` with depth `depth` (`+inf`: the environment): the pixel
/// is inside the frame and one of the depths of its bilinear neighbourhood (the up to four pixel
/// centres around it) is at least `depth · (1 − DEPTH_TOLERANCE)`.
fn sees(frame: &FrameGeometry, pixel: DVec2, depth: f64) -> bool {
    let (width, height) = (frame.camera.width as usize, frame.camera.height as usize);
    if !(pixel.x >= 0.0 && pixel.y >= 0.0 && pixel.x < width as f64 && pixel.y < height as f64) {
        return false;
    }
    let neighbours = |c: f64, n: usize| {
        let first = (c - 0.5).floor().max(0.0) as usize;
        [first, (first + 1).min(n - 1)]
    };
    let threshold = depth * (1.0 - DEPTH_TOLERANCE);
    let [x0, x1] = neighbours(pixel.x, width);
    let [y0, y1] = neighbours(pixel.y, height);
    [(x0, y0), (x1, y0), (x0, y1), (x1, y1)].iter().any(|&(x, y)| f64::from(frame.depth[y * width + x]) >= threshold)
}
