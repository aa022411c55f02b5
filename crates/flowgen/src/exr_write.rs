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
/// The split is written directly: every sample starts at an even offset, so its even bytes
/// go to the first half and its odd bytes to the second.
fn compress_block(size: Size, channels: &[&Channel], rows: std::ops::Range<usize>) -> Vec<u8> {
    let bytes_per_row: usize = channels.iter().map(|c| size.w * sample_bytes(c.storage)).sum();
    let total = bytes_per_row * rows.len();
    let half_len = total / 2;
    let mut split = vec![0u8; total];
    let (even, odd) = split.split_at_mut(half_len);
    let mut at = 0; // position in each half
    let mut halves = vec![half::f16::ZERO; size.w];
    let mut sanitized = vec![0.0f32; size.w];
    for y in rows {
        for c in channels {
            for (s, &v) in sanitized.iter_mut().zip(&c.pixels[y * size.w..][..size.w]) {
                *s = c.storage.sanitize(v);
            }
            match c.storage {
                Storage::Half => {
                    use half::slice::HalfFloatSliceExt;
                    halves.convert_from_f32_slice(&sanitized);
                    for (k, h) in halves.iter().enumerate() {
                        let [lo, hi] = h.to_le_bytes();
                        even[at + k] = lo;
                        odd[at + k] = hi;
                    }
                    at += size.w;
                }
                Storage::Float => {
                    for (k, v) in sanitized.iter().enumerate() {
                        let [b0, b1, b2, b3] = v.to_le_bytes();
                        (even[at + 2 * k], even[at + 2 * k + 1]) = (b0, b2);
                        (odd[at + 2 * k], odd[at + 2 * k + 1]) = (b1, b3);
                    }
                    at += 2 * size.w;
                }
            }
        }
    }
    let predicted = &mut split;
    for i in (1..total).rev() {
        predicted[i] = predicted[i].wrapping_sub(predicted[i - 1]).wrapping_add(128);
    }
    let mut encoder = ZlibEncoder::new(Vec::with_capacity(total / 2), Compression::new(LEVEL));
    encoder.write_all(predicted).expect("writing to memory");
    let compressed = encoder.finish().expect("writing to memory");
    if compressed.len() < total {
        return compressed;
    }
    // Stored uncompressed: undo the predictor, then the split, into plain little-endian order.
    for i in 1..total {
        split[i] = split[i].wrapping_add(split[i - 1]).wrapping_sub(128);
    }
    let mut raw = vec![0u8; total];
    for (k, pair) in raw.chunks_exact_mut(2).enumerate() {
        pair.copy_from_slice(&[split[k], split[half_len + k]]);
    }
    raw
}

/// Bytes per sample of a storage type.
fn sample_bytes(storage: Storage) -> usize {
    match storage {
        Storage::Half => 2,
        Storage::Float => 4,
    }
}
