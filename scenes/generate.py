#!/usr/bin/env python3
"""Generate quintet's built-in indoor scenes (Tungsten scene JSON + OBJ + PNG).

Python 3.11 standard library only, fully deterministic (fixed seeds, fixed
float formatting).  Every run deletes and rewrites the generated scene
folders next to this script:

    python3 scenes/generate.py            # rewrite scenes/<name>/...
    python3 scenes/generate.py --check    # verify committed files are current
    python3 scenes/generate.py --stats    # also print per-primitive bounds

Conventions (Tungsten): metres, y up.  `quad` = unit square in local XZ,
normal +Y; `cube` = [-0.5,0.5]^3; `sphere` radius 1; `disk` radius 1 in XZ,
normal +Y.  M = T * R * S with R = Tungsten's Mat4f::rotYXZ(rotation in
degrees).  Note that in that matrix a pure y rotation [0, a, 0] maps local +z
to (-sin a, 0, cos a) (the transpose of the textbook R_y), while pure x and z
rotations are the textbook ones.  `yaw_facing` below encodes that.
"""

import argparse
import json
import math
import os
import random
import shutil
import struct
import sys
import tempfile
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE_NAMES = ("living-room", "kitchen", "study")


# --------------------------------------------------------------------------
# Small vector helpers
# --------------------------------------------------------------------------

def vadd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def vsub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def vmul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def vneg(a):
    return (-a[0], -a[1], -a[2])


def vnorm(a):
    length = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return (a[0] / length, a[1] / length, a[2] / length)


def fmt(x):
    """Fixed, platform independent float formatting for OBJ files."""
    s = "%.5f" % x
    s = s.rstrip("0").rstrip(".")
    if s in ("-0", "", "-"):
        s = "0"
    return s


def rnd(x, nd=4):
    """Round for JSON output (avoids 0.30000000000000004 and -0.0)."""
    if isinstance(x, (list, tuple)):
        return [rnd(v, nd) for v in x]
    y = round(float(x), nd)
    if y == 0.0:
        y = 0.0
    if y == int(y) and abs(y) < 1e9:
        return int(y) if nd == 0 else float(int(y))
    return y


# --------------------------------------------------------------------------
# PNG writer (8-bit RGB, zlib + struct)
# --------------------------------------------------------------------------

def png_bytes(width, height, rgb):
    """rgb: bytes/bytearray of length width*height*3, rows top to bottom."""
    stride = width * 3
    raw = bytearray()
    for y in range(height):
        raw.append(0)  # filter type None
        raw += rgb[y * stride:(y + 1) * stride]

    def chunk(tag, data):
        body = tag + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
            + chunk(b"IDAT", zlib.compress(bytes(raw), 9)) + chunk(b"IEND", b""))


def png_pixels(data):
    """Decode a PNG written by png_bytes (for --check): (w, h, raw scanlines)."""
    pos = 8
    w = h = None
    idat = b""
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        tag = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        if tag == b"IHDR":
            w, h = struct.unpack(">II", body[:8])
        elif tag == b"IDAT":
            idat += body
        pos += 12 + length
    return w, h, zlib.decompress(idat)


class Image:
    def __init__(self, width, height):
        self.w = width
        self.h = height
        self.px = bytearray(width * height * 3)

    def set(self, x, y, c):
        i = (y * self.w + x) * 3
        self.px[i] = max(0, min(255, int(c[0] * 255.0 + 0.5)))
        self.px[i + 1] = max(0, min(255, int(c[1] * 255.0 + 0.5)))
        self.px[i + 2] = max(0, min(255, int(c[2] * 255.0 + 0.5)))

    def png(self):
        return png_bytes(self.w, self.h, self.px)


# --------------------------------------------------------------------------
# Deterministic value noise
# --------------------------------------------------------------------------

def _hash2(ix, iy, seed):
    h = (ix * 374761393 + iy * 668265263 + seed * 2147483647) & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1274126177) & 0xFFFFFFFF
    h ^= h >> 16
    return (h & 0xFFFF) / 65535.0


def vnoise(x, y, seed):
    ix = math.floor(x)
    iy = math.floor(y)
    fx = x - ix
    fy = y - iy
    ux = fx * fx * (3.0 - 2.0 * fx)
    uy = fy * fy * (3.0 - 2.0 * fy)
    a = _hash2(ix, iy, seed)
    b = _hash2(ix + 1, iy, seed)
    c = _hash2(ix, iy + 1, seed)
    d = _hash2(ix + 1, iy + 1, seed)
    return (a + (b - a) * ux) + ((c + (d - c) * ux) - (a + (b - a) * ux)) * uy


def fbm(x, y, seed, octaves=3):
    total = 0.0
    amp = 0.5
    for o in range(octaves):
        total += amp * vnoise(x, y, seed + o * 101)
        x *= 2.0
        y *= 2.0
        amp *= 0.5
    return total / (1.0 - 0.5 ** octaves)


# --------------------------------------------------------------------------
# Textures
# --------------------------------------------------------------------------

def tex_wood_planks(width_m, depth_m, ppm, base, seed, plank_w=0.16, gap_dark=0.45):
    """Planks running along image x; image covers width_m x depth_m."""
    rng = random.Random(seed)
    w = int(round(width_m * ppm))
    h = int(round(depth_m * ppm))
    img = Image(w, h)
    rows = int(math.ceil(depth_m / plank_w))
    for r in range(rows):
        # plank boundaries along x for this row
        x = -rng.uniform(0.0, 1.6)
        planks = []
        while x < width_m:
            length = rng.uniform(0.9, 1.9)
            tint = 1.0 + rng.uniform(-0.14, 0.14)
            hue = rng.uniform(-0.04, 0.04)
            planks.append((x, x + length, tint, hue, rng.uniform(0, 100), rng.uniform(28.0, 46.0)))
            x += length
        y0 = int(round(r * plank_w * ppm))
        y1 = min(h, int(round((r + 1) * plank_w * ppm)))
        pi = 0
        for px in range(w):
            xm = (px + 0.5) / ppm
            while planks[pi][1] <= xm:
                pi += 1
            p0, p1, tint, hue, ph, freq = planks[pi]
            near_end = (xm - p0) * ppm < 1.0 or (p1 - xm) * ppm < 1.0
            for py in range(y0, y1):
                ym = (py + 0.5) / ppm
                ly = ym - r * plank_w
                lx = xm - p0
                warp = fbm(lx * 1.3 + ph, ly * 9.0, seed + 7, 2)
                g = 0.5 + 0.5 * math.sin((ly * freq + 2.5 * warp + ph) * 2.0 * math.pi * 0.35)
                fine = vnoise(lx * 90.0, ly * 6.0 + ph, seed + 3)
                k = tint * (0.80 + 0.16 * g + 0.08 * fine)
                if near_end or py == y0 or py == y1 - 1:
                    k *= gap_dark
                img.set(px, py, (base[0] * k * (1 + hue), base[1] * k, base[2] * k * (1 - hue)))
    return img


def tex_tiles(width_m, depth_m, ppm, tile, c_a, c_b, grout, seed, checker=True):
    rng = random.Random(seed)
    w = int(round(width_m * ppm))
    h = int(round(depth_m * ppm))
    img = Image(w, h)
    nx = int(math.ceil(width_m / tile)) + 1
    ny = int(math.ceil(depth_m / tile)) + 1
    tint = [[1.0 + rng.uniform(-0.05, 0.05) for _ in range(nx)] for _ in range(ny)]
    gw = 0.006 * ppm  # grout half width in pixels (~6 mm)
    for py in range(h):
        ym = (py + 0.5) / ppm
        ty = int(ym // tile)
        fy = (ym - ty * tile) * ppm
        for px in range(w):
            xm = (px + 0.5) / ppm
            tx = int(xm // tile)
            fx = (xm - tx * tile) * ppm
            if fx < gw or fy < gw or fx > tile * ppm - gw or fy > tile * ppm - gw:
                img.set(px, py, grout)
                continue
            c = c_a if (not checker or (tx + ty) % 2 == 0) else c_b
            k = tint[ty][tx] * (0.94 + 0.06 * fbm(xm * 6.0, ym * 6.0, seed, 2))
            img.set(px, py, (c[0] * k, c[1] * k, c[2] * k))
    return img


def tex_subway(width_m, height_m, ppm, tw, th, color, grout, seed):
    rng = random.Random(seed)
    w = int(round(width_m * ppm))
    h = int(round(height_m * ppm))
    img = Image(w, h)
    tints = {}
    for py in range(h):
        ym = (py + 0.5) / ppm
        row = int(ym // th)
        fy = (ym - row * th) * ppm
        off = 0.5 * tw if row % 2 else 0.0
        for px in range(w):
            xm = (px + 0.5) / ppm + off
            col = int(xm // tw)
            fx = (xm - col * tw) * ppm
            if fx < 1.0 or fy < 1.0:
                img.set(px, py, grout)
                continue
            key = (row, col)
            if key not in tints:
                tints[key] = 1.0 + rng.uniform(-0.04, 0.03)
            # slight bevel shading at the tile's top edge
            k = tints[key] * (0.9 if fy < 2.5 else 1.0)
            img.set(px, py, (color[0] * k, color[1] * k, color[2] * k))
    return img


def tex_landscape(w, h, seed):
    rng = random.Random(seed)
    img = Image(w, h)
    sun = (rng.uniform(0.6, 0.8) * w, rng.uniform(0.2, 0.3) * h, 0.07 * h)
    layers = []
    for i in range(4):
        base = 0.45 + 0.13 * i
        waves = [(rng.uniform(1.0, 5.0), rng.uniform(0, 6.28), rng.uniform(0.02, 0.06)) for _ in range(3)]
        col = [(0.50, 0.62, 0.72), (0.33, 0.50, 0.55), (0.22, 0.42, 0.30), (0.16, 0.30, 0.16)][i]
        layers.append((base, waves, col))
    for py in range(h):
        t = py / (h - 1)
        sky = (0.95 - 0.45 * (1 - t), 0.75 - 0.25 * (1 - t), 0.55 + 0.35 * (1 - t))
        for px in range(w):
            u = px / (w - 1)
            c = sky
            d = math.hypot(px - sun[0], py - sun[1])
            if d < sun[2]:
                c = (1.0, 0.9, 0.6)
            elif d < sun[2] * 2.5:
                k = 1.0 - (d - sun[2]) / (sun[2] * 1.5)
                c = (c[0] + 0.2 * k, c[1] + 0.15 * k, c[2] * (1 - 0.2 * k))
            for base, waves, col in layers:
                hy = base + sum(a * math.sin(f * u * 6.28 + p) for f, p, a in waves)
                if t > hy:
                    k = 0.85 + 0.15 * fbm(u * 20.0, t * 20.0, seed + 5, 2) - 0.25 * (t - hy)
                    c = (col[0] * k, col[1] * k, col[2] * k)
            # painterly canvas noise
            n = 0.94 + 0.06 * vnoise(px * 0.7, py * 0.7, seed + 11)
            img.set(px, py, (c[0] * n, c[1] * n, c[2] * n))
    return img


def tex_mondrian(w, h, seed):
    rng = random.Random(seed)
    rects = [(0, 0, w, h)]
    for _ in range(9):
        i = max(range(len(rects)), key=lambda k: (rects[k][2] - rects[k][0]) * (rects[k][3] - rects[k][1]) + rng.random())
        x0, y0, x1, y1 = rects.pop(i)
        if (x1 - x0) > (y1 - y0):
            s = int(x0 + (x1 - x0) * rng.uniform(0.3, 0.7))
            rects += [(x0, y0, s, y1), (s, y0, x1, y1)]
        else:
            s = int(y0 + (y1 - y0) * rng.uniform(0.3, 0.7))
            rects += [(x0, y0, x1, s), (x0, s, x1, y1)]
    palette = [(0.85, 0.12, 0.10), (0.12, 0.22, 0.62), (0.95, 0.80, 0.15), (0.93, 0.92, 0.88), (0.93, 0.92, 0.88), (0.93, 0.92, 0.88), (0.1, 0.1, 0.1)]
    cols = [palette[rng.randrange(len(palette))] for _ in rects]
    line = max(3, w // 60)
    img = Image(w, h)
    for py in range(h):
        for px in range(w):
            c = (0.05, 0.05, 0.05)
            for (x0, y0, x1, y1), col in zip(rects, cols):
                if x0 + line // 2 <= px < x1 - (line + 1) // 2 and y0 + line // 2 <= py < y1 - (line + 1) // 2:
                    c = col
                    break
            if px < line or py < line or px >= w - line or py >= h - line:
                c = (0.05, 0.05, 0.05)
            n = 0.95 + 0.05 * vnoise(px * 0.5, py * 0.5, seed)
            img.set(px, py, (c[0] * n, c[1] * n, c[2] * n))
    return img


def tex_rug(w, h, seed):
    img = Image(w, h)
    red = (0.55, 0.10, 0.10)
    navy = (0.10, 0.13, 0.30)
    cream = (0.85, 0.78, 0.62)
    gold = (0.75, 0.55, 0.20)
    for py in range(h):
        for px in range(w):
            bx = min(px, w - 1 - px) / w
            by = min(py, h - 1 - py) / w
            b = min(bx, by)
            if b < 0.04:
                c = navy
            elif b < 0.06:
                c = cream
            elif b < 0.11:
                c = navy if ((px + py) // 8) % 2 else gold
            elif b < 0.13:
                c = cream
            else:
                u = (px - w / 2) / (w * 0.14)
                v = (py - h / 2) / (w * 0.14)
                d = abs(u - round(u)) + abs(v - round(v))
                if d < 0.18:
                    c = gold
                elif d < 0.30:
                    c = navy
                elif abs(d - 0.6) < 0.05:
                    c = cream
                else:
                    c = red
            n = 0.85 + 0.15 * vnoise(px * 0.9, py * 0.9, seed) * (0.8 + 0.2 * vnoise(px * 0.1, py * 0.1, seed + 1))
            img.set(px, py, (c[0] * n, c[1] * n, c[2] * n))
    return img


def tex_endgrain_board(w, h, seed):
    img = Image(w, h)
    base = (0.72, 0.52, 0.32)
    for py in range(h):
        for px in range(w):
            u = px / w
            v = py / h
            warp = fbm(u * 3.0, v * 12.0, seed, 3)
            g = 0.5 + 0.5 * math.sin((u * 18.0 + 3.0 * warp) * 2.0 * math.pi)
            k = 0.78 + 0.2 * g + 0.05 * vnoise(px * 0.8, py * 0.1, seed + 9)
            img.set(px, py, (base[0] * k, base[1] * k, base[2] * k))
    return img


# --------------------------------------------------------------------------
# Meshes
# --------------------------------------------------------------------------

class Mesh:
    def __init__(self):
        self.v = []
        self.vt = []
        self.vn = []
        self.faces = []
        self._maps = ({}, {}, {})

    def _index(self, which, lst, value):
        key = tuple(fmt(c) for c in value)
        table = self._maps[which]
        idx = table.get(key)
        if idx is None:
            lst.append(key)
            idx = len(lst)
            table[key] = idx
        return idx

    def vert(self, p, t, n):
        return (self._index(0, self.v, p), self._index(1, self.vt, t), self._index(2, self.vn, n))

    def tri(self, a, b, c):
        if a[0] == b[0] or b[0] == c[0] or a[0] == c[0]:
            return  # degenerate after rounding
        self.faces.append((a, b, c))

    def quad(self, a, b, c, d):
        self.tri(a, b, c)
        self.tri(a, c, d)

    # -- primitives ------------------------------------------------------
    def face(self, center, u, w, uv=((0, 0), (1, 0), (1, 1), (0, 1))):
        """Planar rectangle center +- u +- w, normal u x w (counter-clockwise)."""
        n = vnorm((u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]))
        corners = [vsub(vsub(center, u), w), vsub(vadd(center, u), w), vadd(vadd(center, u), w), vadd(vsub(center, u), w)]
        vs = [self.vert(p, t, n) for p, t in zip(corners, uv)]
        self.quad(*vs)

    def box(self, center, size, axes=None):
        """Box of full extents `size` along `axes` (orthonormal, right handed)."""
        ex, ey, ez = axes or ((1, 0, 0), (0, 1, 0), (0, 0, 1))
        hx, hy, hz = vmul(ex, size[0] / 2), vmul(ey, size[1] / 2), vmul(ez, size[2] / 2)
        self.face(vadd(center, hx), vneg(hz), hy)
        self.face(vsub(center, hx), hz, hy)
        self.face(vadd(center, hz), hx, hy)
        self.face(vsub(center, hz), vneg(hx), hy)
        self.face(vadd(center, hy), hx, vneg(hz))
        self.face(vsub(center, hy), hx, hz)

    def box_minmax(self, lo, hi):
        self.box(vmul(vadd(lo, hi), 0.5), vsub(hi, lo))

    def lathe(self, profile, segments=32, center=(0.0, 0.0, 0.0), crease=40.0):
        """Surface of revolution about the y axis through `center`.

        profile: (r, y) points; the outward side is to the right of the
        direction of travel (bottom-to-top on the outside).  Normals are
        smoothed across profile vertices whose bend is below `crease` degrees.
        """
        pts = []
        for p in profile:
            if not pts or abs(p[0] - pts[-1][0]) + abs(p[1] - pts[-1][1]) > 1e-9:
                pts.append(p)
        en = []
        for j in range(len(pts) - 1):
            dr = pts[j + 1][0] - pts[j][0]
            dy = pts[j + 1][1] - pts[j][1]
            length = math.hypot(dr, dy)
            en.append((dy / length, -dr / length))
        lengths = [math.hypot(pts[j + 1][0] - pts[j][0], pts[j + 1][1] - pts[j][1]) for j in range(len(pts) - 1)]
        total = sum(lengths)
        vcoord = [0.0]
        for length in lengths:
            vcoord.append(vcoord[-1] + length / total)
        cos_crease = math.cos(math.radians(crease))

        def blend(a, b):
            if a[0] * b[0] + a[1] * b[1] >= cos_crease:
                s = (a[0] + b[0], a[1] + b[1])
                length = math.hypot(*s)
                return (s[0] / length, s[1] / length)
            return None

        closed = abs(pts[0][0] - pts[-1][0]) + abs(pts[0][1] - pts[-1][1]) < 1e-9
        for j in range(len(en)):
            na = en[j]
            nb = en[j]
            prev_j = j - 1 if j > 0 else (len(en) - 1 if closed else None)
            next_j = j + 1 if j + 1 < len(en) else (0 if closed else None)
            if prev_j is not None:
                na = blend(en[prev_j], en[j]) or en[j]
            if next_j is not None:
                nb = blend(en[j], en[next_j]) or en[j]
            (r0, y0), (r1, y1) = pts[j], pts[j + 1]
            for i in range(segments):
                t0 = 2.0 * math.pi * i / segments
                t1 = 2.0 * math.pi * (i + 1) / segments

                def vx(r, y, n, t, uu, vv):
                    c, s = math.cos(t), math.sin(t)
                    p = (center[0] + r * c, center[1] + y, center[2] - r * s)
                    nn = (n[0] * c, n[1], -n[0] * s)
                    return self.vert(p, (uu, vv), nn)

                u0, u1 = i / segments, (i + 1) / segments
                a = vx(r0, y0, na, t0, u0, vcoord[j])
                b = vx(r0, y0, na, t1, u1, vcoord[j])
                c = vx(r1, y1, nb, t1, u1, vcoord[j + 1])
                d = vx(r1, y1, nb, t0, u0, vcoord[j + 1])
                if r0 < 1e-9:
                    self.tri(a, c, d)
                elif r1 < 1e-9:
                    self.tri(a, b, c)
                else:
                    self.quad(a, b, c, d)

    def cylinder(self, center, radius, height, segments=16):
        r = radius
        self.lathe([(0, 0), (r, 0), (r, height), (0, height)], segments, center)

    def bounds(self):
        lo = [min(float(v[k]) for v in self.v) for k in range(3)]
        hi = [max(float(v[k]) for v in self.v) for k in range(3)]
        return lo, hi

    def obj_text(self, title):
        out = ["# %s" % title, "# generated by scenes/generate.py (quintet), CC0", "# %d triangles" % len(self.faces)]
        out += ["v %s %s %s" % v for v in self.v]
        out += ["vt %s %s" % t for t in self.vt]
        out += ["vn %s %s %s" % n for n in self.vn]
        for f in self.faces:
            out.append("f " + " ".join("%d/%d/%d" % corner for corner in f))
        return "\n".join(out) + "\n"


def rot_y_axes(deg):
    """Axes of a box turned about y by `deg` (textbook sense, object space only)."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return ((c, 0.0, -s), (0.0, 1.0, 0.0), (s, 0.0, c))


def rot_x_axes(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return ((1.0, 0.0, 0.0), (0.0, c, s), (0.0, -s, c))


# -- furniture models (object space: origin at floor-contact centre, front +z)

def m_table(width, depth, height, top=0.04, leg=0.05, inset=0.05, shelf=False):
    m = Mesh()
    m.box((0, height - top / 2, 0), (width, top, depth))
    for sx in (-1, 1):
        for sz in (-1, 1):
            x = sx * (width / 2 - inset - leg / 2)
            z = sz * (depth / 2 - inset - leg / 2)
            m.box((x, (height - top) / 2, z), (leg, height - top, leg))
    if shelf:
        m.box((0, 0.12, 0), (width - 2 * inset - 2 * leg, 0.025, depth - 2 * inset))
    return m


def m_round_table(radius, height):
    m = Mesh()
    m.lathe([(0, 0), (0.26, 0), (0.26, 0.025), (0.06, 0.05), (0.04, 0.08), (0.04, height - 0.06),
             (0.09, height - 0.035), (radius, height - 0.035), (radius, height), (0, height)], 40)
    return m


def m_chair():
    m = Mesh()
    seat_h, w, d = 0.45, 0.44, 0.44
    m.box((0, seat_h - 0.02, 0), (w, 0.04, d))
    for sx in (-1, 1):
        for sz in (-1, 1):
            m.box((sx * (w / 2 - 0.03), (seat_h - 0.04) / 2, sz * (d / 2 - 0.03)), (0.035, seat_h - 0.04, 0.035))
        # back posts, slightly reclined
        m.box((sx * (w / 2 - 0.03), seat_h + 0.24, -d / 2 + 0.01), (0.035, 0.48, 0.035), rot_x_axes(-6))
    m.box((0, seat_h + 0.42, -d / 2 - 0.01), (w - 0.02, 0.09, 0.025), rot_x_axes(-6))
    m.box((0, seat_h + 0.22, -d / 2 + 0.01), (w - 0.06, 0.05, 0.02), rot_x_axes(-6))
    # stretchers
    m.box((0, 0.15, d / 2 - 0.03), (w - 0.06, 0.025, 0.02))
    m.box((0, 0.15, -d / 2 + 0.03), (w - 0.06, 0.025, 0.02))
    return m


def m_sofa(width, depth=0.9, seats=3):
    """The arms stand 5 mm proud of the base at the sides, front and back, and the back is 5 mm
    inside the base at the sides: no two of the overlapping boxes share a face's plane."""
    m = Mesh()
    arm = 0.16
    m.box((0, 0.25, 0.02), (width - 0.01, 0.3, depth - 0.05))          # base
    m.box((0, 0.62, -depth / 2 + 0.11), (width - 0.02, 0.5, 0.22), rot_x_axes(-8))  # back
    for sx in (-1, 1):
        m.box((sx * (width / 2 - arm / 2), 0.45, 0.02), (arm, 0.32, depth - 0.04))  # arms
        for sz in (-1, 1):
            m.box((sx * (width / 2 - 0.06), 0.05, sz * (depth / 2 - 0.08)), (0.05, 0.1, 0.05))
    inner = width - 2 * arm
    cw = inner / seats
    for i in range(seats):
        x = -inner / 2 + cw * (i + 0.5)
        m.box((x, 0.46, 0.06), (cw - 0.015, 0.12, depth - 0.3))  # seat cushions
    return m


def m_armchair():
    m = m_sofa(0.86, 0.84, seats=1)
    return m


def m_bookshelf(width, depth, height, shelves, board=0.025):
    m = Mesh()
    for sx in (-1, 1):
        m.box((sx * (width / 2 - board / 2), height / 2, 0), (board, height, depth))
    m.box((0, height - board / 2, 0), (width - 2 * board, board, depth))
    m.box((0, 0.04, 0), (width - 2 * board, 0.08, depth))  # plinth + bottom
    # back panel, between the plinth and the top board (not level with their faces)
    m.box((0, (0.08 + height - board) / 2, -depth / 2 + 0.005), (width - 2 * board, height - board - 0.08, 0.01))
    for y in shelves:
        m.box((0, y - board / 2, 0.005), (width - 2 * board, board, depth - 0.01))
    return m


def m_cabinets(width, depth, height, doors, plinth=0.08):
    """Kitchen-style base/wall units: carcass plus proud door fronts."""
    m = Mesh()
    m.box((0, plinth + (height - plinth) / 2, -0.01), (width, height - plinth, depth - 0.02))
    if plinth > 0:
        m.box((0, plinth / 2, -0.04), (width - 0.02, plinth, depth - 0.08))
    dw = width / doors
    for i in range(doors):
        x = -width / 2 + dw * (i + 0.5)
        m.box((x, plinth + (height - plinth) / 2, depth / 2 - 0.01), (dw - 0.006, height - plinth - 0.006, 0.02))
    return m


def m_desk(width, depth, height):
    m = Mesh()
    m.box((0, height - 0.015, 0), (width, 0.03, depth))
    # left drawer pedestal
    pw = 0.42
    px = -width / 2 + pw / 2 + 0.01
    m.box((px, (height - 0.03) / 2, -0.01), (pw, height - 0.03, depth - 0.04))
    for k in range(3):
        h = (height - 0.08) / 3
        y = 0.05 + h * (k + 0.5)
        m.box((px, y, depth / 2 - 0.02), (pw - 0.02, h - 0.012, 0.02))
        m.box((px, y + h * 0.25, depth / 2 - 0.002), (0.12, 0.015, 0.02))  # handle
    # right panel leg and modesty panel
    m.box((width / 2 - 0.03, (height - 0.03) / 2, 0), (0.03, height - 0.03, depth - 0.04))
    m.box((0.2, height * 0.6, -depth / 2 + 0.04), (width - pw - 0.2, height * 0.45, 0.02))
    return m


def m_office_chair():
    m = Mesh()
    for k in range(5):
        ang = 72.0 * k + 18.0
        axes = rot_y_axes(ang)
        ez = axes[2]
        c = (ez[0] * 0.1775, 0.09, ez[2] * 0.1775)
        m.box(c, (0.05, 0.035, 0.285), axes)  # from inside the hub, where no two legs overlap
        m.box((ez[0] * 0.31, 0.03, ez[2] * 0.31), (0.04, 0.06, 0.05), axes)  # caster
    m.cylinder((0, 0.07, 0), 0.045, 0.045, 16)                     # hub over the legs' overlap
    m.cylinder((0, 0.09, 0), 0.03, 0.36, 16)
    m.box((0, 0.47, 0.02), (0.48, 0.08, 0.46))                     # seat
    m.box((0, 0.82, -0.22), (0.44, 0.5, 0.06), rot_x_axes(-10))    # back
    m.box((0, 0.6, -0.2), (0.06, 0.3, 0.03))                      # back support
    for sx in (-1, 1):
        m.box((sx * 0.25, 0.6, 0.02), (0.04, 0.2, 0.04))
        m.box((sx * 0.25, 0.7, 0.04), (0.06, 0.03, 0.26))
    return m


def m_floor_lamp_stand(height):
    m = Mesh()
    m.lathe([(0, 0), (0.16, 0), (0.16, 0.02), (0.1, 0.04), (0.014, 0.045), (0.012, height), (0, height)], 32)
    return m


def m_desk_lamp_body():
    m = Mesh()
    m.lathe([(0, 0), (0.09, 0), (0.09, 0.015), (0.06, 0.03), (0, 0.03)], 32)
    a1 = rot_x_axes(-20)
    m.box((0, 0.2, -0.06), (0.018, 0.36, 0.018), a1)
    a2 = rot_x_axes(55)
    m.box((0, 0.41, 0.06), (0.018, 0.34, 0.018), a2)
    return m


def m_shade(r_bottom, r_top, height, thick=0.006, segments=40):
    m = Mesh()
    m.lathe([(r_bottom, 0), (r_top, height), (r_top - thick, height), (r_bottom - thick, 0), (r_bottom, 0)], segments)
    return m


def m_dome_shade(radius, thick=0.006, segments=40):
    """Hanging dome, opening downwards; origin at the centre of the rim."""
    m = Mesh()
    outer = [(radius * math.cos(math.radians(a)), radius * math.sin(math.radians(a))) for a in range(0, 91, 10)]
    ri = radius - thick
    inner = [(ri * math.cos(math.radians(a)), ri * math.sin(math.radians(a))) for a in range(90, -1, -10)]
    m.lathe(outer + inner + [outer[0]], segments)
    return m


def m_vase():
    m = Mesh()
    m.lathe([(0, 0), (0.05, 0), (0.058, 0.01), (0.085, 0.07), (0.095, 0.13), (0.085, 0.19), (0.055, 0.25),
             (0.04, 0.29), (0.045, 0.32), (0.05, 0.33), (0.04, 0.33), (0.034, 0.31), (0, 0.31)], 32, crease=50)
    return m


def m_bowl(radius, height, thick=0.008):
    m = Mesh()
    curve = [(radius * 0.35, 0.0)]
    for k in range(1, 7):
        a = k / 6 * math.pi / 2
        curve.append((radius * (0.35 + 0.65 * math.sin(a)), height * (1 - math.cos(a))))
    inner = [(r - thick, y + thick) for r, y in reversed(curve[:-1])]
    m.lathe([(0, 0)] + curve + [(radius - thick, height)] + inner + [(0, thick)], 40, crease=50)
    return m


def m_tumbler():
    m = Mesh()
    m.lathe([(0, 0), (0.031, 0), (0.036, 0.105), (0.033, 0.105), (0.0285, 0.012), (0, 0.012)], 32)
    return m


def m_bottle():
    m = Mesh()
    m.lathe([(0, 0), (0.036, 0), (0.038, 0.005), (0.038, 0.19), (0.03, 0.23), (0.014, 0.26),
             (0.013, 0.3), (0.015, 0.305), (0.015, 0.31), (0, 0.31)], 32, crease=50)
    return m


def m_jar():
    m = Mesh()
    m.lathe([(0, 0), (0.05, 0), (0.052, 0.005), (0.052, 0.12), (0.045, 0.135), (0.04, 0.14),
             (0.043, 0.14), (0.043, 0.16), (0, 0.16)], 32, crease=50)
    return m


def m_pot(r_top, height):
    m = Mesh()
    rb = r_top * 0.72
    m.lathe([(0, 0), (rb, 0), (r_top, height), (r_top + 0.012, height), (r_top + 0.012, height + 0.02),
             (r_top - 0.012, height + 0.02), (r_top - 0.015, height - 0.03), (0, height - 0.03)], 32)
    return m


def m_bin(radius, height):
    m = Mesh()
    m.lathe([(0, 0), (radius * 0.85, 0), (radius, height), (radius - 0.005, height),
             (radius * 0.85 - 0.005, 0.008), (0, 0.008)], 32)
    return m


def m_mug():
    m = Mesh()
    m.lathe([(0, 0), (0.04, 0), (0.04, 0.095), (0.036, 0.095), (0.036, 0.008), (0, 0.008)], 32)
    m.box((0.048, 0.078, 0), (0.02, 0.012, 0.014))
    m.box((0.058, 0.048, 0), (0.012, 0.05, 0.012))
    m.box((0.048, 0.02, 0), (0.02, 0.012, 0.014))
    return m


def m_faucet():
    m = Mesh()
    m.cylinder((0, 0, 0), 0.03, 0.02, 24)
    m.cylinder((0, 0.02, 0), 0.014, 0.28, 24)
    m.box((0, 0.29, 0.08), (0.026, 0.026, 0.18))
    m.box((0, 0.27, 0.165), (0.022, 0.05, 0.022))
    m.box((0.04, 0.12, 0), (0.07, 0.014, 0.014))
    return m


def m_sink(width, depth, height, wall=0.012):
    m = Mesh()
    m.box((0, wall / 2, 0), (width - 2 * wall, wall, depth - 2 * wall))  # the bottom, between the walls
    m.box((0, height / 2, depth / 2 - wall / 2), (width, height, wall))
    m.box((0, height / 2, -depth / 2 + wall / 2), (width, height, wall))
    m.box((width / 2 - wall / 2, height / 2, 0), (wall, height, depth - 2 * wall))
    m.box((-width / 2 + wall / 2, height / 2, 0), (wall, height, depth - 2 * wall))
    return m


def m_globe_stand():
    m = Mesh()
    m.lathe([(0, 0), (0.09, 0), (0.09, 0.02), (0.03, 0.035), (0.01, 0.05), (0.008, 0.2), (0, 0.2)], 32)
    return m


def m_picture(width, height):
    """Canvas in the local XY plane facing +z, UVs upright (OBJ convention)."""
    m = Mesh()
    m.face((0, 0, 0), (width / 2, 0, 0), (0, height / 2, 0))
    return m


def m_board(width, depth, thick):
    m = Mesh()
    m.box((0, thick / 2, 0), (width, thick, depth))
    return m


def m_floor(x0, x1, z0, z1):
    """Pre-transformed floor, y = 0, UV (0,0) at (x0, z1) and v = 1 at the back (z0)."""
    m = Mesh()
    cx, cz = (x0 + x1) / 2, (z0 + z1) / 2
    m.face((cx, 0, cz), ((x1 - x0) / 2, 0, 0), (0, 0, -(z1 - z0) / 2))
    return m


def m_handles(positions, vertical):
    """Pre-transformed (world space) bar handles."""
    m = Mesh()
    for (x, y, z) in positions:
        size = (0.012, 0.14, 0.012) if vertical else (0.14, 0.012, 0.012)
        m.box((x, y, z), size)
        for s in (-1, 1):
            off = (0, s * 0.06, 0) if vertical else (s * 0.06, 0, 0)
            m.box((x + off[0], y + off[1], z - 0.014), (0.01, 0.01, 0.02))
    return m


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def polygon_area(poly):
    return 0.5 * abs(sum(p[0] * q[1] - q[0] * p[1] for p, q in zip(poly, poly[1:] + poly[:1])))


def clip_convex(poly, clip):
    """The part of 2D polygon `poly` inside the convex polygon `clip` (Sutherland-Hodgman)."""
    if (clip[1][0] - clip[0][0]) * (clip[2][1] - clip[0][1]) - (clip[1][1] - clip[0][1]) * (clip[2][0] - clip[0][0]) < 0:
        clip = clip[::-1]
    for a, b in zip(clip, clip[1:] + clip[:1]):
        side = lambda p: (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
        kept = []
        for p, q in zip(poly, poly[1:] + poly[:1]):
            if side(p) >= 0:
                kept.append(p)
            if (side(p) >= 0) != (side(q) >= 0):
                t = side(p) / (side(p) - side(q))
                kept.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
        poly = kept
        if not poly:
            return []
    return poly


# --------------------------------------------------------------------------
# Tungsten transform (for bounds / sanity checks)
# --------------------------------------------------------------------------

def tungsten_matrix(t):
    pos = t.get("position", [0, 0, 0])
    sc = t.get("scale", [1, 1, 1])
    if not isinstance(sc, list):
        sc = [sc, sc, sc]
    rx, ry, rz = [math.radians(a) for a in t.get("rotation", [0, 0, 0])]
    c = [math.cos(rx), math.cos(ry), math.cos(rz)]
    s = [math.sin(rx), math.sin(ry), math.sin(rz)]
    r = [
        [c[1] * c[2] - s[1] * s[0] * s[2], -c[1] * s[2] - s[1] * s[0] * c[2], -s[1] * c[0]],
        [c[0] * s[2], c[0] * c[2], -s[0]],
        [s[1] * c[2] + c[1] * s[0] * s[2], -s[1] * s[2] + c[1] * s[0] * c[2], c[1] * c[0]],
    ]
    return [[r[i][j] * sc[j] for j in range(3)] + [pos[i]] for i in range(3)]


def apply(mat, p):
    return tuple(mat[i][0] * p[0] + mat[i][1] * p[1] + mat[i][2] * p[2] + mat[i][3] for i in range(3))


def yaw_facing(dx, dz):
    """Tungsten rotation[1] (degrees) that turns local +z towards (dx, 0, dz)."""
    a = math.degrees(math.atan2(-dx, dz))
    return rnd(a, 2) if abs(a) > 1e-9 else 0.0


# --------------------------------------------------------------------------
# Scene builder
# --------------------------------------------------------------------------

class Scene:
    def __init__(self, name, title):
        self.name = name
        self.title = title
        self.bsdfs = []
        self.prims = []
        self.meshes = {}      # relative path -> Mesh
        self.textures = {}    # relative path -> Image
        self.camera = None

    def bsdf(self, name, **kw):
        d = {"name": name}
        d.update(kw)
        self.bsdfs.append(d)
        return name

    def texture(self, rel, img):
        self.textures[rel] = img
        return {"type": "bitmap", "file": rel}

    def _xf(self, position=None, scale=None, rotation=None):
        t = {}
        if position is not None:
            t["position"] = rnd(position)
        if scale is not None:
            t["scale"] = rnd(scale)
        if rotation is not None and any(abs(a) > 1e-12 for a in rotation):
            t["rotation"] = rnd(rotation, 2)
        return t

    def add(self, name, ptype, bsdf, position=None, scale=None, rotation=None, **extra):
        p = {"name": name, "type": ptype}
        p.update(extra)
        p["transform"] = self._xf(position, scale, rotation)
        if bsdf is not None:
            p["bsdf"] = bsdf
        self.prims.append(p)
        return p

    def mesh(self, name, rel, mesh, bsdf, smooth, position=None, scale=None, rotation=None):
        if rel in self.meshes and self.meshes[rel].obj_text("") != mesh.obj_text(""):
            raise ValueError("two different meshes written to " + rel)
        self.meshes[rel] = mesh
        return self.add(name, "mesh", bsdf, position, scale, rotation, file=rel, smooth=smooth)

    # -- room shell -----------------------------------------------------
    def room(self, width, depth, height, wall_bsdf, floor_bsdf, ceiling_bsdf, window, floor_mesh="models/floor.obj",
             thickness=0.12, frame_bsdf=None):
        """Closed box room centred on the origin with one window opening.

        window = (wall, a0, a1, y0, y1): wall in {"back" (z = -d/2), "left"
        (x = -w/2), "right" (x = +w/2)}; a0..a1 is the opening along the wall
        (x for the back wall, z for side walls), y0..y1 its height.
        """
        w2, d2 = width / 2, depth / 2
        self.bounds = (-w2, w2, 0.0, height, -d2, d2)
        self.mesh("floor", floor_mesh, m_floor(-w2, w2, -d2, d2), floor_bsdf, False)
        self.add("ceiling", "quad", ceiling_bsdf, [0, height, 0], [width + 0.3, 1, depth + 0.3], [180, 0, 0])
        wall, a0, a1, y0, y1 = window
        ext = 0.1
        # the three plain walls are quads facing into the room
        quads = {
            "back": ([0, height / 2, -d2], [width + 2 * ext, 1, height + 2 * ext], [90, 0, 0]),
            "front": ([0, height / 2, d2], [width + 2 * ext, 1, height + 2 * ext], [-90, 0, 0]),
            "left": ([-w2, height / 2, 0], [height + 2 * ext, 1, depth + 2 * ext], [0, 0, -90]),
            "right": ([w2, height / 2, 0], [height + 2 * ext, 1, depth + 2 * ext], [0, 0, 90]),
        }
        for key in ("back", "left", "right", "front"):
            if key != wall:
                pos, sc, rot = quads[key]
                self.add("wall_" + key, "quad", wall_bsdf, pos, sc, rot)
        # the window wall: four thick cubes around the opening
        t = thickness
        length = depth if wall != "back" else width
        lo, hi = -length / 2 - t, length / 2 + t
        pieces = [
            ("below", lo, hi, -0.05, y0),
            ("above", lo, hi, y1, height + 0.05),
            ("side_a", lo, a0, y0, y1),
            ("side_b", a1, hi, y0, y1),
        ]

        def place(s0, s1, h0, h1, off, thick):
            c_s, l_s = (s0 + s1) / 2, s1 - s0
            c_y, l_y = (h0 + h1) / 2, h1 - h0
            if wall == "back":
                return [c_s, c_y, -d2 - off], [l_s, l_y, thick]
            if wall == "left":
                return [-w2 - off, c_y, c_s], [thick, l_y, l_s]
            return [w2 + off, c_y, c_s], [thick, l_y, l_s]

        for label, s0, s1, h0, h1 in pieces:
            pos, sc = place(s0, s1, h0, h1, t / 2, t)
            self.add("wall_%s_%s" % (wall, label), "cube", wall_bsdf, pos, sc)
        # sill and a mullion/transom cross in the opening
        fb = frame_bsdf or wall_bsdf
        pos, sc = place(a0 - 0.05, a1 + 0.05, y0 - 0.02, y0 + 0.01, 0.02, t + 0.12)  # 1 cm above the wall
        self.add("window_sill", "cube", fb, pos, sc)
        mid = (a0 + a1) / 2
        pos, sc = place(mid - 0.025, mid + 0.025, y0, y1, t * 0.6, 0.05)
        self.add("window_mullion", "cube", fb, pos, sc)
        ym = y0 + (y1 - y0) * 0.62
        pos, sc = place(a0, a1, ym - 0.025, ym + 0.025, t * 0.6, 0.04)  # thinner than the mullion it crosses
        self.add("window_transom", "cube", fb, pos, sc)

    def ceiling_light(self, name, x, z, sx, sz, radiance, height):
        """A downward emitting panel 2 mm below its 1 cm housing. Not on the housing's face:
        a coplanar pair is a z-fight, and Cycles' shadow rays to the panel hit the housing
        (Mitsuba's stop short of it), so the backends disagreed by 10 dB (docs/benchmarks.md)."""
        self.add(name, "quad", "LightFixture", [x, height - 0.012, z], [sx, 1, sz], [180, 0, 0], emission=rnd(radiance))
        self.add(name + "_housing", "cube", "LightFixture", [x, height - 0.005, z], [sx + 0.06, 0.01, sz + 0.06])

    def environment(self, radiance):
        self.prims.append({"name": "sky", "type": "infinite_sphere", "emission": rnd(radiance)})

    def set_camera(self, position, look_at, fov=62.0):
        self.camera = {
            "type": "pinhole",
            "fov": fov,
            "resolution": [320, 195],
            "transform": {"position": rnd(position), "look_at": rnd(look_at), "up": [0.0, 1.0, 0.0]},
        }

    # -- output ---------------------------------------------------------
    def json_text(self):
        doc = {
            "media": [],
            "bsdfs": self.bsdfs,
            "primitives": self.prims,
            "camera": self.camera,
            "integrator": {"type": "path_tracer", "max_bounces": 8},
            "renderer": {"spp": 64, "output_file": "%s.png" % self.name},
        }
        return json.dumps(doc, indent=4) + "\n"

    def triangle_count(self):
        n = 0
        for p in self.prims:
            if p["type"] == "mesh":
                n += len(self.meshes[p["file"]].faces)
            elif p["type"] == "cube":
                n += 12
            elif p["type"] == "quad":
                n += 2
        return n

    def world_bounds(self, p):
        t = p.get("transform", {})
        if p["type"] == "mesh":
            lo, hi = self.meshes[p["file"]].bounds()
        elif p["type"] == "quad":
            lo, hi = [-0.5, 0, -0.5], [0.5, 0, 0.5]
        elif p["type"] == "cube":
            lo, hi = [-0.5] * 3, [0.5] * 3
        elif p["type"] == "sphere":
            lo, hi = [-1] * 3, [1] * 3
        elif p["type"] == "disk":
            lo, hi = [-1, 0, -1], [1, 0, 1]
        else:
            return None
        mat = tungsten_matrix(t)
        pts = [apply(mat, (x, y, z)) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        return [min(q[k] for q in pts) for k in range(3)], [max(q[k] for q in pts) for k in range(3)]

    def check(self, verbose=False):
        problems = []
        x0, x1, y0, y1, z0, z1 = self.bounds
        eps = 0.005
        names = set()
        for p in self.prims:
            if p["name"] in names:
                problems.append("duplicate primitive name " + p["name"])
            names.add(p["name"])
            b = self.world_bounds(p)
            if b is None:
                continue
            lo, hi = b
            if verbose:
                print("  %-22s %-6s [%6.2f %5.2f %6.2f] .. [%6.2f %5.2f %6.2f]" % ((p["name"], p["type"]) + tuple(lo) + tuple(hi)))
            structural = p["name"].startswith(("wall", "ceiling", "floor", "window"))
            if not structural and (lo[0] < x0 - eps or hi[0] > x1 + eps or lo[1] < y0 - eps or hi[1] > y1 + eps
                                   or lo[2] < z0 - eps or hi[2] > z1 + eps):
                problems.append("%s leaves the room: %s %s" % (p["name"], lo, hi))
        problems += self.coplanar_overlaps()
        cam = self.camera["transform"]["position"]
        if not (x0 < cam[0] < x1 and y0 < cam[1] < y1 and z0 < cam[2] < z1):
            problems.append("camera outside the room")
        for p in self.prims:
            b = self.world_bounds(p)
            if b and not p["name"].startswith(("wall", "ceiling", "floor", "window")):
                lo, hi = b
                if all(lo[k] - 0.05 < cam[k] < hi[k] + 0.05 for k in range(3)):
                    problems.append("camera inside/near " + p["name"])
        return problems

    def world_triangles(self, p):
        """The world-space triangles of a mesh, quad or cube, wound so that they face outward."""
        mat = tungsten_matrix(p.get("transform", {}))
        if p["type"] == "mesh":
            mesh = self.meshes[p["file"]]
            points = [tuple(float(c) for c in v) for v in mesh.v]
            return [[apply(mat, points[k[0] - 1]) for k in f] for f in mesh.faces]
        if p["type"] == "quad":
            a, b, c, d = [apply(mat, q) for q in ((-0.5, 0, -0.5), (-0.5, 0, 0.5), (0.5, 0, 0.5), (0.5, 0, -0.5))]
            return [[a, b, c], [a, c, d]]
        if p["type"] != "cube":
            return []
        triangles = []
        for axis in range(3):
            u, w = [k for k in range(3) if k != axis]
            for sign in (-0.5, 0.5):
                corners = []
                for cu, cw in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)):
                    q = [0.0, 0.0, 0.0]
                    q[axis], q[u], q[w] = sign, cu, cw
                    corners.append(apply(mat, q))
                outward = vsub(vmul(vadd(corners[0], corners[2]), 0.5), apply(mat, (0, 0, 0)))
                if dot(cross(vsub(corners[1], corners[0]), vsub(corners[2], corners[0])), outward) < 0:
                    corners.reverse()
                triangles += [[corners[0], corners[1], corners[2]], [corners[0], corners[2], corners[3]]]
        return triangles

    def coplanar_overlaps(self, min_area=1e-6):
        """Pairs of surfaces in one plane, facing the same way, that overlap: a z-fight, and in
        Cycles (which skips only the triangle a ray leaves, with no distance offset) the next
        ray hits the other surface at once from behind, so light is trapped or shadowed.
        The ceiling lights on their housings' faces cost the Blender backend 10 dB against
        Mitsuba (docs/benchmarks.md). Faces in contact (facing each other) are allowed."""
        planes = {}
        for p in self.prims:
            for tri in self.world_triangles(p):
                n = cross(vsub(tri[1], tri[0]), vsub(tri[2], tri[0]))
                if dot(n, n) < 1e-20:
                    continue
                n = vnorm(n)
                key = tuple(round(c, 3) for c in n) + (round(dot(n, tri[0]), 4),)
                planes.setdefault(key, []).append((p["name"], tri, n))
        areas = {}
        for items in planes.values():
            for i, (name_a, tri_a, n) in enumerate(items):
                drop = max(range(3), key=lambda k: abs(n[k]))
                flat = lambda tri: [tuple(q[k] for k in range(3) if k != drop) for q in tri]
                for name_b, tri_b, _ in items[i + 1:]:
                    overlap = polygon_area(clip_convex(flat(tri_a), flat(tri_b)))
                    if overlap > min_area:
                        pair = tuple(sorted((name_a, name_b)))
                        areas[pair] = areas.get(pair, 0.0) + overlap
        return ["%s and %s overlap in one plane, facing the same way (%.5f m²)" % (a, b, area)
                for (a, b), area in sorted(areas.items())]

    def write(self, root):
        out = os.path.join(root, self.name)
        os.makedirs(os.path.join(out, "models"), exist_ok=True)
        os.makedirs(os.path.join(out, "textures"), exist_ok=True)
        with open(os.path.join(out, "scene.json"), "w", newline="\n") as f:
            f.write(self.json_text())
        for rel, mesh in sorted(self.meshes.items()):
            with open(os.path.join(out, rel), "w", newline="\n") as f:
                f.write(mesh.obj_text("%s: %s" % (self.name, rel)))
        for rel, img in sorted(self.textures.items()):
            with open(os.path.join(out, rel), "wb") as f:
                f.write(img.png())


# --------------------------------------------------------------------------
# Shared material helpers
# --------------------------------------------------------------------------

def light_fixture(sc):
    sc.bsdf("LightFixture", type="lambert", albedo=0.85)


def books(sc, shelf_name, rng, x_start, x_end, y, z_back, depth, palette, max_count=7):
    """Row of books standing on a shelf board at height y, backs at z_back.

    One cube each; the free space is spread as random gaps so that the books
    stand in small groups over the whole shelf.
    """
    sizes = []
    for _ in range(max_count):
        w = rng.uniform(0.025, 0.055)
        if sum(s[0] for s in sizes) + w > (x_end - x_start) * 0.8:
            break
        sizes.append((w, rng.uniform(0.19, 0.3), min(depth - 0.03, rng.uniform(0.15, 0.22)),
                      palette[rng.randrange(len(palette))]))
    free = (x_end - x_start) - sum(s[0] for s in sizes) - 0.003 * len(sizes)
    weights = [rng.random() ** 3 for _ in range(len(sizes) + 1)]
    total = sum(weights)
    x = x_start
    for i, (w, h, d, col) in enumerate(sizes):
        x += free * weights[i] / total + 0.003
        sc.add("%s_book%d" % (shelf_name, i), "cube", col, [x + w / 2, y + h / 2, z_back + d / 2], [w, h, d])
        x += w
    return len(sizes)


# --------------------------------------------------------------------------
# Scenes
# --------------------------------------------------------------------------

def living_room():
    sc = Scene("living-room", "Living room: sofa, coffee table, shelves, TV, floor lamp")
    W, D, H = 5.6, 4.6, 2.7
    w2, d2 = W / 2, D / 2
    light_fixture(sc)
    sc.bsdf("Wall", type="lambert", albedo=[0.78, 0.75, 0.70])
    sc.bsdf("Ceiling", type="lambert", albedo=0.82)
    sc.bsdf("WindowFrame", type="lambert", albedo=0.9)
    sc.bsdf("OakFloor", type="lambert", albedo=sc.texture("textures/oak_floor.png",
            tex_wood_planks(W, D, 100, (0.72, 0.52, 0.33), seed=11)))
    sc.bsdf("SofaFabric", type="lambert", albedo=[0.22, 0.30, 0.40])
    sc.bsdf("CushionMustard", type="lambert", albedo=[0.75, 0.55, 0.12])
    sc.bsdf("CushionCream", type="lambert", albedo=[0.80, 0.76, 0.66])
    sc.bsdf("Walnut", type="rough_plastic", albedo=[0.30, 0.18, 0.10], ior=1.5, distribution="ggx", roughness=0.25)
    sc.bsdf("WhiteLacquer", type="rough_plastic", albedo=[0.85, 0.85, 0.83], ior=1.5, distribution="ggx", roughness=0.12)
    sc.bsdf("BlackGloss", type="rough_plastic", albedo=0.02, ior=1.5, distribution="ggx", roughness=0.05)
    sc.bsdf("Brass", type="rough_conductor", material="Au", distribution="ggx", roughness=0.25)
    sc.bsdf("Copper", type="rough_conductor", material="Cu", distribution="ggx", roughness=0.15)
    sc.bsdf("LampShade", type="lambert", albedo=[0.85, 0.80, 0.68])
    sc.bsdf("TealCeramic", type="rough_plastic", albedo=[0.05, 0.35, 0.38], ior=1.5, distribution="ggx", roughness=0.08)
    sc.bsdf("Terracotta", type="lambert", albedo=[0.62, 0.32, 0.20])
    sc.bsdf("Leaves", type="lambert", albedo=[0.12, 0.32, 0.10])
    sc.bsdf("Painting", type="lambert", albedo=sc.texture("textures/landscape.png", tex_landscape(384, 256, seed=5)))
    sc.bsdf("PictureFrame", type="plastic", albedo=0.08, ior=1.5)
    sc.bsdf("Rug", type="lambert", albedo={"type": "checker", "on_color": [0.70, 0.66, 0.58],
                                           "off_color": [0.38, 0.30, 0.26], "res_u": 6, "res_v": 8})
    book_cols = []
    for i, c in enumerate([(0.55, 0.12, 0.10), (0.12, 0.25, 0.45), (0.15, 0.35, 0.18), (0.80, 0.72, 0.50),
                           (0.20, 0.20, 0.22), (0.65, 0.45, 0.15)]):
        book_cols.append(sc.bsdf("Book%d" % i, type="lambert", albedo=list(c)))
    book_cols.append(sc.bsdf("BookGloss", type="rough_plastic", albedo=[0.6, 0.1, 0.3], ior=1.5,
                             distribution="ggx", roughness=0.3))

    sc.room(W, D, H, "Wall", "OakFloor", "Ceiling", ("back", -0.1, 1.6, 0.85, 2.2), frame_bsdf="WindowFrame")
    sc.ceiling_light("ceiling_light", -0.4, 0.1, 0.75, 0.75, [15, 14.2, 13], H)
    sc.environment([1.6, 1.8, 2.2])

    # sofa against the left wall, facing +x
    sc.mesh("sofa", "models/sofa.obj", m_sofa(2.1), "SofaFabric", False,
            [-w2 + 0.48, 0, 0.0], rotation=[0, yaw_facing(1, 0), 0])
    sc.add("cushion_a", "cube", "CushionMustard", [-w2 + 0.27, 0.7, -0.55], [0.12, 0.42, 0.42], [0, 0, 14])
    sc.add("cushion_b", "cube", "CushionCream", [-w2 + 0.27, 0.7, 0.6], [0.12, 0.40, 0.40], [0, 8, 12])
    # painting above the sofa (canvas mesh + frame cube)
    sc.mesh("painting", "models/painting.obj", m_picture(1.2, 0.8), "Painting", False,
            [-w2 + 0.026, 1.68, 0.0], rotation=[0, yaw_facing(1, 0), 0])
    sc.add("painting_frame", "cube", "PictureFrame", [-w2 + 0.012, 1.68, 0.0], [0.024, 0.88, 1.28])
    # rug and coffee table
    sc.add("rug", "quad", "Rug", [-1.05, 0.004, 0.0], [2.0, 1, 2.6])
    sc.mesh("coffee_table", "models/coffee_table.obj", m_table(1.1, 0.6, 0.42, leg=0.045, shelf=True), "Walnut",
            False, [-1.15, 0, 0.0], rotation=[0, 90, 0])
    sc.mesh("vase", "models/vase.obj", m_vase(), "TealCeramic", True, [-1.1, 0.42, 0.3])
    sc.mesh("bowl", "models/bowl.obj", m_bowl(0.13, 0.07), "Copper", True, [-1.2, 0.42, -0.2])
    sc.add("coffee_table_book", "cube", "Book1", [-1.0, 0.435, 0.02], [0.2, 0.03, 0.26], [0, 12, 0])
    # TV sideboard on the right wall
    sc.add("sideboard", "cube", "WhiteLacquer", [w2 - 0.24, 0.28, 0.35], [0.44, 0.5, 1.8])
    for i, z in enumerate((-0.25, 0.95)):
        sc.add("sideboard_leg%d" % i, "cube", "Walnut", [w2 - 0.24, 0.015, z], [0.36, 0.03, 0.06])
    sc.add("tv_stand", "cube", "BlackGloss", [w2 - 0.24, 0.55, 0.35], [0.2, 0.02, 0.3])
    sc.add("tv_neck", "cube", "BlackGloss", [w2 - 0.26, 0.62, 0.35], [0.04, 0.14, 0.06])
    sc.add("tv", "cube", "BlackGloss", [w2 - 0.28, 0.98, 0.35], [0.05, 0.68, 1.18])
    sc.mesh("sideboard_bowl", "models/small_bowl.obj", m_bowl(0.1, 0.05), "TealCeramic", True,
            [w2 - 0.22, 0.53, 1.05], scale=[1.0, 1.3, 1.0])
    # bookshelf on the back wall, left of the window
    shelves = [0.45, 0.85, 1.25, 1.65]
    bx, bz = -1.55, -d2 + 0.18
    sc.mesh("bookshelf", "models/bookshelf.obj", m_bookshelf(1.1, 0.34, 1.9, shelves), "Walnut", False, [bx, 0, bz])
    rng = random.Random(1234)
    for k, y in enumerate([0.08] + shelves[:3]):
        books(sc, "shelf%d" % k, rng, bx - 0.52, bx + 0.52 - (0.3 if k == 3 else 0.0), y, -d2 + 0.03, 0.32, book_cols)
    sc.add("shelf_box", "cube", "CushionCream", [bx + 0.35, 1.25 + 0.08, bz + 0.02], [0.22, 0.16, 0.24])
    sc.mesh("shelf_vase", "models/vase.obj", m_vase(), "TealCeramic", True, [bx, 1.65, bz + 0.02], scale=[0.7, 0.7, 0.7])
    # floor lamp in the back-left corner
    sc.mesh("floor_lamp", "models/floor_lamp.obj", m_floor_lamp_stand(1.52), "Brass", True, [-w2 + 0.35, 0, -1.45])
    sc.mesh("floor_lamp_shade", "models/lamp_shade.obj", m_shade(0.22, 0.15, 0.28), "LampShade", True,
            [-w2 + 0.35, 1.4, -1.45])
    sc.add("floor_lamp_bulb", "sphere", "LightFixture", [-w2 + 0.35, 1.5, -1.45], 0.045, emission=[9.0, 7.5, 5.0])
    # armchair by the window, angled towards the sofa
    sc.mesh("armchair", "models/armchair.obj", m_armchair(), "CushionMustard", False, [1.95, 0, -1.35],
            rotation=[0, yaw_facing(-1.0, 1.0), 0])
    sc.mesh("side_table", "models/side_table.obj", m_round_table(0.25, 0.55), "Walnut", True, [1.0, 0, -1.95])
    # plant in the front-right corner
    sc.mesh("plant_pot", "models/plant_pot.obj", m_pot(0.18, 0.36), "Terracotta", True, [w2 - 0.35, 0, d2 - 0.35])
    sc.add("plant_foliage_a", "sphere", "Leaves", [w2 - 0.35, 0.72, d2 - 0.35], 0.3)
    sc.add("plant_foliage_b", "sphere", "Leaves", [w2 - 0.45, 1.02, d2 - 0.28], 0.2)

    sc.set_camera([1.9, 1.55, 2.0], [-1.0, 0.75, -0.7])
    return sc


def kitchen():
    sc = Scene("kitchen", "Kitchen: counters, sink, hob, fridge, dining table with chairs")
    W, D, H = 4.6, 4.0, 2.6
    w2, d2 = W / 2, D / 2
    light_fixture(sc)
    sc.bsdf("Wall", type="lambert", albedo=[0.80, 0.80, 0.74])
    sc.bsdf("Ceiling", type="lambert", albedo=0.85)
    sc.bsdf("WindowFrame", type="lambert", albedo=[0.25, 0.27, 0.28])
    sc.bsdf("FloorTiles", type="lambert", albedo=sc.texture("textures/floor_tiles.png",
            tex_tiles(W, D, 100, 0.4, (0.75, 0.71, 0.64), (0.55, 0.50, 0.44), (0.30, 0.28, 0.26), seed=21)))
    sc.bsdf("Backsplash", type="lambert", albedo=sc.texture("textures/backsplash.png",
            tex_subway(3.5, 0.56, 160, 0.15, 0.075, (0.85, 0.88, 0.88), (0.55, 0.55, 0.52), seed=22)))
    sc.bsdf("CabinetGreen", type="rough_plastic", albedo=[0.22, 0.36, 0.30], ior=1.5, distribution="ggx", roughness=0.3)
    sc.bsdf("CabinetWhite", type="lambert", albedo=[0.84, 0.84, 0.80])
    sc.bsdf("Granite", type="rough_plastic", albedo=[0.07, 0.07, 0.08], ior=1.5, distribution="ggx", roughness=0.08)
    sc.bsdf("Steel", type="rough_conductor", material="Cr", distribution="ggx", roughness=0.22)
    sc.bsdf("BrushedAl", type="rough_conductor", material="Al", distribution="ggx", roughness=0.35)
    sc.bsdf("Copper", type="rough_conductor", material="Cu", distribution="ggx", roughness=0.18)
    sc.bsdf("HobGlass", type="rough_plastic", albedo=0.01, ior=1.5, distribution="ggx", roughness=0.03)
    sc.bsdf("Burner", type="lambert", albedo=[0.05, 0.05, 0.05])
    sc.bsdf("Oak", type="rough_plastic", albedo=[0.55, 0.38, 0.22], ior=1.5, distribution="ggx", roughness=0.35)
    sc.bsdf("ChairPaint", type="lambert", albedo=[0.12, 0.12, 0.13])
    sc.bsdf("Ceramic", type="plastic", albedo=[0.90, 0.88, 0.84], ior=1.5)
    sc.bsdf("Glass", type="dielectric", ior=1.5)
    sc.bsdf("Orange", type="rough_plastic", albedo=[0.80, 0.35, 0.05], ior=1.5, distribution="ggx", roughness=0.3)
    sc.bsdf("Apple", type="rough_plastic", albedo=[0.55, 0.05, 0.05], ior=1.5, distribution="ggx", roughness=0.2)
    sc.bsdf("Lime", type="rough_plastic", albedo=[0.30, 0.55, 0.08], ior=1.5, distribution="ggx", roughness=0.3)
    sc.bsdf("Placemat", type="lambert", albedo={"type": "checker", "on_color": [0.75, 0.2, 0.15],
                                                "off_color": [0.85, 0.8, 0.7], "res_u": 10, "res_v": 10})
    sc.bsdf("CuttingBoard", type="lambert", albedo=sc.texture("textures/cutting_board.png",
            tex_endgrain_board(128, 192, seed=23)))
    sc.bsdf("JarRed", type="plastic", albedo=[0.6, 0.12, 0.1], ior=1.5)
    sc.bsdf("JarBlue", type="plastic", albedo=[0.12, 0.25, 0.55], ior=1.5)
    sc.bsdf("ClockFace", type="lambert", albedo={"type": "checker", "on_color": [0.9, 0.9, 0.88],
                                                 "off_color": [0.75, 0.75, 0.72], "res_u": 12, "res_v": 1})

    sc.room(W, D, H, "Wall", "FloorTiles", "Ceiling", ("left", -1.1, 0.5, 0.95, 2.15), frame_bsdf="WindowFrame")
    sc.ceiling_light("ceiling_light", -0.4, -0.6, 0.9, 0.5, [17, 17, 16.5], H)
    sc.environment([1.7, 1.85, 2.1])

    # base units along the back wall
    cx0, cx1 = -w2 + 0.01, 1.15
    depth, ch = 0.6, 0.86
    ccx = (cx0 + cx1) / 2
    cz = -d2 + depth / 2 + 0.01
    sc.mesh("base_cabinets", "models/base_cabinets.obj", m_cabinets(cx1 - cx0, depth, ch, 6), "CabinetGreen", False,
            [ccx, 0, cz])
    sc.add("countertop", "cube", "Granite", [ccx, ch + 0.02, cz + 0.02], [cx1 - cx0, 0.04, depth + 0.04])
    top = ch + 0.04
    # backsplash (textured quad) and wall units
    sc.add("backsplash", "quad", "Backsplash", [ccx, top + 0.28, -d2 + 0.004], [cx1 - cx0, 1, 0.56], [90, 0, 0])
    ux0, ux1 = -w2 + 0.01, 0.2
    sc.mesh("upper_cabinets", "models/upper_cabinets.obj", m_cabinets(ux1 - ux0, 0.34, 0.72, 4, plinth=0.0),
            "CabinetWhite", False, [(ux0 + ux1) / 2, top + 0.56, -d2 + 0.18])
    # pre-transformed handles (world space mesh)
    handle_pos = []
    dw = (cx1 - cx0) / 6
    for i in range(6):
        handle_pos.append((cx0 + dw * (i + 0.5), ch - 0.1, -d2 + depth + 0.025))
    uw = (ux1 - ux0) / 4
    for i in range(4):
        handle_pos.append((ux0 + uw * (i + 0.5), top + 0.56 + 0.1, -d2 + 0.35 + 0.025))
    sc.mesh("cabinet_handles", "models/handles.obj", m_handles(handle_pos, False), "Steel", False)
    # sink + faucet, hob with burners
    sx = -1.1
    sc.mesh("sink", "models/sink.obj", m_sink(0.55, 0.42, 0.1), "Steel", False, [sx, top, cz + 0.02])
    sc.mesh("faucet", "models/faucet.obj", m_faucet(), "Steel", False, [sx, top, -d2 + 0.08])
    hx = 0.45
    sc.add("hob", "cube", "HobGlass", [hx, top + 0.004, cz + 0.02], [0.6, 0.008, 0.5])
    for i, (ox, oz, r) in enumerate([(-0.15, -0.12, 0.09), (0.15, -0.12, 0.07), (-0.15, 0.12, 0.07), (0.15, 0.12, 0.1)]):
        sc.add("burner%d" % i, "disk", "Burner", [hx + ox, top + 0.0085, cz + 0.02 + oz], [r, 1, r])
    sc.mesh("cutting_board", "models/cutting_board.obj", m_board(0.3, 0.42, 0.025), "CuttingBoard", False,
            [-0.4, top, cz + 0.05], rotation=[0, 8, 0])
    sc.mesh("counter_bottle", "models/bottle.obj", m_bottle(), "Glass", True, [-1.75, top, -d2 + 0.15])
    # fridge
    sc.add("fridge", "cube", "BrushedAl", [1.72, 0.95, -d2 + 0.37], [0.82, 1.9, 0.72])
    sc.add("fridge_door_gap", "cube", "Burner", [1.72, 1.3, -d2 + 0.735], [0.8, 0.01, 0.01])
    sc.add("fridge_handle", "cube", "Steel", [1.38, 1.05, -d2 + 0.76], [0.025, 0.45, 0.03])
    # wall shelf with jars on the right wall
    sc.add("spice_shelf", "cube", "Oak", [w2 - 0.13, 1.5, 0.6], [0.26, 0.03, 1.2])
    for i, (z, mat, s) in enumerate([(0.2, "JarRed", 1.0), (0.42, "JarBlue", 1.25), (0.66, "Glass", 0.9), (0.9, "JarRed", 1.1)]):
        sc.mesh("jar%d" % i, "models/jar.obj", m_jar(), mat, True, [w2 - 0.13, 1.515, z], scale=[1.0, s, 1.0])
    sc.add("clock", "disk", "ClockFace", [w2 - 0.008, 1.95, -0.7], [0.16, 1, 0.16], [0, 0, 90])
    sc.add("clock_rim", "disk", "Copper", [w2 - 0.004, 1.95, -0.7], [0.18, 1, 0.18], [0, 0, 90])
    sc.mesh("bin", "models/bin.obj", m_bin(0.14, 0.42), "BrushedAl", True, [w2 - 0.25, 0, -0.8])
    # dining table with three chairs
    tx, tz = 0.1, 0.7
    sc.mesh("dining_table", "models/dining_table.obj", m_round_table(0.55, 0.75), "Oak", True, [tx, 0, tz])
    chair = m_chair()
    for i, ang in enumerate((200.0, 320.0, 80.0)):
        a = math.radians(ang)
        px, pz = tx + 0.62 * math.cos(a), tz + 0.62 * math.sin(a)
        sc.mesh("chair%d" % i, "models/chair.obj", chair, "ChairPaint", False, [px, 0, pz],
                rotation=[0, yaw_facing(tx - px, tz - pz), 0])
    sc.add("placemat0", "disk", "Placemat", [tx - 0.25, 0.752, tz - 0.12], [0.15, 1, 0.15])
    sc.add("placemat1", "disk", "Placemat", [tx + 0.3, 0.752, tz - 0.15], [0.15, 1, 0.15])
    sc.mesh("fruit_bowl", "models/fruit_bowl.obj", m_bowl(0.16, 0.08), "Ceramic", True, [tx, 0.75, tz + 0.12])
    for i, (ox, oz, r, mat) in enumerate([(-0.04, 0.02, 0.045, "Orange"), (0.05, 0.03, 0.042, "Apple"),
                                           (0.0, -0.06, 0.04, "Lime")]):
        sc.add("fruit%d" % i, "sphere", mat, [tx + ox, 0.75 + 0.01 + r, tz + 0.12 + oz], r)
    sc.mesh("glass", "models/tumbler.obj", m_tumbler(), "Glass", True, [tx + 0.3, 0.752, tz - 0.05])
    sc.mesh("mug", "models/mug.obj", m_mug(), "Ceramic", True, [tx - 0.28, 0.752, tz + 0.05], rotation=[0, 30, 0])
    # pendant lamp above the table
    sc.add("pendant_cord", "cube", "Burner", [tx, H - 0.35, tz], [0.008, 0.7, 0.008])
    sc.mesh("pendant_shade", "models/pendant_shade.obj", m_dome_shade(0.2), "Copper", True,
            [tx, H - 0.9, tz])
    sc.add("pendant_bulb", "sphere", "LightFixture", [tx, H - 0.86, tz], 0.04, emission=[12.0, 10.0, 7.0])

    sc.set_camera([1.65, 1.6, 1.75], [-0.7, 0.85, -1.0])
    return sc


def study():
    sc = Scene("study", "Study: desk under the window, office chair, bookcase, reading corner")
    W, D, H = 4.2, 4.8, 2.6
    w2, d2 = W / 2, D / 2
    light_fixture(sc)
    sc.bsdf("Wall", type="lambert", albedo=[0.62, 0.70, 0.62])
    sc.bsdf("Ceiling", type="lambert", albedo=0.85)
    sc.bsdf("WindowFrame", type="lambert", albedo=0.88)
    sc.bsdf("WalnutFloor", type="lambert", albedo=sc.texture("textures/walnut_floor.png",
            tex_wood_planks(W, D, 96, (0.45, 0.30, 0.19), seed=31, plank_w=0.12)))
    sc.bsdf("Rug", type="lambert", albedo=sc.texture("textures/rug.png", tex_rug(256, 384, seed=32)))
    sc.bsdf("Painting", type="lambert", albedo=sc.texture("textures/abstract.png", tex_mondrian(256, 320, seed=33)))
    sc.bsdf("DeskWood", type="rough_plastic", albedo=[0.50, 0.33, 0.18], ior=1.5, distribution="ggx", roughness=0.2)
    sc.bsdf("DarkWood", type="lambert", albedo=[0.22, 0.13, 0.08])
    sc.bsdf("ChairBlack", type="rough_plastic", albedo=0.03, ior=1.5, distribution="ggx", roughness=0.35)
    sc.bsdf("Leather", type="rough_plastic", albedo=[0.35, 0.15, 0.07], ior=1.5, distribution="ggx", roughness=0.4)
    sc.bsdf("Monitor", type="rough_plastic", albedo=0.02, ior=1.5, distribution="ggx", roughness=0.1)
    sc.bsdf("Chrome", type="rough_conductor", material="Cr", distribution="ggx", roughness=0.08)
    sc.bsdf("Brass", type="rough_conductor", material="Au", distribution="ggx", roughness=0.3)
    sc.bsdf("LampRed", type="rough_plastic", albedo=[0.6, 0.05, 0.04], ior=1.5, distribution="ggx", roughness=0.15)
    sc.bsdf("Cardboard", type="lambert", albedo=[0.55, 0.42, 0.27])
    sc.bsdf("Globe", type="rough_plastic", albedo=[0.15, 0.35, 0.55], ior=1.5, distribution="ggx", roughness=0.1)
    sc.bsdf("Cabinet", type="rough_conductor", material="Al", distribution="ggx", roughness=0.45)
    sc.bsdf("Mug", type="plastic", albedo=[0.85, 0.85, 0.8], ior=1.5)
    sc.bsdf("Keyboard", type="lambert", albedo=[0.15, 0.15, 0.16])
    sc.bsdf("Paper", type="lambert", albedo=0.9)
    sc.bsdf("Leaves", type="lambert", albedo=[0.10, 0.30, 0.12])
    sc.bsdf("Pot", type="plastic", albedo=[0.85, 0.85, 0.82], ior=1.5)
    sc.bsdf("Screen", type="lambert", albedo=0.05)
    book_cols = []
    for i, c in enumerate([(0.45, 0.08, 0.08), (0.10, 0.18, 0.40), (0.10, 0.30, 0.15), (0.75, 0.68, 0.48),
                           (0.15, 0.15, 0.17), (0.55, 0.35, 0.10), (0.40, 0.40, 0.45)]):
        book_cols.append(sc.bsdf("Book%d" % i, type="lambert", albedo=list(c)))

    sc.room(W, D, H, "Wall", "WalnutFloor", "Ceiling", ("right", -1.2, 0.4, 0.9, 2.1), frame_bsdf="WindowFrame")
    sc.ceiling_light("ceiling_light", 0.0, 0.2, 0.7, 0.7, [18, 17.5, 16.5], H)
    sc.environment([1.8, 2.0, 2.4])

    # desk under the window, user side facing -x
    dx, dz = w2 - 0.38, -0.4
    sc.mesh("desk", "models/desk.obj", m_desk(1.5, 0.72, 0.75), "DeskWood", False, [dx, 0, dz],
            rotation=[0, yaw_facing(-1, 0), 0])
    top = 0.75
    sc.add("monitor_base", "cube", "Chrome", [w2 - 0.22, top + 0.006, dz], [0.18, 0.012, 0.22])
    sc.add("monitor_neck", "cube", "Chrome", [w2 - 0.24, top + 0.16, dz], [0.03, 0.3, 0.05])
    sc.add("monitor", "cube", "Monitor", [w2 - 0.27, top + 0.36, dz], [0.03, 0.36, 0.6])
    sc.add("monitor_screen", "quad", "Screen", [w2 - 0.2865, top + 0.36, dz], [0.33, 1, 0.57], [0, 0, 90],
           emission=[0.9, 1.0, 1.15])
    sc.add("keyboard", "cube", "Keyboard", [w2 - 0.55, top + 0.01, dz], [0.15, 0.02, 0.44])
    sc.add("papers", "cube", "Paper", [w2 - 0.5, top + 0.006, dz + 0.5], [0.22, 0.012, 0.3], [0, 15, 0])
    sc.mesh("mug", "models/mug.obj", m_mug(), "Mug", True, [w2 - 0.35, top, dz - 0.38], rotation=[0, 120, 0])
    # desk lamp: body, shade, bulb
    lx, lz = w2 - 0.3, dz - 0.58
    sc.mesh("desk_lamp", "models/desk_lamp.obj", m_desk_lamp_body(), "Chrome", False, [lx, top, lz],
            rotation=[0, yaw_facing(-1, 0.3), 0])
    sc.mesh("desk_lamp_shade", "models/desk_lamp_shade.obj", m_shade(0.075, 0.035, 0.1), "LampRed", True,
            [lx - 0.19, top + 0.40, lz + 0.057])
    sc.add("desk_lamp_bulb", "sphere", "LightFixture", [lx - 0.19, top + 0.45, lz + 0.057], 0.025,
           emission=[14.0, 12.0, 8.0])
    # office chair pulled up to the desk
    sc.mesh("office_chair", "models/office_chair.obj", m_office_chair(), "ChairBlack", False, [w2 - 1.15, 0, dz + 0.05],
            rotation=[0, yaw_facing(1, 0.15), 0])
    # bookcase against the back wall
    shelves = [0.42, 0.8, 1.18, 1.56, 1.94]
    bx, bz = -0.75, -d2 + 0.18
    sc.mesh("bookcase", "models/bookcase.obj", m_bookshelf(1.5, 0.34, 2.2, shelves), "DarkWood", False, [bx, 0, bz])
    rng = random.Random(4321)
    for k, y in enumerate([0.08] + shelves[:4]):
        books(sc, "shelf%d" % k, rng, bx - 0.72, bx + 0.72 - (0.45 if k == 4 else 0.0), y, -d2 + 0.03, 0.32, book_cols)
    sc.add("globe", "sphere", "Globe", [bx + 0.52, 1.56 + 0.2 + 0.13, bz], 0.13)
    sc.mesh("globe_stand", "models/globe_stand.obj", m_globe_stand(), "Brass", True, [bx + 0.52, 1.56, bz])
    # filing cabinet in the back-right corner with a plant on it
    sc.add("filing_cabinet", "cube", "Cabinet", [w2 - 0.3, 0.36, -d2 + 0.3], [0.46, 0.72, 0.55])
    for i in range(3):
        sc.add("filing_drawer%d" % i, "cube", "Chrome", [w2 - 0.3, 0.14 + 0.23 * i, -d2 + 0.58], [0.15, 0.02, 0.015])
    sc.mesh("plant_pot", "models/plant_pot.obj", m_pot(0.09, 0.16), "Pot", True, [w2 - 0.3, 0.72, -d2 + 0.3])
    sc.add("plant_foliage", "sphere", "Leaves", [w2 - 0.3, 1.02, -d2 + 0.3], 0.16)
    # reading corner: armchair, floor lamp, rug, painting
    sc.add("rug", "quad", "Rug", [-0.6, 0.004, 0.7], [1.6, 1, 2.4])
    sc.mesh("armchair", "models/armchair.obj", m_armchair(), "Leather", False, [-w2 + 0.64, 0, 1.2],
            rotation=[0, yaw_facing(1.0, -0.6), 0])
    sc.mesh("side_table", "models/side_table.obj", m_table(0.45, 0.45, 0.5, leg=0.04), "DeskWood", False,
            [-w2 + 0.4, 0, 0.35], rotation=[0, 90, 0])
    sc.add("side_table_book", "cube", "Book2", [-w2 + 0.4, 0.515, 0.35], [0.18, 0.03, 0.25], [0, -20, 0])
    sc.mesh("floor_lamp", "models/floor_lamp.obj", m_floor_lamp_stand(1.45), "Brass", True, [-w2 + 0.3, 0, d2 - 0.3])
    sc.mesh("floor_lamp_shade", "models/lamp_shade.obj", m_shade(0.2, 0.14, 0.26), "Paper", True,
            [-w2 + 0.3, 1.34, d2 - 0.3])
    sc.add("floor_lamp_bulb", "sphere", "LightFixture", [-w2 + 0.3, 1.43, d2 - 0.3], 0.04, emission=[9.0, 7.5, 5.0])
    sc.mesh("painting", "models/painting.obj", m_picture(0.72, 0.9), "Painting", False, [-w2 + 0.026, 1.55, -0.4],
            rotation=[0, yaw_facing(1, 0), 0])
    sc.add("painting_frame", "cube", "DarkWood", [-w2 + 0.012, 1.55, -0.4], [0.024, 0.98, 0.8])
    # boxes stacked in the front-right corner
    sc.add("box0", "cube", "Cardboard", [w2 - 0.35, 0.2, d2 - 0.4], [0.5, 0.4, 0.45])
    sc.add("box1", "cube", "Cardboard", [w2 - 0.38, 0.55, d2 - 0.42], [0.4, 0.3, 0.36], [0, 17, 0])
    sc.add("box2", "cube", "Cardboard", [w2 - 0.8, 0.15, d2 - 0.3], [0.3, 0.3, 0.3], [0, -25, 0])
    sc.mesh("bin", "models/bin.obj", m_bin(0.13, 0.33), "ChairBlack", True, [w2 - 0.3, 0, 0.65])

    sc.set_camera([-1.55, 1.6, 2.1], [0.9, 0.8, -0.9])
    return sc


BUILDERS = {"living-room": living_room, "kitchen": kitchen, "study": study}


# --------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------

def generate(root, verbose=False):
    summary = []
    ok = True
    for name in SCENE_NAMES:
        sc = BUILDERS[name]()
        target = os.path.join(root, name)
        if os.path.isdir(target):
            shutil.rmtree(target)
        sc.write(root)
        if verbose:
            print("%s:" % name)
        problems = sc.check(verbose)
        for p in problems:
            print("  WARNING %s: %s" % (name, p), file=sys.stderr)
            ok = False
        summary.append((name, len(sc.prims), sc.triangle_count(), len(sc.bsdfs), len(sc.meshes), len(sc.textures)))
    return summary, ok


def compare_trees(a, b):
    diffs = []
    for name in SCENE_NAMES:
        fa = set()
        fb = set()
        for base, acc in ((os.path.join(a, name), fa), (os.path.join(b, name), fb)):
            for dirpath, _, files in os.walk(base):
                for f in files:
                    acc.add(os.path.relpath(os.path.join(dirpath, f), base))
        for rel in sorted(fa ^ fb):
            diffs.append("%s/%s: present only in one tree" % (name, rel))
        for rel in sorted(fa & fb):
            with open(os.path.join(a, name, rel), "rb") as f:
                da = f.read()
            with open(os.path.join(b, name, rel), "rb") as f:
                db = f.read()
            if rel.endswith(".png") and da != db:
                # zlib builds may compress differently: compare the pixels
                try:
                    same = png_pixels(da) == png_pixels(db)
                except Exception:
                    same = False
            else:
                same = da == db
            if not same:
                diffs.append("%s/%s differs" % (name, rel))
    return diffs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="regenerate into a temporary folder and compare")
    ap.add_argument("--stats", action="store_true", help="print per-primitive world bounds")
    ap.add_argument("--out", default=HERE, help="output root (default: this script's folder)")
    args = ap.parse_args(argv)
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            summary, ok = generate(tmp, args.stats)
            diffs = compare_trees(tmp, args.out)
        for d in diffs:
            print("stale: " + d, file=sys.stderr)
        if diffs:
            print("scenes are out of date: run python3 scenes/generate.py", file=sys.stderr)
            return 1
        print("scenes up to date")
        return 0 if ok else 1
    summary, ok = generate(args.out, args.stats)
    for name, prims, tris, bsdfs, meshes, textures in summary:
        print("%-12s %3d primitives %6d triangles %3d bsdfs %3d meshes %2d textures"
              % (name, prims, tris, bsdfs, meshes, textures))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
