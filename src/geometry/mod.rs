//! Renderer-independent geometry over a [`Scene`](crate::scene::Scene): every surface as world-space
//! triangles (spheres kept analytic), a bounding volume hierarchy over them, and the queries that
//! cheap filters need before anything is rendered — ray casts, segment occlusion, clearance
//! (distance to the nearest surface), interpenetration of moved or added objects, and how enclosed
//! a point is.
//!
//! Every tolerance is relative to the diagonal of the geometry's bounds ([`Bvh::epsilon`]), so a
//! scene scaled by any factor gives the same answers.
//!
//! Fibres (`Shape::Curves`) are left out: they are hair and fur, far thinner than anything the
//! filters care about, and treating them as solid would reject every camera near a furry object.

mod bounds;
mod bvh;
mod distance;
mod element;
mod enclosure;
mod overlap;
mod ray;
mod tessellate;

use glam::DVec3;

use crate::scene::Bounds;

pub use bvh::{Bvh, Hit, RELATIVE_EPSILON};
pub use enclosure::fibonacci_directions;
pub use tessellate::{primitive_triangles, scene_triangles, sphere_center_radius, CIRCLE_SEGMENTS};

/// Whether the segment from `a` to `b` passes through `bounds`: the cheap test before tracing
/// against what lies inside them. Exact slab arithmetic, the BVH's own, so a segment that misses
/// a box misses every surface a BVH inside it holds.
pub fn segment_meets(bounds: &Bounds, a: DVec3, b: DVec3) -> bool {
    ray::Ray::new(a, b - a).is_some_and(|ray| ray.enters(bounds, 0.0, 1.0).is_some())
}

/// Whether the ray from `origin` along `direction` passes through `bounds` (as [`segment_meets`]).
pub fn ray_meets(bounds: &Bounds, origin: DVec3, direction: DVec3) -> bool {
    ray::Ray::new(origin, direction).is_some_and(|ray| ray.enters(bounds, 0.0, f64::INFINITY).is_some())
}

/// A world-space triangle of one surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    /// Counter-clockwise seen from the front (the side `(v1 − v0) × (v2 − v0)` points to).
    pub vertices: [DVec3; 3],
    /// The surface it belongs to, as an index into `Scene::primitives`.
    pub primitive: u32,
}
