//! Surfaces as world-space triangles, in the geometry that the renderer draws (see
//! `render::mitsuba`): quads, cubes and disks are their local shape under `to_world` (so a
//! non-uniformly scaled disk is an ellipse), a sphere is a true sphere about `to_world`'s origin
//! with the largest axis scale as radius, meshes are their triangles, and fibres are left out.

use std::f64::consts::TAU;

use glam::{DMat3, DMat4, DVec3};

use super::element::Element;
use super::Triangle;
use crate::scene::{PrimitiveKind, Scene, Shape};

/// Segments around a disk's fan, and around (and twice over, pole to pole) a tessellated sphere:
/// the polygon's radius is within 1 − cos(π/48) ≈ 0.2 % of the circle's.
pub const CIRCLE_SEGMENTS: usize = 48;

/// Every surface of the scene in world space, in primitive order; spheres tessellated.
pub fn scene_triangles(scene: &Scene) -> Vec<Triangle> {
    scene.surfaces().flat_map(|(index, primitive, _)| primitive_triangles(scene, index, primitive.to_world)).collect()
}

/// The surface `scene.primitives[index]` under the pose `to_world` instead of its own (a moved
/// object). Empty for lights, environments and fibres.
pub fn primitive_triangles(scene: &Scene, index: usize, to_world: DMat4) -> Vec<Triangle> {
    let PrimitiveKind::Surface(surface) = &scene.primitives[index].kind else { return Vec::new() };
    let local = match &surface.shape {
        Shape::Mesh { mesh, .. } => {
            let world: Vec<DVec3> =
                mesh.positions.iter().map(|p| to_world.transform_point3(DVec3::from(p.map(f64::from)))).collect();
            let primitive = index as u32;
            return mesh
                .triangles
                .iter()
                .map(|t| Triangle { vertices: t.map(|v| world[v as usize]), primitive })
                .collect();
        }
        Shape::Sphere => {
            let (center, radius) = sphere_center_radius(to_world);
            return sphere(center, radius, index as u32);
        }
        Shape::Curves(_) => return Vec::new(),
        Shape::Quad => quad(),
        Shape::Cube => cube(),
        Shape::Disk => disk(),
    };
    local
        .into_iter()
        .map(|t| Triangle { vertices: t.map(|v| to_world.transform_point3(v)), primitive: index as u32 })
        .collect()
}

/// What the BVH holds for the surfaces whose index satisfies `keep`: as [`scene_triangles`],
/// but spheres analytic.
pub(crate) fn scene_elements(scene: &Scene, keep: impl Fn(usize) -> bool) -> Vec<Element> {
    scene
        .surfaces()
        .filter(|(index, _, _)| keep(*index))
        .flat_map(|(index, primitive, surface)| match surface.shape {
            Shape::Sphere => {
                let (center, radius) = sphere_center_radius(primitive.to_world);
                vec![Element::Sphere { center, radius, primitive: index as u32 }]
            }
            _ => primitive_triangles(scene, index, primitive.to_world).into_iter().map(Element::Triangle).collect(),
        })
        .collect()
}

/// A sphere primitive's world centre and radius: `to_world`'s origin and its largest axis
/// scale, as Tungsten and the Mitsuba backend both treat it.
pub fn sphere_center_radius(to_world: DMat4) -> (DVec3, f64) {
    let linear = DMat3::from_mat4(to_world);
    let radius = linear.x_axis.length().max(linear.y_axis.length()).max(linear.z_axis.length());
    (to_world.transform_point3(DVec3::ZERO), radius)
}

/// The unit square [−½, ½]² in XZ, front +Y.
fn quad() -> Vec<[DVec3; 3]> {
    let [a, b, c, d] = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)].map(|(x, z)| DVec3::new(x, 0.0, z));
    vec![[a, d, c], [a, c, b]]
}

/// The cube [−½, ½]³, fronts outward.
fn cube() -> Vec<[DVec3; 3]> {
    // Per face: outward axis and two in-face axes u, v with u × v = outward.
    let faces = [(DVec3::X, DVec3::Y, DVec3::Z), (DVec3::Y, DVec3::Z, DVec3::X), (DVec3::Z, DVec3::X, DVec3::Y)];
    faces
        .into_iter()
        .flat_map(|(n, u, v)| [(n, u, v), (-n, v, u)])
        .flat_map(|(n, u, v)| {
            let corner = |su: f64, sv: f64| 0.5 * (n + su * u + sv * v);
            let [a, b, c, d] = [corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)];
            [[a, b, c], [a, c, d]]
        })
        .collect()
}

/// The unit disk in XZ as a fan, front +Y.
fn disk() -> Vec<[DVec3; 3]> {
    let rim = |i: usize| {
        let angle = TAU * i as f64 / CIRCLE_SEGMENTS as f64;
        DVec3::new(angle.cos(), 0.0, angle.sin())
    };
    (0..CIRCLE_SEGMENTS).map(|i| [DVec3::ZERO, rim(i + 1), rim(i)]).collect()
}

/// A latitude–longitude sphere, fronts outward; the triangles at the poles are fans.
fn sphere(center: DVec3, radius: f64, primitive: u32) -> Vec<Triangle> {
    let rings = CIRCLE_SEGMENTS / 2;
    let point = |ring: usize, segment: usize| {
        let polar = std::f64::consts::PI * ring as f64 / rings as f64;
        let azimuth = TAU * segment as f64 / CIRCLE_SEGMENTS as f64;
        center + radius * DVec3::new(polar.sin() * azimuth.cos(), polar.cos(), polar.sin() * azimuth.sin())
    };
    let mut triangles = Vec::with_capacity(2 * rings * CIRCLE_SEGMENTS);
    for ring in 0..rings {
        for segment in 0..CIRCLE_SEGMENTS {
            let [a, b, c, d] = [
                point(ring, segment),
                point(ring, segment + 1),
                point(ring + 1, segment + 1),
                point(ring + 1, segment),
            ];
            if ring > 0 {
                triangles.push([a, b, d]);
            }
            if ring + 1 < rings {
                triangles.push([b, c, d]);
            }
        }
    }
    triangles.into_iter().map(|vertices| Triangle { vertices, primitive }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn front(t: &[DVec3; 3]) -> DVec3 {
        (t[1] - t[0]).cross(t[2] - t[0])
    }

    fn area(triangles: &[[DVec3; 3]]) -> f64 {
        triangles.iter().map(|t| 0.5 * front(t).length()).sum()
    }

    #[test]
    fn local_shapes_have_their_area_and_face_outward() {
        assert!((area(&quad()) - 1.0).abs() < 1e-12);
        assert!(quad().iter().all(|t| front(t).normalize().abs_diff_eq(DVec3::Y, 1e-12)));
        assert!((area(&cube()) - 6.0).abs() < 1e-12);
        assert_eq!(cube().len(), 12);
        assert!(cube().iter().all(|t| front(t).dot(t[0] + t[1] + t[2]) > 0.0), "outward");
        let polygon = 0.5 * CIRCLE_SEGMENTS as f64 * (TAU / CIRCLE_SEGMENTS as f64).sin();
        assert!((area(&disk()) - polygon).abs() < 1e-12);
        assert!(disk().iter().all(|t| front(t).normalize().abs_diff_eq(DVec3::Y, 1e-12)));
    }

    #[test]
    fn tessellated_sphere_is_closed_outward_and_close_to_round() {
        let center = DVec3::new(1.0, 2.0, 3.0);
        let triangles = sphere(center, 2.0, 7);
        assert_eq!(triangles.len(), 2 * CIRCLE_SEGMENTS * (CIRCLE_SEGMENTS / 2 - 1));
        let area: f64 = triangles.iter().map(|t| 0.5 * front(&t.vertices).length()).sum();
        let exact = 4.0 * std::f64::consts::PI * 4.0;
        assert!(area < exact && area > 0.99 * exact, "{area} vs {exact}");
        for t in &triangles {
            assert!(t.vertices.iter().all(|v| (v.distance(center) - 2.0).abs() < 1e-12));
            assert!(front(&t.vertices).dot(t.vertices[0] - center) > 0.0, "outward");
        }
    }

    #[test]
    fn sphere_radius_is_the_largest_axis_scale() {
        let m = DMat4::from_scale_rotation_translation(
            DVec3::new(1.0, 3.0, 2.0),
            glam::DQuat::from_rotation_z(0.3),
            DVec3::new(4.0, 5.0, 6.0),
        );
        let (center, radius) = sphere_center_radius(m);
        assert!(center.abs_diff_eq(DVec3::new(4.0, 5.0, 6.0), 1e-12));
        assert!((radius - 3.0).abs() < 1e-12);
    }
}
