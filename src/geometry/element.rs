//! What a BVH leaf holds: a triangle or an analytic sphere, with every per-element query
//! dispatched in one place.

use glam::DVec3;

use super::distance::{point_sphere_distance, point_triangle_distance};
use super::overlap::{triangle_crosses_sphere, triangles_cross};
use super::ray::{ray_sphere, ray_triangle, Ray};
use super::Triangle;
use crate::scene::Bounds;

#[derive(Debug, Clone, Copy)]
pub(crate) enum Element {
    Triangle(Triangle),
    /// Spheres stay exact: a tessellation fine enough for 1e-3 accuracy would cost thousands of
    /// triangles per sphere and still be off at grazing angles.
    Sphere {
        center: DVec3,
        radius: f64,
        primitive: u32,
    },
}

impl Element {
    pub fn primitive(&self) -> u32 {
        match self {
            Element::Triangle(t) => t.primitive,
            Element::Sphere { primitive, .. } => *primitive,
        }
    }

    /// Finite, and of non-zero size: what the BVH keeps (anything else can never be hit).
    pub fn is_usable(&self) -> bool {
        match self {
            Element::Triangle(t) => {
                let [a, b, c] = t.vertices;
                let area = (b - a).cross(c - a).length();
                area > 0.0 && area.is_finite()
            }
            Element::Sphere { center, radius, .. } => center.is_finite() && radius.is_finite() && *radius > 0.0,
        }
    }

    pub fn bounds(&self) -> Bounds {
        match self {
            Element::Triangle(t) => {
                let [a, b, c] = t.vertices;
                Bounds { min: a.min(b).min(c), max: a.max(b).max(c) }
            }
            Element::Sphere { center, radius, .. } => {
                Bounds { min: *center - DVec3::splat(*radius), max: *center + DVec3::splat(*radius) }
            }
        }
    }

    pub fn centroid(&self) -> DVec3 {
        match self {
            Element::Triangle(t) => (t.vertices[0] + t.vertices[1] + t.vertices[2]) / 3.0,
            Element::Sphere { center, .. } => *center,
        }
    }

    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
        match self {
            Element::Triangle(t) => ray_triangle(ray, &t.vertices, t_min, t_max),
            Element::Sphere { center, radius, .. } => ray_sphere(ray, *center, *radius, t_min, t_max),
        }
    }

    /// The unit geometric normal at `point` (on the element): the triangle's front side, or
    /// outward for a sphere.
    pub fn normal_at(&self, point: DVec3) -> DVec3 {
        match self {
            Element::Triangle(t) => {
                let [a, b, c] = t.vertices;
                (b - a).cross(c - a).normalize()
            }
            Element::Sphere { center, .. } => (point - *center).normalize(),
        }
    }

    pub fn distance(&self, p: DVec3) -> f64 {
        match self {
            Element::Triangle(t) => point_triangle_distance(p, &t.vertices),
            Element::Sphere { center, radius, .. } => point_sphere_distance(p, *center, *radius),
        }
    }

    /// Whether `triangle` crosses this element's surface by more than `epsilon`.
    pub fn crosses(&self, triangle: &[DVec3; 3], epsilon: f64) -> bool {
        match self {
            Element::Triangle(t) => triangles_cross(&t.vertices, triangle, epsilon),
            Element::Sphere { center, radius, .. } => triangle_crosses_sphere(triangle, *center, *radius, epsilon),
        }
    }
}
