//! The pictures of the gallery, from one sample's EXR frames: colour and albedo through the
//! project's sRGB preview curve ([`crate::frame::srgb_preview`]), normal, depth, id, every flow
//! through [`crate::package::flow_colour`] and every visibility mask; plus the grid's
//! thumbnails and the flow legend (colour wheel and magnitude scale), drawn with the same
//! `flow_colour` so the legend always matches the pictures whatever that function's body is.

use std::path::Path;

use anyhow::{Context, Result};
use image::imageops::FilterType;
use image::{Rgb, RgbImage};

use quintet_contract::channels::quintuplet::{self as channels, flow_to};
use quintet_contract::exr_read::ExrChannels;
use quintet_contract::NO_ID;

use crate::frame::srgb_preview;
use crate::package::flow_colour;

/// Pictures on a sample page are at most this wide (shrunk by a whole-pixel rule, see
/// [`shrink`]); a 1280-pixel dataset would otherwise need 65 full-size PNGs a sample.
pub const MAX_WIDTH: u32 = 512;

/// Grid thumbnails are at most this wide.
pub const THUMB_WIDTH: u32 = 192;

/// Side of the colour-wheel legend, in pixels.
pub const WHEEL_SIZE: u32 = 129;

/// The magnitude scale's size, in pixels.
pub const SCALE_SIZE: (u32, u32) = (256, 14);

/// What a channel group is, for choosing how to shrink it: values that must not blend (ids,
/// flows, masks, normals, depth) are sampled at the nearest pixel, colours are filtered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Colour,
    Buffer,
}

/// The range of finite depth over a sample's frames, for one depth scale across them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthRange {
    pub near: f32,
    pub far: f32,
}

/// A sample's frames, read once.
pub struct Frames {
    pub frames: Vec<ExrChannels>,
}

impl Frames {
    /// Reads `frame_0.exr` … of `dir` through the contract's reader.
    pub fn read(dir: &Path, count: usize) -> Result<Frames> {
        let frames = (0..count)
            .map(|k| ExrChannels::read(&dir.join(quintet_contract::frame_file(k))))
            .collect::<Result<Vec<_>>>()?;
        Ok(Frames { frames })
    }

    /// The largest finite flow magnitude over every flow of every frame (at least 1e-6): one
    /// scale for all of a sample's flow pictures, so they compare.
    pub fn largest_flow(&self) -> f32 {
        let mut largest = 0.0f32;
        for (k, frame) in self.frames.iter().enumerate() {
            for j in (0..self.frames.len()).filter(|&j| j != k) {
                let [x, y, _] = flow_to(j);
                if let (Ok(x), Ok(y)) = (frame.float(&x), frame.float(&y)) {
                    for (a, b) in x.iter().zip(y) {
                        let m = a.hypot(*b);
                        if m.is_finite() {
                            largest = largest.max(m);
                        }
                    }
                }
            }
        }
        largest.max(1e-6)
    }

    /// Nearest and farthest finite depth over the frames, or `None` where no pixel sees a
    /// surface.
    pub fn depth_range(&self) -> Option<DepthRange> {
        let mut range: Option<DepthRange> = None;
        for frame in &self.frames {
            let Ok(depth) = frame.float(channels::DEPTH.names[0]) else { continue };
            for &z in depth.iter().filter(|z| z.is_finite()) {
                let r = range.get_or_insert(DepthRange { near: z, far: z });
                r.near = r.near.min(z);
                r.far = r.far.max(z);
            }
        }
        range
    }
}

fn image_from(frame: &ExrChannels, pixel: impl Fn(usize) -> [u8; 3]) -> RgbImage {
    let (w, h) = (frame.width() as u32, frame.height() as u32);
    let mut image = RgbImage::new(w, h);
    for (i, p) in image.pixels_mut().enumerate() {
        *p = Rgb(pixel(i));
    }
    image
}

fn rgb<'a>(frame: &'a ExrChannels, names: &[&str]) -> Option<[&'a [f32]; 3]> {
    Some([frame.float(names[0]).ok()?, frame.float(names[1]).ok()?, frame.float(names[2]).ok()?])
}

/// Linear colour (or albedo) through the preview curve; `None` when the frame lacks it.
pub fn colour(frame: &ExrChannels, names: &[&str]) -> Option<RgbImage> {
    let [r, g, b] = rgb(frame, names)?;
    Some(image_from(frame, |i| [srgb_preview(r[i]), srgb_preview(g[i]), srgb_preview(b[i])]))
}

/// World-space normal as (n + 1) / 2; black where there is no surface (a zero normal).
pub fn normal(frame: &ExrChannels) -> Option<RgbImage> {
    let [x, y, z] = rgb(frame, channels::NORMAL.names)?;
    Some(image_from(frame, |i| {
        let n = [x[i], y[i], z[i]];
        if n.iter().map(|v| v * v).sum::<f32>() < 0.25 || n.iter().any(|v| !v.is_finite()) {
            return [0; 3];
        }
        n.map(|v| ((v.clamp(-1.0, 1.0) + 1.0) * 0.5 * 255.0 + 0.5) as u8)
    }))
}

/// Camera depth, bright near and dark far on the sample's [`DepthRange`]; blue where no
/// surface (environment).
pub fn depth(frame: &ExrChannels, range: Option<DepthRange>) -> Option<RgbImage> {
    let depth = frame.float(channels::DEPTH.names[0]).ok()?;
    let range = range.unwrap_or(DepthRange { near: 0.0, far: 1.0 });
    let span = (range.far - range.near).max(f32::MIN_POSITIVE);
    Some(image_from(frame, |i| {
        let z = depth[i];
        if !z.is_finite() {
            return [20, 30, 70];
        }
        let shade = (40.0 + 215.0 * (1.0 - (z - range.near) / span).clamp(0.0, 1.0) + 0.5) as u8;
        [shade; 3]
    }))
}

/// The colour of a primitive id: a fixed hash, so the same id has the same colour in every
/// frame and sample; black for none.
pub fn id_colour(id: u32) -> [u8; 3] {
    if id == NO_ID {
        return [0; 3];
    }
    let h = id.wrapping_add(1).wrapping_mul(0x9E37_79B1);
    let h = h ^ (h >> 15);
    let h = h.wrapping_mul(0x85EB_CA77);
    [(h >> 24) as u8, (h >> 16) as u8, (h >> 8) as u8].map(|c| 60 + (c as u16 * 195 / 255) as u8)
}

/// Primitive ids through [`id_colour`].
pub fn ids(frame: &ExrChannels) -> Option<RgbImage> {
    let id = frame.uint(channels::ID.names[0]).ok()?;
    Some(image_from(frame, |i| id_colour(id[i])))
}

/// `flow_to_J` through [`flow_colour`] with the sample's largest magnitude.
pub fn flow(frame: &ExrChannels, to: usize, largest: f32) -> Option<RgbImage> {
    let [x, y, _] = flow_to(to);
    let (x, y) = (frame.float(&x).ok()?, frame.float(&y).ok()?);
    Some(image_from(frame, |i| {
        let f = [x[i], y[i]];
        flow_colour(if f.iter().all(|v| v.is_finite()) { f } else { [0.0, 0.0] }, largest)
    }))
}

/// `flow_to_J.V`: white where visible in frame J, dark red where not.
pub fn visibility(frame: &ExrChannels, to: usize) -> Option<RgbImage> {
    let [_, _, v] = flow_to(to);
    let v = frame.float(&v).ok()?;
    Some(image_from(frame, |i| if v[i] > 0.5 { [240, 240, 240] } else { [90, 10, 10] }))
}

/// Shrinks `image` to at most `width` pixels wide, keeping its aspect: colours with a triangle
/// filter, buffers at the nearest pixel (no blends of two surfaces' ids or flows).
pub fn shrink(image: RgbImage, width: u32, kind: Kind) -> RgbImage {
    if image.width() <= width {
        return image;
    }
    let height = ((image.height() as u64 * width as u64) / image.width() as u64).max(1) as u32;
    let filter = match kind {
        Kind::Colour => FilterType::Triangle,
        Kind::Buffer => FilterType::Nearest,
    };
    image::imageops::resize(&image, width, height, filter)
}

/// Writes a PNG through a temporary file and a rename (a page never shows half a picture).
pub fn save(image: &RgbImage, path: &Path) -> Result<()> {
    let mut bytes = Vec::new();
    image.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    crate::package::write_atomic(path, &bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// The colour wheel: [`crate::package::flow_legend`], the one legend of every flow picture
/// (the edge of the disc = the sample's largest magnitude, x right and y down as flows are).
pub fn wheel() -> RgbImage {
    crate::package::flow_legend(WHEEL_SIZE)
}

/// The magnitude scale: flows pointing right (+x), from 0 on the left to the largest
/// magnitude on the right.
pub fn magnitude_scale() -> RgbImage {
    let (w, h) = SCALE_SIZE;
    RgbImage::from_fn(w, h, |x, _| Rgb(flow_colour([(x as f32 + 0.5) / w as f32, 0.0], 1.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_have_stable_distinct_colours() {
        assert_eq!(id_colour(NO_ID), [0; 3]);
        assert_eq!(id_colour(3), id_colour(3));
        let colours: std::collections::BTreeSet<[u8; 3]> = (0..64).map(id_colour).collect();
        assert!(colours.len() > 60, "{}", colours.len());
        assert!(colours.iter().all(|c| c.iter().any(|&v| v >= 60)));
    }

    #[test]
    fn the_legend_is_drawn_with_flow_colour() {
        let wheel = wheel();
        assert_eq!(wheel.get_pixel(0, 0).0, [255; 3], "outside the disc is white");
        // The pixel right of the centre, on the row through it: a flow pointing right.
        let half = WHEEL_SIZE as f32 / 2.0;
        let right = wheel.get_pixel(WHEEL_SIZE - 2, WHEEL_SIZE / 2);
        let expected = flow_colour([WHEEL_SIZE as f32 - 1.5 - half, 0.0], half);
        assert_eq!(right.0, expected);
        let scale = magnitude_scale();
        assert_eq!(scale.get_pixel(0, 0).0, flow_colour([0.5 / SCALE_SIZE.0 as f32, 0.0], 1.0));
    }

    #[test]
    fn shrinking_keeps_aspect_and_never_blends_buffers() {
        let image = RgbImage::from_fn(1024, 10, |x, _| if x % 2 == 0 { Rgb([255, 0, 0]) } else { Rgb([0, 0, 255]) });
        let small = shrink(image.clone(), MAX_WIDTH, Kind::Buffer);
        assert_eq!(small.dimensions(), (512, 5));
        assert!(small.pixels().all(|p| p.0 == [255, 0, 0] || p.0 == [0, 0, 255]));
        assert_eq!(shrink(image, 2048, Kind::Colour).dimensions(), (1024, 10));
    }
}
