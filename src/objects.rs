//! The procedural object library that variants add to scenes: a sphere, tables, chairs,
//! pillows, plates, vases and a teapot, as the supplementary document lists them. Each is a
//! mesh in object space standing on y = 0, about one metre across at scale 1.

use glam::{DVec2, DVec3};

use crate::scene::mesh::Mesh;

/// The library's names, as recipes spell them.
pub const NAMES: [&str; 7] = ["sphere", "table", "chair", "pillow", "plate", "vase", "teapot"];

/// The object's mesh, standing on y = 0, centred on the vertical axis.
pub fn mesh(name: &str) -> Option<Mesh> {
    let mut builder = Builder::default();
    match name {
        "sphere" => builder.lathe(&circle_profile(0.25, 0.25, 24), 32),
        "pillow" => {
            builder.lathe(&circle_profile(0.3, 0.3, 16), 24);
            builder.scale(DVec3::new(1.0, 0.35, 0.7));
        }
        "table" => {
            builder.cuboid(DVec3::new(0.0, 0.72, 0.0), DVec3::new(0.5, 0.03, 0.35));
            for (x, z) in [(-0.44, -0.29), (0.44, -0.29), (-0.44, 0.29), (0.44, 0.29)] {
                builder.cuboid(DVec3::new(x, 0.345, z), DVec3::new(0.03, 0.345, 0.03));
            }
        }
        "chair" => {
            builder.cuboid(DVec3::new(0.0, 0.45, 0.0), DVec3::new(0.22, 0.025, 0.22));
            builder.cuboid(DVec3::new(0.0, 0.72, -0.2), DVec3::new(0.22, 0.25, 0.02));
            for (x, z) in [(-0.19, -0.19), (0.19, -0.19), (-0.19, 0.19), (0.19, 0.19)] {
                builder.cuboid(DVec3::new(x, 0.2125, z), DVec3::new(0.02, 0.2125, 0.02));
            }
        }
        "plate" => builder.lathe(
            &[
                DVec2::new(0.0, 0.0),
                DVec2::new(0.09, 0.0),
                DVec2::new(0.13, 0.02),
                DVec2::new(0.14, 0.025),
                DVec2::new(0.0, 0.012),
            ],
            40,
        ),
        "vase" => builder.lathe(
            &[
                DVec2::new(0.0, 0.0),
                DVec2::new(0.08, 0.0),
                DVec2::new(0.12, 0.08),
                DVec2::new(0.13, 0.16),
                DVec2::new(0.08, 0.28),
                DVec2::new(0.05, 0.34),
                DVec2::new(0.07, 0.4),
                DVec2::new(0.0, 0.4),
            ],
            32,
        ),
        "teapot" => {
            let mut body = circle_profile(0.12, 0.12, 16);
            body.extend([DVec2::new(0.05, 0.25), DVec2::new(0.015, 0.28), DVec2::new(0.0, 0.28)]);
            builder.lathe(&body, 32);
            builder.cuboid(DVec3::new(0.16, 0.14, 0.0), DVec3::new(0.05, 0.015, 0.015));
            builder.cuboid(DVec3::new(-0.14, 0.12, 0.0), DVec3::new(0.02, 0.05, 0.012));
        }
        _ => return None,
    }
    Some(builder.mesh)
}

/// A circle of radius `r` centred at height `centre`, from the bottom pole to the top pole,
/// as a lathe profile (radius, height).
fn circle_profile(r: f64, centre: f64, steps: usize) -> Vec<DVec2> {
    (0..=steps)
        .map(|i| {
            let a = std::f64::consts::PI * (i as f64 / steps as f64) - std::f64::consts::FRAC_PI_2;
            DVec2::new(r * a.cos().max(0.0), centre + r * a.sin())
        })
        .collect()
}

#[derive(Default)]
struct Builder {
    mesh: Mesh,
}

impl Builder {
    fn vertex(&mut self, p: DVec3, uv: [f32; 2]) -> u32 {
        self.mesh.positions.push([p.x as f32, p.y as f32, p.z as f32]);
        self.mesh.uvs.get_or_insert_with(Vec::new).push(uv);
        (self.mesh.positions.len() - 1) as u32
    }

    /// A box from its centre and half-extents, faces outward.
    fn cuboid(&mut self, centre: DVec3, half: DVec3) {
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                let n = DVec3::from_array(std::array::from_fn(|i| if i == axis { sign } else { 0.0 }));
                let u = DVec3::from_array(std::array::from_fn(|i| if i == (axis + 1) % 3 { 1.0 } else { 0.0 }));
                let v = n.cross(u);
                let corner = |a: f64, b: f64| centre + (n + u * a + v * b) * half;
                let quad = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .map(|(a, b)| self.vertex(corner(a, b), [(a as f32 + 1.0) / 2.0, (b as f32 + 1.0) / 2.0]));
                self.mesh.triangles.push([quad[0], quad[1], quad[2]]);
                self.mesh.triangles.push([quad[0], quad[2], quad[3]]);
            }
        }
    }

    /// A surface of revolution about the y axis from a (radius, height) profile.
    fn lathe(&mut self, profile: &[DVec2], segments: usize) {
        let first = self.mesh.positions.len() as u32;
        for (j, p) in profile.iter().enumerate() {
            for i in 0..=segments {
                let a = std::f64::consts::TAU * i as f64 / segments as f64;
                let uv = [i as f32 / segments as f32, j as f32 / (profile.len() - 1) as f32];
                self.vertex(DVec3::new(p.x * a.cos(), p.y, -p.x * a.sin()), uv);
            }
        }
        let row = (segments + 1) as u32;
        for j in 0..profile.len() as u32 - 1 {
            for i in 0..segments as u32 {
                let a = first + j * row + i;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                self.mesh.triangles.push([a, b, d]);
                self.mesh.triangles.push([a, d, c]);
            }
        }
    }

    fn scale(&mut self, s: DVec3) {
        for p in &mut self.mesh.positions {
            *p = [p[0] * s.x as f32, p[1] * s.y as f32, p[2] * s.z as f32];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_object_stands_on_the_floor_and_is_about_a_metre_or_less() {
        for name in NAMES {
            let mesh = mesh(name).unwrap();
            let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
            for p in &mesh.positions {
                let p = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                lo = lo.min(p);
                hi = hi.max(p);
            }
            assert!(lo.y.abs() < 1e-6, "{name} stands on y = 0 (lowest {})", lo.y);
            assert!((hi - lo).max_element() <= 1.01, "{name} is at most a metre across");
            assert!(mesh.triangles.iter().flatten().all(|&v| (v as usize) < mesh.positions.len()));
            assert!(mesh.area(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)) > 0.0);
        }
        assert!(mesh("dragon").is_none());
    }
}
