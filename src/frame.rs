//! One frame's buffers, and writing them per the data contract: a single-part scanline EXR
//! with ZIP compression and the contract's channel names and types, plus a PNG preview.
//!
//! What the file holds is worked out once ([`FrameBuffers::write_exr`] writes it): the
//! contract's channels with what it forbids replaced (colour clamped to the half range, NaN
//! depth as the environment, non-finite flow as 0). [`FrameBuffers::read_back`] gives the
//! same values as the interpolation methods' frame, half channels rounded to half, so that
//! `quintet study` evaluates a sequence it rendered in memory exactly as if it had been
//! written and read back.

use std::path::Path;

use anyhow::{bail, Context, Result};
use half::f16;

use quintet_contract::channels::quintuplet::{self as channels, flow_to, reliable_to};
use quintet_contract::channels::{ChannelGroup, PixelType};
use quintet_contract::exr_write::{ExrWriter, FrameCamera};
#[cfg(test)]
use quintet_contract::NO_ID;
use quintet_contract::{ENVIRONMENT_DEPTH, FRAME_COUNT, HALF_MAX};
use quintet_interp::image::Image;
use quintet_interp::quintuplet::{Frame, Motion};

/// Per-pixel buffers of one frame, row 0 at the top, row-major. Each is present only when it
/// was asked for.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameBuffers {
    pub width: u32,
    pub height: u32,
    /// Linear-light RGB.
    pub color: Option<Vec<[f32; 3]>>,
    pub albedo: Option<Vec<[f32; 3]>>,
    /// World-space unit shading normal, 0 where no surface.
    pub normal: Option<Vec<[f32; 3]>>,
    /// Camera-space depth along the forward axis, `+inf` where no surface.
    pub depth: Option<Vec<f32>>,
    /// Primitive index of the first hit, [`quintet_contract::NO_ID`] where no surface.
    pub id: Option<Vec<u32>>,
    /// [`quintet_contract::SurfaceClass`] code of the first hit, per pixel.
    pub surface_class: Option<Vec<u32>>,
    /// The colour before denoising, when kept.
    pub noisy: Option<Vec<[f32; 3]>>,
    /// Motion to other frames of the same sample, in the order they are written.
    pub flows: Vec<FlowBuffer>,
    /// The frame's camera, recorded in the EXR header (`worldToCamera`, `worldToNDC`,
    /// intrinsics) when known.
    pub camera: Option<FrameCamera>,
}

/// `flow_to_J`: per-pixel motion to frame `to` in pixels, and where it lands visibly.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlowBuffer {
    pub to: u32,
    pub xy: Vec<[f32; 2]>,
    /// 1 where the point is inside frame `to` and not occluded there, else 0.
    pub visible: Vec<f32>,
    /// 1 where the flow carries the colour too (`flow_to_J.reliable`), else 0.
    pub reliable: Option<Vec<f32>>,
}

/// What writing a frame had to change to keep the contract.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct WriteStats {
    /// Pixels whose colour was NaN, infinite or beyond the half range, and was clamped.
    pub clamped_pixels: u64,
}

impl FrameBuffers {
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Writes the frame's buffers as one EXR, atomically (a temporary file renamed into place).
    pub fn write_exr(&self, path: &Path) -> Result<WriteStats> {
        let (stored, stats) = self.stored();
        let mut writer = ExrWriter::new(self.width as usize, self.height as usize);
        for channel in &stored {
            writer = match &channel.values {
                Values::Half(v) => writer.half(&channel.name, v),
                Values::Float(v) => writer.float(&channel.name, v),
                Values::Uint(v) => writer.uint(&channel.name, v),
            };
        }
        if writer.is_empty() {
            bail!("nothing to write: the frame has no buffers");
        }
        if let Some(camera) = self.camera {
            writer = writer.camera(camera);
        }
        writer.write(path)?;
        Ok(stats)
    }

    /// Frame `index` of a quintuplet as its EXR file reads back ([`Frame::load`]), without
    /// the file: the stored values, half channels rounded to half and back.
    pub fn read_back(&self, index: usize) -> Result<Frame> {
        let (stored, _) = self.stored();
        let (w, h) = (self.width as usize, self.height as usize);
        let find = |name: &str| {
            stored.iter().find(|c| c.name == name).with_context(|| format!("frame {index} has no channel `{name}`"))
        };
        let image = |names: &[&str]| -> Result<Image> {
            let planes = names
                .iter()
                .map(|name| match &find(name)?.values {
                    Values::Half(v) => Ok(v.iter().map(|&x| f16::from_f32(x).to_f32()).collect()),
                    Values::Float(v) => Ok(v.clone()),
                    Values::Uint(_) => bail!("frame {index}: channel `{name}` is uint, expected half or float"),
                })
                .collect::<Result<Vec<Vec<f32>>>>()?;
            Image::from_planes(w, h, &planes.iter().map(Vec::as_slice).collect::<Vec<_>>())
        };
        let motion = (0..FRAME_COUNT)
            .map(|j| {
                let [x, y, v] = flow_to(j);
                if j == index || !stored.iter().any(|c| [&x, &y, &v].contains(&&c.name)) {
                    return Ok(None);
                }
                let reliable_name = reliable_to(j);
                let reliable =
                    stored.iter().any(|c| c.name == reliable_name).then(|| image(&[&reliable_name])).transpose()?;
                Ok(Some(Motion { flow: image(&[&x, &y])?, visible: image(&[&v])?, reliable }))
            })
            .collect::<Result<Vec<_>>>()?;
        let uint = |name: &str| match &find(name)?.values {
            Values::Uint(v) => Ok(v.clone()),
            _ => bail!("frame {index}: channel `{name}` is not uint"),
        };
        let id = uint(channels::ID.names[0])?;
        let surface_class_name = channels::SURFACE_CLASS.names[0];
        let surface_class =
            stored.iter().any(|c| c.name == surface_class_name).then(|| uint(surface_class_name)).transpose()?;
        Ok(Frame {
            color: image(channels::COLOR.names)?,
            albedo: image(channels::ALBEDO.names)?,
            normal: image(channels::NORMAL.names)?,
            depth: image(channels::DEPTH.names)?,
            id,
            surface_class,
            motion,
        })
    }

    /// The channels the EXR holds, in writing order, with the values the contract allows
    /// (see [`add_rgb`]), and what had to change.
    fn stored(&self) -> (Vec<Stored>, WriteStats) {
        let mut stored = Vec::new();
        let mut stats = WriteStats::default();
        if let Some(color) = &self.color {
            add_rgb(&mut stored, &channels::COLOR, color, &mut stats);
        }
        if let Some(noisy) = &self.noisy {
            add_rgb(&mut stored, &channels::NOISY, noisy, &mut stats);
        }
        let mut ignored = WriteStats::default();
        if let Some(albedo) = &self.albedo {
            add_rgb(&mut stored, &channels::ALBEDO, albedo, &mut ignored);
        }
        if let Some(normal) = &self.normal {
            add_rgb(&mut stored, &channels::NORMAL, normal, &mut ignored);
        }
        if let Some(depth) = &self.depth {
            let safe: Vec<f32> = depth.iter().map(|&z| if z.is_nan() { ENVIRONMENT_DEPTH } else { z }).collect();
            stored.push(Stored::real(&channels::DEPTH, channels::DEPTH.names[0], safe));
        }
        if let Some(id) = &self.id {
            stored.push(Stored { name: channels::ID.names[0].to_string(), values: Values::Uint(id.clone()) });
        }
        if let Some(classes) = &self.surface_class {
            stored.push(Stored {
                name: channels::SURFACE_CLASS.names[0].to_string(),
                values: Values::Uint(classes.clone()),
            });
        }
        for flow in &self.flows {
            let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
            let x: Vec<f32> = flow.xy.iter().map(|f| finite(f[0])).collect();
            let y: Vec<f32> = flow.xy.iter().map(|f| finite(f[1])).collect();
            let v: Vec<f32> = flow.visible.iter().map(|&v| if v > 0.5 { 1.0 } else { 0.0 }).collect();
            let [x_name, y_name, v_name] = flow_to(flow.to as usize);
            stored.push(Stored::real(&channels::FLOW, &x_name, x));
            stored.push(Stored::real(&channels::FLOW, &y_name, y));
            stored.push(Stored::real(&channels::VISIBLE, &v_name, v));
            if let Some(reliable) = &flow.reliable {
                let r: Vec<f32> = reliable.iter().map(|&r| if r > 0.5 { 1.0 } else { 0.0 }).collect();
                stored.push(Stored::real(&channels::RELIABLE, &reliable_to(flow.to as usize), r));
            }
        }
        (stored, stats)
    }

    /// Writes the colour as an 8-bit sRGB PNG preview (see [`srgb_preview`]).
    pub fn write_png(&self, path: &Path) -> Result<()> {
        let color = self.color.as_ref().context("no colour to preview")?;
        let bytes: Vec<u8> = color.iter().flat_map(|p| p.map(srgb_preview)).collect();
        let image = image::RgbImage::from_raw(self.width, self.height, bytes).expect("size matches");
        let tmp = tempfile::Builder::new().suffix(".png").tempfile_in(path.parent().unwrap_or(Path::new(".")))?;
        image.save_with_format(tmp.path(), image::ImageFormat::Png)?;
        tmp.persist(path).map_err(|e| e.error)?;
        Ok(())
    }
}

/// The preview operator: linear value clamped to [0, 1], then the sRGB transfer curve.
pub fn srgb_preview(linear: f32) -> u8 {
    let x = if linear.is_finite() { linear.clamp(0.0, 1.0) } else { 0.0 };
    let encoded = if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
    (encoded * 255.0 + 0.5) as u8
}

/// One channel as the EXR stores it.
struct Stored {
    name: String,
    values: Values,
}

/// A channel's values, by the contract's pixel type (half values still as `f32`: the writer
/// rounds them).
enum Values {
    Half(Vec<f32>),
    Float(Vec<f32>),
    Uint(Vec<u32>),
}

impl Stored {
    /// A half or float channel of `group`, typed as the contract says.
    fn real(group: &ChannelGroup, name: &str, values: Vec<f32>) -> Stored {
        let values = match group.pixel {
            PixelType::Half => Values::Half(values),
            PixelType::Float => Values::Float(values),
            PixelType::Uint => panic!("the contract's `{}` channels are uint, not real-valued", group.key),
        };
        Stored { name: name.to_string(), values }
    }
}

/// Adds RGB data as the three channels of `group`, clamped to the half range
/// ([`clamp_to_half`]), counting the pixels that had to change into `stats`.
fn add_rgb(stored: &mut Vec<Stored>, group: &ChannelGroup, data: &[[f32; 3]], stats: &mut WriteStats) {
    let mut planes: [Vec<f32>; 3] = std::array::from_fn(|_| Vec::with_capacity(data.len()));
    for pixel in data {
        let (safe, clamped) = clamp_to_half(*pixel);
        stats.clamped_pixels += u64::from(clamped);
        for (plane, value) in planes.iter_mut().zip(safe) {
            plane.push(value);
        }
    }
    for (name, plane) in group.names.iter().zip(planes) {
        stored.push(Stored::real(group, name, plane));
    }
}

/// A colour with every channel finite and inside the half range (NaN → 0), and whether any
/// channel had to change.
fn clamp_to_half(pixel: [f32; 3]) -> ([f32; 3], bool) {
    let mut clamped = false;
    let safe = pixel.map(|v| {
        let safe = if v.is_nan() { 0.0 } else { v.clamp(-HALF_MAX, HALF_MAX) };
        clamped |= safe != v || v.is_nan();
        safe
    });
    (safe, clamped)
}

#[cfg(test)]
mod tests {
    use exr::prelude::*;

    use super::*;

    #[test]
    fn clamps_and_counts_what_half_cannot_hold() {
        assert_eq!(clamp_to_half([1.0, 2.0, 3.0]), ([1.0, 2.0, 3.0], false));
        assert_eq!(clamp_to_half([1e6, 0.0, 0.0]), ([HALF_MAX, 0.0, 0.0], true));
        assert_eq!(clamp_to_half([f32::NAN, f32::INFINITY, -f32::INFINITY]), ([0.0, HALF_MAX, -HALF_MAX], true));
    }

    #[test]
    fn read_back_is_the_exr_read_back() {
        let flow = |to| FlowBuffer {
            to,
            xy: vec![[0.1, -2.5e-3], [f32::INFINITY, 7.0]],
            visible: vec![0.7, 0.2],
            reliable: Some(vec![1.0, 0.0]),
        };
        let frame = FrameBuffers {
            width: 2,
            height: 1,
            color: Some(vec![[1e9, 0.123_456_79, f32::NAN], [1.0e-6, 3.3, -0.0]]),
            albedo: Some(vec![[0.333_333_34, 0.5, 0.25], [0.0, 0.9, 1.1]]),
            normal: Some(vec![[0.577_350_3, -0.577_350_3, 0.577_350_3], [0.0, 0.0, 0.0]]),
            noisy: Some(vec![[0.3, 0.2, 0.1], [0.0, 0.0, 0.0]]),
            depth: Some(vec![1.234_567_9, f32::NAN]),
            id: Some(vec![3, NO_ID]),
            surface_class: Some(vec![2, 0]),
            flows: vec![flow(0), flow(2)],
            camera: None,
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.exr");
        frame.write_exr(&path).unwrap();
        let in_memory = frame.read_back(1).unwrap();
        assert_eq!(in_memory, Frame::load(&path, 1).unwrap());
        let half = in_memory.color.data()[1];
        assert!(half != 0.123_456_79 && half == f16::from_f32(0.123_456_79).to_f32(), "rounded to half: {half}");
        assert_eq!(in_memory.depth.data()[0], 1.234_567_9, "float kept");
        assert!(in_memory.motion[0].is_some() && in_memory.motion[1].is_none() && in_memory.motion[3].is_none());
    }

    #[test]
    fn exr_has_contract_channels() {
        let frame = FrameBuffers {
            width: 2,
            height: 1,
            color: Some(vec![[1e9, 0.5, 0.25], [0.0, 0.0, 0.0]]),
            depth: Some(vec![1.5, f32::INFINITY]),
            id: Some(vec![3, NO_ID]),
            ..FrameBuffers::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.exr");
        let stats = frame.write_exr(&path).unwrap();
        assert_eq!(stats.clamped_pixels, 1);
        let image = read_all_data_from_file(&path).unwrap();
        let layer = &image.layer_data[0];
        let names: Vec<String> = layer.channel_data.list.iter().map(|c| c.name.to_string()).collect();
        let mut expected = [channels::COLOR.names, channels::DEPTH.names, channels::ID.names].concat();
        expected.sort();
        assert_eq!(names, expected);
        assert_eq!(layer.encoding.compression, Compression::ZIP16);
        let z = layer.channel_data.list.iter().find(|c| c.name.to_string() == channels::DEPTH.names[0]).unwrap();
        assert!(matches!(&z.sample_data, Levels::Singular(FlatSamples::F32(v)) if v[1] == f32::INFINITY));
        let r = layer.channel_data.list.iter().find(|c| c.name.to_string() == channels::COLOR.names[0]).unwrap();
        assert!(matches!(&r.sample_data, Levels::Singular(FlatSamples::F16(v)) if v[0].to_f32() == HALF_MAX));
    }
}
