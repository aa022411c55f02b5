//! A zlib (RFC 1950) / deflate (RFC 1951) encoder specialised for the predicted EXR ZIP
//! blocks that [`crate::exr_write`] produces.
//!
//! # Why not a general LZ77
//!
//! After the byte-plane split and the delta predictor, an EXR block is half noise (the low
//! mantissa bytes, where there is nothing to match), and half stretches where the predicted
//! byte repeats at a short distance (flat regions give runs at distance 1, the byte pairs of
//! floats in a plane period 2) or repeats the previous scanline of the same channel
//! (one plane row back). A hash-chain matcher, even libdeflate's fastest, spends most of its
//! time probing the noise. This encoder instead tries only a few fixed candidate distances:
//! per aligned window of 64 positions it computes, per candidate, the bitmask of positions
//! whose byte equals the one a distance back (SSE2 compares), and from it where a match
//! starts and how long it is. Stretches with no match start become literal runs at once,
//! so the noise costs a few operations per byte, and the longest match at a start is read off
//! the masks without branches; matching is greedy. Because the distances are fixed, each
//! one's distance code and extra bits are precomputed.
//!
//! On 96 real blocks (`examples/deflate_bench.rs`), with distances 1, 2 and the plane row,
//! this is about 3 times as fast as libdeflate's level 1, for an output 13.9 % larger
//! (ratio 0.5705 against 0.5008).
//!
//! # Format
//!
//! The input is cut into deflate blocks of about `BLOCK_INPUT` (128 KiB) bytes; each gets dynamic
//! Huffman codes built from its own symbol histogram (the statistics of the high-byte and
//! low-byte planes differ a lot), limited to 15 bits (7 for the code-length code). Past a
//! block's first 4096 literals only every eighth literal position is counted, and every
//! literal value then gets a count of at least one so that each has a code: counting was a
//! sixth of the encoder's time, and on the real blocks the sampled codes make the output
//! 0.25 % larger. A block whose estimated size would not shrink is stored instead, and so is
//! one that turns out larger than stored once written, which bounds the output at the input
//! size plus a few bytes per block.
//! Bits go out through a 64-bit accumulator, flushed once per match or three literals; the
//! checksum is libdeflate's Adler-32.

/// Input bytes per deflate block (a block ends at the first symbol boundary at or after it).
/// Smaller blocks adapt the codes better to the planes, larger ones build fewer codes: on the
/// real blocks 32 KiB gives ratio 0.5680, 64 KiB 0.5675, 128 KiB 0.5674 (5 % faster than
/// 64 KiB), 512 KiB 0.5711 (measured with distances 1, 2, 4, 8 and a plane row).
const BLOCK_INPUT: usize = 1 << 17;
/// After the first [`EXACT_LITERALS`] of a block, one literal in this many is counted for the
/// literal code.
const LITERAL_SAMPLING: usize = 8;
/// The literals of a block counted one by one before sampling starts.
const EXACT_LITERALS: usize = 4096;
/// The longest match deflate can express.
const MAX_MATCH: usize = 258;
/// The shortest match deflate can express.
const MIN_MATCH: usize = 3;
/// The largest distance deflate can express (the window size).
const MAX_DISTANCE: usize = 32768;
/// Code-length limit of the literal/length and distance codes.
const MAX_BITS: usize = 15;
/// Code-length limit of the code-length code.
const MAX_CODE_LENGTH_BITS: usize = 7;
/// Literal/length alphabet size: 256 literals, end of block, 29 length codes.
const LITLEN_CODES: usize = 286;
/// Distance alphabet size.
const DIST_CODES: usize = 30;
/// Marks a match in the symbol buffer.
const MATCH_FLAG: u32 = 1 << 31;
/// The end-of-block symbol.
const END_OF_BLOCK: usize = 256;
/// The order in which the code-length code's lengths are transmitted.
const CODE_LENGTH_ORDER: [usize; 19] = [16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15];

const LENGTH_BASE: [u16; 29] =
    [3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258];
const LENGTH_EXTRA: [u8; 29] = [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0];
const DIST_BASE: [u16; 30] = [
    1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769, 1025, 1537, 2049, 3073, 4097, 6145,
    8193, 12289, 16385, 24577,
];
const DIST_EXTRA: [u8; 30] =
    [0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13];

/// The length code (index into [`LENGTH_BASE`]) of every match length up to [`MAX_MATCH`].
const LENGTH_CODE: [u8; MAX_MATCH + 1] = {
    let mut table = [0u8; MAX_MATCH + 1];
    let mut code = 0;
    let mut length = MIN_MATCH;
    while length <= MAX_MATCH {
        while code + 1 < LENGTH_BASE.len() && LENGTH_BASE[code + 1] as usize <= length {
            code += 1;
        }
        table[length] = code as u8;
        length += 1;
    }
    table
};

/// One candidate distance with its precomputed distance code.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    distance: usize,
    /// 3 or 4: shorter matches at this distance cost more bits than the literals they replace.
    min_length: u32,
    code: usize,
    extra_bits: u32,
    extra_value: u64,
}

/// A reusable encoder: the `N` candidate distances and the buffers of one stream. `N` is a
/// constant so that the candidate loop unrolls into straight-line code.
pub struct Compressor<const N: usize> {
    candidates: [Candidate; N],
    /// The symbols of the current block: a run of that many literals (< [`MATCH_FLAG`]), or a
    /// match as `MATCH_FLAG | length << 8 | candidate index`.
    symbols: Vec<u32>,
    litlen_freq: [u32; LITLEN_CODES],
    dist_freq: [u32; DIST_CODES],
}

impl<const N: usize> Compressor<N> {
    /// An encoder that tries matches at `distances` (each in 1..=32768), preferring the
    /// earlier ones on ties, and accepting a match at a distance only from the length at which
    /// it beats literals (three literals cost about as much as a length code plus a distance
    /// code with 6 extra bits).
    pub fn new(distances: [usize; N]) -> Compressor<N> {
        assert!((1..16).contains(&N), "1 to 15 candidate distances");
        let candidates = distances.map(|distance| {
            assert!((1..=MAX_DISTANCE).contains(&distance), "distance {distance} is outside the window");
            let code = DIST_BASE.iter().rposition(|&b| b as usize <= distance).expect("distance ≥ 1");
            let extra_bits = DIST_EXTRA[code] as u32;
            Candidate {
                distance,
                min_length: if extra_bits > 6 { MIN_MATCH as u32 + 1 } else { MIN_MATCH as u32 },
                code,
                extra_bits,
                extra_value: (distance - DIST_BASE[code] as usize) as u64,
            }
        });
        Compressor { candidates, symbols: Vec::new(), litlen_freq: [0; LITLEN_CODES], dist_freq: [0; DIST_CODES] }
    }

    /// The largest zlib stream [`Compressor::zlib_compress`] writes for `length` input bytes.
    pub fn zlib_compress_bound(length: usize) -> usize {
        // Header and checksum; per stored piece (at most 65535 bytes, at most two per block)
        // under 6 bytes of framing with the alignment; 8 bytes of slack for the bit writer;
        // and room for a dynamic block that turns out larger than stored (at most 15 bits per
        // byte and its header) before it is replaced.
        let blocks = length / BLOCK_INPUT + 1;
        let pieces = 2 * blocks + length / 0xffff;
        let attempt = 2 * (BLOCK_INPUT + MAX_MATCH).min(length) + 320;
        2 + 4 + length + 6 * pieces + 8 + attempt
    }

    /// Compresses `input` into a zlib stream at the start of `out`, which must hold
    /// [`Compressor::zlib_compress_bound`] bytes, and returns the stream's length. What `out`
    /// held is overwritten, so a buffer kept from earlier streams serves without being zeroed.
    pub fn zlib_compress(&mut self, input: &[u8], out: &mut [u8]) -> usize {
        let bound = Self::zlib_compress_bound(input.len());
        assert!(out.len() >= bound, "{} bytes of output space for a bound of {bound}", out.len());
        let mut bits = BitWriter { out, pos: 0, buf: 0, count: 0 };
        bits.bits(0x0178, 16); // CMF 0x78 (deflate, 32 KiB window), FLG 0x01 (fastest)
        let mut block_start = 0;
        loop {
            let block_end = self.find_matches(input, block_start);
            let last = block_end == input.len();
            self.write_block(input, block_start..block_end, last, &mut bits);
            block_start = block_end;
            if last {
                break;
            }
        }
        bits.align();
        bits.bytes(&libdeflater::adler32(input).to_be_bytes());
        bits.pos
    }

    /// Greedy matching of one block from `start`: fills the symbols and their histograms and
    /// returns where the block ends.
    ///
    /// The input is scanned in aligned windows of 64 positions. For each candidate, one
    /// vectorisable compare gives the bitmask of the positions whose byte equals the one a
    /// distance back, and shifted ANDs of it the positions where a long enough match starts.
    /// Runs of positions where no candidate matches are taken as literals at once, so the
    /// noise costs a few operations per byte; only where a match starts are the candidates
    /// extended and compared.
    fn find_matches(&mut self, input: &[u8], start: usize) -> usize {
        self.symbols.clear();
        self.litlen_freq = [0; LITLEN_CODES];
        self.dist_freq = [0; DIST_CODES];
        let limit = (start + BLOCK_INPUT).min(input.len());
        let mut window = usize::MAX;
        let mut next = [0u64; N];
        // Per candidate, the equality masks of this window and the next, and the positions
        // where a match of at least its minimum length starts.
        let mut equal = [0u128; N];
        let mut starts = [0u64; N];
        let mut any = 0u64;
        let mut sampled = false;
        let mut exact_left = EXACT_LITERALS;
        let mut i = start;
        while i < limit {
            let base = i & !63;
            if base != window {
                let current = if base == window.wrapping_add(64) { next } else { self.equal_masks(input, base) };
                next = self.equal_masks(input, base + 64);
                any = 0;
                for (k, c) in self.candidates.iter().enumerate() {
                    let e = (next[k] as u128) << 64 | current[k] as u128;
                    let three = e as u64 & (e >> 1) as u64 & (e >> 2) as u64;
                    starts[k] = if c.min_length > 3 { three & (e >> 3) as u64 } else { three };
                    any |= starts[k];
                    equal[k] = e;
                }
                window = base;
            }
            let offset = (i - base) as u32;
            let ahead = any >> offset;
            if ahead & 1 == 0 {
                let run = if ahead == 0 { 64 - offset } else { ahead.trailing_zeros() } as usize;
                let run = run.min(limit - i);
                if exact_left == 0 {
                    // Only the literals at positions divisible by LITERAL_SAMPLING are counted,
                    // each for LITERAL_SAMPLING.
                    let first = i.next_multiple_of(LITERAL_SAMPLING).min(i + run);
                    for &byte in input[first..i + run].iter().step_by(LITERAL_SAMPLING) {
                        self.litlen_freq[byte as usize] += LITERAL_SAMPLING as u32;
                    }
                    sampled = true;
                } else {
                    for &byte in &input[i..i + run] {
                        self.litlen_freq[byte as usize] += 1;
                    }
                    exact_left = exact_left.saturating_sub(run);
                }
                match self.symbols.last_mut() {
                    Some(last) if *last < MATCH_FLAG => *last += run as u32,
                    _ => self.symbols.push(run as u32),
                }
                i += run;
                continue;
            }
            // The longest match, read off the masks without branches (a maximum of
            // `length << 4 | (15 - candidate)` prefers earlier candidates on ties); only a
            // match of 64 bytes or more is extended by comparing bytes.
            let mut best = 0u32;
            for (k, (&e, &s)) in equal.iter().zip(&starts).enumerate() {
                let length = (!((e >> offset) as u64)).trailing_zeros();
                let length = if s >> offset & 1 != 0 { length } else { 0 };
                best = best.max(length << 4 | (15 - k as u32));
            }
            let k = 15 - (best & 15) as usize;
            let mut length = (best >> 4) as usize;
            if length == 64 {
                length = extend(input, i, i - self.candidates[k].distance, length);
            }
            let length = length.min(MAX_MATCH);
            self.symbols.push(MATCH_FLAG | (length as u32) << 8 | k as u32);
            self.litlen_freq[257 + LENGTH_CODE[length] as usize] += 1;
            self.dist_freq[self.candidates[k].code] += 1;
            i += length;
        }
        if sampled {
            // A literal that no sample saw still needs a code.
            for f in &mut self.litlen_freq[..END_OF_BLOCK] {
                *f += 1;
            }
        }
        i
    }

    /// Per candidate, the bitmask of the positions `base..base + 64` whose byte equals the
    /// one the candidate's distance back (positions outside the input, or whose distance
    /// reaches before its start, are unequal). Only the windows at the ends of the input take
    /// the bytewise path.
    #[inline(always)]
    fn equal_masks(&self, input: &[u8], base: usize) -> [u64; N] {
        let mut masks = [0u64; N];
        let inside = base + 64 <= input.len();
        for (mask, c) in masks.iter_mut().zip(&self.candidates) {
            if inside && base >= c.distance {
                let here: &[u8; 64] = input[base..base + 64].try_into().expect("64 bytes");
                let back: &[u8; 64] = input[base - c.distance..base - c.distance + 64].try_into().expect("64 bytes");
                *mask = equal_mask(here, back);
            } else if base + 64 > c.distance {
                for j in 0..64 {
                    let p = base + j;
                    if p >= c.distance && p < input.len() && input[p] == input[p - c.distance] {
                        *mask |= 1 << j;
                    }
                }
            }
        }
        masks
    }

    /// Writes the block of `range` (whose symbols are in `self.symbols`) as a dynamic Huffman
    /// block, or stored if that is not larger.
    fn write_block(&mut self, input: &[u8], range: std::ops::Range<usize>, last: bool, bits: &mut BitWriter) {
        self.litlen_freq[END_OF_BLOCK] += 1;
        let mut litlen_lengths = [0u8; LITLEN_CODES];
        let mut dist_lengths = [0u8; DIST_CODES];
        code_lengths(&self.litlen_freq, MAX_BITS, &mut litlen_lengths);
        code_lengths(&self.dist_freq, MAX_BITS, &mut dist_lengths);
        let header = Header::new(&litlen_lengths, &dist_lengths);

        let mut dynamic_bits = 3 + header.bits();
        for (code, (&f, &l)) in self.litlen_freq.iter().zip(&litlen_lengths).enumerate() {
            let extra = if code > END_OF_BLOCK { LENGTH_EXTRA[code - 257] as u64 } else { 0 };
            dynamic_bits += f as u64 * (l as u64 + extra);
        }
        for (code, (&f, &l)) in self.dist_freq.iter().zip(&dist_lengths).enumerate() {
            dynamic_bits += f as u64 * (l as u64 + DIST_EXTRA[code] as u64);
        }
        let stored_length = range.len();
        let pieces = stored_length.div_ceil(0xffff).max(1) as u64;
        let stored_bits = pieces * (3 + 32 + 7) + 8 * stored_length as u64;
        if stored_bits <= dynamic_bits {
            write_stored(&input[range], last, bits);
            return;
        }

        let block_start = (bits.pos, bits.buf, bits.count);
        bits.bits(last as u64 | 2 << 1, 3); // BFINAL, BTYPE = 10 (dynamic)
        header.write(bits);
        // Per-block tables: a literal's code, and a match length's code with its extra bits.
        let litlen_codes = canonical_codes(&litlen_lengths);
        let dist_codes = canonical_codes(&dist_lengths);
        let mut length_codes = [(0u64, 0u32); MAX_MATCH + 1];
        for (length, entry) in length_codes.iter_mut().enumerate().skip(MIN_MATCH) {
            let code = LENGTH_CODE[length] as usize;
            let (huffman, n) = litlen_codes[257 + code];
            let extra = (length - LENGTH_BASE[code] as usize) as u64;
            *entry = (huffman | extra << n, n + LENGTH_EXTRA[code] as u32);
        }
        let distance_codes = self.candidates.map(|c| {
            let (huffman, n) = dist_codes[c.code];
            (huffman | c.extra_value << n, n + c.extra_bits)
        });
        // A local writer, so that its state stays in registers.
        let mut w = BitWriter { out: std::mem::take(&mut bits.out), ..*bits };
        let mut p = range.start;
        for &symbol in &self.symbols {
            if symbol < MATCH_FLAG {
                let run = symbol as usize;
                // Three literals of at most 15 bits fit before a flush.
                let mut triples = input[p..p + run].chunks_exact(3);
                for triple in &mut triples {
                    // Joined first, so that only one addition waits on the writer's count.
                    let (c0, n0) = litlen_codes[triple[0] as usize];
                    let (c1, n1) = litlen_codes[triple[1] as usize];
                    let (c2, n2) = litlen_codes[triple[2] as usize];
                    w.bits(c0 | c1 << n0 | c2 << (n0 + n1), n0 + n1 + n2);
                    w.flush();
                }
                for &byte in triples.remainder() {
                    let (code, n) = litlen_codes[byte as usize];
                    w.bits(code, n);
                    w.flush();
                }
                p += run;
            } else {
                let length = (symbol >> 8 & 0x1ff) as usize;
                let (code, n) = length_codes[length];
                w.bits(code, n);
                let (code, n) = distance_codes[(symbol & 0xff) as usize];
                w.bits(code, n);
                w.flush();
                p += length;
            }
        }
        *bits = w;
        let (code, n) = litlen_codes[END_OF_BLOCK];
        bits.bits(code, n);
        bits.flush();
        let written = 8 * (bits.pos - block_start.0) as u64 + bits.count as u64 - block_start.2 as u64;
        if written > stored_bits {
            (bits.pos, bits.buf, bits.count) = block_start;
            write_stored(&input[range], last, bits);
        }
    }
}

/// Bit `j` set where `a[j] == b[j]`: on x86-64, 16 bytes at a time with SSE2 (compare and
/// move-mask), about four times fewer operations than the portable version below. The vectors
/// are built from two 8-byte loads, which the compiler merges into one.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn equal_mask(a: &[u8; 64], b: &[u8; 64]) -> u64 {
    use std::arch::x86_64::{_mm_cmpeq_epi8, _mm_movemask_epi8, _mm_set_epi64x};
    let half = |s: &[u8], at: usize| i64::from_le_bytes(s[at..at + 8].try_into().expect("8 bytes"));
    let mut mask = 0;
    for (j, (a, b)) in a.chunks_exact(16).zip(b.chunks_exact(16)).enumerate() {
        // SAFETY: SSE2 is part of the x86-64 baseline, and these intrinsics touch no memory.
        let equal = unsafe {
            let (a, b) = (_mm_set_epi64x(half(a, 8), half(a, 0)), _mm_set_epi64x(half(b, 8), half(b, 0)));
            _mm_movemask_epi8(_mm_cmpeq_epi8(a, b)) as u16
        };
        mask |= (equal as u64) << (16 * j);
    }
    mask
}

/// Bit `j` set where `a[j] == b[j]`, eight bytes at a time (SWAR): a byte of the XOR is zero
/// exactly when adding 0x7f to its low seven bits leaves its top bit clear; the eight top bits
/// are gathered into one byte by a multiplication whose partial products do not overlap.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn equal_mask(a: &[u8; 64], b: &[u8; 64]) -> u64 {
    const LOW7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    let mut mask = 0;
    for (j, (a, b)) in a.chunks_exact(8).zip(b.chunks_exact(8)).enumerate() {
        let x = u64::from_le_bytes(a.try_into().expect("8 bytes")) ^ u64::from_le_bytes(b.try_into().expect("8 bytes"));
        let equal = !(((x & LOW7) + LOW7) | x | LOW7);
        mask |= ((equal >> 7).wrapping_mul(0x0102_0408_1020_4080) >> 56) << (8 * j);
    }
    mask
}

/// Little-endian 8 bytes at `i`.
#[inline(always)]
fn load(data: &[u8], i: usize) -> u64 {
    u64::from_le_bytes(data[i..i + 8].try_into().expect("8 bytes"))
}

/// The length of the match of `data[i..]` against `data[j..]` (j < i), knowing the first
/// `known` bytes match, capped at [`MAX_MATCH`] and the end of the data.
#[inline]
fn extend(data: &[u8], i: usize, j: usize, known: usize) -> usize {
    let max = MAX_MATCH.min(data.len() - i);
    let mut length = known.min(max);
    while length + 8 <= max {
        let x = load(data, i + length) ^ load(data, j + length);
        if x != 0 {
            return length + (x.trailing_zeros() / 8) as usize;
        }
        length += 8;
    }
    while length < max && data[i + length] == data[j + length] {
        length += 1;
    }
    length
}

/// Writes `data` as stored blocks (at most 65535 bytes each); an empty `data` gives one
/// empty block.
fn write_stored(data: &[u8], last: bool, bits: &mut BitWriter) {
    let mut pieces = data.chunks(0xffff).peekable();
    if pieces.peek().is_none() {
        bits.bits(last as u64, 3);
        bits.align();
        bits.bytes(&[0, 0, 0xff, 0xff]);
        return;
    }
    while let Some(piece) = pieces.next() {
        let final_piece = last && pieces.peek().is_none();
        bits.bits(final_piece as u64, 3); // BTYPE = 00 (stored)
        bits.align();
        let length = piece.len() as u16;
        bits.bytes(&length.to_le_bytes());
        bits.bytes(&(!length).to_le_bytes());
        bits.bytes(piece);
    }
}

/// An LSB-first bit writer into a buffer sized by [`Compressor::zlib_compress_bound`]: bits
/// collect in a 64-bit accumulator, and [`BitWriter::flush`] stores all 8 of its bytes and
/// advances by the whole bytes written, so the accumulator never holds more than 7 bits
/// after a flush. Between flushes at most 56 bits may be added (a match is at most 48).
struct BitWriter<'a> {
    out: &'a mut [u8],
    pos: usize,
    buf: u64,
    count: u32,
}

impl BitWriter<'_> {
    #[inline(always)]
    fn bits(&mut self, value: u64, n: u32) {
        self.buf |= value << self.count;
        self.count += n;
    }

    #[inline(always)]
    fn flush(&mut self) {
        self.out[self.pos..self.pos + 8].copy_from_slice(&self.buf.to_le_bytes());
        let bytes = self.count / 8;
        self.pos += bytes as usize;
        self.buf >>= bytes * 8; // count < 64, so at most 7 whole bytes
        self.count -= bytes * 8;
    }

    /// Flushes and pads to a byte boundary with zero bits.
    fn align(&mut self) {
        self.flush();
        if self.count > 0 {
            self.pos += 1;
            self.buf = 0;
            self.count = 0;
        }
    }

    /// Appends whole bytes; the writer must be aligned.
    fn bytes(&mut self, data: &[u8]) {
        debug_assert_eq!(self.count, 0);
        self.out[self.pos..self.pos + data.len()].copy_from_slice(data);
        self.pos += data.len();
    }
}

/// The code lengths of the dynamic block header, run-length coded with the code-length code.
struct Header {
    hlit: usize,
    hdist: usize,
    hclen: usize,
    /// Code-length symbols (0..=18) with the value of their extra bits.
    runs: Vec<(u8, u8)>,
    lengths: [u8; 19],
    codes: [(u64, u32); 19],
}

impl Header {
    fn new(litlen_lengths: &[u8; LITLEN_CODES], dist_lengths: &[u8; DIST_CODES]) -> Header {
        let hlit = litlen_lengths.iter().rposition(|&l| l != 0).map_or(0, |p| p + 1).max(257);
        let hdist = dist_lengths.iter().rposition(|&l| l != 0).map_or(0, |p| p + 1).max(1);
        let all: Vec<u8> = litlen_lengths[..hlit].iter().chain(&dist_lengths[..hdist]).copied().collect();
        let mut runs = Vec::new();
        let mut i = 0;
        while i < all.len() {
            let l = all[i];
            let run = all[i..].iter().take_while(|&&x| x == l).count();
            let mut left = run;
            if l == 0 {
                while left >= 11 {
                    let n = left.min(138);
                    runs.push((18, (n - 11) as u8));
                    left -= n;
                }
                if left >= 3 {
                    runs.push((17, (left - 3) as u8));
                    left = 0;
                }
            } else {
                runs.push((l, 0));
                left -= 1;
                while left >= 3 {
                    let n = left.min(6);
                    runs.push((16, (n - 3) as u8));
                    left -= n;
                }
            }
            runs.extend(std::iter::repeat_n((l, 0), left));
            i += run;
        }
        let mut freq = [0u32; 19];
        for &(s, _) in &runs {
            freq[s as usize] += 1;
        }
        let mut lengths = [0u8; 19];
        code_lengths(&freq, MAX_CODE_LENGTH_BITS, &mut lengths);
        let hclen = CODE_LENGTH_ORDER.iter().rposition(|&s| lengths[s] != 0).map_or(0, |p| p + 1).max(4);
        let codes = canonical_codes(&lengths);
        Header { hlit, hdist, hclen, runs, lengths, codes }
    }

    /// The size of the header in bits, after the 3 block-type bits.
    fn bits(&self) -> u64 {
        let runs: u64 = self.runs.iter().map(|&(s, _)| self.codes[s as usize].1 as u64 + extra_bits(s) as u64).sum();
        5 + 5 + 4 + 3 * self.hclen as u64 + runs
    }

    fn write(&self, bits: &mut BitWriter) {
        bits.bits((self.hlit - 257) as u64, 5);
        bits.bits((self.hdist - 1) as u64, 5);
        bits.bits((self.hclen - 4) as u64, 4);
        bits.flush();
        for &s in &CODE_LENGTH_ORDER[..self.hclen] {
            bits.bits(self.lengths[s] as u64, 3);
            bits.flush();
        }
        for &(s, extra) in &self.runs {
            let (code, n) = self.codes[s as usize];
            bits.bits(code | (extra as u64) << n, n + extra_bits(s));
            bits.flush();
        }
    }
}

/// Extra bits of a code-length symbol.
fn extra_bits(symbol: u8) -> u32 {
    match symbol {
        16 => 2,
        17 => 3,
        18 => 7,
        _ => 0,
    }
}

/// Huffman code lengths for `freq`, at most `limit` bits, into `lengths`. At least two
/// symbols get a length (unused ones are given the lowest frequency), so every code is a
/// complete prefix code even when a block uses a single symbol, which all inflaters accept.
fn code_lengths(freq: &[u32], limit: usize, lengths: &mut [u8]) {
    lengths.fill(0);
    // The used symbols as `frequency << 32 | symbol`, so that they sort as plain integers
    // (by frequency, then symbol).
    let key = |f: u32, s: usize| (f as u64) << 32 | s as u64;
    let symbol = |key: u64| key as u32 as usize;
    let mut used: Vec<u64> = freq.iter().enumerate().filter(|(_, &f)| f > 0).map(|(s, &f)| key(f, s)).collect();
    for s in 0..2 {
        if used.len() < 2 && !used.iter().any(|&k| symbol(k) == s) {
            used.push(key(1, s));
        }
    }
    used.sort_unstable();
    let mut depth: Vec<u32> = used.iter().map(|&k| (k >> 32) as u32).collect();
    minimum_redundancy(&mut depth);

    // Limit the lengths (as miniz does): clamp, then lengthen the shortest codes that can
    // be lengthened until the Kraft sum is exactly one.
    let mut count = [0u32; 33];
    for &d in &depth {
        count[(d as usize).min(limit)] += 1;
    }
    let mut kraft: u64 = (1..=limit).map(|l| (count[l] as u64) << (limit - l)).sum();
    while kraft > 1 << limit {
        count[limit] -= 1;
        let l = (1..limit).rev().find(|&l| count[l] != 0).expect("an over-full code has a shorter length");
        count[l] -= 1;
        count[l + 1] += 2;
        kraft -= 1;
    }
    // The most frequent symbols (at the end of `used`) get the shortest codes.
    let mut symbols = used.iter().rev();
    for (l, &n) in count.iter().enumerate().take(limit + 1).skip(1) {
        for &k in symbols.by_ref().take(n as usize) {
            lengths[symbol(k)] = l as u8;
        }
    }
}

/// Moffat and Katajainen's in-place computation of Huffman code lengths: `a` holds the
/// frequencies in increasing order (at least two) and receives each one's code length.
fn minimum_redundancy(a: &mut [u32]) {
    let n = a.len();
    debug_assert!(n >= 2);
    // First pass: internal node weights, each node pointing at its parent.
    a[0] += a[1];
    let (mut root, mut leaf) = (0, 2);
    for next in 1..n - 1 {
        if leaf >= n || a[root] < a[leaf] {
            a[next] = a[root];
            a[root] = next as u32;
            root += 1;
        } else {
            a[next] = a[leaf];
            leaf += 1;
        }
        if leaf >= n || (root < next && a[root] < a[leaf]) {
            a[next] += a[root];
            a[root] = next as u32;
            root += 1;
        } else {
            a[next] += a[leaf];
            leaf += 1;
        }
    }
    // Second pass: internal node depths.
    a[n - 2] = 0;
    for next in (0..n - 2).rev() {
        a[next] = a[a[next] as usize] + 1;
    }
    // Third pass: leaf depths.
    let (mut available, mut used, mut depth) = (1i64, 0i64, 0u32);
    let (mut root, mut next) = (n as i64 - 2, n as i64 - 1);
    while available > 0 {
        while root >= 0 && a[root as usize] == depth {
            used += 1;
            root -= 1;
        }
        while available > used {
            a[next as usize] = depth;
            next -= 1;
            available -= 1;
        }
        available = 2 * used;
        depth += 1;
        used = 0;
    }
}

/// Canonical Huffman codes of `lengths`, bit-reversed for the LSB-first writer, with their
/// lengths. A fixed-size array, so that indexing it with a byte needs no bounds check.
fn canonical_codes<const M: usize>(lengths: &[u8; M]) -> [(u64, u32); M] {
    let mut count = [0u32; MAX_BITS + 1];
    for &l in lengths {
        count[l as usize] += 1;
    }
    count[0] = 0;
    let mut next = [0u32; MAX_BITS + 2];
    for l in 1..=MAX_BITS {
        next[l + 1] = (next[l] + count[l]) << 1;
    }
    lengths.map(|l| {
        if l == 0 {
            return (0, 0);
        }
        let code = next[l as usize];
        next[l as usize] += 1;
        ((code.reverse_bits() >> (32 - l as u32)) as u64, l as u32)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use libdeflater::Decompressor;

    /// Those of an EXR block (1, 2 and a plane row of 16896 bytes) and more, for more codes.
    const DISTANCES: [usize; 6] = [1, 2, 4, 8, 512, 16896];

    fn round_trip(input: &[u8]) -> usize {
        // Filled with garbage, which the stream must overwrite wherever it reaches.
        let mut out = vec![0xa5; Compressor::<6>::zlib_compress_bound(input.len())];
        let length = Compressor::new(DISTANCES).zlib_compress(input, &mut out);
        assert!(length <= out.len() - 8);
        out.truncate(length);
        let mut back = vec![0u8; input.len()];
        let n = Decompressor::new().zlib_decompress(&out, &mut back).expect("a valid zlib stream");
        assert_eq!(n, input.len());
        assert!(back == input, "round trip differs");
        out.len()
    }

    /// A xorshift generator, for reproducible noise.
    fn noise(n: usize, mut state: u64) -> Vec<u8> {
        (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 32) as u8
            })
            .collect()
    }

    #[test]
    fn empty_and_tiny() {
        round_trip(&[]);
        round_trip(&[42]);
        round_trip(&[1, 2]);
        round_trip(&[7; 8]);
        round_trip(&[7; 9]);
    }

    #[test]
    fn long_runs() {
        for n in [258, 259, 261, 262, 1000, 70000, 300_000] {
            let len = round_trip(&vec![0x80; n]);
            assert!(len < 40 + n / 100, "{n} equal bytes took {len}");
        }
    }

    #[test]
    fn incompressible() {
        for n in [100, 65535, 65536, 200_000] {
            let len = round_trip(&noise(n, n as u64));
            assert!(len <= n + n / 1000 + 16, "{n} random bytes took {len}");
        }
    }

    #[test]
    fn a_block_that_its_sampled_counts_misjudge_is_stored() {
        // Noise with a zero at every eighth position: the samples see only zeros, so the code
        // gives the noise long codes, and the block is stored once its size is known.
        let n = 100_000;
        let mut input = noise(n, 7);
        for byte in input.iter_mut().step_by(LITERAL_SAMPLING) {
            *byte = 0;
        }
        let len = round_trip(&input);
        assert!(len <= n + 6 * (n / 0xffff + 2) + 6, "{n} bytes took {len}");
    }

    #[test]
    fn periodic() {
        for period in [2, 3, 4, 8, 5, 512] {
            let unit = noise(period, period as u64 + 1);
            let input: Vec<u8> = unit.iter().cycle().take(100_000).copied().collect();
            let len = round_trip(&input);
            if DISTANCES.contains(&period) {
                assert!(len < 2000, "period {period} took {len}");
            }
        }
    }

    #[test]
    fn single_literal_and_exact_lengths() {
        // One literal repeated, mostly as matches: one literal symbol in the histogram.
        round_trip(&[9; 4]);
        // Runs of exactly 3 and 258 (after the first byte) between unmatched bytes.
        for run in [3, 258, 259] {
            let mut input = Vec::new();
            for k in 0..50u8 {
                input.extend(std::iter::repeat_n(k.wrapping_mul(37), run + 1));
                input.extend_from_slice(&[k ^ 0x55, k ^ 0xaa, k ^ 0x5a, k ^ 0xa5, k, !k, k ^ 0x0f, k ^ 0xf0, k ^ 0x3c]);
            }
            round_trip(&input);
            let mut compressor = Compressor::new(DISTANCES);
            compressor.find_matches(&input, 0);
            let longest = run.min(MAX_MATCH) as u32;
            assert!(compressor.symbols.iter().any(|&s| s >= MATCH_FLAG && (s >> 8 & 0x1ff) == longest));
        }
        // A block with a single distance code and a single length code.
        let mut input = vec![0u8, 1];
        input.extend(std::iter::repeat_n([0u8, 1], 200).flatten());
        round_trip(&input);
    }

    #[test]
    fn degenerate_codes_are_complete() {
        for freq in [
            [0u32; 30],
            {
                let mut f = [0; 30];
                f[7] = 5;
                f
            },
            {
                let mut f = [0; 30];
                f[0] = 1;
                f
            },
        ] {
            let mut lengths = [0u8; 30];
            code_lengths(&freq, MAX_BITS, &mut lengths);
            let used: Vec<u8> = lengths.iter().copied().filter(|&l| l != 0).collect();
            assert_eq!(used, [1, 1], "{freq:?} gave {lengths:?}");
            assert!(freq.iter().zip(&lengths).all(|(&f, &l)| f == 0 || l != 0));
        }
        // Fibonacci frequencies: an unlimited Huffman code would be 29 bits deep.
        let mut freq = [0u32; 30];
        let (mut a, mut b) = (1, 1);
        for f in &mut freq {
            *f = a;
            (a, b) = (b, a + b);
        }
        let mut lengths = [0u8; 30];
        code_lengths(&freq, MAX_BITS, &mut lengths);
        assert_eq!(lengths.iter().max(), Some(&(MAX_BITS as u8)));
        let kraft: u32 = lengths.iter().map(|&l| 1 << (MAX_BITS - l as usize)).sum();
        assert_eq!(kraft, 1 << MAX_BITS, "{lengths:?}");
    }

    #[test]
    fn skewed_frequencies_need_the_length_limit() {
        // Fibonacci-like frequencies give a Huffman tree deeper than 15 levels.
        let mut input = Vec::new();
        let (mut a, mut b) = (1usize, 1usize);
        for s in 0..25u8 {
            input.extend(std::iter::repeat_n(s.wrapping_mul(71), a));
            (a, b) = (b, a + b);
        }
        let shuffled = noise(input.len(), 5);
        let mut order: Vec<usize> = (0..input.len()).collect();
        order.sort_by_key(|&i| shuffled[i]);
        let input: Vec<u8> = order.iter().map(|&i| input[i]).collect();
        round_trip(&input[..input.len().min(400_000)]);
    }

    #[test]
    fn real_blocks() {
        let Ok(data) = std::fs::read("/tmp/dfl/blocks.bin") else { return };
        let mut rest = &data[..];
        while rest.len() >= 4 {
            let n = u32::from_le_bytes(rest[..4].try_into().unwrap()) as usize;
            round_trip(&rest[4..4 + n]);
            rest = &rest[4 + n..];
        }
    }
}
