//! Direct light at a surface point of one frame, for `flow_to_J.reliable` (see
//! [`super::reliability`]): every emitter as a fixed, deterministic set of samples, what each
//! sends to a point before shadowing, and the geometry that shadows it.
//!
//! Only what decides whether a point's light *changes* between two frames is modelled, not its
//! value: a textured emission counts as one number ([`Texture::as_constant`]), and an
//! environment as a constant radiance in fixed directions with no lookup into its map. The
//! same emitter gives the same samples in every frame, moved with its pose there, so two
//! frames' light at a point compare sample by sample.

use std::f64::consts::PI;

use glam::{DMat3, DVec3};

use crate::geometry::{
    fibonacci_directions, primitive_triangles, ray_meets, segment_meets, sphere_center_radius, Bvh, RELATIVE_EPSILON,
};
use crate::scene::{Bounds, Environment, PrimitiveKind, Scene, Shape, Texture};

/// Sample points per area emitter: enough that a shadow edge crossing a light changes the
/// light in steps of 1/16, well under the 5 % that counts as a change when it crosses it all.
pub const AREA_SAMPLES: usize = 16;

/// Directions an environment map is sampled in, over the whole sphere (Fibonacci lattice);
/// about half are above any surface.
pub const ENVIRONMENT_DIRECTIONS: usize = 64;

/// Where a sample's light comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Source {
    /// A point on an area emitter with its front normal (it emits on that side only), or a
    /// point light (`front: None`, isotropic).
    Point { position: DVec3, front: Option<DVec3> },
    /// Light arriving from the environment in this unit direction.
    Direction(DVec3),
}

/// One sample of one emitter in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LightSample {
    /// The emitter's primitive index.
    pub emitter: usize,
    pub source: Source,
    /// Radiance times the area (or solid angle) the sample stands for; a point light's
    /// intensity. Irradiance at a point is `power · cos θ (· cos θ' / r²)`.
    pub power: f64,
}

/// Every emitter's samples in primitive order: an area emitter (a surface with `emission`)
/// [`AREA_SAMPLES`] points, a point light one, an environment map [`ENVIRONMENT_DIRECTIONS`]
/// directions, a sky those of them above the horizon, a sphere cap its axis (the directional
/// light the backends render it as). The count per emitter depends only on its kind, so two
/// frames of one variant give lists that line up.
pub(crate) fn light_samples(scene: &Scene) -> Vec<LightSample> {
    let mut samples = Vec::new();
    for (emitter, primitive) in scene.primitives.iter().enumerate() {
        let to_world = primitive.to_world;
        let linear = DMat3::from_mat4(to_world);
        let sample = |source, power| LightSample { emitter, source, power };
        match &primitive.kind {
            PrimitiveKind::Surface(surface) => {
                let Some(emission) = &surface.emission else { continue };
                let radiance = radiance(emission);
                let points = match surface.shape {
                    Shape::Sphere => sphere_points(to_world),
                    _ => surface_points(&primitive_triangles(scene, emitter, to_world)),
                };
                samples.extend(points.into_iter().map(|(position, front, area)| {
                    sample(Source::Point { position, front: Some(front) }, radiance * area)
                }));
            }
            PrimitiveKind::PointLight { intensity } => {
                let position = to_world.transform_point3(DVec3::ZERO);
                samples.push(sample(Source::Point { position, front: None }, luminance(*intensity)));
            }
            PrimitiveKind::Environment(environment) => {
                let solid_angle = 4.0 * PI / ENVIRONMENT_DIRECTIONS as f64;
                let turned = |d: DVec3| (linear * d).normalize_or(d);
                match environment {
                    Environment::Map { radiance: map, scale } => {
                        let power = radiance(map) * scale * solid_angle;
                        let directions = fibonacci_directions(ENVIRONMENT_DIRECTIONS);
                        samples.extend(directions.into_iter().map(|d| sample(Source::Direction(turned(d)), power)));
                    }
                    // The sky is Y-up in the world whatever its pose (which only aims its sun).
                    Environment::Sky { intensity, .. } => {
                        let above = fibonacci_directions(ENVIRONMENT_DIRECTIONS).into_iter().filter(|d| d.y > 0.0);
                        samples.extend(above.map(|d| sample(Source::Direction(d), intensity * solid_angle)));
                    }
                    Environment::Cap { radiance, cap_angle_deg } => {
                        let cap = 2.0 * PI * (1.0 - cap_angle_deg.to_radians().cos());
                        samples.push(sample(Source::Direction(turned(DVec3::Y)), luminance(*radiance) * cap));
                    }
                }
            }
        }
    }
    samples
}

impl LightSample {
    /// The irradiance this sample gives the point `p` with unit normal `n`, unshadowed: 0 from
    /// behind the surface (cos ≤ 0), from behind an area emitter, from a sample within
    /// `epsilon` of `p` (a light at the point has no direction), and for any NaN input.
    pub fn unshadowed(&self, p: DVec3, n: DVec3, epsilon: f64) -> f64 {
        let light = match self.source {
            Source::Point { position, front } => {
                let to_light = position - p;
                let distance = to_light.length();
                let direction = to_light / distance;
                let cos_emitter = front.map_or(1.0, |front| -front.dot(direction));
                let light = self.power * n.dot(direction) * cos_emitter / (distance * distance);
                if distance > epsilon && cos_emitter > 0.0 {
                    light
                } else {
                    0.0
                }
            }
            Source::Direction(direction) => self.power * n.dot(direction),
        };
        if light > 0.0 {
            light
        } else {
            0.0
        }
    }

    /// Whether the way from `origin` to the sample passes through `bounds` at all.
    fn meets(&self, bounds: &Bounds, origin: DVec3) -> bool {
        match self.source {
            Source::Point { position, .. } => segment_meets(bounds, origin, position),
            Source::Direction(direction) => ray_meets(bounds, origin, direction),
        }
    }

    /// Whether `bvh` has a surface between `origin` and the sample (surfaces within `epsilon`
    /// of either end do not count; towards the environment, any surface along the ray).
    fn shadowed_by(&self, bvh: &Bvh, origin: DVec3, epsilon: f64) -> bool {
        match self.source {
            Source::Point { position, .. } => bvh.occluded_beyond(origin, position, epsilon),
            Source::Direction(direction) => bvh.hits_anything(origin, direction),
        }
    }
}

/// The geometry that casts shadows in each frame of a variant, split into the surfaces that
/// keep their pose in every frame (one BVH) and those that move (one BVH per frame): a point
/// that stays put between two frames only needs its shadow rays to be traced again against
/// the moving part. Together the two answer exactly as one BVH over the frame's scene would.
pub(crate) struct Occluders {
    still: Bvh,
    moving: Vec<Bvh>,
    /// Bounds of the moving surfaces in every frame together: a shadow ray that misses them is
    /// shadowed by no moving surface in any frame.
    moving_bounds: Bounds,
    /// The tolerance of every shadow test, and the offset of a shadow ray's origin along the
    /// normal: a millionth of the largest frame's scene diagonal, as a BVH's own.
    pub epsilon: f64,
}

impl Occluders {
    /// Over the frames' scenes, which list the same primitives (with each frame's poses).
    pub fn new(scenes: &[Scene]) -> Occluders {
        let moves =
            |index: usize| scenes.iter().any(|s| s.primitives[index].to_world != scenes[0].primitives[index].to_world);
        let still = Bvh::for_surfaces(&scenes[0], |i| !moves(i));
        let moving: Vec<Bvh> = scenes.iter().map(|scene| Bvh::for_surfaces(scene, moves)).collect();
        let mut moving_bounds = Bounds::EMPTY;
        for bounds in moving.iter().map(Bvh::bounds).filter(|b| !b.is_empty()) {
            moving_bounds.include(bounds.min);
            moving_bounds.include(bounds.max);
        }
        let diagonal = scenes.iter().map(|s| s.bounds().diagonal()).fold(0.0, f64::max);
        Occluders { still, moving, moving_bounds, epsilon: RELATIVE_EPSILON * diagonal }
    }

    /// Whether a moving surface, in any frame's pose, might shadow `sample` from `origin`:
    /// false means none does in any frame.
    pub fn moving_may_shadow(&self, sample: &LightSample, origin: DVec3) -> bool {
        !self.moving_bounds.is_empty() && sample.meets(&self.moving_bounds, origin)
    }

    /// Whether a surface that never moves shadows `sample` from `origin`.
    pub fn still_shadows(&self, sample: &LightSample, origin: DVec3) -> bool {
        sample.shadowed_by(&self.still, origin, self.epsilon)
    }

    /// Whether a moving surface, posed as in `frame`, shadows `sample` from `origin`.
    pub fn moving_shadows(&self, frame: usize, sample: &LightSample, origin: DVec3) -> bool {
        sample.shadowed_by(&self.moving[frame], origin, self.epsilon)
    }

    /// Whether anything of `frame` shadows `sample` from `origin`.
    pub fn shadows(&self, frame: usize, sample: &LightSample, origin: DVec3) -> bool {
        self.still_shadows(sample, origin) || self.moving_shadows(frame, sample, origin)
    }
}

/// The samples that light the point `p` with unit normal `n` (unshadowed light above 0), with
/// their index and that light.
pub(crate) fn lighting(
    samples: &[LightSample],
    p: DVec3,
    n: DVec3,
    epsilon: f64,
) -> impl Iterator<Item = (usize, &LightSample, f64)> {
    samples
        .iter()
        .enumerate()
        .map(move |(s, sample)| (s, sample, sample.unshadowed(p, n, epsilon)))
        .filter(|l| l.2 > 0.0)
}

/// An emission texture as one radiance: a constant's luminance, else the texture's
/// [`as_constant`](Texture::as_constant) stand-in.
fn radiance(texture: &Texture) -> f64 {
    texture.constant().map_or_else(|| texture.as_constant("emission").0, luminance)
}

/// Rec. 709 luminance of linear RGB.
fn luminance(rgb: DVec3) -> f64 {
    rgb.dot(DVec3::new(0.2126, 0.7152, 0.0722))
}

/// [`AREA_SAMPLES`] points on the triangles, each with its triangle's front normal and an
/// equal share of the total area: point i is at the cumulative area (i + ½)/N of the total,
/// placed inside its triangle by that area's fraction (distance from the first vertex) and a
/// golden-ratio sequence (across). A surface without area gives points that carry none.
fn surface_points(triangles: &[crate::geometry::Triangle]) -> Vec<(DVec3, DVec3, f64)> {
    let area = |[a, b, c]: [DVec3; 3]| 0.5 * (b - a).cross(c - a).length();
    let cumulative: Vec<f64> = triangles
        .iter()
        .scan(0.0, |sum, t| {
            *sum += area(t.vertices);
            Some(*sum)
        })
        .collect();
    let total = cumulative.last().copied().unwrap_or(0.0);
    if !(total > 0.0 && total.is_finite()) {
        return vec![(DVec3::ZERO, DVec3::Y, 0.0); AREA_SAMPLES];
    }
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    (0..AREA_SAMPLES)
        .map(|i| {
            let target = (i as f64 + 0.5) / AREA_SAMPLES as f64 * total;
            let t = cumulative.partition_point(|&c| c <= target).min(triangles.len() - 1);
            let [a, b, c] = triangles[t].vertices;
            let before = if t == 0 { 0.0 } else { cumulative[t - 1] };
            let along = ((target - before) / area([a, b, c])).clamp(0.0, 1.0).sqrt();
            let across = (i as f64 * golden).fract();
            let point = a + along * ((b - a) + across * (c - b));
            (point, (b - a).cross(c - a).normalize(), total / AREA_SAMPLES as f64)
        })
        .collect()
}

/// [`AREA_SAMPLES`] points on the true sphere (the BVH's, not a tessellation that its own
/// surface would shadow), outward, in the object's Fibonacci directions turned by its pose.
fn sphere_points(to_world: glam::DMat4) -> Vec<(DVec3, DVec3, f64)> {
    let (center, radius) = sphere_center_radius(to_world);
    let linear = DMat3::from_mat4(to_world);
    let area = 4.0 * PI * radius * radius / AREA_SAMPLES as f64;
    fibonacci_directions(AREA_SAMPLES)
        .into_iter()
        .map(|d| {
            let outward = (linear * d).normalize_or(d);
            (center + radius * outward, outward, area)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_of_a_quad_cover_it_with_its_area_and_normal() {
        let scene = crate::scene::tungsten::load_str(
            r#"{"primitives": [{"type": "quad", "emission": [2, 2, 2],
                "transform": {"position": [0, 3, 0], "scale": [2, 1, 4], "rotation": [180, 0, 0]}}]}"#,
        )
        .unwrap();
        let samples = light_samples(&scene);
        assert_eq!(samples.len(), AREA_SAMPLES);
        let power: f64 = samples.iter().map(|s| s.power).sum();
        assert!((power - 2.0 * 8.0).abs() < 1e-9, "radiance × area: {power}");
        let mut spread = [false; 4];
        for s in &samples {
            let Source::Point { position, front: Some(front) } = s.source else { panic!("{s:?}") };
            assert!((position.y - 3.0).abs() < 1e-12 && position.x.abs() <= 1.0 && position.z.abs() <= 2.0);
            assert!(front.abs_diff_eq(-DVec3::Y, 1e-12), "faces down: {front}");
            spread[usize::from(position.x > 0.0) + 2 * usize::from(position.z > 0.0)] = true;
        }
        assert_eq!(spread, [true; 4], "every quarter of the quad has a sample");
    }

    #[test]
    fn sphere_samples_lie_on_the_sphere_facing_out() {
        let to_world = glam::DMat4::from_scale_rotation_translation(
            DVec3::splat(0.5),
            glam::DQuat::from_rotation_y(0.4),
            DVec3::new(1.0, 2.0, 3.0),
        );
        let points = sphere_points(to_world);
        assert_eq!(points.len(), AREA_SAMPLES);
        for (p, n, area) in points {
            assert!(((p - DVec3::new(1.0, 2.0, 3.0)).length() - 0.5).abs() < 1e-12);
            assert!(n.abs_diff_eq((p - DVec3::new(1.0, 2.0, 3.0)) / 0.5, 1e-12));
            assert!((area * AREA_SAMPLES as f64 - PI).abs() < 1e-12);
        }
    }

    #[test]
    fn unshadowed_light_is_zero_behind_at_and_on_the_emitter_plane() {
        let down = LightSample {
            emitter: 0,
            source: Source::Point { position: DVec3::Y, front: Some(-DVec3::Y) },
            power: 1.0,
        };
        assert_eq!(down.unshadowed(DVec3::ZERO, DVec3::Y, 1e-6), 1.0);
        assert_eq!(down.unshadowed(DVec3::ZERO, -DVec3::Y, 1e-6), 0.0, "behind the surface");
        assert_eq!(down.unshadowed(2.0 * DVec3::Y, DVec3::Y, 1e-6), 0.0, "behind the emitter");
        assert_eq!(down.unshadowed(DVec3::new(1.0, 1.0, 0.0), DVec3::Y, 1e-6), 0.0, "in the emitter's plane");
        assert_eq!(down.unshadowed(DVec3::Y, DVec3::Y, 1e-6), 0.0, "at the sample");
        assert_eq!(down.unshadowed(DVec3::splat(f64::NAN), DVec3::Y, 1e-6), 0.0);
        let point = LightSample { source: Source::Point { position: DVec3::Y, front: None }, ..down };
        assert_eq!(point.unshadowed(DVec3::new(0.0, -1.0, 0.0), DVec3::Y, 1e-6), 0.25);
        let sky = LightSample { emitter: 0, source: Source::Direction(DVec3::Y), power: 2.0 };
        assert_eq!(sky.unshadowed(DVec3::ZERO, DVec3::new(0.6, 0.8, 0.0), 1e-6), 1.6);
    }
}
