//! Images in and out of EXR files, through the contract's one reader ([`ExrChannels`]) and
//! writer ([`ExrWriter`]).

use std::path::Path;

use anyhow::{Context, Result};
use quintet_contract::channels::quintuplet::COLOR;

use crate::image::Image;

pub use quintet_contract::exr_read::ExrChannels;
pub use quintet_contract::exr_write::ExrWriter;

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

/// Width and height of the first layer's data window, from the header alone (no pixels read).
pub fn read_size(path: &Path) -> Result<(usize, usize)> {
    let context = || format!("cannot read EXR file {}", path.display());
    let meta = exr::meta::MetaData::read_from_file(path, false).with_context(context)?;
    let header = meta.headers.first().with_context(|| format!("{}: the EXR file has no layer", path.display()))?;
    Ok((header.layer_size.width(), header.layer_size.height()))
}

/// Adds an image's channels to a writer.
pub trait HalfImage {
    /// Adds every channel of `image` as half floats, named by `names` in channel order.
    fn half_image(self, names: &[&str], image: &Image) -> Self;
}

impl HalfImage for ExrWriter {
    fn half_image(self, names: &[&str], image: &Image) -> Self {
        names.iter().enumerate().fold(self, |writer, (c, name)| writer.half(name, &image.plane(c)))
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
