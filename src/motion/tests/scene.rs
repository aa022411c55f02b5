//! An analytic test scene (an infinite floor and boxes) ray-cast in f64, and the reference flow
//! computed from its exact hit points with the test cameras' own bases. Nothing here goes through
//! the code under test except `CameraModel::look_at` for the camera that is handed to it.

use glam::{DAffine3, DMat4, DQuat, DVec2, DVec3, EulerRot};

use quintet_contract::NO_ID;

use crate::motion::{CameraModel, FrameGeometry};

/// An object-space shape.
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    /// The plane y = 0, seen from both sides.
    Floor,
    /// The cube [−0.5, 0.5]³.
    Cube,
    /// The ball of radius 0.5 around the origin.
    Ball,
}

/// A pinhole camera described by its orthonormal basis (right, down, forward).
#[derive(Debug, Clone, Copy)]
pub struct Pinhole {
    pub position: DVec3,
    pub right: DVec3,
    pub down: DVec3,
    pub forward: DVec3,
    pub fov_x_deg: f64,
    pub width: u32,
    pub height: u32,
}

impl Pinhole {
    /// Looking along +z turned by `yaw_deg` about +y (towards +x) after tilting down by `pitch_deg`.
    pub fn new(position: DVec3, yaw_deg: f64, pitch_deg: f64, fov_x_deg: f64, width: u32, height: u32) -> Pinhole {
        let turn = DQuat::from_euler(EulerRot::YXZ, yaw_deg.to_radians(), pitch_deg.to_radians(), 0.0);
        Pinhole {
            position,
            right: turn * DVec3::NEG_X,
            down: turn * DVec3::NEG_Y,
            forward: turn * DVec3::Z,
            fov_x_deg,
            width,
            height,
        }
    }

    pub fn focal(&self) -> f64 {
        (f64::from(self.width) / 2.0) / (self.fov_x_deg.to_radians() / 2.0).tan()
    }

    /// The camera handed to the code under test.
    pub fn model(&self) -> CameraModel {
        let look_at = self.position + self.forward;
        CameraModel::look_at(self.position, look_at, -self.down, self.fov_x_deg, self.width, self.height).unwrap()
    }

    /// The (unnormalised, forward component 1) world ray through continuous pixel coordinates.
    pub fn ray(&self, pixel: DVec2) -> DVec3 {
        let f = self.focal();
        let offset = pixel - DVec2::new(f64::from(self.width), f64::from(self.height)) / 2.0;
        self.forward + self.right * (offset.x / f) + self.down * (offset.y / f)
    }

    /// Pixel coordinates and depth of a world point, by dot products with the basis.
    pub fn project(&self, point: DVec3) -> (DVec2, f64) {
        self.project_direction(point - self.position)
    }

    /// Pixel coordinates of a world direction (and its forward component).
    pub fn project_direction(&self, direction: DVec3) -> (DVec2, f64) {
        let z = direction.dot(self.forward);
        let size = DVec2::new(f64::from(self.width), f64::from(self.height));
        let offset = DVec2::new(direction.dot(self.right), direction.dot(self.down)) * self.focal() / z;
        (offset + size / 2.0, z)
    }
}

/// The first hit of a ray.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    pub id: u32,
    /// Ray parameter, with the ray from [`Pinhole::ray`] this is the camera depth.
    pub t: f64,
    /// Where on the primitive, in its object coordinates.
    pub object_point: DVec3,
    /// Which smooth piece of the primitive: the axis of a cube's face, else 0.
    pub face: usize,
}

/// Shapes and, per frame, their poses.
#[derive(Debug, Clone)]
pub struct Scene {
    pub shapes: Vec<Shape>,
}

impl Scene {
    /// Floor (id 0), a cube (id 1) and a ball (id 2).
    pub fn standard() -> Scene {
        Scene { shapes: vec![Shape::Floor, Shape::Cube, Shape::Ball] }
    }

    pub fn cast(&self, poses: &[DMat4], origin: DVec3, direction: DVec3) -> Option<Hit> {
        let hits = self.shapes.iter().zip(poses).enumerate().filter_map(|(id, (shape, pose))| {
            let to_object = DAffine3::from_mat4(*pose).inverse();
            let (o, d) = (to_object.transform_point3(origin), to_object.transform_vector3(direction));
            let t = match shape {
                Shape::Floor => Some(-o.y / d.y).filter(|t| *t > 0.0),
                Shape::Cube => cube_entry(o, d),
                Shape::Ball => ball_entry(o, d),
            }?;
            let object_point = o + d * t;
            let face = match shape {
                Shape::Cube => object_point.abs().max_position(),
                Shape::Floor | Shape::Ball => 0,
            };
            Some(Hit { id: id as u32, t, object_point, face })
        });
        hits.min_by(|a, b| a.t.total_cmp(&b.t))
    }
}

/// Slab test against [−0.5, 0.5]³; the entry parameter when it is ahead of the origin.
fn cube_entry(o: DVec3, d: DVec3) -> Option<f64> {
    let (a, b) = ((DVec3::splat(-0.5) - o) / d, (DVec3::splat(0.5) - o) / d);
    let (near, far) = (a.min(b).max_element(), a.max(b).min_element());
    (near <= far && near > 0.0).then_some(near)
}

/// Where the ray enters the ball of radius 0.5, when that is ahead of the origin.
fn ball_entry(o: DVec3, d: DVec3) -> Option<f64> {
    let (a, b, c) = (d.dot(d), o.dot(d), o.dot(o) - 0.25);
    let discriminant = b * b - a * c;
    (discriminant >= 0.0).then(|| (-b - discriminant.sqrt()) / a).filter(|t| *t > 0.0)
}

/// One rendered frame: what the code under test gets, and the exact hits behind it.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub pinhole: Pinhole,
    pub poses: Vec<DMat4>,
    pub hits: Vec<Option<Hit>>,
    pub depth: Vec<f32>,
    pub id: Vec<u32>,
}

impl Rendered {
    pub fn new(scene: &Scene, pinhole: Pinhole, poses: Vec<DMat4>) -> Rendered {
        let (w, h) = (pinhole.width, pinhole.height);
        let hits: Vec<_> = (0..h)
            .flat_map(|y| (0..w).map(move |x| DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5)))
            .map(|centre| scene.cast(&poses, pinhole.position, pinhole.ray(centre)))
            .collect();
        let depth = hits.iter().map(|hit| hit.map_or(f32::INFINITY, |hit| hit.t as f32)).collect();
        let id = hits.iter().map(|hit| hit.map_or(NO_ID, |hit| hit.id)).collect();
        Rendered { pinhole, poses, hits, depth, id }
    }

    pub fn geometry(&self) -> FrameGeometry<'_> {
        FrameGeometry { camera: self.pinhole.model(), depth: &self.depth, id: &self.id, object_to_world: &self.poses }
    }

    pub fn centre(&self, p: usize) -> DVec2 {
        let w = self.pinhole.width as usize;
        DVec2::new((p % w) as f64 + 0.5, (p / w) as f64 + 0.5)
    }
}

/// The exact flow of one pixel and whether frame J sees its point (by casting J's ray through the
/// landing point).
#[derive(Debug, Clone, Copy)]
pub struct Reference {
    pub flow: DVec2,
    pub visible: bool,
}

/// The reference flow of pixel `p` of `k` towards `j`, from the exact hit point moved in object
/// coordinates (or the exact ray direction for the environment).
pub fn reference(scene: &Scene, k: &Rendered, j: &Rendered, p: usize) -> Reference {
    let centre = k.centre(p);
    let cam = &j.pinhole;
    let inside = |pixel: DVec2| {
        pixel.x >= 0.0 && pixel.y >= 0.0 && pixel.x < f64::from(cam.width) && pixel.y < f64::from(cam.height)
    };
    match k.hits[p] {
        Some(hit) => {
            let moved = j.poses[hit.id as usize].transform_point3(hit.object_point);
            let (pixel, z) = cam.project(moved);
            let seen = z > 0.0
                && inside(pixel)
                && scene
                    .cast(&j.poses, cam.position, cam.ray(pixel))
                    .is_some_and(|first| first.id == hit.id && (first.t - z).abs() <= 1e-6 * z);
            Reference { flow: pixel - centre, visible: seen }
        }
        None => {
            let (pixel, z) = cam.project_direction(k.pinhole.ray(centre));
            let seen = z > 0.0 && inside(pixel) && scene.cast(&j.poses, cam.position, cam.ray(pixel)).is_none();
            Reference { flow: pixel - centre, visible: seen }
        }
    }
}

/// A pose from a translation, a turn about +y in degrees and a uniform scale.
pub fn pose(translation: DVec3, yaw_deg: f64, scale: f64) -> DMat4 {
    DMat4::from_scale_rotation_translation(
        DVec3::splat(scale),
        DQuat::from_rotation_y(yaw_deg.to_radians()),
        translation,
    )
}
