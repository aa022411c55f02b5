//! Rays and the exact ray tests: box (slab), triangle (Möller–Trumbore) and sphere, all in f64.
//!
//! Hit distances `t` are in units of the ray's direction (`origin + t·direction`), which need not
//! be normalised; a test reports hits with `t_min < t < t_max` only.

use glam::DVec3;

use crate::scene::Bounds;

/// A ray with its reciprocal direction precomputed for box tests.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ray {
    pub origin: DVec3,
    pub direction: DVec3,
    inv_direction: DVec3,
}

impl Ray {
    /// `None` for a zero or non-finite direction or a non-finite origin: such a ray hits nothing.
    pub fn new(origin: DVec3, direction: DVec3) -> Option<Ray> {
        let usable = origin.is_finite() && direction.is_finite() && direction != DVec3::ZERO;
        usable.then(|| Ray { origin, direction, inv_direction: direction.recip() })
    }

    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.direction
    }

    /// Where the ray enters `bounds` within (`t_min`, `t_max`), if it does.
    ///
    /// An axis the ray runs parallel to only asks whether the origin is within the slab
    /// (boundary included); the far distance is widened by a few ulps so that flat boxes (a
    /// quad's) are never missed through rounding.
    pub fn enters(&self, bounds: &Bounds, t_min: f64, t_max: f64) -> Option<f64> {
        let (mut near, mut far) = (t_min, t_max);
        for axis in 0..3 {
            if self.direction[axis] == 0.0 {
                if !(bounds.min[axis]..=bounds.max[axis]).contains(&self.origin[axis]) {
                    return None;
                }
                continue;
            }
            let t0 = (bounds.min[axis] - self.origin[axis]) * self.inv_direction[axis];
            let t1 = (bounds.max[axis] - self.origin[axis]) * self.inv_direction[axis];
            near = near.max(t0.min(t1));
            far = far.min(t0.max(t1) * (1.0 + 4.0 * f64::EPSILON));
        }
        (near <= far).then_some(near)
    }
}

/// Möller–Trumbore. A degenerate triangle or a ray in its plane gives a zero determinant and no
/// hit; the boundary is inclusive so that rays through a shared edge hit one side or the other.
pub(crate) fn ray_triangle(ray: &Ray, [v0, v1, v2]: &[DVec3; 3], t_min: f64, t_max: f64) -> Option<f64> {
    let e1 = *v1 - *v0;
    let e2 = *v2 - *v0;
    let p = ray.direction.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - *v0;
    let u = s.dot(p) * inv;
    // Written so that a NaN fails every test.
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = ray.direction.dot(q) * inv;
    if !(v >= 0.0 && u + v <= 1.0) {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > t_min && t < t_max).then_some(t)
}

/// The first crossing of the sphere's surface, from inside or outside. Uses the closest approach
/// to the centre rather than the textbook discriminant, which loses everything to cancellation
/// for a small sphere far away.
pub(crate) fn ray_sphere(ray: &Ray, center: DVec3, radius: f64, t_min: f64, t_max: f64) -> Option<f64> {
    let a = ray.direction.length_squared();
    let to_origin = ray.origin - center;
    let t_closest = -to_origin.dot(ray.direction) / a;
    let miss = to_origin + t_closest * ray.direction;
    let half_chord_sq = (radius * radius - miss.length_squared()) / a;
    // A miss makes this NaN, which fails both range tests below.
    let half_chord = half_chord_sq.sqrt();
    [t_closest - half_chord, t_closest + half_chord].into_iter().find(|&t| t > t_min && t < t_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRIANGLE: [DVec3; 3] = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];

    fn ray(o: [f64; 3], d: [f64; 3]) -> Ray {
        Ray::new(DVec3::from(o), DVec3::from(d)).unwrap()
    }

    #[test]
    fn zero_and_non_finite_rays_are_refused() {
        assert!(Ray::new(DVec3::ZERO, DVec3::ZERO).is_none());
        assert!(Ray::new(DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 1.0)).is_none());
        assert!(Ray::new(DVec3::splat(f64::INFINITY), DVec3::X).is_none());
    }

    #[test]
    fn triangle_hit_distance_is_in_direction_units() {
        let t = ray_triangle(&ray([0.25, 0.25, 2.0], [0.0, 0.0, -2.0]), &TRIANGLE, 0.0, f64::INFINITY);
        assert_eq!(t, Some(1.0));
        assert_eq!(ray_triangle(&ray([0.25, 0.25, 2.0], [0.0, 0.0, -2.0]), &TRIANGLE, 0.0, 0.9), None);
        assert_eq!(ray_triangle(&ray([0.75, 0.75, 2.0], [0.0, 0.0, -1.0]), &TRIANGLE, 0.0, 9.0), None);
    }

    #[test]
    fn ray_in_the_plane_and_degenerate_triangles_miss() {
        assert_eq!(ray_triangle(&ray([-1.0, 0.1, 0.0], [1.0, 0.0, 0.0]), &TRIANGLE, 0.0, 9.0), None);
        let sliver = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0];
        assert_eq!(ray_triangle(&ray([0.5, 0.0, 1.0], [0.0, 0.0, -1.0]), &sliver, 0.0, 9.0), None);
        let nan = [DVec3::ZERO, DVec3::X, DVec3::splat(f64::NAN)];
        assert_eq!(ray_triangle(&ray([0.1, 0.1, 1.0], [0.0, 0.0, -1.0]), &nan, 0.0, 9.0), None);
    }

    #[test]
    fn sphere_hits_front_from_outside_and_back_from_inside() {
        let c = DVec3::new(0.0, 0.0, -5.0);
        assert_eq!(ray_sphere(&ray([0.0; 3], [0.0, 0.0, -1.0]), c, 1.0, 0.0, 99.0), Some(4.0));
        assert_eq!(ray_sphere(&ray([0.0, 0.0, -5.0], [0.0, 0.0, -1.0]), c, 1.0, 0.0, 99.0), Some(1.0));
        assert_eq!(ray_sphere(&ray([0.0, 1.5, 0.0], [0.0, 0.0, -1.0]), c, 1.0, 0.0, 99.0), None);
    }

    #[test]
    fn small_far_sphere_is_hit_accurately() {
        let c = DVec3::new(0.0, 0.0, -1e8);
        let t = ray_sphere(&ray([0.0; 3], [0.0, 0.0, -1.0]), c, 1e-3, 0.0, f64::INFINITY).unwrap();
        assert!((t - (1e8 - 1e-3)).abs() < 1e-7, "{t}");
    }

    #[test]
    fn flat_box_is_entered() {
        let flat = Bounds { min: DVec3::new(-1.0, 0.0, -1.0), max: DVec3::new(1.0, 0.0, 1.0) };
        assert_eq!(ray([0.3, 1.0, 0.2], [0.0, -1.0, 0.0]).enters(&flat, 0.0, 9.0), Some(1.0));
        // Parallel to the x slabs and exactly on one of them.
        assert!(ray([1.0, 1.0, 0.0], [0.0, -1.0, 0.0]).enters(&flat, 0.0, 9.0).is_some());
        assert!(ray([0.0, 1.0, 0.0], [0.0, 1.0, 0.0]).enters(&flat, 0.0, 9.0).is_none());
    }
}
