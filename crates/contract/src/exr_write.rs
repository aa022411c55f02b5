//! The one EXR writer of quintuplet frames: named channels, single part, scanlines, ZIP
//! compression (docs/dataset-format.md), and the frame's camera in the header
//! ([`FrameCamera`]). The flow set has its own faster encoder for its fixed layout
//! (crates/flowgen/src/exr_write.rs).

use std::path::Path;

use anyhow::{bail, ensure, Context, Result};
use exr::prelude::{
    AnyChannel, AnyChannels, Blocks, Compression, Encoding, FlatSamples, Image as ExrImage, Layer, LayerAttributes,
    LineOrder, WritableImage,
};
use half::f16;

/// The pinhole camera of a frame, in the contract's convention (docs/conventions.md), as its
/// EXR header records it: OpenEXR's standard `worldToCamera` and `worldToNDC` (M44f), and the
/// intrinsics as the custom attributes `fx`, `fy`, `cx`, `cy` (double, pixels) and `width`,
/// `height` (int, pixels) — the same numbers as sample.json's `intrinsics`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameCamera {
    /// World to camera with x right, y down, z forward (OpenCV), for column vectors
    /// (`X_cam = M · X_world`), rows first: sample.json's `world_to_camera`.
    pub world_to_camera: [[f64; 4]; 4],
    /// Focal lengths in pixels.
    pub fx: f64,
    pub fy: f64,
    /// Principal point in continuous pixel coordinates (pixel (x, y) covers [x, x+1) × [y, y+1)).
    pub cx: f64,
    pub cy: f64,
    /// Image size in pixels.
    pub width: u32,
    pub height: u32,
}

/// The custom attributes of [`FrameCamera`]'s intrinsics, in the order they are written.
pub const INTRINSICS_ATTRIBUTES: [&str; 6] = ["fx", "fy", "cx", "cy", "width", "height"];

impl FrameCamera {
    /// OpenEXR's `worldToCamera`, rows first: OpenEXR's camera space has x right, y **up**, z
    /// forward (left-handed, as RenderMan's), and Imath multiplies row vectors
    /// (`p_cam = p_world · M`), so this is `(diag(1, −1, 1, 1) · world_to_camera)ᵀ`: the
    /// translation is in the bottom row.
    pub fn openexr_world_to_camera(&self) -> [[f64; 4]; 4] {
        let mut m = self.world_to_camera;
        m[1] = m[1].map(|v| -v);
        transpose(m)
    }

    /// OpenEXR's `worldToNDC`, rows first (row vectors, as [`Self::openexr_world_to_camera`]):
    /// NDC (0, 0) is the top left corner of the display window and (1, 1) its bottom right,
    /// x right, y down, so `p_world · M` divided by its w is `(u / width, v / height, 1 / z)`
    /// for the continuous pixel coordinates (u, v) and camera depth z of the contract. The z
    /// of NDC (which OpenEXR says to discard) is inverse depth, which keeps the matrix
    /// invertible.
    pub fn openexr_world_to_ndc(&self) -> [[f64; 4]; 4] {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let ndc = [
            [self.fx / w, 0.0, self.cx / w, 0.0],
            [0.0, self.fy / h, self.cy / h, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 1.0, 0.0],
        ];
        transpose(multiply(&ndc, &self.world_to_camera))
    }

    /// The header attributes that OpenEXR has no standard for, as written: the name, its
    /// OpenEXR type name and the value's little-endian bytes.
    fn intrinsics_attributes(&self) -> [(&'static str, &'static str, Vec<u8>); 6] {
        let double = |v: f64| ("double", v.to_le_bytes().to_vec());
        let int = |v: u32| ("int", i32::try_from(v).unwrap_or(i32::MAX).to_le_bytes().to_vec());
        let values =
            [double(self.fx), double(self.fy), double(self.cx), double(self.cy), int(self.width), int(self.height)];
        let mut values = values.into_iter();
        INTRINSICS_ATTRIBUTES.map(|name| {
            let (kind, bytes) = values.next().expect("one value per name");
            (name, kind, bytes)
        })
    }

    fn check(&self) -> Result<()> {
        let finite = self.world_to_camera.iter().flatten().chain([&self.fx, &self.fy, &self.cx, &self.cy]);
        ensure!(finite.into_iter().all(|v| v.is_finite()), "the frame's camera is not finite: {self:?}");
        ensure!(self.width > 0 && self.height > 0, "the frame's camera has no pixels: {self:?}");
        Ok(())
    }
}

fn transpose(m: [[f64; 4]; 4]) -> [[f64; 4]; 4] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[c][r]))
}

fn multiply(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    std::array::from_fn(|r| std::array::from_fn(|c| (0..4).map(|k| a[r][k] * b[k][c]).sum()))
}

/// A matrix, rows first, as the 16 floats of an M44f attribute (OpenEXR stores `x[0][0]`,
/// `x[0][1]`, … row by row), with −0 written as 0.
fn m44f(m: &[[f64; 4]; 4]) -> [f32; 16] {
    std::array::from_fn(|i| m[i / 4][i % 4] as f32 + 0.0)
}

/// Collects named channels and writes them as one ZIP-compressed scanline EXR.
#[derive(Default)]
pub struct ExrWriter {
    width: usize,
    height: usize,
    channels: Vec<AnyChannel<FlatSamples>>,
    camera: Option<FrameCamera>,
}

impl ExrWriter {
    /// A writer for a `width` × `height` file.
    pub fn new(width: usize, height: usize) -> Self {
        Self { width, height, channels: Vec::new(), camera: None }
    }

    /// Records the frame's camera in the header ([`FrameCamera`]).
    pub fn camera(mut self, camera: FrameCamera) -> Self {
        self.camera = Some(camera);
        self
    }

    /// Whether no channel was added yet.
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }

    /// Adds a channel stored as half floats.
    pub fn half(mut self, name: &str, values: &[f32]) -> Self {
        let samples = values.iter().copied().map(f16::from_f32).collect();
        self.channels.push(AnyChannel::new(name, FlatSamples::F16(samples)));
        self
    }

    /// Adds a channel stored as 32-bit floats.
    pub fn float(mut self, name: &str, values: &[f32]) -> Self {
        self.channels.push(AnyChannel::new(name, FlatSamples::F32(values.to_vec())));
        self
    }

    /// Adds a channel stored as 32-bit unsigned integers.
    pub fn uint(mut self, name: &str, values: &[u32]) -> Self {
        self.channels.push(AnyChannel::new(name, FlatSamples::U32(values.to_vec())));
        self
    }

    /// Writes the file atomically (a temporary file beside it, renamed into place), on this
    /// thread: callers that write many files parallelize across files.
    pub fn write(self, path: &Path) -> Result<()> {
        let encoding =
            Encoding { compression: Compression::ZIP16, blocks: Blocks::ScanLines, line_order: LineOrder::Increasing };
        let mut attributes = LayerAttributes::default();
        if let Some(camera) = &self.camera {
            camera.check()?;
            attributes.world_to_camera = Some(m44f(&camera.openexr_world_to_camera()));
            attributes.world_to_normalized_device = Some(m44f(&camera.openexr_world_to_ndc()));
        }
        let layer =
            Layer::new((self.width, self.height), attributes, encoding, AnyChannels::sort(self.channels.into()));
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let context = || format!("cannot write EXR file {}", path.display());
        let mut bytes = std::io::Cursor::new(Vec::new());
        ExrImage::from_layer(layer).write().non_parallel().to_buffered(&mut bytes).with_context(context)?;
        let mut bytes = bytes.into_inner();
        if let Some(camera) = &self.camera {
            // The exr crate keeps custom attributes in a HashMap, whose order changes from run
            // to run; these go into the header here, in a fixed order.
            bytes = insert_attributes(&bytes, &camera.intrinsics_attributes()).with_context(context)?;
        }
        let mut tmp = tempfile::Builder::new().suffix(".exr").tempfile_in(dir).with_context(context)?;
        std::io::Write::write_all(&mut tmp, &bytes).with_context(context)?;
        tmp.persist(path).map_err(|e| e.error).with_context(context)?;
        Ok(())
    }
}

/// Adds attributes at the end of the header of a single-part scanline EXR file, moving the
/// chunk offsets that follow the header by the bytes added.
fn insert_attributes(file: &[u8], attributes: &[(&str, &str, Vec<u8>)]) -> Result<Vec<u8>> {
    ensure!(file.len() > 8 && file[..4] == [0x76, 0x2f, 0x31, 0x01], "not an EXR file");
    ensure!(file[5] & 0x1a == 0, "only single-part scanline files get attributes added");
    let string = |at: usize| -> Result<(&[u8], usize)> {
        let len = file[at..].iter().position(|&b| b == 0).context("a header string without its end")?;
        Ok((&file[at..at + len], at + len + 1))
    };
    let (mut at, mut chunks) = (8, None);
    let end = loop {
        let (name, next) = string(at)?;
        if name.is_empty() {
            break at;
        }
        let (_, next) = string(next)?;
        let size = i32::from_le_bytes(file.get(next..next + 4).context("a truncated header")?.try_into()?);
        let value = next + 4..next + 4 + usize::try_from(size)?;
        ensure!(value.end <= file.len(), "a truncated header");
        if name == b"chunkCount" {
            chunks = Some(usize::try_from(i32::from_le_bytes(file[value.clone()].try_into()?))?);
        }
        at = value.end;
    };
    let Some(chunks) = chunks else { bail!("the header has no chunkCount") };
    let mut added = Vec::new();
    for (name, kind, value) in attributes {
        for text in [name, kind] {
            added.extend_from_slice(text.as_bytes());
            added.push(0);
        }
        added.extend_from_slice(&i32::try_from(value.len())?.to_le_bytes());
        added.extend_from_slice(value);
    }
    let table = end + 1..end + 1 + 8 * chunks;
    ensure!(table.end <= file.len(), "a truncated offset table");
    let mut out = Vec::with_capacity(file.len() + added.len());
    out.extend_from_slice(&file[..end]);
    out.extend_from_slice(&added);
    out.push(0);
    for offset in file[table.clone()].chunks_exact(8) {
        let offset = u64::from_le_bytes(offset.try_into()?) + added.len() as u64;
        out.extend_from_slice(&offset.to_le_bytes());
    }
    out.extend_from_slice(&file[table.end..]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera 2 units behind the origin looking along +z with up +y, 60° wide, 8 × 6.
    pub(crate) fn camera() -> FrameCamera {
        let focal = 4.0 / 30f64.to_radians().tan();
        FrameCamera {
            world_to_camera: [[-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 2.0], [0.0, 0.0, 0.0, 1.0]],
            fx: focal,
            fy: focal,
            cx: 4.0,
            cy: 3.0,
            width: 8,
            height: 6,
        }
    }

    fn row_times(p: [f64; 4], m: &[[f64; 4]; 4]) -> [f64; 4] {
        std::array::from_fn(|c| (0..4).map(|r| p[r] * m[r][c]).sum())
    }

    #[test]
    fn openexr_matrices_take_row_vectors_to_its_camera_and_ndc() {
        let camera = camera();
        let world = [0.5, -0.25, 3.0, 1.0];
        // OpenCV camera: x = −0.5, y = 0.25, z = 5; OpenEXR's has y up.
        assert_eq!(row_times(world, &camera.openexr_world_to_camera()), [-0.5, -0.25, 5.0, 1.0]);
        let ndc = row_times(world, &camera.openexr_world_to_ndc());
        let (u, v) = (camera.fx * -0.5 / 5.0 + 4.0, camera.fy * 0.25 / 5.0 + 3.0);
        let got = [ndc[0] / ndc[3], ndc[1] / ndc[3], ndc[2] / ndc[3]];
        let want = [u / 8.0, v / 6.0, 0.2];
        assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-12), "{got:?} {want:?}");
        // The image corners of the window at any depth.
        let corner = |u: f64, v: f64| {
            let (x, y, z) = ((u - 4.0) / camera.fx * 7.0, (v - 3.0) / camera.fy * 7.0, 7.0);
            let world = [-x, -y, z - 2.0, 1.0];
            let n = row_times(world, &camera.openexr_world_to_ndc());
            [n[0] / n[3], n[1] / n[3]]
        };
        assert!(corner(0.0, 0.0).iter().all(|c| c.abs() < 1e-12));
        assert!(corner(8.0, 6.0).iter().all(|c| (c - 1.0).abs() < 1e-12));
    }

    #[test]
    fn the_header_holds_the_camera_and_the_pixels_are_unchanged() {
        let dir = tempfile::tempdir().unwrap();
        let (plain, with) = (dir.path().join("plain.exr"), dir.path().join("camera.exr"));
        let values: Vec<f32> = (0..48).map(|i| i as f32 * 0.25).collect();
        ExrWriter::new(8, 6).float("Z", &values).half("R", &values).write(&plain).unwrap();
        ExrWriter::new(8, 6).float("Z", &values).half("R", &values).camera(camera()).write(&with).unwrap();
        let first = std::fs::read(&with).unwrap();
        ExrWriter::new(8, 6).float("Z", &values).half("R", &values).camera(camera()).write(&with).unwrap();
        assert_eq!(std::fs::read(&with).unwrap(), first, "the same frame gives the same bytes");
        let image = exr::prelude::read_all_data_from_file(&with).unwrap();
        let plain_image = exr::prelude::read_all_data_from_file(&plain).unwrap();
        assert_eq!(image.layer_data[0].channel_data, plain_image.layer_data[0].channel_data);
        let attributes = &image.layer_data[0].attributes;
        assert_eq!(attributes.world_to_camera, Some(m44f(&camera().openexr_world_to_camera())));
        assert_eq!(attributes.world_to_normalized_device, Some(m44f(&camera().openexr_world_to_ndc())));
        let other = |name: &str| attributes.other.get(&exr::prelude::Text::from(name)).cloned();
        use exr::meta::attribute::AttributeValue;
        assert_eq!(other("fx"), Some(AttributeValue::F64(camera().fx)));
        assert_eq!(other("cy"), Some(AttributeValue::F64(3.0)));
        assert_eq!(other("width"), Some(AttributeValue::I32(8)));
        assert_eq!(other("height"), Some(AttributeValue::I32(6)));
        assert!(plain_image.layer_data[0].attributes.world_to_camera.is_none());
    }

    #[test]
    fn a_camera_that_is_not_finite_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let broken = FrameCamera { fx: f64::NAN, ..camera() };
        let err = ExrWriter::new(8, 6).float("Z", &[0.0; 48]).camera(broken).write(&dir.path().join("x.exr"));
        assert!(err.unwrap_err().to_string().contains("not finite"));
    }
}
