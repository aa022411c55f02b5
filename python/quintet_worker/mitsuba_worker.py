"""quintet's Mitsuba 3 worker: a long-lived process that renders jobs sent by the Rust side.

Protocol (one JSON object per line):
  start-up   -> {"ready": true, "variant": ..., "mitsuba": ...}
  job        <- {"job": N, "scene": <load_dict dictionary>, "primitive_of_shape": {key: id},
                 "class_of_shape": {key: surface class code},
                 "camera": {"position": [x, y, z], "forward": [x, y, z]},
                 "color": {"spp": S, "seed": K, "halves": null or [K0, K1]} or null,
                 "aux": true|false,
                 "denoise": {"quality": "high", "keep_noisy": false, "clean_guides": true} or null,
                 "out_dir": DIR}
  denoising  <- {"job": N, "denoise_images": {"width": W, "height": H, "count": C,
                 "quality": "high", "clean_guides": true}, "out_dir": DIR}
  reply      -> {"job": N, "ok": true, "seconds": {...}, "cpu_seconds": ...}
                or {"job": N, "ok": false, "error": ...}

Buffers are written to DIR as raw little-endian arrays, row 0 at the top:
  color.f32 (H*W*3), albedo.f32 (H*W*3), normal.f32 (H*W*3), depth.f32 (H*W), id.u32 (H*W),
  class.u32 (H*W, the hit shape's surface class, 0 = environment where none), and noisy.f32
  (H*W*3, the colour before denoising) when asked to keep it. With "halves" the colour is two
  independent renders of S spp each (seeds K0 and K1), written as half_0.f32 and half_1.f32
  (H*W*3 each) with their filtered denoising guides guides_0.f32 and guides_1.f32 (H*W*6:
  albedo, normal): what the Rust side accumulates when it renders a frame to a target error.
A denoising job denoises the C images input_I.f32 (H*W*3) guided by guides_I.f32 (H*W*6) that
the Rust side wrote into DIR, into denoised_I.f32.
Denoising (Intel Open Image Denoise through `pyoidn`) is guided by albedo and normal filtered
like the colour: the Rust side wraps the integrator of a job that denoises in Mitsuba's `aov`
integrator, so the rendered image carries them as its last six channels (the pixel-centre
auxiliary buffers are aliased at edges, and OIDN copies that aliasing into the colour).

The worker decides nothing: the job says what to render. It only turns `to_world`/`to_uv`
matrices into Mitsuba transforms, and computes the auxiliary buffers from the first hit of
the ray through each pixel centre (no reconstruction filter), as the data contract requires.
Depth is measured from the camera position along its forward axis (not Mitsuba's ray
distance, which starts at the near clip plane).
"""

import os
import sys
import time

NO_ID = 0xFFFFFFFF
ENVIRONMENT = 0  # the surface class where the ray hits nothing


def to_mitsuba(mi, value, key=None):
    """Turns the JSON dictionary into what `mi.load_dict` takes."""
    if isinstance(value, dict):
        return {k: to_mitsuba(mi, v, k) for k, v in value.items()}
    if key in ("to_world", "to_uv") and isinstance(value, list):
        return mi.ScalarTransform4f(value) if len(value) == 4 else mi.ScalarTransform3f(value)
    return value


def pixel_centre_rays(mi, dr, sensor, width, height):
    """One ray per pixel through its centre, through the lens centre."""
    index = dr.arange(mi.UInt32, width * height)
    x = mi.Float(index % width) + 0.5
    y = mi.Float(index // width) + 0.5
    film_position = mi.Point2f(x / width, y / height)
    ray, _ = sensor.sample_ray(0.0, 0.5, film_position, mi.Point2f(0.5, 0.5))
    return ray


def auxiliary_vectorized(mi, dr, np, scene, shape_ids, shape_classes, camera, width, height):
    sensor = scene.sensors()[0]
    position = mi.Point3f(*camera["position"])
    forward = mi.Vector3f(*camera["forward"])
    ray = pixel_centre_rays(mi, dr, sensor, width, height)
    si = scene.ray_intersect(ray)
    hit = si.is_valid()
    depth = dr.select(hit, dr.dot(si.p - position, forward), dr.inf)
    normal = dr.select(hit, si.sh_frame.n, 0.0)
    albedo = dr.select(hit, si.bsdf(ray).eval_diffuse_reflectance(si, hit), 0.0)
    ids = dr.full(mi.UInt32, NO_ID, width * height)
    classes = dr.full(mi.UInt32, ENVIRONMENT, width * height)
    for shape in scene.shapes():
        key = shape.id()
        if key in shape_ids:
            this = hit & (si.shape == mi.ShapePtr(shape))
            ids = dr.select(this, shape_ids[key], ids)
            classes = dr.select(this, shape_classes[key], classes)
    return (
        np.asarray(albedo, dtype=np.float32).T.copy(),
        np.asarray(normal, dtype=np.float32).T.copy(),
        np.asarray(depth, dtype=np.float32),
        np.asarray(ids, dtype=np.uint32),
        np.asarray(classes, dtype=np.uint32),
    )


def auxiliary_scalar(mi, dr, np, scene, shape_ids, shape_classes, camera, width, height):
    """The same as `auxiliary_vectorized`, one ray at a time (scalar variants)."""
    sensor = scene.sensors()[0]
    position = np.array(camera["position"], np.float64)
    forward = np.array(camera["forward"], np.float64)
    ids_of = {}
    for shape in scene.shapes():
        if shape.id() in shape_ids:
            ids_of[shape.id()] = shape_ids[shape.id()]
    albedo = np.zeros((height * width, 3), np.float32)
    normal = np.zeros((height * width, 3), np.float32)
    depth = np.full(height * width, np.inf, np.float32)
    ids = np.full(height * width, NO_ID, np.uint32)
    classes = np.full(height * width, ENVIRONMENT, np.uint32)
    for i in range(width * height):
        film_position = mi.Point2f(((i % width) + 0.5) / width, ((i // width) + 0.5) / height)
        ray, _ = sensor.sample_ray(0.0, 0.5, film_position, mi.Point2f(0.5, 0.5))
        si = scene.ray_intersect(ray)
        if not si.is_valid():
            continue
        depth[i] = np.dot(np.array(si.p, np.float64) - position, forward)
        normal[i] = np.array(si.sh_frame.n)
        albedo[i] = np.array(si.bsdf(ray).eval_diffuse_reflectance(si))
        ids[i] = ids_of.get(si.shape.id(), NO_ID)
        classes[i] = shape_classes.get(si.shape.id(), ENVIRONMENT)
    return albedo, normal, depth, ids, classes


def oidn(np, pixels, guides, quality, clean_guides):
    """OIDN on linear `pixels` (H, W, 3) guided by `guides` (H, W, 6: albedo, normal)."""
    import pyoidn

    clean = pyoidn.denoise(
        np.nan_to_num(pixels, nan=0.0, posinf=65504.0, neginf=0.0).clip(0.0, None),
        np.clip(np.nan_to_num(guides[:, :, :3]), 0.0, 1.0),
        np.nan_to_num(guides[:, :, 3:]),
        hdr=True,
        clean_aux=clean_guides,
        quality=quality,
    )
    return np.asarray(clean, dtype=np.float32)


def denoise_images(np, job):
    """A denoising job: the images the Rust side wrote into `out_dir`, each denoised."""
    spec = job["denoise_images"]
    width, height, out_dir = spec["width"], spec["height"], job["out_dir"]

    def read(name, channels):
        values = np.fromfile(os.path.join(out_dir, name), dtype=np.float32)
        return values.reshape(height, width, channels)

    start = time.perf_counter()
    for i in range(spec["count"]):
        clean = oidn(np, read(f"input_{i}.f32", 3), read(f"guides_{i}.f32", 6), spec["quality"], spec["clean_guides"])
        clean.tofile(os.path.join(out_dir, f"denoised_{i}.f32"))
    return {"seconds": {"load": 0.0, "denoise": time.perf_counter() - start}, "width": width, "height": height}


def render(mi, dr, np, job):
    seconds = {}
    start = time.perf_counter()
    scene = mi.load_dict(to_mitsuba(mi, job["scene"]), optimize=False)
    seconds["load"] = time.perf_counter() - start
    non_finite = 0
    film = scene.sensors()[0].film()
    width, height = film.size()
    out_dir = job["out_dir"]
    color = job.get("color")
    if color is not None and color.get("halves") is not None:
        start = time.perf_counter()
        for half, seed in enumerate(color["halves"]):
            channels = np.asarray(mi.render(scene, spp=color["spp"], seed=seed), dtype=np.float32)
            pixels = np.ascontiguousarray(channels[:, :, :3])
            non_finite += int(np.count_nonzero(~np.isfinite(pixels).all(axis=2)))
            pixels.tofile(os.path.join(out_dir, f"half_{half}.f32"))
            np.ascontiguousarray(channels[:, :, -6:]).tofile(os.path.join(out_dir, f"guides_{half}.f32"))
        seconds["color"] = time.perf_counter() - start
    elif color is not None:
        start = time.perf_counter()
        image = mi.render(scene, spp=color["spp"], seed=color["seed"])
        channels = np.asarray(image, dtype=np.float32)
        pixels = np.ascontiguousarray(channels[:, :, :3])
        seconds["color"] = time.perf_counter() - start
        non_finite = int(np.count_nonzero(~np.isfinite(pixels).all(axis=2)))
        pixels.tofile(os.path.join(out_dir, "color.f32"))
    if job.get("aux"):
        start = time.perf_counter()
        compute = auxiliary_scalar if mi.variant().startswith("scalar") else auxiliary_vectorized
        albedo, normal, depth, ids, classes = compute(
            mi, dr, np, scene, job["primitive_of_shape"], job["class_of_shape"], job["camera"], width, height
        )
        seconds["aux"] = time.perf_counter() - start
        albedo.tofile(os.path.join(out_dir, "albedo.f32"))
        normal.tofile(os.path.join(out_dir, "normal.f32"))
        depth.tofile(os.path.join(out_dir, "depth.f32"))
        ids.tofile(os.path.join(out_dir, "id.u32"))
        classes.tofile(os.path.join(out_dir, "class.u32"))
        denoise = job.get("denoise")
        if denoise is not None and color is not None and color.get("halves") is None:
            start = time.perf_counter()
            clean = oidn(np, pixels, channels[:, :, -6:], denoise["quality"], denoise["clean_guides"])
            seconds["denoise"] = time.perf_counter() - start
            if denoise.get("keep_noisy"):
                pixels.tofile(os.path.join(out_dir, "noisy.f32"))
            clean.tofile(os.path.join(out_dir, "color.f32"))
    return {
        "seconds": seconds,
        "width": width,
        "height": height,
        "non_finite_pixels": non_finite,
    }


def main():
    from job_loop import claim_protocol, serve

    variant = sys.argv[1]
    # Anything Mitsuba, Dr.Jit or numpy prints (on fd 1 too) must not corrupt the replies.
    protocol = claim_protocol()

    import drjit as dr
    import mitsuba as mi
    import numpy as np

    mi.set_variant(variant)
    import difftrans
    import tungsten_bsdfs  # both define their plugins for the variant just set

    difftrans.register(mi, dr)
    tungsten_bsdfs.register()
    hello = {"ready": True, "variant": variant, "mitsuba": mi.__version__}

    def answer(job):
        return denoise_images(np, job) if "denoise_images" in job else render(mi, dr, np, job)

    serve(protocol, hello, answer)


if __name__ == "__main__":
    main()
