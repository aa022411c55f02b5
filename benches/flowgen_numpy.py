"""A plain numpy/scipy implementation of the flowgen algorithm (supplementary Algorithm 1),
written only to compare speed with `quintet flowgen` (docs/benchmarks.md).

Same steps and parameters as crates/flowgen (procedural textures and outlines, ProjectFlow by
bilinear splatting with iterated masked-Gaussian hole filling, backward warps, Merge with depth
shift), written the way one would in numpy: whole-array operations, scipy.ndimage for warps and
filters. Random streams differ from the Rust generator, so samples are not identical.

    python benches/flowgen_numpy.py --count 8 --out /tmp/fg-numpy      # prints samples/s and steps
"""

import argparse
import os
import time
from collections import defaultdict

import numpy as np
from scipy import ndimage

W, H = 512, 384
TIMES = defaultdict(float)


class timed:
    def __init__(self, name):
        self.name = name

    def __enter__(self):
        self.t = time.perf_counter()

    def __exit__(self, *exc):
        TIMES[self.name] += time.perf_counter() - self.t


def random_flow(rng, h, w):
    """SampleRandomFlow(): uniform + zoom (p 1/4) + rotation (p 1/8) + local grid (p 1/2)."""
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32) + 0.5
    angle = rng.uniform(0, 2 * np.pi)
    mag = rng.gamma(1.2, 25.0)
    fx = np.full((h, w), mag * np.cos(angle), np.float32)
    fy = np.full((h, w), mag * np.sin(angle), np.float32)
    if rng.random() < 0.25:
        cx, cy, s = rng.uniform(0, w), rng.uniform(0, h), rng.normal(0, 0.2)
        fx += s * (xs - cx)
        fy += s * (ys - cy)
    if rng.random() < 0.125:
        cx, cy, a = rng.uniform(0, w), rng.uniform(0, h), np.radians(rng.normal(0, np.sqrt(30)))
        dx, dy = xs - cx, ys - cy
        fx += np.cos(a) * dx - np.sin(a) * dy - dx
        fy += np.sin(a) * dx + np.cos(a) * dy - dy
    if rng.random() < 0.5:
        k = rng.integers(2, 6)
        m = rng.gamma(1.1, 15.0, (k, k))
        d = rng.uniform(0, 2 * np.pi, (k, k))
        gy = (np.arange(h) + 0.5) / h * (k - 1)
        gx = (np.arange(w) + 0.5) / w * (k - 1)
        gyy, gxx = np.meshgrid(gy, gx, indexing="ij")
        fx += ndimage.map_coordinates(m * np.cos(d), [gyy, gxx], order=1, mode="nearest")
        fy += ndimage.map_coordinates(m * np.sin(d), [gyy, gxx], order=1, mode="nearest")
    return fx, fy


def project(gx, gy):
    """ProjectFlow(g): splat -g to p + g bilinearly, normalize, fill holes with the masked Gaussian."""
    h, w = gx.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    u, v = (xs + gx).ravel(), (ys + gy).ravel()
    x0, y0 = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    ax, ay = u - x0, v - y0
    sx, sy, sw = (np.zeros(h * w) for _ in range(3))
    for dx, dy, wt in ((0, 0, (1 - ax) * (1 - ay)), (1, 0, ax * (1 - ay)), (0, 1, (1 - ax) * ay), (1, 1, ax * ay)):
        tx, ty = x0 + dx, y0 + dy
        ok = (tx >= 0) & (ty >= 0) & (tx < w) & (ty < h) & (wt > 0)
        idx = ty[ok] * w + tx[ok]
        sx += np.bincount(idx, wt[ok] * -gx.ravel()[ok], h * w)
        sy += np.bincount(idx, wt[ok] * -gy.ravel()[ok], h * w)
        sw += np.bincount(idx, wt[ok], h * w)
    known = sw > 0
    out_x = np.where(known, sx / np.where(known, sw, 1), 0).reshape(h, w)
    out_y = np.where(known, sy / np.where(known, sw, 1), 0).reshape(h, w)
    known = known.reshape(h, w)
    if not known.any():
        return np.full((h, w), -gx.mean(), np.float32), np.full((h, w), -gy.mean(), np.float32)
    taps = np.exp(-((np.arange(11) - 5) ** 2) / (2 * 11.0**2))
    while not known.all():
        m = known.astype(np.float64)
        conv = lambda a: ndimage.correlate1d(ndimage.correlate1d(a, taps, 0, mode="constant"), taps, 1, mode="constant")
        den = conv(m)
        fill = ~known & (den > 0)
        out_x[fill] = conv(out_x * m)[fill] / den[fill]
        out_y[fill] = conv(out_y * m)[fill] / den[fill]
        known = known | fill
    return out_x.astype(np.float32), out_y.astype(np.float32)


def texture(rng, h, w):
    """Procedural static image: palette over value noise, shading noise, smooth depth."""
    def noise(cell):
        lattice = rng.random((int(h / cell) + 2, int(w / cell) + 2))
        return ndimage.zoom(lattice, cell, order=1)[:h, :w]
    palette = rng.uniform(0.03, 0.9, (rng.integers(2, 6), 3))
    s = noise(rng.uniform(6, 48))
    g = s * (len(palette) - 1)
    i = np.minimum(g.astype(int), len(palette) - 2)
    t = (g - i)[..., None]
    albedo = palette[i] * (1 - t) + palette[i + 1] * t
    shade = 0.55 + 0.6 * noise(rng.uniform(64, 256))
    colour = albedo * shade[..., None]
    depth = rng.uniform(2, 20) * (1 + 0.3 * (noise(rng.uniform(64, 256)) - 0.5))
    return np.concatenate([colour, albedo, depth[..., None]], axis=2).astype(np.float32)  # H, W, 7


def outline(rng, h, w):
    """A random star polygon, placed and rasterized with 2x2 supersampling (even-odd)."""
    n = rng.integers(5, 17)
    theta = np.arange(n) / n * 2 * np.pi + rng.uniform(0, 2 * np.pi)
    r = rng.uniform(0.3, 1.0, n) * rng.uniform(0.2, 0.8) * min(w, h) / 2
    cx, cy = rng.uniform(0, w), rng.uniform(0, h)
    px, py = cx + r * np.cos(theta), cy + r * np.sin(theta)
    x0, x1 = max(0, int(px.min()) - 1), min(w, int(px.max()) + 2)
    y0, y1 = max(0, int(py.min()) - 1), min(h, int(py.max()) + 2)
    mask = np.zeros((h, w), np.float32)
    if x0 >= x1 or y0 >= y1:
        return mask
    acc = np.zeros((y1 - y0, x1 - x0), np.float32)
    for oy in (0.25, 0.75):
        for ox in (0.25, 0.75):
            sy, sx = np.mgrid[y0:y1, x0:x1] + np.array([oy, ox])[:, None, None]
            inside = np.zeros(sx.shape, bool)
            for a in range(n):
                b = (a + 1) % n
                cond = (py[a] <= sy) != (py[b] <= sy)
                xc = px[a] + (sy - py[a]) * (px[b] - px[a]) / (py[b] - py[a] + 1e-12)
                inside ^= cond & (sx < xc)
            acc += inside * 0.25
    mask[y0:y1, x0:x1] = acc
    return mask


def warp(img, fx, fy, crop):
    """Backward warp of a cropped window (bilinear, edge-clamped), all channels."""
    h, w = fx.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    coords = [np.clip(ys + fy, 0, h - 1) + crop[0], np.clip(xs + fx, 0, w - 1) + crop[1]]
    if img.ndim == 2:
        return ndimage.map_coordinates(img, coords, order=1, mode="nearest")
    return np.stack([ndimage.map_coordinates(img[..., c], coords, order=1, mode="nearest") for c in range(img.shape[2])], 2)


def sample(index, seed=0):
    rng = np.random.default_rng([seed, index])
    ph, pw = H + H // 4, W + W // 4
    with timed("textures"):
        textures = [texture(rng, ph, pw) for _ in range(3)]
    frames, flows = None, None
    for layer in range(1 + rng.integers(5, 16)):
        with timed("flows+project"):
            ftx, fty = random_flow(rng, H, W)
            f0 = project(-ftx, -fty)
            f1 = project(ftx, fty)
        tex = textures[rng.integers(0, 3)]
        crop = (rng.integers(0, ph - H + 1), rng.integers(0, pw - W + 1))
        with timed("outlines"):
            mask_t = np.ones((H, W), np.float32) if layer == 0 else outline(rng, H, W)
        with timed("warp+merge"):
            it = tex[crop[0]:crop[0] + H, crop[1]:crop[1] + W]
            i0, i1 = warp(tex, *f0, crop), warp(tex, *f1, crop)
            m0 = mask_t if layer == 0 else warp(mask_t, *f0, (0, 0))
            m1 = mask_t if layer == 0 else warp(mask_t, *f1, (0, 0))
            if frames is None:
                frames, flows = [i0, it.copy(), i1], [np.stack(f0, 2), np.stack(f1, 2)]
                continue
            shift = it[..., 6].max() + rng.integers(0, 21)
            for f in frames:
                f[..., 6] += shift
            for f, src, m in zip(frames, (i0, it, i1), (m0, mask_t, m1)):
                f[:] = m[..., None] * src + (1 - m[..., None]) * f
            for k, (fl, m) in enumerate(zip(flows, (m0, m1))):
                flows[k] = m[..., None] * np.stack((f0, f1)[k], 2) + (1 - m[..., None]) * fl
    return frames, flows, mask_t


def write_exr(path, frames, flows, mask_t):
    import OpenEXR

    channels = {}
    for tag, f in zip("0t1", frames):
        for c, name in enumerate("RGB"):
            channels[f"I{tag}.{name}"] = f[..., c].astype(np.float16)
            channels[f"A{tag}.albedo.{name}"] = f[..., 3 + c].astype(np.float16)
        channels[f"A{tag}.Z"] = f[..., 6].astype(np.float32)
    for tag, fl in zip("01", flows):
        channels[f"flow_{tag}_to_t.X"] = np.ascontiguousarray(fl[..., 0], np.float32)
        channels[f"flow_{tag}_to_t.Y"] = np.ascontiguousarray(fl[..., 1], np.float32)
    channels["mask_t"] = mask_t.astype(np.float16)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, channels) as f:
        f.write(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=8)
    ap.add_argument("--out", help="also write EXR files here (ZIP, as the contract)")
    args = ap.parse_args()
    if args.out:
        os.makedirs(args.out, exist_ok=True)
    start = time.perf_counter()
    for i in range(args.count):
        frames, flows, mask_t = sample(i)
        if args.out:
            with timed("encode+write"):
                write_exr(os.path.join(args.out, f"{i:06d}.exr"), frames, flows, mask_t)
    wall = time.perf_counter() - start
    steps = ", ".join(f"{k} {1e3 * v / args.count:.1f}" for k, v in TIMES.items())
    print(f"numpy: {args.count} samples in {wall:.2f} s = {args.count / wall:.3f} samples/s; per sample (ms): {steps}")


if __name__ == "__main__":
    main()
