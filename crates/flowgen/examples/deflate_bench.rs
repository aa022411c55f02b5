//! Compares this crate's deflate encoder with libdeflate level 1 on predicted EXR blocks
//! framed as `u32 little-endian length` + bytes (default `/tmp/dfl/blocks.bin`, made by
//! `benches/exr_blocks.py` from flowgen's files): ratio and MB/s, the median of 7 runs each,
//! alternating. Arguments: the file, then the candidate distances (comma-separated; default
//! those of a 512-wide block of the generator's channels).

use libdeflater::{CompressionLvl, Compressor as Libdeflate};
use quintet_flowgen::deflate::Compressor;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| "/tmp/dfl/blocks.bin".into());
    let distances: Vec<usize> = args
        .next()
        .map(|s| s.split(',').map(|d| d.parse().expect("a distance")).collect())
        .unwrap_or_else(|| vec![1, 2, 16896]);
    let data = std::fs::read(&path).expect("the blocks file");
    let mut blocks = Vec::new();
    let mut rest = &data[..];
    while rest.len() >= 4 {
        let n = u32::from_le_bytes(rest[..4].try_into().expect("4 bytes")) as usize;
        blocks.push(&rest[4..4 + n]);
        rest = &rest[4 + n..];
    }
    match distances.len() {
        1 => run::<1>(&blocks, &distances),
        2 => run::<2>(&blocks, &distances),
        3 => run::<3>(&blocks, &distances),
        4 => run::<4>(&blocks, &distances),
        5 => run::<5>(&blocks, &distances),
        6 => run::<6>(&blocks, &distances),
        7 => run::<7>(&blocks, &distances),
        8 => run::<8>(&blocks, &distances),
        n => panic!("{n} distances: 1 to 8 are supported here"),
    }
}

fn run<const N: usize>(blocks: &[&[u8]], distances: &[usize]) {
    let raw: usize = blocks.iter().map(|b| b.len()).sum();
    let mut libdeflate = Libdeflate::new(CompressionLvl::new(1).expect("level 1"));
    let mut ours = Compressor::<N>::new(distances.try_into().expect("N distances"));
    let mut out = Vec::new();
    let mut runs: [Vec<(f64, usize)>; 2] = [Vec::new(), Vec::new()];
    for _ in 0..7 {
        for (which, times) in runs.iter_mut().enumerate() {
            let start = Instant::now();
            let mut total = 0;
            for block in blocks {
                out.clear();
                if which == 0 {
                    out.resize(libdeflate.zlib_compress_bound(block.len()), 0);
                    total += libdeflate.zlib_compress(block, &mut out).expect("the bound fits");
                } else {
                    out.resize(Compressor::<N>::zlib_compress_bound(block.len()), 0);
                    total += ours.zlib_compress(block, &mut out);
                }
            }
            times.push((start.elapsed().as_secs_f64(), total));
        }
    }
    println!("{} blocks, {:.2} MB; distances {distances:?}", blocks.len(), raw as f64 / 1e6);
    let mut base = 0.0;
    for (name, times) in ["libdeflate level 1", "quintet deflate"].iter().zip(&mut runs) {
        times.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (seconds, total) = times[times.len() / 2];
        let speed = raw as f64 / seconds / 1e6;
        if base == 0.0 {
            base = speed;
        }
        println!("{name:<20} ratio {:.4}  {speed:7.1} MB/s  ({:.2}x)", total as f64 / raw as f64, speed / base);
    }
}
