//! Loading an image file as display-referred RGB in [0, 1], the input of every metric.

use std::path::Path;

use anyhow::{bail, Context, Result};

use crate::exr_io::ExrChannels;
use crate::image::Image;
use crate::tonemap::tonemap;

/// Loads `path`: an EXR's half/float `R`, `G`, `B` mapped by the fixed tonemap operator, or a
/// PNG's RGB divided by its maximum code value (255 for 8-bit), alpha ignored.
pub fn load_display_image(path: &Path) -> Result<Image> {
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("exr") => Ok(tonemap(&ExrChannels::read(path)?.image(&["R", "G", "B"])?)),
        Some("png") => {
            let decoded =
                image::open(path).with_context(|| format!("cannot read PNG file {}", path.display()))?.to_rgb32f();
            let (width, height) = (decoded.width() as usize, decoded.height() as usize);
            Image::from_vec(width, height, 3, decoded.into_raw())
        }
        _ => bail!("{}: unsupported image type; give an .exr (linear, tonemapped first) or a .png", path.display()),
    }
}
