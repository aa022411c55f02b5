"""Issue 21, glass in the Cornell box: both boxes stand on the floor, their bottom faces coplanar
with it, and a ray inside a transmissive box that reaches its bottom meets two surfaces at the
same distance. Which one a renderer's floating point picks decides whether the floor under the
glass is inside the glass (lit, and it traps light) or whether the ray leaves through the bottom
and escapes under the floor (black). This script measures that choice on both sides.

  glass_ties.py tungsten SCENE.json
      Tungsten's choice, modelled in float32 from its sources (88ea020: Mat4f::rotYXZ and
      JsonPtr::get(Mat4f), Quad/Cube::prepareForRender and ::intersect; with the scene BVH every
      primitive is Embree user geometry). Quad::intersect rejects only t > farT, Cube::intersect
      needs t < farT, so the floor wins when t_floor <= t_cube, exact ties included. Rays start
      on the box's other faces (where Tungsten's rays inside a box start) and head down.
  glass_ties.py mitsuba DICT.json
      Mitsuba's choice: the same kind of rays through scene.ray_intersect (llvm_ad_rgb).
  glass_ties.py render DICT.json REF.exr SPP SEED (--shift DY | --floor-wins P_FIRST P_SECOND)
      Renders DICT.json (llvm_ad_rgb) and prints the mean radiance per channel against REF.exr
      and the PSNR (4x4 downsample, sRGB clamped), as tests/tungsten_references.rs does.
      --shift moves the boxes up by DY (negative: into the floor, where the floor always wins).
      --floor-wins replaces each box by six rectangles, the bottom one just above the floor with
      blendbsdf(P: the floor's BSDF, as met from inside; 1 - P: the box's BSDF with what it
      transmits lost): a per-ray coin flip with the given floor-wins fraction.

DICT.json: `cargo run --release --example mitsuba_dict -- SCENE.json llvm_ad_rgb 256 256`. The
Mitsuba modes need the worker's venv python (~/.cache/quintet/venv-*/bin/python) and, for
llvm_ad_rgb, DRJIT_LIBLLVM_PATH (e.g. /usr/lib/x86_64-linux-gnu/libLLVM-19.so).
"""

import json
import sys
from pathlib import Path

import numpy as np

F32 = np.float32


def tungsten_matrix(t):
    """JsonPtr::get(Mat4f) in float32: axes scaled, then rotated by rotYXZ; columns and position."""
    axes = [np.eye(3, dtype=F32)[i] for i in range(3)]
    if "scale" in t:
        axes = [a * F32(s) for a, s in zip(axes, t["scale"])]
    if "rotation" in t:
        r = (np.array(t["rotation"], F32) * F32(np.pi)) / F32(180.0)
        c, s = np.cos(r).astype(F32), np.sin(r).astype(F32)
        rot = np.array(
            [
                [c[1] * c[2] - s[1] * s[0] * s[2], -c[1] * s[2] - s[1] * s[0] * c[2], -s[1] * c[0]],
                [c[0] * s[2], c[0] * c[2], -s[0]],
                [s[1] * c[2] + c[1] * s[0] * s[2], -s[1] * s[2] + c[1] * s[0] * c[2], c[1] * c[0]],
            ],
            F32,
        )
        axes = [np.array([(rot[i, 0] * a[0] + rot[i, 1] * a[1]) + rot[i, 2] * a[2] for i in range(3)], F32) for a in axes]
    return np.stack(axes, 1).astype(F32), np.array(t.get("position", [0, 0, 0]), F32)


def dot3(m, v):
    """Rows of m (3x3) against each row of v, summed left to right as Tungsten's Vec3f does."""
    return np.stack([(m[i, 0] * v[:, 0] + m[i, 1] * v[:, 1]) + m[i, 2] * v[:, 2] for i in range(3)], 1).astype(F32)


def rays_from_faces(rng, n, rot, scale, pos, bottom_axis, bottom_sign):
    """Float32 rays starting on the box's faces other than its bottom, heading down into the box."""
    local = rng.uniform(-1, 1, (n, 3))
    faces = [(a, s) for a in range(3) for s in (1, -1) if (a, s) != (bottom_axis, bottom_sign)]
    which = rng.integers(0, len(faces), n)
    axis = np.array([faces[i][0] for i in which])
    sign = np.array([faces[i][1] for i in which])
    local[np.arange(n), axis] = sign
    origin = ((local.astype(F32) * scale) @ rot.T + pos).astype(F32)
    normal = np.zeros((n, 3))
    normal[np.arange(n), axis] = sign
    normal = normal @ rot.T
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[:, 1] = -np.abs(d[:, 1])
    outward = (d * normal).sum(1)
    d -= 2 * np.maximum(outward, 0)[:, None] * normal
    d[:, 1] = -np.abs(d[:, 1])
    return origin, d.astype(F32)


def bottom_of(rot):
    """The cube-local axis and sign whose face looks down."""
    axis = int(np.argmax(np.abs(rot[1])))
    return axis, -1 if rot[1, axis] > 0 else 1


def tungsten(scene_file, n=400000):
    scene = json.load(open(scene_file))
    prims = scene["primitives"]
    floor = next(p for p in prims if p["type"] == "quad")
    a, p = tungsten_matrix(floor["transform"])
    e0, e1 = a[:, 0].copy(), a[:, 2].copy()
    base = ((p - e0 * F32(0.5)).astype(F32) - e1 * F32(0.5)).astype(F32)
    normal = np.cross(e1, e0).astype(F32)
    normal = (normal / np.sqrt(F32(normal @ normal))).astype(F32)
    rng = np.random.default_rng(2)
    for box in (p for p in prims if p["type"] == "cube"):
        a, pos = tungsten_matrix(box["transform"])
        length = np.sqrt((a * a).sum(0)).astype(F32)
        scale = (length * F32(0.5)).astype(F32)
        rot = (a / length).astype(F32)
        axis, sign = bottom_of(rot)
        o, d = rays_from_faces(rng, n, rot, scale, pos, axis, sign)
        n_dot_w = (d[:, 0] * normal[0] + d[:, 1] * normal[1]) + d[:, 2] * normal[2]
        to_base = (base - o).astype(F32)
        t_floor = (((to_base[:, 0] * normal[0] + to_base[:, 1] * normal[1]) + to_base[:, 2] * normal[2]) / n_dot_w).astype(F32)
        local_o = dot3(rot.T, (o - pos).astype(F32))
        inv_d = (F32(1.0) / dot3(rot.T, d)).astype(F32)
        t_far = np.where(inv_d >= 0, (scale - local_o) * inv_d, (-scale - local_o) * inv_d).astype(F32)
        leaves_by_bottom = (t_far.argmin(1) == axis) & (t_far.min(1) > 5e-4)
        t_cube = t_far.min(1)[leaves_by_bottom]
        t_f = t_floor[leaves_by_bottom]
        print(
            f"{box['bsdf']}: Tungsten, of {leaves_by_bottom.sum()} rays reaching the bottom: floor wins "
            f"{np.mean(t_f <= t_cube):.3f} (exact ties {np.mean(t_f == t_cube):.3f})"
        )


def boxes(d):
    return [k for k, v in d.items() if isinstance(v, dict) and v.get("type") == "cube"]


def floor_key(d):
    return next(k for k, v in d.items() if isinstance(v, dict) and v.get("type") == "rectangle")


def mitsuba_scene(mi, d):
    def convert(v, k=None):
        if isinstance(v, dict):
            return {kk: convert(vv, kk) for kk, vv in v.items()}
        if k == "to_world" and isinstance(v, list):
            return mi.ScalarTransform4f(v)
        return v

    return mi.load_dict(convert(d), optimize=False)


def mitsuba(dict_file, n=400000):
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    d = json.load(open(dict_file))
    scene = mitsuba_scene(mi, d)
    shapes = {s.id(): s for s in scene.shapes()}
    rng = np.random.default_rng(2)
    for key in boxes(d):
        m = np.array(d[key]["to_world"])
        length = np.linalg.norm(m[:3, :3], axis=0)
        rot = m[:3, :3] / length
        axis, sign = bottom_of(rot)
        o, v = rays_from_faces(rng, n, rot.astype(F32), length.astype(F32), m[:3, 3].astype(F32), axis, sign)
        o = o + 1e-4 * v  # off the face the ray starts on, as spawn_ray would
        ray = mi.Ray3f(mi.Point3f(*[mi.Float(o[:, i]) for i in range(3)]), mi.Vector3f(*[mi.Float(v[:, i]) for i in range(3)]))
        si = scene.ray_intersect(ray)
        at_bottom = np.abs(np.asarray(si.p.y)) < 1e-3
        on_floor = np.asarray(si.shape == mi.ShapePtr(shapes[floor_key(d)]))
        print(f"{key}: Mitsuba, of {at_bottom.sum()} rays reaching the bottom: floor wins {on_floor[at_bottom].mean():.3f}")


def rotation(axis, degrees):
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    m = np.eye(4)
    if axis == "x":
        m[1:3, 1:3] = [[c, -s], [s, c]]
    else:
        m[0, 0], m[0, 2], m[2, 0], m[2, 2] = c, s, -s, c
    return m


def translation(v):
    m = np.eye(4)
    m[:3, 3] = v
    return m


# Mitsuba's rectangle ([-1, 1]², normal +z) onto each face of its cube ([-1, 1]³).
FACES = {
    (2, 1): np.eye(4),
    (2, -1): rotation("x", 180),
    (0, 1): rotation("y", 90),
    (0, -1): rotation("y", -90),
    (1, 1): rotation("x", -90),
    (1, -1): rotation("x", 90),
}


def with_floor_wins(d, fractions, lift=1e-5):
    floor_bsdf = d[floor_key(d)]["bsdf"]
    for key, fraction in zip(boxes(d), fractions):
        box = d.pop(key)
        m = np.array(box["to_world"])
        glass = box["bsdf"]
        axis, sign = bottom_of(m[:3, :3] / np.linalg.norm(m[:3, :3], axis=0))
        for (a, s), face in FACES.items():
            offset = np.zeros(3)
            offset[a] = s
            to_world = m @ translation(offset) @ face
            bsdf = glass
            if (a, s) == (axis, sign):
                to_world = translation([0, lift, 0]) @ to_world
                if glass["type"] == "mask":
                    opacity = glass["opacity"]["value"][0]
                    albedo = glass["bsdf"]["bsdf"]["reflectance"]["value"]
                    lost = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [opacity * c for c in albedo]}}}
                else:
                    lost = dict(glass, specular_transmittance={"type": "rgb", "value": [0, 0, 0]})
                bsdf = {"type": "blendbsdf", "weight": fraction, "bsdf_0": lost, "bsdf_1": floor_bsdf}
            d[f"{key}_{a}{s:+d}"] = {"type": "rectangle", "to_world": to_world.tolist(), "bsdf": bsdf}


def render(dict_file, reference, spp, seed, options):
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    d = json.load(open(dict_file))
    if options[0] == "--shift":
        for key in boxes(d):
            d[key]["to_world"][1][3] += float(options[1])
    elif options[0] == "--floor-wins":
        with_floor_wins(d, [float(x) for x in options[1:3]])
    d["sensor"]["sampler"] = {"type": "independent", "sample_count": spp}
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "python" / "quintet_worker"))
    import tungsten_bsdfs

    tungsten_bsdfs.register()
    image = np.asarray(mi.render(mitsuba_scene(mi, d), spp=spp, seed=seed), dtype=np.float64)[:, :, :3]
    ref = np.asarray(mi.Bitmap(reference), dtype=np.float64)[:, :, :3]

    def srgb(x):
        x = np.clip(x, 0, 1)
        return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)

    def down(x):
        h, w = x.shape[:2]
        return x.reshape(h // 4, 4, w // 4, 4, 3).mean((1, 3))

    psnr = -10 * np.log10(((srgb(down(image)) - srgb(down(ref))) ** 2).mean())
    ratio = image.mean((0, 1)) / ref.mean((0, 1))
    print(f"{' '.join(options)}: spp {spp} seed {seed}: mean / reference {ratio[0]:.3f}, {ratio[1]:.3f}, {ratio[2]:.3f}; {psnr:.2f} dB")


if __name__ == "__main__":
    mode, rest = sys.argv[1], sys.argv[2:]
    if mode == "tungsten":
        tungsten(rest[0])
    elif mode == "mitsuba":
        mitsuba(rest[0])
    elif mode == "render":
        render(rest[0], rest[1], int(rest[2]), int(rest[3]), rest[4:])
    else:
        sys.exit(__doc__)
