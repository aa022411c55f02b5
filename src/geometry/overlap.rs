//! Whether two surfaces interpenetrate: triangle–triangle and triangle–sphere, with a tolerance
//! `epsilon` (a distance) under which contact counts as touching, not crossing.
//!
//! Two non-coplanar triangles intersect exactly when an edge of one crosses the other, so the
//! test is six segment–triangle crossings. A segment crosses only when its ends lie more than
//! `epsilon` on either side of the plane: a box resting on a floor, faces flush against each
//! other, or coplanar triangles are contact, not interpenetration.

use glam::DVec3;

use super::distance::point_triangle_distance;

/// Whether the triangles' surfaces cross each other by more than `epsilon`.
pub(crate) fn triangles_cross(a: &[DVec3; 3], b: &[DVec3; 3], epsilon: f64) -> bool {
    let edges_cross = |from: &[DVec3; 3], into: &[DVec3; 3]| {
        (0..3).any(|i| segment_crosses_triangle(from[i], from[(i + 1) % 3], into, epsilon))
    };
    edges_cross(a, b) || edges_cross(b, a)
}

/// Whether the segment p→q passes through the triangle, its ends strictly more than `epsilon`
/// from the triangle's plane on opposite sides. Degenerate triangles have no plane and are never
/// crossed.
fn segment_crosses_triangle(p: DVec3, q: DVec3, triangle: &[DVec3; 3], epsilon: f64) -> bool {
    let [v0, v1, v2] = *triangle;
    let normal = (v1 - v0).cross(v2 - v0);
    let unit = normal.normalize_or_zero();
    if unit == DVec3::ZERO {
        return false;
    }
    let dp = unit.dot(p - v0);
    let dq = unit.dot(q - v0);
    if !((dp > epsilon && dq < -epsilon) || (dp < -epsilon && dq > epsilon)) {
        return false;
    }
    let x = p + (q - p) * (dp / (dp - dq));
    [(v0, v1), (v1, v2), (v2, v0)].iter().all(|&(a, b)| (b - a).cross(x - a).dot(normal) >= 0.0)
}

/// Whether the triangle crosses the sphere's surface: part of it more than `epsilon` inside and
/// part more than `epsilon` outside. A triangle wholly inside does not cross the surface.
pub(crate) fn triangle_crosses_sphere(triangle: &[DVec3; 3], center: DVec3, radius: f64, epsilon: f64) -> bool {
    let nearest = point_triangle_distance(center, triangle);
    let farthest = triangle.iter().map(|v| v.distance(center)).fold(0.0, f64::max);
    nearest < radius - epsilon && farthest > radius + epsilon
}

#[cfg(test)]
mod tests {
    use super::*;

    const FLOOR: [DVec3; 3] = [DVec3::new(-1.0, 0.0, -1.0), DVec3::new(0.0, 0.0, 2.0), DVec3::new(2.0, 0.0, -1.0)];

    fn wall(y0: f64) -> [DVec3; 3] {
        [DVec3::new(0.0, y0, 0.0), DVec3::new(0.5, y0, 0.0), DVec3::new(0.0, y0 + 1.0, 0.0)]
    }

    #[test]
    fn piercing_triangles_cross() {
        assert!(triangles_cross(&wall(-0.5), &FLOOR, 1e-9));
        assert!(triangles_cross(&FLOOR, &wall(-0.5), 1e-9));
    }

    #[test]
    fn resting_within_epsilon_and_separated_triangles_do_not_cross() {
        assert!(!triangles_cross(&wall(0.0), &FLOOR, 1e-9));
        assert!(!triangles_cross(&wall(-1e-10), &FLOOR, 1e-9));
        assert!(triangles_cross(&wall(-1e-8), &FLOOR, 1e-9));
        assert!(!triangles_cross(&wall(0.5), &FLOOR, 1e-9));
    }

    #[test]
    fn coplanar_and_degenerate_triangles_do_not_cross() {
        let shifted = FLOOR.map(|v| v + DVec3::new(0.3, 0.0, 0.3));
        assert!(!triangles_cross(&shifted, &FLOOR, 1e-9));
        let needle = [DVec3::new(0.0, -1.0, 0.0), DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        // The needle's edge still pierces the floor; the floor's edges cannot pierce the needle.
        assert!(triangles_cross(&needle, &FLOOR, 1e-9));
        let nan = [DVec3::splat(f64::NAN); 3];
        assert!(!triangles_cross(&nan, &FLOOR, 1e-9));
    }

    #[test]
    fn triangle_crosses_a_sphere_only_through_its_surface() {
        let around = |y: f64, size: f64| {
            [DVec3::new(-size, y, -size), DVec3::new(0.0, y, 2.0 * size), DVec3::new(size, y, -size)]
        };
        assert!(triangle_crosses_sphere(&around(0.0, 3.0), DVec3::ZERO, 1.0, 1e-9));
        assert!(!triangle_crosses_sphere(&around(0.0, 0.1), DVec3::ZERO, 1.0, 1e-9), "inside");
        assert!(!triangle_crosses_sphere(&around(2.0, 3.0), DVec3::ZERO, 1.0, 1e-9), "outside");
        assert!(!triangle_crosses_sphere(&around(1.0, 3.0), DVec3::ZERO, 1.0, 1e-9), "tangent");
    }
}
