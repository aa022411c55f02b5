//! The box operations a BVH needs, on the scene's own [`Bounds`].

use glam::DVec3;

use crate::scene::Bounds;

/// Box arithmetic for BVH construction and traversal.
pub(crate) trait BoxOps {
    /// The smallest box holding both.
    fn union(self, other: Bounds) -> Bounds;
    /// Half the surface area (the SAH weight); 0 for an empty box.
    fn half_area(&self) -> f64;
    /// Grown by `margin` on every side.
    fn expanded(self, margin: f64) -> Bounds;
    /// Whether the two boxes share at least a point.
    fn touches(&self, other: &Bounds) -> bool;
    /// Euclidean distance from `p` to the box (0 inside).
    fn distance_to(&self, p: DVec3) -> f64;
}

impl BoxOps for Bounds {
    fn union(self, other: Bounds) -> Bounds {
        Bounds { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    fn half_area(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        let d = self.max - self.min;
        d.x * d.y + d.y * d.z + d.z * d.x
    }

    fn expanded(self, margin: f64) -> Bounds {
        Bounds { min: self.min - DVec3::splat(margin), max: self.max + DVec3::splat(margin) }
    }

    fn touches(&self, other: &Bounds) -> bool {
        self.min.cmple(other.max).all() && other.min.cmple(self.max).all()
    }

    fn distance_to(&self, p: DVec3) -> f64 {
        (self.min - p).max(p - self.max).max(DVec3::ZERO).length()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Bounds {
        Bounds { min: DVec3::ZERO, max: DVec3::ONE }
    }

    #[test]
    fn half_area_of_unit_cube_and_empty_box() {
        assert_eq!(unit().half_area(), 3.0);
        assert_eq!(Bounds::EMPTY.half_area(), 0.0);
        assert_eq!(Bounds::EMPTY.union(unit()), unit());
    }

    #[test]
    fn distance_is_zero_inside_and_euclidean_outside() {
        assert_eq!(unit().distance_to(DVec3::splat(0.5)), 0.0);
        assert!((unit().distance_to(DVec3::new(2.0, 2.0, 0.5)) - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn touching_boxes_touch_and_separated_ones_do_not() {
        let right = Bounds { min: DVec3::new(1.0, 0.0, 0.0), max: DVec3::new(2.0, 1.0, 1.0) };
        assert!(unit().touches(&right));
        let far = Bounds { min: DVec3::splat(1.5), max: DVec3::splat(2.0) };
        assert!(!unit().touches(&far));
        assert!(unit().expanded(0.5).touches(&far));
    }
}
