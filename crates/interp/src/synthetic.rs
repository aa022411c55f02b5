//! Synthetic quintuplets with exactly known buffers and motion, for tests and benchmarks.
//!
//! A scene is a stack of textured, fronto-parallel planes translating in screen space: a
//! background filling the view and rectangles in front of it. Frame i shows the scene at
//! time i; every buffer, the motion to every other frame and its visibility follow exactly
//! from the planes, the way a renderer would write them. A plane may be a mirror, whose colour
//! is a reflection sliding across it: its `surface_class` is `specular` and its motion is not
//! `reliable`, so the error of the methods on it can be told apart from the rest.

use quintet_contract::{SurfaceClass, ENVIRONMENT_DEPTH, NO_ID};

use crate::image::Image;
use crate::quintuplet::{Frame, Motion, Quintuplet, FRAME_COUNT};

/// A textured plane translating in screen space.
#[derive(Debug, Clone)]
pub struct Plane {
    /// Pixels per frame, x right, y down.
    pub velocity: [f32; 2],
    /// Camera-space depth (`f32::INFINITY` for an environment).
    pub depth: f32,
    /// World-space unit normal.
    pub normal: [f32; 3],
    /// Picks the texture's frequencies and phases.
    pub seed: u32,
    /// Extent at frame 0 as `[x0, y0, x1, y1]` in pixels, `None` for the whole view.
    pub rect: Option<[f32; 4]>,
    /// What its colour is.
    pub surface: Surface,
}

/// How a plane's colour moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Surface {
    /// Lambertian: its texture, shaded by a fixed light, moves with the plane.
    Diffuse,
    /// A mirror: it shows a reflected texture that slides across the screen at `reflection`
    /// pixels per frame whatever the plane does, so the plane's motion does not carry the
    /// colour. Its albedo is still its own texture (a tint), as the G-buffer of a tinted
    /// mirror would be.
    Mirror {
        /// Screen motion of the reflection, pixels per frame.
        reflection: [f32; 2],
    },
}

impl Surface {
    /// The `surface_class` a renderer would write.
    pub fn class(self) -> SurfaceClass {
        match self {
            Surface::Diffuse => SurfaceClass::Opaque,
            Surface::Mirror { .. } => SurfaceClass::Specular,
        }
    }
}

/// Planes in front of a background, seen by a `width` × `height` camera.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Planes, nearest first; the last should cover the whole view.
    pub planes: Vec<Plane>,
}

impl Scene {
    /// Two textured rectangles moving over a panning textured background, occluding it and
    /// (near the end) each other; motion scaled by `speed` pixels per frame.
    pub fn occluding_planes(width: usize, height: usize, speed: f32) -> Self {
        let (w, h) = (width as f32, height as f32);
        let rect = |x0: f32, y0: f32, x1: f32, y1: f32| Some([x0 * w, y0 * h, x1 * w, y1 * h]);
        Self {
            width,
            height,
            planes: vec![
                Plane {
                    velocity: [speed, 0.5 * speed],
                    depth: 2.0,
                    normal: [0.0, 0.0, 1.0],
                    seed: 1,
                    surface: Surface::Diffuse,
                    rect: rect(0.15, 0.2, 0.45, 0.6),
                },
                Plane {
                    velocity: [-0.6 * speed, 0.3 * speed],
                    depth: 4.0,
                    normal: [0.6, 0.0, 0.8],
                    seed: 2,
                    surface: Surface::Diffuse,
                    rect: rect(0.55, 0.15, 0.85, 0.75),
                },
                Plane {
                    velocity: [-0.3 * speed, -0.2 * speed],
                    depth: 10.0,
                    normal: [0.0, 0.6, 0.8],
                    seed: 3,
                    surface: Surface::Diffuse,
                    rect: None,
                },
            ],
        }
    }

    /// [`Scene::occluding_planes`] with the nearest rectangle a mirror whose reflection moves
    /// against it (`-speed` pixels per frame in x): the methods' error gathers there.
    pub fn reflecting_planes(width: usize, height: usize, speed: f32) -> Self {
        let mut scene = Self::occluding_planes(width, height, speed);
        scene.planes[0].surface = Surface::Mirror { reflection: [-speed, 0.0] };
        scene
    }

    /// Renders all five frames.
    pub fn quintuplet(&self) -> Quintuplet {
        let frames = (0..FRAME_COUNT).map(|i| self.frame(i)).collect();
        Quintuplet::new(frames).expect("synthetic frames follow the contract")
    }

    /// Frame `i`: buffers at time i and motion to every other frame.
    fn frame(&self, i: usize) -> Frame {
        let (w, h) = (self.width, self.height);
        let time = i as f32;
        let hits = |x: usize, y: usize| self.hit(x as f32 + 0.5, y as f32 + 0.5, time);
        let surface = |x: usize, y: usize, out: &mut [f32], what: fn(&Plane, [f32; 2], &mut [f32])| match hits(x, y) {
            Some((plane, point)) => what(&self.planes[plane], point, out),
            None => out.fill(0.0),
        };
        let color = Image::from_fn(w, h, 3, |x, y, out| match hits(x, y) {
            Some((plane, point)) => shade(&self.planes[plane], point, [x as f32 + 0.5, y as f32 + 0.5], time, out),
            None => out.fill(0.0),
        });
        let albedo =
            Image::from_fn(w, h, 3, |x, y, out| surface(x, y, out, |p, s, o| o.copy_from_slice(&texture(p.seed, s))));
        let normal = Image::from_fn(w, h, 3, |x, y, out| surface(x, y, out, |p, _, o| o.copy_from_slice(&p.normal)));
        let depth = Image::from_fn(w, h, 1, |x, y, out| {
            out[0] = hits(x, y).map_or(ENVIRONMENT_DEPTH, |(plane, _)| self.planes[plane].depth);
        });
        let id = (0..w * h).map(|p| hits(p % w, p / w).map_or(NO_ID, |(plane, _)| plane as u32)).collect();
        let classes: Vec<SurfaceClass> = (0..w * h)
            .map(|p| {
                hits(p % w, p / w).map_or(SurfaceClass::Environment, |(plane, _)| self.planes[plane].surface.class())
            })
            .collect();
        let motion = (0..FRAME_COUNT).map(|j| (j != i).then(|| self.motion(i, j, &classes))).collect();
        let surface_class = Some(classes.iter().map(|c| c.code()).collect());
        Frame { color, albedo, normal, depth, id, surface_class, motion }
    }

    /// Motion from frame i to frame j, whether frame j sees each point, and whether the
    /// motion carries the colour: by the class alone, as the light is fixed and the planes
    /// only translate (no shadow or shading changes).
    fn motion(&self, i: usize, j: usize, classes: &[SurfaceClass]) -> Motion {
        let (w, h) = (self.width, self.height);
        let dt = j as f32 - i as f32;
        let visible = Image::from_fn(w, h, 1, |x, y, out| {
            let (cx, cy) = (x as f32 + 0.5, y as f32 + 0.5);
            out[0] = match self.hit(cx, cy, i as f32) {
                Some((plane, _)) => {
                    let v = self.planes[plane].velocity;
                    let (tx, ty) = (cx + v[0] * dt, cy + v[1] * dt);
                    let inside = tx >= 0.0 && ty >= 0.0 && tx < w as f32 && ty < h as f32;
                    let unoccluded = self.hit(tx, ty, j as f32).map(|(p, _)| p) == Some(plane);
                    f32::from(u8::from(inside && unoccluded))
                }
                None => 0.0,
            };
        });
        let flow = Image::from_fn(w, h, 2, |x, y, out| {
            out.fill(0.0);
            if let Some((plane, _)) = self.hit(x as f32 + 0.5, y as f32 + 0.5, i as f32) {
                let v = self.planes[plane].velocity;
                out.copy_from_slice(&[v[0] * dt, v[1] * dt]);
            }
        });
        let reliable = classes.iter().map(|c| f32::from(u8::from(c.motion_carries_colour()))).collect();
        let reliable = Image::from_vec(w, h, 1, reliable).expect("one value per pixel");
        Motion { flow, visible, reliable: Some(reliable) }
    }

    /// The nearest plane at screen point (x, y) at `time`, and the point in its texture.
    fn hit(&self, x: f32, y: f32, time: f32) -> Option<(usize, [f32; 2])> {
        self.planes.iter().enumerate().find_map(|(index, plane)| {
            let point = [x - plane.velocity[0] * time, y - plane.velocity[1] * time];
            let inside = plane
                .rect
                .is_none_or(|[x0, y0, x1, y1]| point[0] >= x0 && point[0] < x1 && point[1] >= y0 && point[1] < y1);
            inside.then_some((index, point))
        })
    }
}

/// The linear colour of `plane` at texture point `point`, seen at `screen` at `time`: its
/// texture shaded by a fixed light (Lambertian), or for a mirror the reflection there.
fn shade(plane: &Plane, point: [f32; 2], screen: [f32; 2], time: f32, out: &mut [f32]) {
    match plane.surface {
        Surface::Diffuse => {
            let light = [0.3f32, -0.5, 0.81];
            let lambert = plane.normal.iter().zip(light).map(|(n, l)| n * l).sum::<f32>().max(0.0);
            for (o, a) in out.iter_mut().zip(texture(plane.seed, point)) {
                *o = a * (0.2 + 1.2 * lambert);
            }
        }
        Surface::Mirror { reflection } => {
            let reflected = [screen[0] - reflection[0] * time, screen[1] - reflection[1] * time];
            out.copy_from_slice(&texture(plane.seed + 7, reflected));
        }
    }
}

/// A smooth, multi-scale colour texture in [0.05, 0.95] chosen by `seed`.
fn texture(seed: u32, [u, v]: [f32; 2]) -> [f32; 3] {
    let s = seed as f32;
    std::array::from_fn(|c| {
        let k = s * 3.1 + c as f32 * 1.7;
        let fine = (u * (0.21 + 0.05 * k.sin()) + v * (0.13 + 0.04 * k.cos()) + k).sin();
        let mid = (u * (0.07 - 0.02 * k.cos()) - v * (0.11 + 0.03 * k.sin()) + 2.0 * k).sin();
        let coarse = (u * 0.023 + v * 0.031 * (1.0 + 0.3 * k.sin()) + 3.0 * k).sin();
        0.5 + 0.15 * fine + 0.15 * mid + 0.15 * coarse
    })
}
