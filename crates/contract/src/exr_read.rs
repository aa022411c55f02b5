//! The one reader of both products' EXR files (quintuplet frames, flow set sources): a
//! single-part scanline EXR whose channels are looked up by name, with the guards that make
//! any file safe to open (`tests/fuzz_readers.rs`, docs/fuzzing.md): a header promising more
//! pixels than the file can hold and deep data are refused before decoding, and a decoder
//! panic on a malformed file is an error.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use exr::prelude::{read, FlatSamples, ReadChannels, ReadLayers};
use half::f16;

/// The samples of one channel, widened for computation.
#[derive(Debug, Clone)]
enum Samples {
    Float(Vec<f32>),
    Uint(Vec<u32>),
}

/// All channels of the first layer of an EXR file, by name.
#[derive(Debug)]
pub struct ExrChannels {
    path: PathBuf,
    width: usize,
    height: usize,
    channels: BTreeMap<String, Samples>,
}

impl ExrChannels {
    /// Reads every channel of the first valid layer of `path`.
    pub fn read(path: &Path) -> Result<Self> {
        check_header(path)?;
        let decode = || {
            read()
                .no_deep_data()
                .largest_resolution_level()
                .all_channels()
                .first_valid_layer()
                .all_attributes()
                .from_file(path)
        };
        // The decoder asserts on some malformed files (a tile of a resolution level that the
        // header does not have); that is one more unreadable file, not a crash.
        let image = std::panic::catch_unwind(std::panic::AssertUnwindSafe(decode))
            .map_err(|panic| {
                let message = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                anyhow::anyhow!("the EXR decoder failed on a malformed file: {message}")
            })
            .and_then(|result| result.map_err(anyhow::Error::from))
            .with_context(|| format!("cannot read EXR file {}", path.display()))?;
        let layer = image.layer_data;
        let size = layer.size;
        let channels = layer
            .channel_data
            .list
            .into_iter()
            .map(|channel| {
                let samples = match channel.sample_data {
                    FlatSamples::F16(v) => Samples::Float(v.into_iter().map(f16::to_f32).collect()),
                    FlatSamples::F32(v) => Samples::Float(v),
                    FlatSamples::U32(v) => Samples::Uint(v),
                };
                (channel.name.to_string(), samples)
            })
            .collect();
        Ok(Self { path: path.to_path_buf(), width: size.width(), height: size.height(), channels })
    }

    /// Width of the data window.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height of the data window.
    pub fn height(&self) -> usize {
        self.height
    }

    /// True when the file has a channel of this name.
    pub fn has(&self, name: &str) -> bool {
        self.channels.contains_key(name)
    }

    /// A half or float channel as `f32`.
    pub fn float(&self, name: &str) -> Result<&[f32]> {
        match self.channel(name)? {
            Samples::Float(v) => Ok(v),
            Samples::Uint(_) => bail!("{}: channel `{name}` is uint, expected half or float", self.path.display()),
        }
    }

    /// A uint channel.
    pub fn uint(&self, name: &str) -> Result<&[u32]> {
        match self.channel(name)? {
            Samples::Uint(v) => Ok(v),
            Samples::Float(_) => bail!("{}: channel `{name}` is half/float, expected uint", self.path.display()),
        }
    }

    fn channel(&self, name: &str) -> Result<&Samples> {
        self.channels.get(name).with_context(|| {
            let present: Vec<&str> = self.channels.keys().map(String::as_str).collect();
            format!(
                "{}: missing channel `{name}` (the file has: {}); \
                 see the frame data contract for the expected channels",
                self.path.display(),
                present.join(", ")
            )
        })
    }
}

/// A frame's camera as its header records it ([`crate::exr_write::FrameCamera`]'s attributes),
/// as stored: OpenEXR's `worldToCamera` and `worldToNDC` (32-bit floats, rows first) and the
/// intrinsics. Kept raw so that a check compares the file with the camera it should hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeaderCamera {
    pub world_to_camera: [f32; 16],
    pub world_to_ndc: [f32; 16],
    /// `fx`, `fy`, `cx`, `cy`.
    pub intrinsics: [f64; 4],
    /// `width`, `height`.
    pub size: [i32; 2],
}

impl HeaderCamera {
    /// Reads the camera from the header of `path` (the pixels are not read); an error names
    /// the attribute that is missing or of another type.
    pub fn read(path: &Path) -> Result<Self> {
        let context = || format!("cannot read the camera in the header of {}", path.display());
        let meta = exr::meta::MetaData::read_from_file(path, false).with_context(context)?;
        let header = meta.headers.first().with_context(context)?;
        let attributes = &header.own_attributes;
        let matrix =
            |value: Option<[f32; 16]>, name: &str| value.with_context(|| format!("no `{name}`")).with_context(context);
        let other = |name: &str| attributes.other.get(&exr::prelude::Text::from(name));
        use exr::meta::attribute::AttributeValue;
        let double = |name: &str| match other(name) {
            Some(AttributeValue::F64(v)) => Ok(*v),
            _ => Err(anyhow::anyhow!("no double `{name}`")).with_context(context),
        };
        let int = |name: &str| match other(name) {
            Some(AttributeValue::I32(v)) => Ok(*v),
            _ => Err(anyhow::anyhow!("no int `{name}`")).with_context(context),
        };
        let [fx, fy, cx, cy, width, height] = crate::exr_write::INTRINSICS_ATTRIBUTES;
        Ok(Self {
            world_to_camera: matrix(attributes.world_to_camera, "worldToCamera")?,
            world_to_ndc: matrix(attributes.world_to_normalized_device, "worldToNDC")?,
            intrinsics: [double(fx)?, double(fy)?, double(cx)?, double(cy)?],
            size: [int(width)?, int(height)?],
        })
    }

    /// The largest difference between this header and the one `camera` is written as,
    /// relative to each value (at least 1): f32 rounding of the matrices gives about 6e-8;
    /// the intrinsics are stored exactly.
    pub fn max_error(&self, camera: &crate::exr_write::FrameCamera) -> f64 {
        let relative = |got: f64, want: f64| (got - want).abs() / want.abs().max(1.0);
        let matrix = |got: &[f32; 16], want: [[f64; 4]; 4]| {
            got.iter().zip(want.iter().flatten()).map(|(g, w)| relative(f64::from(*g), *w)).fold(0.0, f64::max)
        };
        let intrinsics = [camera.fx, camera.fy, camera.cx, camera.cy];
        let size = [camera.width, camera.height].map(|v| i32::try_from(v).unwrap_or(i32::MAX));
        let scalars = self.intrinsics.iter().zip(intrinsics).map(|(g, w)| relative(*g, w));
        let sizes = self.size.iter().zip(size).map(|(g, w)| relative(f64::from(*g), f64::from(w)));
        let error = matrix(&self.world_to_camera, camera.openexr_world_to_camera())
            .max(matrix(&self.world_to_ndc, camera.openexr_world_to_ndc()))
            .max(scalars.chain(sizes).fold(0.0, f64::max));
        // A NaN in the file is as wrong as can be, and is written as a finite number.
        if error.is_nan() {
            f64::MAX
        } else {
            error.min(f64::MAX)
        }
    }
}

/// No EXR compression packs more than about 1032 bytes of pixels into one byte of file
/// (deflate's limit; RLE, PIZ and B44 pack less), so a header that promises more decoded
/// samples than this many bytes per byte of file, beyond a fixed allowance, is refused before
/// the decoder allocates them.
const DECODED_BYTES_PER_FILE_BYTE: u128 = 2048;
const DECODED_BYTES_ALLOWANCE: u128 = 64 << 20;

/// Refuses deep data and headers whose data windows are larger than the file could hold: the
/// decoder allocates every channel of the data window before it reads a pixel, so a 100-byte
/// file claiming 10⁹ pixels would otherwise allocate gigabytes.
fn check_header(path: &Path) -> Result<()> {
    let context = || format!("cannot read EXR file {}", path.display());
    let file_bytes = std::fs::metadata(path).with_context(context)?.len();
    let meta = exr::meta::MetaData::read_from_file(path, false).with_context(context)?;
    let mut decoded: u128 = 0;
    for header in meta.headers.iter() {
        if header.deep {
            bail!("cannot read EXR file {}: it holds deep data, which quintet does not read", path.display());
        }
        let (width, height) = (header.layer_size.width() as u128, header.layer_size.height() as u128);
        // Every sample is widened to four bytes when read.
        decoded += width * height * 4 * header.channels.list.len() as u128;
    }
    let limit = DECODED_BYTES_ALLOWANCE + DECODED_BYTES_PER_FILE_BYTE * file_bytes as u128;
    if decoded > limit {
        let sizes: Vec<String> = meta
            .headers
            .iter()
            .map(|h| {
                format!(
                    "{} × {} pixels of {} channels",
                    h.layer_size.width(),
                    h.layer_size.height(),
                    h.channels.list.len()
                )
            })
            .collect();
        bail!(
            "cannot read EXR file {}: its header promises {} ({decoded} bytes decoded), more than a file of {file_bytes} \
             bytes can hold",
            path.display(),
            sizes.join(", ")
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exr_write::{ExrWriter, FrameCamera};

    #[test]
    fn the_header_camera_reads_back_and_a_changed_one_is_measured() {
        let camera = FrameCamera {
            world_to_camera: [[-1.0, 0.0, 0.0, 0.1], [0.0, -1.0, 0.0, 2.7], [0.0, 0.0, 1.0, 3.3], [0.0, 0.0, 0.0, 1.0]],
            fx: 7.123_456_789,
            fy: 7.123_456_789,
            cx: 4.0,
            cy: 3.0,
            width: 8,
            height: 6,
        };
        let dir = tempfile::tempdir().unwrap();
        let (with, without) = (dir.path().join("camera.exr"), dir.path().join("plain.exr"));
        ExrWriter::new(8, 6).float("Z", &[1.0; 48]).camera(camera).write(&with).unwrap();
        ExrWriter::new(8, 6).float("Z", &[1.0; 48]).write(&without).unwrap();
        let header = HeaderCamera::read(&with).unwrap();
        assert_eq!(header.intrinsics, [camera.fx, camera.fy, 4.0, 3.0]);
        assert_eq!(header.size, [8, 6]);
        let error = header.max_error(&camera);
        assert!(error < 1e-7, "f32 rounding only: {error}");
        let mut moved = camera;
        moved.world_to_camera[0][3] = 0.2;
        assert!(header.max_error(&moved) > 0.05, "{}", header.max_error(&moved));
        assert!(header.max_error(&FrameCamera { width: 9, ..camera }) > 0.1);
        let error = format!("{:#}", HeaderCamera::read(&without).unwrap_err());
        assert!(error.contains("worldToCamera") && error.contains("plain.exr"), "{error}");
    }
}
