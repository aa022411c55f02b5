//! The camera of a variant and its motion: a camera in free space aimed at a visible point of
//! a random surface, then one of the camera paths (`motion.camera_paths`) and a displacement,
//! redrawn while it fails the pre-render filters (path through a surface, clearance, look-at
//! point hidden). Recorded under `randomization.camera` and `randomization.motion`.

use glam::DVec3;
use rand::RngExt;
use serde_json::json;

use super::objects::{pose_at, AddedObject};
use super::{reject, CameraPath, Drawer, Rejection, ENCLOSURE_DIRECTIONS};
use crate::geometry::{Bvh, Triangle};
use crate::scene::{Camera, Lens, Scene};

impl Drawer<'_> {
    /// A camera in free space aimed at a visible point on a random object. Returns the
    /// camera and the aimed-at surface point.
    pub(super) fn camera(
        &mut self,
        scene: &Scene,
        triangles: &[Triangle],
        bvh: &Bvh,
    ) -> Result<(Camera, (usize, DVec3)), Rejection> {
        let size = self.base.size;
        let clearance = self.recipe.camera.clearance * size;
        let surfaces: Vec<usize> = scene.surfaces().map(|(i, _, _)| i).collect();
        if surfaces.is_empty() {
            return Err(reject("no_camera", "the scene has no surfaces to look at"));
        }
        for _ in 0..self.recipe.camera.attempts {
            let position = self.point_in_bounds(clearance);
            if bvh.nearest_distance(position, clearance).is_some() {
                continue;
            }
            if bvh.enclosure(position, ENCLOSURE_DIRECTIONS) < self.base.camera_enclosure - 0.1 {
                continue;
            }
            let object = surfaces[self.rng.random_range(0..surfaces.len())];
            let own: Vec<&Triangle> = triangles.iter().filter(|t| t.primitive as usize == object).collect();
            if own.is_empty() {
                continue;
            }
            let triangle = own[self.rng.random_range(0..own.len())];
            let (mut u, mut v): (f64, f64) = (self.rng.random(), self.rng.random());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let [a, b, c] = triangle.vertices;
            let target = a + (b - a) * u + (c - a) * v;
            let distance = (target - position).length();
            let [lo, hi] = self.recipe.camera.look_distance;
            if distance < lo * size || distance > hi * size || bvh.occluded(position, target) {
                continue;
            }
            let fov_x_deg = self.uniform(self.recipe.camera.fov_deg);
            let camera = Camera {
                position,
                look_at: target,
                up: camera_up(position, target),
                fov_x_deg,
                resolution: (self.recipe.resolution[0], self.recipe.resolution[1]),
                lens: Lens::Pinhole,
            };
            self.record.insert(
                "camera".into(),
                json!({
                    "position": position.to_array(), "look_at": target.to_array(), "fov_x_deg": fov_x_deg,
                    "look_at_object": scene.primitives[object].name, "look_at_primitive": object,
                }),
            );
            return Ok((camera, (object, target)));
        }
        Err(reject(
            "no_camera",
            format!("no free camera position with a visible object in {} attempts", self.recipe.camera.attempts),
        ))
    }

    /// Draws the camera path and its displacement; one that fails a pre-render filter is drawn
    /// again, up to `motion.redraws` times, before the variant is rejected with the last
    /// failure. Returns the path, the displacement and the number of redraws.
    pub(super) fn camera_motion(
        &mut self,
        scene: &Scene,
        bvh: &Bvh,
        camera: &Camera,
        target: (usize, DVec3),
        moves: &[AddedObject],
    ) -> Result<(CameraPath, DVec3, u32), Rejection> {
        let look_distance = (camera.look_at - camera.position).length();
        let mut failure = None;
        for redraws in 0..=self.recipe.motion.redraws {
            let path = CameraPath::parse(&self.pick(&self.recipe.motion.camera_paths.clone()));
            let displacement =
                self.unit_vector() * self.uniform(self.recipe.motion.camera_displacement) * look_distance;
            match self.check_camera_motion(scene, bvh, camera, path.end(camera, displacement).0, target, moves) {
                Ok(()) => return Ok((path, displacement, redraws)),
                Err(rejection) => failure = Some(rejection),
            }
        }
        Err(failure.expect("at least one draw"))
    }

    /// The pre-render filters of a camera motion: the path, its clearance, and the look-at
    /// point's visibility at the first and last frame.
    fn check_camera_motion(
        &self,
        scene: &Scene,
        bvh: &Bvh,
        camera: &Camera,
        end_position: DVec3,
        (object, point): (usize, DVec3),
        moves: &[AddedObject],
    ) -> Result<(), Rejection> {
        let start = camera.position;
        if start != end_position && bvh.occluded(start, end_position) {
            return Err(reject("camera_path_crosses_surface", "the camera's path passes through a surface"));
        }
        let clearance = self.recipe.camera.clearance * self.base.size;
        let checks = self.recipe.filters.path_checks.max(1);
        for i in 0..=checks {
            let p = start.lerp(end_position, f64::from(i) / f64::from(checks));
            if let Some(d) = bvh.nearest_distance(p, clearance) {
                return Err(reject(
                    "camera_clearance",
                    format!("the camera comes within {d:.4} of a surface (clearance {clearance:.4})"),
                ));
            }
        }
        let local = scene.primitives[object].to_world.inverse().transform_point3(point);
        for (t, position) in [(0.0, start), (1.0, end_position)] {
            let seen = pose_at(scene, moves, object, t).transform_point3(local);
            if bvh.occluded(position, seen) {
                return Err(reject(
                    "look_at_hidden",
                    format!("the look-at object `{}` is hidden at t = {t}", scene.primitives[object].name),
                ));
            }
        }
        Ok(())
    }
}

/// World up, unless the view is (nearly) vertical, where world z serves instead.
pub(super) fn camera_up(position: DVec3, look_at: DVec3) -> DVec3 {
    let forward = (look_at - position).normalize_or_zero();
    let up = if forward.y.abs() > 0.999 { DVec3::Z } else { DVec3::Y };
    (up - forward * forward.dot(up)).normalize()
}
