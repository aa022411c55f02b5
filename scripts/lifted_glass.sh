#!/bin/bash
# Issue 21, glass: the shared glass references (bsdfs/dielectric, rough_dielectric, thinsheet)
# have both boxes standing on the floor, their bottoms coplanar with it, and which surface a
# renderer's rounding picks there decides 2–3 % of the image (scripts/glass_ties.py). This
# renders those scenes with the boxes lifted 1e-3 off the floor, where no tie is left, with
# Tungsten (as ../shared/references/render.sh does: 256×256, 512 spp, seed 3, and Tungsten's own
# 64 spp at seed 5), and compares quintet's Mitsuba backend with them.
#
#   TUNGSTEN=/path/to/tungsten PY=python-with-numpy-and-OpenEXR scripts/lifted_glass.sh OUT
#
# Tungsten builds from its sources in about 20 minutes (../shared/references/README.md). The
# comparison is tests/tungsten_references.rs on OUT/refs (QUINTET_REFERENCE_ROOT).
set -eu
: "${TUNGSTEN:?set TUNGSTEN to a tungsten binary}" "${PY:?set PY to a python with numpy and OpenEXR}"
out=$(mkdir -p "$1" && cd "$1" && pwd)
here=$(cd "$(dirname "$0")/.." && pwd)
refs=$here/../shared/references
for name in dielectric rough_dielectric thinsheet; do
  mkdir -p "$out/src/$name" "$out/refs/bsdfs/$name"
  "$PY" - "$refs/bsdfs/$name/scene.json" "$out/src/$name/scene.json" <<'PY'
import json, sys
scene = json.load(open(sys.argv[1]))
for primitive in scene["primitives"]:
    if primitive["type"] == "cube":
        primitive["transform"]["position"][1] += 1e-3
json.dump(scene, open(sys.argv[2], "w"), indent=1)
PY
  cp "$out/src/$name/scene.json" "$out/refs/bsdfs/$name/"
  OUT=$out/tungsten bash "$refs/render.sh" "$name" "$out/src/$name" scene.json 256 256 512 3
  OUT=$out/own64 bash "$refs/render.sh" "$name" "$out/src/$name" scene.json 256 256 64 5
  "$PY" - "$out/tungsten/$name/out.pfm" "$out/own64/$name/out.pfm" "$out/refs/bsdfs/$name/tungsten.exr" <<'PY'
import sys
import numpy as np
import OpenEXR

def read_pfm(path):
    with open(path, "rb") as f:
        channels = 3 if f.readline().strip() == b"PF" else 1
        width, height = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    return np.flipud(data.reshape(height, width, channels)).astype(np.float32)

def srgb_of_4x4(image):
    h, w, c = image.shape
    x = np.clip(image.reshape(h // 4, 4, w // 4, 4, c).mean(axis=(1, 3)), 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)

reference, own = read_pfm(sys.argv[1]), read_pfm(sys.argv[2])
OpenEXR.File({"type": OpenEXR.scanlineimage, "compression": OpenEXR.ZIP_COMPRESSION}, {"RGB": reference}).write(sys.argv[3])
psnr = 10 * np.log10(1 / ((srgb_of_4x4(own) - srgb_of_4x4(reference)) ** 2).mean())
ratio = own.mean(axis=(0, 1)) / reference.mean(axis=(0, 1))
print(f"{sys.argv[3]}: Tungsten's own 64 spp {psnr:.2f} dB, mean {', '.join(f'{r:.3f}' for r in ratio)}")
PY
done
cd "$here"
for spp in 64 512; do
  QUINTET_REFERENCE_ROOT=$out/refs QUINTET_REFERENCES=bsdfs QUINTET_REFERENCE_SPP=$spp \
    cargo test --release --test tungsten_references -- --nocapture | grep '^|'
done
