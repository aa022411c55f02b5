//! Loading an image file as display-referred RGB in [0, 1], the input of every metric.

use std::path::Path;

use std::io::BufReader;

use anyhow::{bail, Context, Result};
use image::codecs::png::PngDecoder;
use image::{DynamicImage, ImageDecoder, Limits};
use quintet_contract::channels::quintuplet::COLOR;

use crate::exr_io::{ChannelImage, ExrChannels};
use crate::image::Image;
use crate::tonemap::aces_srgb;

/// Deflate packs at most about 1032 bytes into one, and a 1-bit PNG has eight pixels a byte,
/// so a header that promises more pixels than this many per byte of file, beyond a fixed
/// allowance, is refused before its image buffers are allocated.
const PNG_PIXELS_PER_FILE_BYTE: u64 = 8300;
const PNG_PIXELS_ALLOWANCE: u64 = 1 << 22;

/// Loads `path`: an EXR's half/float `R`, `G`, `B` mapped by the fixed tonemap operator, or a
/// PNG's RGB divided by its maximum code value (255 for 8-bit), alpha ignored.
pub fn load_display_image(path: &Path) -> Result<Image> {
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("exr") => Ok(aces_srgb(&read_linear_color(path)?)),
        Some("png") => {
            let context = || format!("cannot read PNG file {}", path.display());
            let file = std::fs::File::open(path).with_context(context)?;
            let file_bytes = file.metadata().with_context(context)?.len();
            let decoder = PngDecoder::with_limits(BufReader::new(file), Limits::default()).with_context(context)?;
            let (width, height) = decoder.dimensions();
            let pixels = u64::from(width) * u64::from(height);
            if pixels > PNG_PIXELS_ALLOWANCE + PNG_PIXELS_PER_FILE_BYTE * file_bytes {
                bail!(
                    "cannot read PNG file {}: its header promises {width} × {height} pixels, more than a file of \
                     {file_bytes} bytes can hold",
                    path.display()
                );
            }
            let decoded = DynamicImage::from_decoder(decoder).with_context(context)?.to_rgb32f();
            let (width, height) = (decoded.width() as usize, decoded.height() as usize);
            Image::from_vec(width, height, 3, decoded.into_raw())
        }
        _ => bail!("{}: unsupported image type; give an .exr (linear, tonemapped first) or a .png", path.display()),
    }
}

/// An EXR's half/float `R`, `G`, `B`: the linear colour the fixed operator maps for display.
pub fn read_linear_color(path: &Path) -> Result<Image> {
    ExrChannels::read(path)?.image(COLOR.names)
}
