//! The self-check of a sample just written, before it is moved into place: its files are read
//! back as a reader would (`sample.json` through the contract, every listed file's size and
//! sha256, every contract channel of every frame and the camera in each frame's header), and
//! at a seeded subset of pixels its depth, ids and flows are recomputed by a path that shares
//! nothing with the renderer's buffers: the pixel-centre ray of sample.json's camera is cast
//! against a BVH of the frame's geometry ([`crate::geometry`], f64), the hit is moved rigidly
//! with its primitive (sample.json's poses) and projected by the other frame's camera.
//!
//! Why: the flows are computed from the renderer's depth and ids, so a wrong buffer, camera,
//! pose or file would give flows that agree with the buffers and are still wrong; only an
//! independent path catches it, and a sample that fails is rejected (`self_check`) instead of
//! silently training a model on it. The result goes into `sample.json`'s `self_check`
//! ([`SelfCheck`]); the measures are deterministic (the pixels come from the sample's seed).
//!
//! Fibres (`Shape::Curves`) are not in the BVH: pixels whose `id` is a fibre are left out.

use std::path::Path;

use glam::{DMat4, DVec2, DVec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use quintet_contract::channels::quintuplet::{flow_to, ALBEDO, COLOR, DEPTH, ID, NORMAL};
use quintet_contract::exr_read::{ExrChannels, HeaderCamera};
use quintet_contract::records::{SampleRecord, SelfCheck};
use quintet_contract::{frame_file, NO_ID};

use crate::geometry::Bvh;
use crate::motion::CameraModel;
use crate::package::{read_sample, sha256_hex};
use crate::scene::{PrimitiveKind, Shape};
use crate::variant::Variant;

/// Pixels cast per frame (all of them in a smaller image): 320 per sample, a few milliseconds
/// of ray casts, enough to see a buffer that is wrong anywhere but at a few pixels.
pub const PIXELS_PER_FRAME: usize = 64;

/// Largest relative depth error: how far the point the file's depth puts on the pixel's ray lies
/// from the cast surface (along its normal), relative to the larger of the two depths. Measured
/// across the surface, not along the ray, so that a renderer's tessellation of a curved surface
/// (Blender's spheres are 256×128 meshes: 7.5e-5 of the radius) stays that small even where
/// the ray grazes it; the renderer intersects in f32 (~1e-6), so anything near 1e-3 is a
/// wrong buffer.
pub const MAX_DEPTH_REL_ERROR: f64 = 1e-3;

/// Largest flow error in pixels. Both flows are exact reprojections; they differ by the f32
/// depth and flow storage (well below 1e-3 px at these resolutions), so 0.05 px is a bug.
pub const MAX_FLOW_ERROR_PX: f64 = 0.05;

/// Largest fraction of cast pixels whose `id` differs from the ray cast's primitive. A pixel
/// centre within f32 round-off of a silhouette, or on a disk's rim (the BVH holds a 48-gon),
/// may legitimately see the other surface; 2 % is several such pixels in a 320-pixel check.
pub const MAX_ID_MISMATCH_FRACTION: f64 = 0.02;

/// Largest relative difference between a header's camera and sample.json's: the header's
/// matrices are f32 (rounding ≤ 6e-8), its intrinsics exact.
pub const MAX_HEADER_CAMERA_ERROR: f64 = 1e-6;

/// Flows are compared where the point lands within this many image sizes of frame J: beyond,
/// the contract caps and bends flows of points behind or far off the camera.
const LANDING_MARGIN: f64 = 1.0;

/// Mixed into the sample's seed for the pixels to check, so they are not the variant's draws.
const PIXEL_SEED_SALT: u64 = 0x5e1f_c4ec_4000_0001;

/// Checks the sample written in `dir` (its `sample.json` and frames) against `variant`'s
/// geometry, the scene each frame was rendered from. Never fails: what cannot be read is a
/// failure of the check.
pub fn check_sample(dir: &Path, variant: &Variant) -> SelfCheck {
    let mut failures = Vec::new();
    let record = match read_sample(dir) {
        Ok(record) => record,
        Err(error) => return failed(without_folder(vec![format!("sample.json does not read: {error:#}")], dir)),
    };
    check_files(dir, &record, &mut failures);
    let frames = match read_frames(dir, &record, variant, &mut failures) {
        Some(frames) => frames,
        None => return failed(without_folder(failures, dir)),
    };
    let fibres: Vec<bool> = variant
        .scene
        .primitives
        .iter()
        .map(|p| matches!(&p.kind, PrimitiveKind::Surface(s) if matches!(s.shape, Shape::Curves(_))))
        .collect();
    let mut check = measure(&frames, &fibres, record.seed);
    check.header_camera_max_error = frames.iter().map(|f| f.header_error).fold(0.0, f64::max);
    failures.extend(std::mem::take(&mut check.failures));
    judge(check, without_folder(failures, dir))
}

/// Failures name files by their name in the sample folder, not by the temporary folder's path,
/// so that the rejection record is the same wherever the dataset is written.
fn without_folder(failures: Vec<String>, dir: &Path) -> Vec<String> {
    let prefix = format!("{}/", dir.display());
    failures.into_iter().map(|f| f.replace(&prefix, "")).collect()
}

/// A check that could not measure anything.
fn failed(failures: Vec<String>) -> SelfCheck {
    SelfCheck { failures, passed: false, ..SelfCheck::default() }
}

/// Every file `files` lists has its size and sha256, and every frame is listed.
fn check_files(dir: &Path, record: &SampleRecord, failures: &mut Vec<String>) {
    for (name, entry) in &record.files {
        match std::fs::read(dir.join(name)) {
            Err(error) => failures.push(format!("{name} does not read: {error}")),
            Ok(bytes) if bytes.len() as u64 != entry.bytes => {
                failures.push(format!("{name} has {} bytes, sample.json says {}", bytes.len(), entry.bytes))
            }
            Ok(bytes) if sha256_hex(&bytes) != entry.sha256 => {
                failures.push(format!("{name}'s sha256 is not sample.json's"))
            }
            Ok(_) => {}
        }
    }
    for k in 0..record.frames.len() {
        if !record.files.contains_key(&frame_file(k)) {
            failures.push(format!("sample.json's files do not list {}", frame_file(k)));
        }
    }
}

/// A frame's `flow_to_J.X` and `flow_to_J.Y`.
pub(crate) type FlowXy = (Vec<f32>, Vec<f32>);

/// One frame as the check reads it: sample.json's camera and poses, the file's depth, ids and
/// flows, and the BVH of the geometry it was rendered from.
pub(crate) struct CheckedFrame {
    pub camera: CameraModel,
    /// Object to world of every primitive, in id order.
    pub poses: Vec<DMat4>,
    pub bvh: std::sync::Arc<Bvh>,
    pub depth: Vec<f32>,
    pub id: Vec<u32>,
    /// `flows[j]`: `flow_to_j`; `None` for the frame itself.
    pub flows: Vec<Option<FlowXy>>,
    /// The header camera's difference from sample.json's ([`HeaderCamera::max_error`]).
    pub header_error: f64,
}

/// Reads every frame's channels and header, or `None` (with the failures) when one does not
/// read, lacks a contract channel or is not the recorded size.
fn read_frames(
    dir: &Path,
    record: &SampleRecord,
    variant: &Variant,
    failures: &mut Vec<String>,
) -> Option<Vec<CheckedFrame>> {
    let [width, height] = record.resolution;
    let count = record.frames.len();
    if count != variant.frames.len() {
        failures.push(format!("sample.json has {count} frames, the variant {}", variant.frames.len()));
        return None;
    }
    if record.objects.len() != variant.scene.primitives.len() {
        let primitives = variant.scene.primitives.len();
        failures.push(format!("sample.json lists {} objects for {primitives} primitives", record.objects.len()));
        return None;
    }
    let before = failures.len();
    let mut bvhs: Vec<std::sync::Arc<Bvh>> = Vec::with_capacity(count);
    let mut frames = Vec::with_capacity(count);
    for (k, frame) in record.frames.iter().enumerate() {
        let name = frame_file(k);
        let path = dir.join(&name);
        let camera = camera_of(&frame.camera, width, height);
        let poses: Option<Vec<DMat4>> = record
            .objects
            .iter()
            .map(|object| {
                frame.object_to_world.get(&object.name).map(|rows| DMat4::from_cols_array_2d(rows).transpose())
            })
            .collect();
        let Some(poses) = poses else {
            failures.push(format!("frame {k} of sample.json lacks an object's pose"));
            continue;
        };
        let header_error = match HeaderCamera::read(&path) {
            Ok(header) => header.max_error(&camera.frame_camera()),
            Err(error) => {
                failures.push(format!("{error:#}"));
                continue;
            }
        };
        let file = match ExrChannels::read(&path) {
            Ok(file) => file,
            Err(error) => {
                failures.push(format!("{error:#}"));
                continue;
            }
        };
        if (file.width(), file.height()) != (width as usize, height as usize) {
            failures.push(format!("{name} is {}×{}, sample.json says {width}×{height}", file.width(), file.height()));
            continue;
        }
        let others = (0..count).filter(|&j| j != k).flat_map(flow_to);
        let required = [COLOR.names, ALBEDO.names, NORMAL.names, DEPTH.names, ID.names].concat();
        let missing: Vec<String> =
            required.iter().map(|n| n.to_string()).chain(others).filter(|n| !file.has(n)).collect();
        if !missing.is_empty() {
            failures.push(format!("{name} lacks the contract's channels {}", missing.join(", ")));
            continue;
        }
        let (Ok(depth), Ok(id)) = (file.float(DEPTH.names[0]), file.uint(ID.names[0])) else {
            failures.push(format!("{name}: `Z` is not float or `id` not uint"));
            continue;
        };
        let flows: Option<Vec<Option<FlowXy>>> = (0..count)
            .map(|j| {
                let [x, y, _] = flow_to(j);
                if j == k {
                    return Some(None);
                }
                Some(Some((file.float(&x).ok()?.to_vec(), file.float(&y).ok()?.to_vec())))
            })
            .collect();
        let Some(flows) = flows else {
            failures.push(format!("{name}: a flow channel is not float"));
            continue;
        };
        // Frames with the same poses have the same geometry: one BVH for them.
        let same = (k > 0).then(|| &variant.frames[k - 1].object_to_world) == Some(&variant.frames[k].object_to_world);
        let bvh = match bvhs.last() {
            Some(last) if same => last.clone(),
            _ => std::sync::Arc::new(Bvh::for_scene(&variant.frame_scene(k))),
        };
        bvhs.push(bvh.clone());
        frames.push(CheckedFrame { camera, poses, bvh, depth: depth.to_vec(), id: id.to_vec(), flows, header_error });
    }
    (failures.len() == before).then_some(frames)
}

/// sample.json's camera of a frame as the contract's camera model.
fn camera_of(camera: &quintet_contract::records::CameraRecord, width: u32, height: u32) -> CameraModel {
    let k = camera.intrinsics;
    CameraModel {
        world_to_camera: DMat4::from_cols_array_2d(&camera.world_to_camera).transpose(),
        fx: k[0][0],
        fy: k[1][1],
        cx: k[0][2],
        cy: k[1][2],
        width,
        height,
    }
}

/// What a cast pixel's ray found: a surface point of a primitive, or a direction to the
/// environment.
enum Seen {
    Surface(DVec3, usize),
    Environment(DVec3),
}

/// Casts the seeded pixels of every frame and compares with the frames' depth, ids and flows.
/// `fibres[i]` says primitive i is a fibre. The measures are in the result; its `failures`
/// are left for [`judge`].
pub(crate) fn measure(frames: &[CheckedFrame], fibres: &[bool], seed: u64) -> SelfCheck {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ PIXEL_SEED_SALT);
    let mut check = SelfCheck::default();
    let mut mismatches = 0u64;
    for frame in frames {
        let camera = &frame.camera;
        let (width, height) = (camera.width as usize, camera.height as usize);
        let origin = camera.camera_to_world().translation;
        for p in pixels_to_check(width * height, &mut rng) {
            let file_id = frame.id[p];
            if fibres.get(file_id as usize).copied().unwrap_or(false) {
                continue;
            }
            check.pixels += 1;
            let centre = DVec2::new((p % width) as f64 + 0.5, (p / width) as f64 + 0.5);
            let direction = camera.ray_direction(centre.x, centre.y);
            let hit = frame.bvh.intersect(origin, direction, f64::INFINITY);
            if hit.map_or(NO_ID, |h| h.primitive) != file_id {
                mismatches += 1;
                continue;
            }
            let (seen, depth, incidence) = match hit {
                Some(hit) => {
                    let point = origin + hit.t * direction;
                    let depth = camera.world_to_camera.transform_point3(point).z;
                    (Seen::Surface(point, hit.primitive as usize), depth, direction.normalize().dot(hit.normal).abs())
                }
                None => (Seen::Environment(direction), f64::INFINITY, 1.0),
            };
            let written = f64::from(frame.depth[p]);
            let across = if written.is_finite() && depth.is_finite() { incidence } else { 1.0 };
            let error = depth_error(written, depth) * across;
            check.depth_max_rel_error = check.depth_max_rel_error.max(error);
            for (j, other) in frames.iter().enumerate() {
                let Some((flow_x, flow_y)) = &frame.flows[j] else { continue };
                let Some(landing) = landing(&seen, frame, other) else { continue };
                let written = DVec2::new(f64::from(flow_x[p]), f64::from(flow_y[p]));
                check.flow_max_error_px = check.flow_max_error_px.max((landing - centre - written).length());
                check.flow_comparisons += 1;
            }
        }
    }
    check.id_mismatch_fraction = if check.pixels == 0 { 0.0 } else { mismatches as f64 / check.pixels as f64 };
    check
}

/// The pixels of an image of `count` pixels to cast, ascending: all of them up to
/// [`PIXELS_PER_FRAME`], else that many distinct ones drawn from `rng`.
fn pixels_to_check(count: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    if count <= PIXELS_PER_FRAME {
        return (0..count).collect();
    }
    let mut chosen = std::collections::BTreeSet::new();
    while chosen.len() < PIXELS_PER_FRAME {
        chosen.insert(rng.random_range(0..count));
    }
    chosen.into_iter().collect()
}

/// |a − b| relative to the larger of the two: the relative error for close depths, 1 when one
/// is the environment (+inf) and the other not, 0 when both are.
fn depth_error(written: f64, cast: f64) -> f64 {
    if written == cast {
        return 0.0;
    }
    if !written.is_finite() || !cast.is_finite() {
        return 1.0;
    }
    (written - cast).abs() / written.abs().max(cast.abs())
}

/// Where frame `to`'s camera sees what a pixel of `from` saw (a point moved rigidly with its
/// primitive, or a direction), in continuous pixels; `None` behind the camera or farther than
/// [`LANDING_MARGIN`] image sizes outside it.
fn landing(seen: &Seen, from: &CheckedFrame, to: &CheckedFrame) -> Option<DVec2> {
    let camera = &to.camera;
    let pixel = match *seen {
        Seen::Surface(point, i) => {
            let moved = to.poses[i] * from.poses[i].inverse();
            let (u, v, _) = camera.project(moved.transform_point3(point))?;
            DVec2::new(u, v)
        }
        Seen::Environment(direction) => {
            let (u, v, _) = camera.project_camera_space(camera.world_to_camera.transform_vector3(direction))?;
            DVec2::new(u, v)
        }
    };
    let size = DVec2::new(f64::from(camera.width), f64::from(camera.height));
    let near = pixel.cmpge(-LANDING_MARGIN * size).all() && pixel.cmple((1.0 + LANDING_MARGIN) * size).all();
    (near && pixel.is_finite()).then_some(pixel)
}

/// The measures against their limits: the failures in words, and whether it passed.
fn judge(mut check: SelfCheck, mut failures: Vec<String>) -> SelfCheck {
    let limits = [
        ("depth relative error", check.depth_max_rel_error, MAX_DEPTH_REL_ERROR),
        ("flow error (px)", check.flow_max_error_px, MAX_FLOW_ERROR_PX),
        ("id mismatch fraction", check.id_mismatch_fraction, MAX_ID_MISMATCH_FRACTION),
        ("header camera error", check.header_camera_max_error, MAX_HEADER_CAMERA_ERROR),
    ];
    for (what, value, limit) in limits {
        if value > limit {
            failures.push(format!("{what} {value:.3e} is over its limit {limit:e}"));
        }
    }
    check.passed = failures.is_empty();
    check.failures = failures;
    check
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::geometry::Triangle;
    use crate::motion::{self, FrameGeometry};

    /// Two triangles of the quad `a b c d`.
    fn quad([a, b, c, d]: [DVec3; 4], primitive: u32) -> [Triangle; 2] {
        [Triangle { vertices: [a, b, c], primitive }, Triangle { vertices: [a, c, d], primitive }]
    }

    /// A Cornell-like box open towards −z (floor 0, left 1, right 2, ceiling 3, back 4) and a
    /// block (5) at `offset` from its rest pose: the block's corners are the cube [−¼, ¼]³.
    fn cornell(offset: DVec3) -> Vec<Triangle> {
        let v = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
        let mut triangles = Vec::new();
        for (corners, id) in [
            ([v(-1., 0., -1.), v(1., 0., -1.), v(1., 0., 2.), v(-1., 0., 2.)], 0),
            ([v(-1., 0., -1.), v(-1., 0., 2.), v(-1., 2., 2.), v(-1., 2., -1.)], 1),
            ([v(1., 0., -1.), v(1., 2., -1.), v(1., 2., 2.), v(1., 0., 2.)], 2),
            ([v(-1., 2., -1.), v(-1., 2., 2.), v(1., 2., 2.), v(1., 2., -1.)], 3),
            ([v(-1., 0., 2.), v(1., 0., 2.), v(1., 2., 2.), v(-1., 2., 2.)], 4),
        ] {
            triangles.extend(quad(corners, id));
        }
        let c = v(0.3, 0.25, 1.0) + offset;
        let h = 0.25;
        for (axis, u, w) in
            [(DVec3::X, DVec3::Y, DVec3::Z), (DVec3::Y, DVec3::Z, DVec3::X), (DVec3::Z, DVec3::X, DVec3::Y)]
        {
            for n in [axis, -axis] {
                let corner = |su: f64, sv: f64| c + h * (n + su * u + sv * w);
                triangles.extend(quad([corner(-1., -1.), corner(1., -1.), corner(1., 1.), corner(-1., 1.)], 5));
            }
        }
        triangles
    }

    /// Frames as the generator makes them: depth and ids from pixel-centre first hits (in
    /// f32, as a renderer stores them) and the flows of [`motion::flow`] from those.
    fn rendered(
        cameras: &[CameraModel],
        offsets: &[DVec3],
        geometry: impl Fn(DVec3) -> Vec<Triangle>,
    ) -> Vec<CheckedFrame> {
        let mut frames: Vec<CheckedFrame> = cameras
            .iter()
            .zip(offsets)
            .map(|(camera, offset)| {
                let bvh = Arc::new(Bvh::new(geometry(*offset)));
                let (width, height) = (camera.width as usize, camera.height as usize);
                let origin = camera.camera_to_world().translation;
                let (mut depth, mut id) = (Vec::new(), Vec::new());
                for p in 0..width * height {
                    let (u, v) = ((p % width) as f64 + 0.5, (p / width) as f64 + 0.5);
                    let direction = camera.ray_direction(u, v);
                    match bvh.intersect(origin, direction, f64::INFINITY) {
                        Some(hit) => {
                            depth.push(camera.world_to_camera.transform_point3(origin + hit.t * direction).z as f32);
                            id.push(hit.primitive);
                        }
                        None => {
                            depth.push(f32::INFINITY);
                            id.push(NO_ID);
                        }
                    }
                }
                let mut poses = vec![DMat4::IDENTITY; 6];
                poses[5] = DMat4::from_translation(*offset);
                CheckedFrame { camera: *camera, poses, bvh, depth, id, flows: Vec::new(), header_error: 0.0 }
            })
            .collect();
        fn frame_geometry(f: &CheckedFrame) -> FrameGeometry<'_> {
            FrameGeometry { camera: f.camera, depth: &f.depth, id: &f.id, object_to_world: &f.poses }
        }
        let flows: Vec<Vec<Option<FlowXy>>> = (0..frames.len())
            .map(|k| {
                (0..frames.len())
                    .map(|j| {
                        (j != k).then(|| {
                            let flow = motion::flow(&frame_geometry(&frames[k]), &frame_geometry(&frames[j])).unwrap();
                            (flow.xy.iter().map(|f| f[0]).collect(), flow.xy.iter().map(|f| f[1]).collect())
                        })
                    })
                    .collect()
            })
            .collect();
        for (frame, flows) in frames.iter_mut().zip(flows) {
            frame.flows = flows;
        }
        frames
    }

    fn cameras(width: u32, height: u32) -> Vec<CameraModel> {
        (0..3)
            .map(|k| {
                let position = DVec3::new(0.1 * k as f64, 1.0, -2.5);
                CameraModel::look_at(position, DVec3::new(0.0, 0.8, 1.0), DVec3::Y, 60.0, width, height).unwrap()
            })
            .collect()
    }

    const OFFSETS: [DVec3; 3] = [DVec3::ZERO, DVec3::new(0.05, 0.0, 0.0), DVec3::new(0.1, 0.0, 0.02)];

    fn all_finite(check: &SelfCheck) -> bool {
        [check.depth_max_rel_error, check.flow_max_error_px, check.id_mismatch_fraction].iter().all(|v| v.is_finite())
    }

    #[test]
    fn a_cornell_box_passes_with_round_off_errors_only() {
        let frames = rendered(&cameras(48, 32), &OFFSETS, cornell);
        let check = judge(measure(&frames, &[false; 6], 7), Vec::new());
        eprintln!("{check:?}");
        assert!(check.passed, "{check:?}");
        assert_eq!(check.pixels, 3 * PIXELS_PER_FRAME as u64);
        assert!(check.flow_comparisons > 300, "{check:?}");
        assert!(check.depth_max_rel_error < 1e-6 && check.flow_max_error_px < 1e-3, "{check:?}");
        assert_eq!(check.id_mismatch_fraction, 0.0);
        let again = judge(measure(&frames, &[false; 6], 7), Vec::new());
        assert_eq!(again, check, "the same sample gives the same check");
    }

    #[test]
    fn a_corrupted_depth_flow_or_id_is_caught() {
        let clean = rendered(&cameras(48, 32), &OFFSETS, cornell);
        let check_of = |frames: &[CheckedFrame]| judge(measure(frames, &[false; 6], 7), Vec::new());

        let mut frames = rendered(&cameras(48, 32), &OFFSETS, cornell);
        frames[1].depth.iter_mut().for_each(|z| *z *= 1.01);
        let check = check_of(&frames);
        assert!(!check.passed && check.depth_max_rel_error > 9e-3, "{check:?}");
        assert!(check.failures.iter().any(|f| f.contains("depth")), "{check:?}");

        let mut frames = clean;
        frames[2].flows[0].as_mut().unwrap().0.iter_mut().for_each(|x| *x += 0.2);
        let check = check_of(&frames);
        assert!(!check.passed && (check.flow_max_error_px - 0.2).abs() < 1e-3, "{check:?}");

        let mut frames = rendered(&cameras(48, 32), &OFFSETS, cornell);
        frames[0].id.iter_mut().filter(|i| **i == 4).for_each(|i| *i = 3);
        let check = check_of(&frames);
        assert!(!check.passed && check.id_mismatch_fraction > 0.02, "{check:?}");
    }

    #[test]
    fn fibre_pixels_are_left_out() {
        let frames = rendered(&cameras(48, 32), &OFFSETS, cornell);
        let mut fibres = [false; 6];
        fibres[4] = true;
        let check = measure(&frames, &fibres, 7);
        assert!(check.pixels < 3 * PIXELS_PER_FRAME as u64 && check.pixels > 0, "{check:?}");
    }

    #[test]
    fn a_one_pixel_image_is_checked_at_its_pixel() {
        let frames = rendered(&cameras(1, 1), &OFFSETS, cornell);
        let check = judge(measure(&frames, &[false; 6], 3), Vec::new());
        assert!(check.passed && check.pixels == 3 && check.flow_comparisons == 6, "{check:?}");
    }

    #[test]
    fn an_all_environment_sample_has_finite_measures() {
        let frames = rendered(&cameras(20, 10), &OFFSETS, |_| Vec::new());
        assert!(frames.iter().all(|f| f.id.iter().all(|&i| i == NO_ID)));
        let check = judge(measure(&frames, &[false; 6], 3), Vec::new());
        assert!(check.passed && all_finite(&check) && check.flow_comparisons > 0, "{check:?}");
        assert!(check.flow_max_error_px < 1e-3, "{check:?}");
        let json = serde_json::to_string(&check).unwrap();
        assert!(!json.contains("NaN") && !json.contains("null"), "{json}");
    }

    #[test]
    fn depth_error_is_relative_and_bounded() {
        assert_eq!(depth_error(2.0, 2.0), 0.0);
        assert!((depth_error(2.02, 2.0) - 0.02 / 2.02).abs() < 1e-15);
        assert_eq!(depth_error(f64::INFINITY, 3.0), 1.0);
        assert_eq!(depth_error(3.0, f64::INFINITY), 1.0);
        assert_eq!(depth_error(f64::INFINITY, f64::INFINITY), 0.0);
    }
}
