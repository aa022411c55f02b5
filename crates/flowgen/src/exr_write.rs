//! A writer for the one EXR flavour of the contract: single-part scanline, ZIP compression
//! (16-line blocks), data window at (0, 0), increasing Y. Blocks are compressed in parallel.
//!
//! Written here rather than with the `exr` crate because ZIP compression of ~30 channels
//! dominates the cost of a sample: this writer uses zlib-rs at a fast level. The preprocessing
//! (byte-plane split and delta predictor) is the standard one, so any EXR reader decodes it.

use crate::channels::{Channel, Storage};
use crate::grid::Size;
use flate2::{write::ZlibEncoder, Compression};
use rayon::prelude::*;
use std::io::Write;

/// Scanlines per ZIP block (fixed by the EXR format for ZIP_COMPRESSION).
const LINES_PER_BLOCK: usize = 16;
/// zlib level: the fastest, since compression dominates the sample cost.
const LEVEL: u32 = 1;

/// Encodes channels of `size` into a complete EXR file, values passed through
/// [`Storage::sanitize`].
pub fn encode(size: Size, channels: &[Channel]) -> Vec<u8> {
    let mut sorted: Vec<&Channel> = channels.iter().collect();
    sorted.sort_by(|a, b| a.name.as_bytes().cmp(b.name.as_bytes()));
    let blocks: Vec<Vec<u8>> = (0..size.h.div_ceil(LINES_PER_BLOCK))
        .into_par_iter()
        .map(|b| compress_block(size, &sorted, b * LINES_PER_BLOCK..((b + 1) * LINES_PER_BLOCK).min(size.h)))
        .collect();

    let mut out = header(size, &sorted);
    let table_end = out.len() + 8 * blocks.len();
    let mut offset = table_end as u64;
    for block in &blocks {
        out.extend_from_slice(&offset.to_le_bytes());
        offset += (8 + block.len()) as u64;
    }
    for (b, block) in blocks.iter().enumerate() {
        out.extend_from_slice(&((b * LINES_PER_BLOCK) as i32).to_le_bytes());
        out.extend_from_slice(&(block.len() as i32).to_le_bytes());
        out.extend_from_slice(block);
    }
    out
}

/// The magic number, version and header attributes, ending with the header terminator.
fn header(size: Size, channels: &[&Channel]) -> Vec<u8> {
    let mut h = Vec::new();
    h.extend_from_slice(&20000630i32.to_le_bytes());
    h.extend_from_slice(&2i32.to_le_bytes()); // version 2, single-part scanline
    let mut chlist = Vec::new();
    for c in channels {
        chlist.extend_from_slice(c.name.as_bytes());
        chlist.push(0);
        let pixel_type: i32 = match c.storage {
            Storage::Half => 1,
            Storage::Float => 2,
        };
        chlist.extend_from_slice(&pixel_type.to_le_bytes());
        chlist.extend_from_slice(&[0, 0, 0, 0]); // pLinear, reserved
        chlist.extend_from_slice(&1i32.to_le_bytes());
        chlist.extend_from_slice(&1i32.to_le_bytes());
    }
    chlist.push(0);
    attribute(&mut h, "channels", "chlist", &chlist);
    attribute(&mut h, "compression", "compression", &[3]); // ZIP_COMPRESSION
    let window: Vec<u8> = [0, 0, size.w as i32 - 1, size.h as i32 - 1].iter().flat_map(|v| v.to_le_bytes()).collect();
    attribute(&mut h, "dataWindow", "box2i", &window);
    attribute(&mut h, "displayWindow", "box2i", &window);
    attribute(&mut h, "lineOrder", "lineOrder", &[0]); // INCREASING_Y
    attribute(&mut h, "pixelAspectRatio", "float", &1f32.to_le_bytes());
    attribute(&mut h, "screenWindowCenter", "v2f", &[0u8; 8]);
    attribute(&mut h, "screenWindowWidth", "float", &1f32.to_le_bytes());
    h.push(0);
    h
}

fn attribute(out: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]) {
    out.extend_from_slice(name.as_bytes());
    out.push(0);
    out.extend_from_slice(kind.as_bytes());
    out.push(0);
    out.extend_from_slice(&(value.len() as i32).to_le_bytes());
    out.extend_from_slice(value);
}

/// One ZIP block: per scanline, per channel, the little-endian samples; then the byte-plane
/// split (even bytes first), the delta predictor, and zlib. Stored raw if that is not smaller.
fn compress_block(size: Size, channels: &[&Channel], rows: std::ops::Range<usize>) -> Vec<u8> {
    let mut raw = Vec::new();
    for y in rows {
        for c in channels {
            let row = &c.pixels[y * size.w..][..size.w];
            match c.storage {
                Storage::Half => {
                    raw.extend(row.iter().flat_map(|&v| half::f16::from_f32(c.storage.sanitize(v)).to_le_bytes()))
                }
                Storage::Float => raw.extend(row.iter().flat_map(|&v| c.storage.sanitize(v).to_le_bytes())),
            }
        }
    }
    let half_len = raw.len().div_ceil(2);
    let mut split = vec![0u8; raw.len()];
    for (i, &b) in raw.iter().enumerate() {
        split[if i % 2 == 0 { i / 2 } else { half_len + i / 2 }] = b;
    }
    let mut previous = split.first().copied().unwrap_or(0);
    for b in split.iter_mut().skip(1) {
        let current = *b;
        *b = current.wrapping_sub(previous).wrapping_add(128);
        previous = current;
    }
    let mut encoder = ZlibEncoder::new(Vec::with_capacity(raw.len() / 2), Compression::new(LEVEL));
    encoder.write_all(&split).expect("writing to memory");
    let compressed = encoder.finish().expect("writing to memory");
    if compressed.len() < raw.len() {
        compressed
    } else {
        raw
    }
}
