//! How enclosed a point is: the fraction of a fixed set of directions in which it sees a surface.
//! A camera inside a closed room sees walls everywhere (1.0); one in the open sees mostly sky.

use glam::DVec3;

use super::Bvh;

/// `n` unit directions spread evenly over the sphere (a Fibonacci lattice): the same for the
/// same `n`, so enclosure fractions are reproducible.
pub fn fibonacci_directions(n: usize) -> Vec<DVec3> {
    let golden_angle = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let ring = (1.0 - y * y).sqrt();
            let azimuth = golden_angle * i as f64;
            DVec3::new(ring * azimuth.cos(), y, ring * azimuth.sin())
        })
        .collect()
}

impl Bvh {
    /// The fraction of `directions` [`fibonacci_directions`] whose ray from `p` hits a surface,
    /// at any distance; 0 for no directions.
    pub fn enclosure(&self, p: DVec3, directions: usize) -> f64 {
        if directions == 0 {
            return 0.0;
        }
        let hits = fibonacci_directions(directions).into_iter().filter(|&d| self.hits_anything(p, d)).count();
        hits as f64 / directions as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_are_unit_and_balanced() {
        let directions = fibonacci_directions(1000);
        assert!(directions.iter().all(|d| (d.length() - 1.0).abs() < 1e-12));
        let mean = directions.iter().sum::<DVec3>() / 1000.0;
        assert!(mean.length() < 1e-2, "{mean}");
        assert!(fibonacci_directions(0).is_empty());
        assert_eq!(fibonacci_directions(1), vec![DVec3::new(1.0, 0.0, 0.0)]);
    }
}
