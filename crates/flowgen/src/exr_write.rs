//! A writer for the one EXR flavour of the contract: single-part scanline, ZIP compression
//! (16-line blocks), data window at (0, 0), increasing Y.
//!
//! Written here rather than with the `exr` crate because ZIP compression of ~30 channels
//! dominates the cost of a sample: the preprocessing (byte-plane split and delta predictor) is
//! the standard one, so any EXR reader decodes it, but the zlib stream comes from
//! [`crate::deflate`], an encoder specialised for these blocks (about three times as fast as
//! libdeflate's fastest level on them, for files about 14 % larger).

use crate::channels::{Channel, Storage};
use crate::deflate::Compressor;
use crate::grid::Size;

/// Scanlines per ZIP block (fixed by the EXR format for ZIP_COMPRESSION).
const LINES_PER_BLOCK: usize = 16;
/// The match distances the encoder tries, besides a plane row (see [`BlockEncoder::new`]):
/// flat regions repeat at distance 1, and the byte pairs of floats in a plane at 2. (Adding
/// 4 and 8 saves 0.3 % of the output for a quarter more encoding time; see `deflate_bench`.)
const SHORT_DISTANCES: [usize; 2] = [1, 2];

/// Encodes samples into complete EXR files, one after another, with block buffers kept from
/// one file to the next: fresh buffers per sample would be faulted in (and zeroed by the
/// kernel) every time.
#[derive(Default)]
pub struct ExrEncoder {
    blocks: Option<BlockEncoder>,
}

impl ExrEncoder {
    /// Writes the EXR file of channels of `size`, values passed through [`Storage::sanitize`],
    /// at the start of `file` and returns its length. Each block is compressed straight after
    /// the previous one in the file, and the offset table filled in as they go. `file` only
    /// grows, and what it held is overwritten, so a buffer kept from earlier files serves
    /// without being zeroed again.
    pub fn encode(&mut self, size: Size, channels: &[Channel], file: &mut Vec<u8>) -> usize {
        let mut sorted: Vec<&Channel> = channels.iter().collect();
        sorted.sort_by(|a, b| a.name.as_bytes().cmp(b.name.as_bytes()));
        let bytes_per_row: usize = sorted.iter().map(|c| size.w * sample_bytes(c.storage)).sum();
        let blocks = match &mut self.blocks {
            Some(blocks) if blocks.bytes_per_row == bytes_per_row => blocks,
            slot => slot.insert(BlockEncoder::new(bytes_per_row)),
        };
        let header = header(size, &sorted);
        let count = size.h.div_ceil(LINES_PER_BLOCK);
        let table = header.len();
        // Per block: its first line, its length and at most its bound.
        let block_bound = 8 + BlockEncoder::bound(bytes_per_row * LINES_PER_BLOCK.min(size.h));
        let bound = table + 8 * count + count * block_bound;
        if file.len() < bound {
            file.resize(bound, 0);
        }
        let file = file.as_mut_slice();
        file[..table].copy_from_slice(&header);
        let mut length = table + 8 * count;
        for b in 0..count {
            file[table + 8 * b..][..8].copy_from_slice(&(length as u64).to_le_bytes());
            file[length..][..4].copy_from_slice(&((b * LINES_PER_BLOCK) as i32).to_le_bytes());
            let rows = b * LINES_PER_BLOCK..((b + 1) * LINES_PER_BLOCK).min(size.h);
            let data = blocks.compress(size, &sorted, rows, &mut file[length + 8..]);
            file[length + 4..][..4].copy_from_slice(&(data as i32).to_le_bytes());
            length += 8 + data;
        }
        length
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
        }
    }

    /// The most bytes [`BlockEncoder::compress`] writes for a block of `total` bytes.
    fn bound(total: usize) -> usize {
        Compressor::<3>::zlib_compress_bound(total).max(total)
    }

    /// One ZIP block: per scanline, per channel, the little-endian samples; then the
    /// byte-plane split (even bytes first), the delta predictor, and zlib. Stored raw if that
    /// is not smaller. Written at the start of `out` (which holds [`BlockEncoder::bound`]
    /// bytes); returns its length. The split is written directly, channel row by channel row
    /// ([`split_row`]).
    fn compress(&mut self, size: Size, channels: &[&Channel], rows: std::ops::Range<usize>, out: &mut [u8]) -> usize {
        let total = self.bytes_per_row * rows.len();
        let split = &mut self.split;
        split.resize(total, 0);
        let (even, odd) = split.split_at_mut(total / 2);
        let mut at = 0; // position in each half
        for y in rows {
            for c in channels {
                let n = size.w * sample_bytes(c.storage) / 2;
                split_row(c.storage, &c.pixels[y * size.w..][..size.w], &mut even[at..at + n], &mut odd[at..at + n]);
                at += n;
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
        let length = self.compressor.zlib_compress(predicted, out);
        if length < total {
            return length;
        }
        // Stored uncompressed: the split undone, in plain little-endian order.
        let (even, odd) = split.split_at(total / 2);
        for ((pair, &e), &o) in out[..total].chunks_exact_mut(2).zip(even).zip(odd) {
            pair.copy_from_slice(&[e, o]);
        }
        total
    }
}

/// Writes one channel row, sanitized ([`Storage::sanitize`]) and in its storage type, as the
/// byte-plane split takes it: every sample starts at an even offset of the block, so the even
/// bytes of the row's little-endian samples go to `even` and its odd bytes to `odd` (each half
/// of them). On x86-64 with AVX2 and F16C (detected at run time) eight values at a time.
fn split_row(storage: Storage, values: &[f32], even: &mut [u8], odd: &mut [u8]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("f16c") {
        // SAFETY: the features the function is compiled for are present.
        unsafe { split_row_avx2(storage, values, even, odd) };
        return;
    }
    split_row_portable(storage, values, even, odd);
}

/// [`split_row`] value by value.
fn split_row_portable(storage: Storage, values: &[f32], even: &mut [u8], odd: &mut [u8]) {
    let n = sample_bytes(storage) / 2;
    for ((&v, e), o) in values.iter().zip(even.chunks_exact_mut(n)).zip(odd.chunks_exact_mut(n)) {
        let v = storage.sanitize(v);
        match storage {
            Storage::Half => [e[0], o[0]] = half::f16::from_f32(v).to_le_bytes(),
            Storage::Float => {
                let [b0, b1, b2, b3] = v.to_le_bytes();
                e.copy_from_slice(&[b0, b2]);
                o.copy_from_slice(&[b1, b3]);
            }
        }
    }
}

/// [`split_row`] eight values at a time: one clamp, one half conversion and one byte shuffle
/// each, instead of a pass per step. The clamp is `min(max(v, −limit), limit)`
/// with NaN masked to 0 (for a NaN `max` returns its second operand, which the mask then
/// clears), which is [`Storage::sanitize`] for every input, −0 included; the conversion rounds
/// to nearest even, as [`half::f16::from_f32`] does. The last `len % 8` values go value by value.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,f16c")]
unsafe fn split_row_avx2(storage: Storage, values: &[f32], even: &mut [u8], odd: &mut [u8]) {
    use std::arch::x86_64::*;
    let limit = storage.limit();
    let (high, low) = (_mm256_set1_ps(limit), _mm256_set1_ps(-limit));
    // Per 16 bytes: the even bytes to the low 8, the odd bytes to the high 8.
    let deinterleave = _mm_setr_epi8(0, 2, 4, 6, 8, 10, 12, 14, 1, 3, 5, 7, 9, 11, 13, 15);
    let sanitize =
        |v: __m256| _mm256_and_ps(_mm256_min_ps(_mm256_max_ps(v, low), high), _mm256_cmp_ps::<_CMP_ORD_Q>(v, v));
    let chunks = values.chunks_exact(8);
    let tail = chunks.remainder();
    let per_value = sample_bytes(storage) / 2; // bytes of a value in each half
    for (k, chunk) in chunks.enumerate() {
        // SAFETY: `chunk` holds 8 floats; each store writes 8 · per_value bytes at offset
        // 8 · per_value · k of a half, inside it since the half holds per_value bytes per value.
        let v = sanitize(_mm256_loadu_ps(chunk.as_ptr()));
        let (e, o) = (even.as_mut_ptr().add(8 * per_value * k), odd.as_mut_ptr().add(8 * per_value * k));
        match storage {
            Storage::Half => {
                let split = _mm_shuffle_epi8(_mm256_cvtps_ph::<_MM_FROUND_TO_NEAREST_INT>(v), deinterleave);
                _mm_storel_epi64(e as *mut __m128i, split);
                _mm_storel_epi64(o as *mut __m128i, _mm_unpackhi_epi64(split, split));
            }
            Storage::Float => {
                let bytes = _mm256_castps_si256(v);
                let a = _mm_shuffle_epi8(_mm256_castsi256_si128(bytes), deinterleave);
                let b = _mm_shuffle_epi8(_mm256_extracti128_si256::<1>(bytes), deinterleave);
                _mm_storeu_si128(e as *mut __m128i, _mm_unpacklo_epi64(a, b));
                _mm_storeu_si128(o as *mut __m128i, _mm_unpackhi_epi64(a, b));
            }
        }
    }
    let at = (values.len() - tail.len()) * per_value;
    split_row_portable(storage, tail, &mut even[at..], &mut odd[at..]);
}

/// Bytes per sample of a storage type.
fn sample_bytes(storage: Storage) -> usize {
    match storage {
        Storage::Half => 2,
        Storage::Float => 4,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of every length up to 40 mixing ordinary values with NaN, infinities, ±0, values
    /// past the half range and subnormals, so that both the vector body and the tail see them.
    #[test]
    fn the_vector_split_equals_the_portable_one() {
        let special = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, -0.0, 65504.0, 65519.0, -1e9, 6e-8, 1e-40];
        let values: Vec<f32> = (0..40)
            .map(|i| if i % 3 == 0 { special[i / 3 % special.len()] } else { (i as f32 * 0.731).sin() * 300.0 })
            .collect();
        for storage in [Storage::Half, Storage::Float] {
            for len in 0..=values.len() {
                let n = len * sample_bytes(storage) / 2;
                let (mut even, mut odd) = (vec![0; n], vec![0; n]);
                split_row(storage, &values[..len], &mut even, &mut odd);
                let (mut even_portable, mut odd_portable) = (vec![0; n], vec![0; n]);
                split_row_portable(storage, &values[..len], &mut even_portable, &mut odd_portable);
                assert_eq!((even, odd), (even_portable, odd_portable), "{storage:?}, {len} values");
            }
        }
    }
}
