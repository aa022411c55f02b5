//! A bounding volume hierarchy over triangles and spheres, and the queries on it.
//!
//! Built top-down with a binned surface-area heuristic, single-threaded and with ties broken by
//! position and index only, so the same input always gives the same tree.

use std::ops::Range;

use glam::DVec3;

use super::bounds::BoxOps;
use super::element::Element;
use super::ray::Ray;
use super::tessellate::scene_elements;
use super::Triangle;
use crate::scene::{Bounds, Scene};

/// Tolerances are this fraction of the bounds' diagonal.
pub const RELATIVE_EPSILON: f64 = 1e-6;
/// Centroid bins per axis for the SAH.
const BINS: usize = 16;
/// A node with this many elements or fewer may stay a leaf when splitting does not pay.
const MAX_LEAF: usize = 8;
/// Cost of visiting a node relative to testing one element.
const TRAVERSAL_COST: f64 = 1.0;
/// Below this depth, SAH splits; deeper, median splits bound the depth (SAH alone can degrade to
/// one element per level on skewed input).
const SAH_DEPTH: usize = 48;
/// Traversal stack entries: at least the tree's depth, ≤ `SAH_DEPTH` + log2(u32::MAX).
const STACK: usize = 96;

/// A closest ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the ray, in units of its direction: the point is `origin + t·direction`.
    pub t: f64,
    /// The surface hit, as an index into `Scene::primitives` (or the triangles' `primitive`).
    pub primitive: u32,
    /// Unit geometric normal there: the triangle's front side, or outward on a sphere.
    pub normal: DVec3,
}

/// Leaf when `count > 0` (elements `first..first + count`); otherwise an inner node whose
/// children are the nodes `first` and `first + 1`.
#[derive(Debug, Clone, Copy)]
struct Node {
    bounds: Bounds,
    first: u32,
    count: u32,
}

/// A BVH over world-space surfaces; see the module documentation of [`crate::geometry`].
#[derive(Debug, Clone)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// In leaf order.
    elements: Vec<Element>,
    epsilon: f64,
}

impl Bvh {
    /// Over arbitrary triangles. Degenerate (zero-area) and non-finite ones are dropped.
    pub fn new(triangles: Vec<Triangle>) -> Bvh {
        Bvh::build(triangles.into_iter().map(Element::Triangle).collect())
    }

    /// Over every surface of the scene in world space, spheres analytic (see
    /// [`scene_triangles`](super::scene_triangles) for the tessellation of the others).
    pub fn for_scene(scene: &Scene) -> Bvh {
        Bvh::for_surfaces(scene, |_| true)
    }

    /// Over the surfaces of the scene whose primitive index satisfies `keep`, as
    /// [`for_scene`](Self::for_scene) (the still or the moving part of a scene).
    pub fn for_surfaces(scene: &Scene, keep: impl Fn(usize) -> bool) -> Bvh {
        Bvh::build(scene_elements(scene, keep))
    }

    fn build(elements: Vec<Element>) -> Bvh {
        let elements: Vec<Element> = elements.into_iter().filter(Element::is_usable).collect();
        let mut builder = Builder {
            boxes: elements.iter().map(Element::bounds).collect(),
            centroids: elements.iter().map(Element::centroid).collect(),
            order: (0..elements.len() as u32).collect(),
            nodes: vec![Node { bounds: Bounds::EMPTY, first: 0, count: 0 }],
        };
        if !elements.is_empty() {
            builder.split(0, 0..elements.len(), 0);
        }
        let bounds = builder.nodes[0].bounds;
        let elements = builder.order.iter().map(|&i| elements[i as usize]).collect();
        Bvh { nodes: builder.nodes, elements, epsilon: RELATIVE_EPSILON * bounds.diagonal() }
    }

    /// World-space bounds of everything in it (`Bounds::EMPTY` when empty).
    pub fn bounds(&self) -> Bounds {
        self.nodes[0].bounds
    }

    /// The tolerance used by [`occluded`](Self::occluded) and [`overlaps`](Self::overlaps): a
    /// millionth of the bounds' diagonal, so answers do not depend on the scene's units.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// The closest surface hit by the ray `origin + t·direction` with 0 < t < `t_max` (t in
    /// units of `direction`, which need not be normalised). `None` for a zero or non-finite
    /// direction. A ray starting on a surface may hit it at a tiny t: start `epsilon()` off it.
    pub fn intersect(&self, origin: DVec3, direction: DVec3, t_max: f64) -> Option<Hit> {
        let ray = Ray::new(origin, direction)?;
        let (t, element) = self.cast(&ray, 0.0, t_max, false)?;
        let element = &self.elements[element];
        Some(Hit { t, primitive: element.primitive(), normal: element.normal_at(ray.at(t)) })
    }

    /// Whether the segment a→b crosses a surface. Surfaces within `epsilon()` of either end do
    /// not count, so a segment between two points on surfaces (touching) is not occluded.
    pub fn occluded(&self, a: DVec3, b: DVec3) -> bool {
        self.occluded_beyond(a, b, self.epsilon)
    }

    /// As [`occluded`](Self::occluded), with surfaces within `epsilon` (not this BVH's own) of
    /// either end not counting: BVHs over parts of one scene then answer as one over all of it.
    pub fn occluded_beyond(&self, a: DVec3, b: DVec3, epsilon: f64) -> bool {
        let Some(ray) = Ray::new(a, b - a) else { return false };
        let margin = epsilon / (b - a).length();
        margin < 0.5 && self.cast(&ray, margin, 1.0 - margin, true).is_some()
    }

    /// Whether the ray from `origin` along `direction` hits anything at all.
    pub(crate) fn hits_anything(&self, origin: DVec3, direction: DVec3) -> bool {
        Ray::new(origin, direction).is_some_and(|ray| self.cast(&ray, 0.0, f64::INFINITY, true).is_some())
    }

    /// Closest (or, with `any`, the first found) element hit in (`t_min`, `t_max`), depth first,
    /// nearer child first, skipping subtrees that start beyond the best hit so far.
    fn cast(&self, ray: &Ray, t_min: f64, mut t_max: f64, any: bool) -> Option<(f64, usize)> {
        if self.elements.is_empty() {
            return None;
        }
        // A ray that misses everything (most shadow rays tested against a few moving objects)
        // returns before the stack is set up.
        let mut next = Some((0u32, ray.enters(&self.nodes[0].bounds, t_min, t_max)?));
        let mut best = None;
        let mut stack = [(0u32, 0f64); STACK];
        let mut depth = 0;
        loop {
            let (index, entry) = match next.take() {
                Some(found) => found,
                None if depth == 0 => return best,
                None => {
                    depth -= 1;
                    stack[depth]
                }
            };
            if entry > t_max {
                continue;
            }
            let node = &self.nodes[index as usize];
            if node.count > 0 {
                for i in node.first as usize..(node.first + node.count) as usize {
                    if let Some(t) = self.elements[i].intersect(ray, t_min, t_max) {
                        t_max = t;
                        best = Some((t, i));
                        if any {
                            return best;
                        }
                    }
                }
                continue;
            }
            let enter = |child: u32| ray.enters(&self.nodes[child as usize].bounds, t_min, t_max).map(|t| (child, t));
            next = match (enter(node.first), enter(node.first + 1)) {
                (Some(a), Some(b)) => {
                    let (near, far) = if a.1 <= b.1 { (a, b) } else { (b, a) };
                    stack[depth] = far;
                    depth += 1;
                    Some(near)
                }
                (a, b) => a.or(b),
            };
        }
    }

    /// Distance from `p` to the nearest surface, if one is within `max` (clearance checks).
    pub fn nearest_distance(&self, p: DVec3, max: f64) -> Option<f64> {
        if self.elements.is_empty() || !p.is_finite() {
            return None;
        }
        let mut best = max;
        let mut found = false;
        let mut stack = [(0u32, 0f64); STACK];
        let mut depth = 0;
        let mut next = Some((0u32, self.nodes[0].bounds.distance_to(p)));
        loop {
            let (index, distance) = match next.take() {
                Some(found) => found,
                None if depth == 0 => return found.then_some(best),
                None => {
                    depth -= 1;
                    stack[depth]
                }
            };
            if distance > best {
                continue;
            }
            let node = &self.nodes[index as usize];
            if node.count > 0 {
                for element in &self.elements[node.first as usize..(node.first + node.count) as usize] {
                    let d = element.distance(p);
                    if d <= best {
                        best = d;
                        found = true;
                    }
                }
                continue;
            }
            let a = (node.first, self.nodes[node.first as usize].bounds.distance_to(p));
            let b = (node.first + 1, self.nodes[node.first as usize + 1].bounds.distance_to(p));
            let (near, far) = if a.1 <= b.1 { (a, b) } else { (b, a) };
            stack[depth] = far;
            depth += 1;
            next = Some(near);
        }
    }

    /// Whether any of `triangles` crosses a surface here by more than `epsilon()` — an added or
    /// moved object interpenetrating the scene. Surfaces whose primitive satisfies `ignore` are
    /// skipped (the object itself, at its old pose). Contact (resting, flush faces) is not
    /// overlap, and neither is an object wholly inside another without their surfaces crossing.
    pub fn overlaps(&self, triangles: &[Triangle], ignore: impl Fn(u32) -> bool) -> bool {
        triangles.iter().any(|triangle| {
            let [a, b, c] = triangle.vertices;
            let reach = Bounds { min: a.min(b).min(c), max: a.max(b).max(c) }.expanded(self.epsilon);
            self.any_near(&reach, |element| {
                !ignore(element.primitive()) && element.crosses(&triangle.vertices, self.epsilon)
            })
        })
    }

    /// Whether `test` holds for an element in a leaf whose box touches `reach`.
    fn any_near(&self, reach: &Bounds, test: impl Fn(&Element) -> bool) -> bool {
        if self.elements.is_empty() {
            return false;
        }
        let mut stack = [0u32; STACK];
        let mut depth = 0;
        let mut next = Some(0u32);
        loop {
            let index = match next.take() {
                Some(index) => index,
                None if depth == 0 => return false,
                None => {
                    depth -= 1;
                    stack[depth]
                }
            };
            let node = &self.nodes[index as usize];
            if !node.bounds.touches(reach) {
                continue;
            }
            if node.count > 0 {
                if self.elements[node.first as usize..(node.first + node.count) as usize].iter().any(&test) {
                    return true;
                }
                continue;
            }
            stack[depth] = node.first + 1;
            depth += 1;
            next = Some(node.first);
        }
    }
}

/// Construction state: per-element boxes and centroids, and the element order being sorted
/// into leaves.
struct Builder {
    boxes: Vec<Bounds>,
    centroids: Vec<DVec3>,
    order: Vec<u32>,
    nodes: Vec<Node>,
}

impl Builder {
    /// Makes `node` hold `order[range]`, splitting it recursively.
    fn split(&mut self, node: usize, range: Range<usize>, depth: usize) {
        let ids = &self.order[range.clone()];
        let bounds = ids.iter().fold(Bounds::EMPTY, |b, &i| b.union(self.boxes[i as usize]));
        let mut centroid_bounds = Bounds::EMPTY;
        ids.iter().for_each(|&i| centroid_bounds.include(self.centroids[i as usize]));
        self.nodes[node] = Node { bounds, first: range.start as u32, count: range.len() as u32 };
        let extent = centroid_bounds.max - centroid_bounds.min;
        if range.len() <= 2 || extent.max_element() <= 0.0 {
            return;
        }
        let middle = if depth < SAH_DEPTH {
            match self.sah_partition(range.clone(), &bounds, &centroid_bounds) {
                Some(middle) => middle,
                None => return,
            }
        } else {
            self.median_partition(range.clone(), extent.max_position())
        };
        let children = self.nodes.len();
        self.nodes[node] = Node { bounds, first: children as u32, count: 0 };
        self.nodes.extend([Node { bounds: Bounds::EMPTY, first: 0, count: 0 }; 2]);
        self.split(children, range.start..middle, depth + 1);
        self.split(children + 1, middle..range.end, depth + 1);
    }

    /// The best binned SAH split, applied; `None` when a leaf is cheaper (small nodes only).
    fn sah_partition(&mut self, range: Range<usize>, bounds: &Bounds, centroids: &Bounds) -> Option<usize> {
        let extent = centroids.max - centroids.min;
        let bin_of = |c: DVec3, axis: usize| {
            let f = (c[axis] - centroids.min[axis]) / extent[axis] * BINS as f64;
            (f as usize).min(BINS - 1)
        };
        // (cost, axis, last bin on the left); strict `<` keeps the first of equal costs.
        let mut best: Option<(f64, usize, usize)> = None;
        for axis in (0..3).filter(|&axis| extent[axis] > 0.0) {
            let mut bins = [(Bounds::EMPTY, 0usize); BINS];
            for &i in &self.order[range.clone()] {
                let bin = &mut bins[bin_of(self.centroids[i as usize], axis)];
                bin.0 = bin.0.union(self.boxes[i as usize]);
                bin.1 += 1;
            }
            let mut right = [(0.0, 0usize); BINS];
            let mut acc = (Bounds::EMPTY, 0);
            for b in (1..BINS).rev() {
                acc = (acc.0.union(bins[b].0), acc.1 + bins[b].1);
                right[b] = (acc.0.half_area(), acc.1);
            }
            let mut left = (Bounds::EMPTY, 0);
            for b in 0..BINS - 1 {
                left = (left.0.union(bins[b].0), left.1 + bins[b].1);
                let (right_area, right_count) = right[b + 1];
                if left.1 == 0 || right_count == 0 {
                    continue;
                }
                let cost = left.0.half_area() * left.1 as f64 + right_area * right_count as f64;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, b));
                }
            }
        }
        let (cost, axis, last_left) = best?;
        let leaf_cost = range.len() as f64;
        let split_cost = TRAVERSAL_COST + cost / bounds.half_area().max(f64::MIN_POSITIVE);
        if range.len() <= MAX_LEAF && split_cost >= leaf_cost {
            return None;
        }
        // In-place partition of the ids by bin.
        let (start, end) = (range.start, range.end);
        let mut middle = start;
        for i in start..end {
            if bin_of(self.centroids[self.order[i] as usize], axis) <= last_left {
                self.order.swap(i, middle);
                middle += 1;
            }
        }
        Some(middle)
    }

    /// Splits at the median centroid along `axis` (ties by index), for guaranteed depth.
    fn median_partition(&mut self, range: Range<usize>, axis: usize) -> usize {
        let middle = range.len() / 2;
        let centroids = &self.centroids;
        self.order[range.clone()].select_nth_unstable_by(middle, |&a, &b| {
            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]).then(a.cmp(&b))
        });
        range.start + middle
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(center: DVec3, size: f64, primitive: u32) -> [Triangle; 2] {
        let h = size / 2.0;
        let [a, b, c, d] = [(-h, -h), (h, -h), (h, h), (-h, h)].map(|(x, y)| center + DVec3::new(x, y, 0.0));
        [Triangle { vertices: [a, b, c], primitive }, Triangle { vertices: [a, c, d], primitive }]
    }

    /// Brute force against the tree, over a skewed layout that forces median splits too.
    #[test]
    fn closest_hits_and_distances_match_brute_force() {
        let triangles: Vec<Triangle> = (0..300)
            .flat_map(|i| {
                let x = 1.05f64.powi(i) - 1.0;
                square(DVec3::new(x, (i % 7) as f64, -(i % 5) as f64), 0.8, i as u32)
            })
            .collect();
        let bvh = Bvh::new(triangles.clone());
        let elements: Vec<Element> = triangles.iter().copied().map(Element::Triangle).collect();
        for k in 0..200 {
            let origin = DVec3::new(k as f64 * 7.3 % 1000.0, (k % 9) as f64 - 1.0, 5.0);
            let direction = DVec3::new(((k * 37) % 11) as f64 - 5.0, ((k * 13) % 7) as f64 - 3.0, -4.0);
            let ray = Ray::new(origin, direction).unwrap();
            let brute = elements
                .iter()
                .filter_map(|e| e.intersect(&ray, 0.0, f64::INFINITY))
                .fold(None, |m, t| Some(m.map_or(t, |m: f64| m.min(t))));
            assert_eq!(bvh.intersect(origin, direction, f64::INFINITY).map(|h| h.t), brute, "ray {k}");
            let nearest = elements.iter().map(|e| e.distance(origin)).fold(f64::INFINITY, f64::min);
            assert_eq!(bvh.nearest_distance(origin, f64::INFINITY), Some(nearest), "point {k}");
        }
    }

    #[test]
    fn same_input_gives_the_same_tree() {
        let triangles: Vec<Triangle> =
            (0..500).flat_map(|i| square(DVec3::new((i * 31 % 97) as f64, (i % 13) as f64, 0.0), 1.5, i)).collect();
        let (a, b) = (Bvh::new(triangles.clone()), Bvh::new(triangles));
        assert_eq!(a.nodes.len(), b.nodes.len());
        assert!(a
            .nodes
            .iter()
            .zip(&b.nodes)
            .all(|(x, y)| (x.first, x.count, x.bounds) == (y.first, y.count, y.bounds)));
    }

    #[test]
    fn empty_and_degenerate_input_answers_nothing() {
        let degenerate = vec![
            Triangle { vertices: [DVec3::ZERO; 3], primitive: 0 },
            Triangle { vertices: [DVec3::ZERO, DVec3::X, DVec3::splat(f64::NAN)], primitive: 1 },
        ];
        for bvh in [Bvh::new(Vec::new()), Bvh::new(degenerate)] {
            assert!(bvh.bounds().is_empty());
            assert_eq!(bvh.epsilon(), 0.0);
            assert_eq!(bvh.intersect(DVec3::ZERO, DVec3::X, f64::INFINITY), None);
            assert!(!bvh.occluded(DVec3::ZERO, DVec3::X));
            assert_eq!(bvh.nearest_distance(DVec3::ZERO, f64::INFINITY), None);
            assert!(!bvh.overlaps(&square(DVec3::ZERO, 1.0, 0), |_| false));
        }
    }
}
