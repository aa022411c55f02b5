//! Writing single-part scanline EXR files of named channels, and reading them as images
//! through the contract's one reader ([`ExrChannels`]).

use std::path::Path;

use anyhow::{Context, Result};
use exr::prelude::{
    AnyChannel, AnyChannels, Blocks, Compression, Encoding, FlatSamples, Image as ExrImage, Layer, LayerAttributes,
    LineOrder, WritableImage,
};
use half::f16;
use quintet_contract::channels::quintuplet::COLOR;

use crate::image::Image;

pub use quintet_contract::exr_read::ExrChannels;

/// A file's half or float channels as one image.
pub trait ChannelImage {
    /// Several half or float channels interleaved into one image, in the given order.
    fn image(&self, names: &[&str]) -> Result<Image>;
}

impl ChannelImage for ExrChannels {
    fn image(&self, names: &[&str]) -> Result<Image> {
        let planes = names.iter().map(|name| self.float(name)).collect::<Result<Vec<_>>>()?;
        Image::from_planes(self.width(), self.height(), &planes)
    }
}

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

    /// Adds every channel of `image` as half floats, named by `names` in channel order.
    pub fn half_image(self, names: &[&str], image: &Image) -> Self {
        names.iter().enumerate().fold(self, |writer, (c, name)| writer.half(name, &image.plane(c)))
    }

    /// Writes the file.
    pub fn write(self, path: &Path) -> Result<()> {
        let encoding =
            Encoding { compression: Compression::ZIP16, blocks: Blocks::ScanLines, line_order: LineOrder::Increasing };
        let layer = Layer::new(
            (self.width, self.height),
            LayerAttributes::default(),
            encoding,
            AnyChannels::sort(self.channels.into()),
        );
        ExrImage::from_layer(layer)
            .write()
            .to_file(path)
            .with_context(|| format!("cannot write EXR file {}", path.display()))
    }
}

/// Writes a linear-light colour image as half `R`, `G`, `B`.
pub fn write_color(path: &Path, color: &Image) -> Result<()> {
    ExrWriter::new(color.width(), color.height()).half_image(COLOR.names, color).write(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_channels_and_names_missing_ones() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.exr");
        ExrWriter::new(2, 1)
            .half("R", &[0.5, 1.0])
            .float("Z", &[1.0, f32::INFINITY])
            .uint("id", &[7, u32::MAX])
            .write(&path)
            .unwrap();
        let file = ExrChannels::read(&path).unwrap();
        assert_eq!((file.width(), file.height()), (2, 1));
        assert_eq!(file.float("R").unwrap(), &[0.5, 1.0]);
        assert_eq!(file.float("Z").unwrap(), &[1.0, f32::INFINITY]);
        assert_eq!(file.uint("id").unwrap(), &[7, u32::MAX]);
        let error = file.float("G").unwrap_err().to_string();
        assert!(error.contains("missing channel `G`") && error.contains("R, Z, id"), "{error}");
        assert!(file.uint("R").is_err());
    }
}
