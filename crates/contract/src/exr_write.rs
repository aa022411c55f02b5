//! The one EXR writer of quintuplet frames: named channels, single part, scanlines, ZIP
//! compression (docs/dataset-format.md). The flow set has its own faster encoder for its fixed
//! layout (crates/flowgen/src/exr_write.rs).

use std::path::Path;

use anyhow::{Context, Result};
use exr::prelude::{
    AnyChannel, AnyChannels, Blocks, Compression, Encoding, FlatSamples, Image as ExrImage, Layer, LayerAttributes,
    LineOrder, WritableImage,
};
use half::f16;

/// Collects named channels and writes them as one ZIP-compressed scanline EXR.
#[derive(Default)]
pub struct ExrWriter {
    width: usize,
    height: usize,
    channels: Vec<AnyChannel<FlatSamples>>,
}

impl ExrWriter {
    /// A writer for a `width` × `height` file.
    pub fn new(width: usize, height: usize) -> Self {
        Self { width, height, channels: Vec::new() }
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
        let layer = Layer::new(
            (self.width, self.height),
            LayerAttributes::default(),
            encoding,
            AnyChannels::sort(self.channels.into()),
        );
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let context = || format!("cannot write EXR file {}", path.display());
        let tmp = tempfile::Builder::new().suffix(".exr").tempfile_in(dir).with_context(context)?;
        ExrImage::from_layer(layer).write().non_parallel().to_file(tmp.path()).with_context(context)?;
        tmp.persist(path).map_err(|e| e.error).with_context(context)?;
        Ok(())
    }
}
