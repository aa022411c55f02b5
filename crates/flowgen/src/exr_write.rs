//! A writer for the one EXR flavour of the contract: single-part scanline, ZIP compression
//! (16-line blocks), data window at (0, 0), increasing Y.
//!
//! Written here rather than with the `exr` crate because ZIP compression of ~30 channels
//! dominates the cost of a sample: the preprocessing (byte-plane split and delta predictor) is
//! the standard one, so any EXR reader decodes it, but the zlib stream comes from
//! [`crate::deflate`], an encoder specialised for these blocks (over twice as fast as
//! libdeflate's fastest level on them, for files about 13 % larger).

use crate::channels::{Channel, Storage};
use crate::deflate::Compressor;
use crate::grid::Size;
use half::slice::HalfFloatSliceExt;

/// Scanlines per ZIP block (fixed by the EXR format for ZIP_COMPRESSION).
const LINES_PER_BLOCK: usize = 16;
/// The match distances the encoder tries, besides a plane row (see [`BlockEncoder::new`]):
/// flat regions repeat at distance 1, and the byte pairs of floats in a plane at 2. (Adding
/// 4 and 8 saves 0.3 % of the output for a quarter more encoding time; see `deflate_bench`.)
const SHORT_DISTANCES: [usize; 2] = [1, 2];

/// Encodes samples into complete EXR files, one after another, reusing its buffers: a fresh
/// file-sized buffer per sample would be faulted in (and zeroed by the kernel) every time.
#[derive(Default)]
pub struct ExrEncoder {
    blocks: Option<BlockEncoder>,
    file: Vec<u8>,
}

impl ExrEncoder {
    /// The EXR file of channels of `size`, values passed through [`Storage::sanitize`]. Each
    /// block is compressed straight after the previous one in the file, and the offset table
    /// filled in as they go.
    pub fn encode(&mut self, size: Size, channels: &[Channel]) -> &[u8] {
        let mut sorted: Vec<&Channel> = channels.iter().collect();
        sorted.sort_by(|a, b| a.name.as_bytes().cmp(b.name.as_bytes()));
        let bytes_per_row: usize = sorted.iter().map(|c| size.w * sample_bytes(c.storage)).sum();
        let blocks = match &mut self.blocks {
            Some(blocks) if blocks.bytes_per_row == bytes_per_row => blocks,
            slot => slot.insert(BlockEncoder::new(bytes_per_row)),
        };
        let file = &mut self.file;
        file.clear();
        file.extend_from_slice(&header(size, &sorted));
        let table = file.len();
        let count = size.h.div_ceil(LINES_PER_BLOCK);
        file.resize(table + 8 * count, 0);
        for b in 0..count {
            let offset = file.len() as u64;
            file[table + 8 * b..][..8].copy_from_slice(&offset.to_le_bytes());
            file.extend_from_slice(&((b * LINES_PER_BLOCK) as i32).to_le_bytes());
            let length_at = file.len();
            file.extend_from_slice(&[0; 4]);
            blocks.compress(size, &sorted, b * LINES_PER_BLOCK..((b + 1) * LINES_PER_BLOCK).min(size.h), file);
            let length = (file.len() - length_at - 4) as i32;
            file[length_at..][..4].copy_from_slice(&length.to_le_bytes());
        }
        file
    }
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

/// The state of block compression: the compressor and the block-sized buffers, reused across
/// blocks and files of scanlines of `bytes_per_row` bytes.
struct BlockEncoder {
    bytes_per_row: usize,
    compressor: Compressor<3>,
    split: Vec<u8>,
    predicted: Vec<u8>,
    sanitized: Vec<f32>,
    halves: Vec<half::f16>,
}

impl BlockEncoder {
    /// The encoder of blocks whose scanlines have `bytes_per_row` bytes. Each byte plane of a
    /// block holds half of every scanline, so the same channel's bytes one scanline up are
    /// `bytes_per_row / 2` back: the third match distance (4 where that is beyond deflate's
    /// 32 KiB window).
    fn new(bytes_per_row: usize) -> BlockEncoder {
        let row = bytes_per_row / 2;
        let [a, b] = SHORT_DISTANCES;
        let far = if (1..=32768).contains(&row) { row } else { 4 };
        BlockEncoder {
            bytes_per_row,
            compressor: Compressor::new([a, b, far]),
            split: Vec::new(),
            predicted: Vec::new(),
            sanitized: Vec::new(),
            halves: Vec::new(),
        }
    }

    /// One ZIP block: per scanline, per channel, the little-endian samples; then the
    /// byte-plane split (even bytes first), the delta predictor, and zlib. Stored raw if that
    /// is not smaller. Appended to `out`. The split is written directly: every sample starts at
    /// an even offset, so its even bytes go to the first half and its odd bytes to the second.
    fn compress(&mut self, size: Size, channels: &[&Channel], rows: std::ops::Range<usize>, out: &mut Vec<u8>) {
        let total = self.bytes_per_row * rows.len();
        let split = &mut self.split;
        split.resize(total, 0);
        let (even, odd) = split.split_at_mut(total / 2);
        let mut at = 0; // position in each half
        self.sanitized.resize(size.w, 0.0);
        self.halves.resize(size.w, half::f16::ZERO);
        for y in rows {
            for c in channels {
                c.storage.sanitize_into(&c.pixels[y * size.w..][..size.w], &mut self.sanitized);
                let n = size.w * sample_bytes(c.storage) / 2;
                let (even, odd) = (&mut even[at..at + n], &mut odd[at..at + n]);
                at += n;
                match c.storage {
                    Storage::Half => {
                        self.halves.convert_from_f32_slice(&self.sanitized);
                        for ((e, o), h) in even.iter_mut().zip(odd.iter_mut()).zip(&self.halves) {
                            [*e, *o] = h.to_le_bytes();
                        }
                    }
                    Storage::Float => {
                        let pairs = even.chunks_exact_mut(2).zip(odd.chunks_exact_mut(2));
                        for ((e, o), v) in pairs.zip(&self.sanitized) {
                            let [b0, b1, b2, b3] = v.to_le_bytes();
                            e.copy_from_slice(&[b0, b2]);
                            o.copy_from_slice(&[b1, b3]);
                        }
                    }
                }
            }
        }
        let predicted = &mut self.predicted;
        predicted.resize(total, 0);
        if let (Some(p), Some(&s)) = (predicted.first_mut(), split.first()) {
            *p = s;
        }
        for (p, s) in predicted[1..].iter_mut().zip(split.windows(2)) {
            *p = s[1].wrapping_sub(s[0]).wrapping_add(128);
        }
        let start = out.len();
        self.compressor.zlib_compress(predicted, out);
        if out.len() - start < total {
            return;
        }
        // Stored uncompressed: the split undone, in plain little-endian order.
        out.truncate(start);
        let (even, odd) = split.split_at(total / 2);
        out.extend(even.iter().zip(odd).flat_map(|(&e, &o)| [e, o]));
    }
}

/// Bytes per sample of a storage type.
fn sample_bytes(storage: Storage) -> usize {
    match storage {
        Storage::Half => 2,
        Storage::Float => 4,
    }
}
