//! Exact point–surface distances: triangles (closest point by Voronoi regions) and spheres.

use glam::DVec3;

/// The point of the triangle closest to `p` (Ericson, *Real-Time Collision Detection*, §5.1.5).
/// Needs edges of non-zero length; the BVH drops triangles of zero area before any query.
pub(crate) fn closest_point_on_triangle(p: DVec3, [a, b, c]: &[DVec3; 3]) -> DVec3 {
    let (a, b, c) = (*a, *b, *c);
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Distance from `p` to the triangle.
pub(crate) fn point_triangle_distance(p: DVec3, triangle: &[DVec3; 3]) -> f64 {
    p.distance(closest_point_on_triangle(p, triangle))
}

/// Distance from `p` to the sphere's surface, from inside or outside.
pub(crate) fn point_sphere_distance(p: DVec3, center: DVec3, radius: f64) -> f64 {
    (p.distance(center) - radius).abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: [DVec3; 3] = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0), DVec3::new(0.0, 2.0, 0.0)];

    #[test]
    fn every_voronoi_region_gives_the_analytic_distance() {
        for (p, expected) in [
            (DVec3::new(0.5, 0.5, 3.0), 3.0),           // face
            (DVec3::new(-1.0, -1.0, 0.0), 2f64.sqrt()), // vertex a
            (DVec3::new(4.0, 0.0, 0.0), 2.0),           // vertex b
            (DVec3::new(0.0, 5.0, 0.0), 3.0),           // vertex c
            (DVec3::new(1.0, -2.0, 0.0), 2.0),          // edge ab
            (DVec3::new(-3.0, 1.0, 4.0), 5.0),          // edge ac
            (DVec3::new(2.0, 2.0, 0.0), 2f64.sqrt()),   // edge bc
            (DVec3::new(0.5, 0.5, 0.0), 0.0),           // on it
        ] {
            let d = point_triangle_distance(p, &T);
            assert!((d - expected).abs() < 1e-12, "{p}: {d} vs {expected}");
        }
    }

    #[test]
    fn sphere_distance_from_inside_and_outside() {
        assert_eq!(point_sphere_distance(DVec3::new(0.0, 3.0, 0.0), DVec3::ZERO, 1.0), 2.0);
        assert_eq!(point_sphere_distance(DVec3::new(0.0, 0.25, 0.0), DVec3::ZERO, 1.0), 0.75);
    }
}
