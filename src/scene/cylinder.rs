//! Tungsten's `cylinder` primitive (`Cylinder.cpp`), as a triangle mesh that both backends
//! draw like any other.
//!
//! Tungsten's cylinder is analytic: its axis is the transform's local Y, its radius
//! r = ½ · max(|col0|, |col2|) and its half-height h = ½ · |col1| (so a non-uniform scale across
//! the axis keeps it round, with the larger radius), rotated by the transform's normalised
//! columns. The sides face outward (a light emits outward only); `capped` (default true) closes
//! it with two disks. Its uv is u = atan2(z, x)/2π + ½ around the side and v = y/2h + ½ along the
//! axis; on the caps, (x, z)/2r + ½.
//!
//! The mesh here is that surface with [`SEGMENTS`] sides: its rim lies within
//! 1 − cos(π/256) ≈ 7.5·10⁻⁵ of the circle, its shading normals are the exact radial ones and its
//! uv is Tungsten's. It is built for radius ½ and height 1 about the origin, so that
//! [`to_world`] (the canonical pose above) places it.

use std::f64::consts::{PI, TAU};
use std::path::PathBuf;

use glam::{DMat3, DMat4, DVec3};

use super::mesh::Mesh;

/// Sides of the tessellated cylinder (as the Blender backend's disks and spheres).
pub const SEGMENTS: usize = 256;

/// Tungsten's radius and half-height for a transform `m`.
pub fn radius_and_half_height(m: DMat4) -> (f64, f64) {
    let linear = DMat3::from_mat4(m);
    (0.5 * linear.x_axis.length().max(linear.z_axis.length()), 0.5 * linear.y_axis.length())
}

/// The surface area Tungsten divides `power` by: 2πr² + 2πr · 2h, the caps counted even when
/// the cylinder is open (as `Cylinder::prepareForRender` does).
pub fn power_area(m: DMat4) -> f64 {
    let (r, h) = radius_and_half_height(m);
    TAU * r * r + TAU * r * 2.0 * h
}

/// The pose of [`mesh`] that gives Tungsten's cylinder for the transform `m`: its origin, its
/// normalised columns, and the radius and height as scales.
pub fn to_world(m: DMat4) -> DMat4 {
    let (r, h) = radius_and_half_height(m);
    DMat4::from_translation(m.w_axis.truncate())
        * DMat4::from_mat3(super::transform::extract_rotation(m))
        * DMat4::from_scale(DVec3::new(2.0 * r, 2.0 * h, 2.0 * r))
}

/// The cylinder of radius ½ from y = −½ to ½, with or without its caps.
pub fn mesh(capped: bool) -> Mesh {
    let mut mesh =
        Mesh { source: PathBuf::from(if capped { "(cylinder)" } else { "(open cylinder)" }), ..Mesh::default() };
    // The side: a column of two vertices per angle, the seam doubled so that u runs 0 → 1.
    let around = |i: usize| -PI + TAU * i as f64 / SEGMENTS as f64;
    let side: Vec<(u32, u32)> = (0..=SEGMENTS)
        .map(|i| {
            let n = DVec3::new(around(i).cos(), 0.0, around(i).sin());
            let u = i as f64 / SEGMENTS as f64;
            let bottom = vertex(&mut mesh, 0.5 * n - 0.5 * DVec3::Y, n, [u, 0.0]);
            let top = vertex(&mut mesh, 0.5 * n + 0.5 * DVec3::Y, n, [u, 1.0]);
            (bottom, top)
        })
        .collect();
    for pair in side.windows(2) {
        let [(b0, t0), (b1, t1)] = [pair[0], pair[1]];
        mesh.triangles.push([b0, t0, b1]);
        mesh.triangles.push([b1, t0, t1]);
    }
    if capped {
        for sign in [1.0, -1.0] {
            let n = DVec3::Y * sign;
            let centre = vertex(&mut mesh, 0.5 * n, n, [0.5, 0.5]);
            let rim: Vec<u32> = (0..SEGMENTS)
                .map(|i| {
                    let (x, z) = (0.5 * around(i).cos(), 0.5 * around(i).sin());
                    vertex(&mut mesh, DVec3::new(x, 0.5 * sign, z), n, [x + 0.5, z + 0.5])
                })
                .collect();
            for i in 0..SEGMENTS {
                let (a, b) = (rim[i], rim[(i + 1) % SEGMENTS]);
                mesh.triangles.push(if sign > 0.0 { [centre, b, a] } else { [centre, a, b] });
            }
        }
    }
    mesh
}

/// Adds a vertex with its normal and uv; returns its index.
fn vertex(mesh: &mut Mesh, p: DVec3, n: DVec3, uv: [f64; 2]) -> u32 {
    mesh.positions.push(p.as_vec3().to_array());
    mesh.normals.get_or_insert_with(Vec::new).push(n.as_vec3().to_array());
    mesh.uvs.get_or_insert_with(Vec::new).push(uv.map(|c| c as f32));
    (mesh.positions.len() - 1) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(mesh: &Mesh, v: u32) -> DVec3 {
        DVec3::from(mesh.positions[v as usize].map(f64::from))
    }

    #[test]
    fn every_triangle_faces_outward() {
        let mesh = mesh(true);
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|v| point(&mesh, v));
            let centre = (a + b + c) / 3.0;
            let outward =
                if centre.y.abs() > 0.499 { DVec3::Y * centre.y } else { DVec3::new(centre.x, 0.0, centre.z) };
            assert!((b - a).cross(c - a).dot(outward) > 0.0, "{t:?}");
        }
    }

    #[test]
    fn area_and_uv_are_tungstens() {
        let m = DMat4::from_scale(DVec3::new(2.0, 3.0, 2.0));
        let (r, h) = radius_and_half_height(m);
        assert_eq!((r, h), (1.0, 1.5));
        let world = to_world(m);
        let exact = TAU * r * r + TAU * r * 2.0 * h;
        let meshed = mesh(true).area(|p| world.transform_point3(DVec3::from(p.map(f64::from))));
        assert!((meshed / exact - 1.0).abs() < 2e-4, "{meshed} vs {exact}");
        assert!((power_area(m) - exact).abs() < 1e-12);
        let open = mesh(false).area(|p| world.transform_point3(DVec3::from(p.map(f64::from))));
        assert!((open / (TAU * r * 2.0 * h) - 1.0).abs() < 2e-4);
        // u = atan2(z, x)/2π + ½: the point on +x is u = ½, on +z u = ¾; v runs bottom to top.
        let mesh = mesh(false);
        let uv_at = |p: DVec3| {
            let v = (0..mesh.positions.len()).min_by(|&a, &b| {
                (point(&mesh, a as u32) - p).length().total_cmp(&(point(&mesh, b as u32) - p).length())
            });
            mesh.uvs.as_ref().unwrap()[v.unwrap()]
        };
        assert_eq!(uv_at(DVec3::new(0.5, 0.5, 0.0)), [0.5, 1.0]);
        assert_eq!(uv_at(DVec3::new(0.0, -0.5, 0.5)), [0.75, 0.0]);
    }

    #[test]
    fn a_scale_across_the_axis_keeps_it_round_with_the_larger_radius() {
        let m = DMat4::from_translation(DVec3::new(1.0, 2.0, 3.0))
            * DMat4::from_rotation_x(0.3)
            * DMat4::from_scale(DVec3::new(1.0, 4.0, 3.0));
        let world = to_world(m);
        let axis = world.transform_vector3(DVec3::Y);
        assert!(axis.abs_diff_eq(m.transform_vector3(DVec3::Y), 1e-12), "height 4 along the same axis");
        for direction in [DVec3::X, DVec3::Z] {
            assert!((world.transform_vector3(direction).length() - 3.0).abs() < 1e-12);
        }
        assert!(world.transform_point3(DVec3::ZERO).abs_diff_eq(DVec3::new(1.0, 2.0, 3.0), 1e-12));
    }
}
