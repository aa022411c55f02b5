//! The stream framing of `quintet flowgen --stream`: samples as raw planes on stdout, so a
//! training job reads them without files (see docs/flowgen.md, "Stream format").
//!
//! ```text
//! header:  b"QFLOWSTR"  u32 version (=1)  u32 width  u32 height  u32 channel count C
//!          C × { u16 name length, name (UTF-8), u8 storage in the EXR files (0 half, 1 float) }
//! sample:  u64 index, then C planes of width × height little-endian f32, row 0 first
//! ```
//! All integers little-endian. Samples follow in increasing index order until the end of the
//! stream. Values are those of the EXR files before half rounding (same clamping).

use crate::channels::{Channel, Storage};
use crate::grid::Size;
use std::io::Write;

/// The stream's magic bytes.
pub const MAGIC: &[u8; 8] = b"QFLOWSTR";
/// The framing version.
pub const VERSION: u32 = 1;

/// Writes the stream header for samples of `size` with the channels `layout`.
pub fn write_header(out: &mut impl Write, size: Size, layout: &[(String, Storage)]) -> std::io::Result<()> {
    out.write_all(MAGIC)?;
    for v in [VERSION, size.w as u32, size.h as u32, layout.len() as u32] {
        out.write_all(&v.to_le_bytes())?;
    }
    for (name, storage) in layout {
        out.write_all(&(name.len() as u16).to_le_bytes())?;
        out.write_all(name.as_bytes())?;
        out.write_all(&[u8::from(*storage == Storage::Float)])?;
    }
    Ok(())
}

/// Encodes one sample's frame (index, then the planes in the header's order) into `buf`,
/// replacing its contents (a buffer reused from frame to frame is not faulted in again).
pub fn encode_sample(index: u64, channels: &[Channel], buf: &mut Vec<u8>) {
    buf.clear();
    buf.extend_from_slice(&index.to_le_bytes());
    for c in channels {
        buf.extend(c.pixels.iter().flat_map(|&v| c.storage.sanitize(v).to_le_bytes()));
    }
}
