#!/usr/bin/env python3
"""Extracts the predicted bytes of every ZIP block of flowgen's EXR files (what goes into zlib
after the byte-plane split and the delta predictor), for `examples/deflate_bench.rs`.

    target-flowgen/release/examples/flowgen --out /tmp/fg4 --count 4 --seed 0
    python3 benches/exr_blocks.py /tmp/fg4/samples /tmp/dfl/blocks.bin

Output framing: per block, a u32 little-endian length, then the bytes. Standard library only.
"""
import glob
import os
import struct
import sys
import zlib


def blocks(path):
    """The decompressed ZIP blocks of a single-part scanline EXR, in file order."""
    data = open(path, "rb").read()
    at, height = 8, None
    while data[at] != 0:  # header attributes: name, type, size, value
        name_end = data.index(b"\0", at)
        type_end = data.index(b"\0", name_end + 1)
        size = struct.unpack("<i", data[type_end + 1:type_end + 5])[0]
        value = data[type_end + 5:type_end + 5 + size]
        if data[at:name_end] == b"dataWindow":
            y_min, y_max = struct.unpack("<4i", value)[1::2]
            height = y_max - y_min + 1
        at = type_end + 5 + size
    at += 1
    count = (height + 15) // 16
    offsets = struct.unpack(f"<{count}Q", data[at:at + 8 * count])
    for offset in offsets:
        _, size = struct.unpack("<ii", data[offset:offset + 8])
        yield zlib.decompress(data[offset + 8:offset + 8 + size])


def main():
    samples, out = sys.argv[1], sys.argv[2]
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    total = 0
    with open(out, "wb") as f:
        for path in sorted(glob.glob(os.path.join(samples, "*.exr"))):
            for block in blocks(path):
                f.write(struct.pack("<I", len(block)) + block)
                total += 1
    print(f"{total} blocks written to {out}")


if __name__ == "__main__":
    main()
