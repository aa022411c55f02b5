"""Property tests of quintet.transforms: after every transform and compositions of them the
geometry is still true.

Two kinds of data:
- an analytic item (conftest.make_analytic_item): a textured tilted plane under a sky, a camera
  that moves and turns; flows, visibility, depth, normals and cameras are exact, so warping
  frame K by flow_K_to_J leaves only bilinear-interpolation residue;
- a real dataset rendered by the binary (conftest.real_root: 64x40, 4 spp, Mitsuba), where the
  residue also holds shading, noise and anti-aliased edges.

The checks, for each transform T:
- warp: the mean |frame_K(p) - frame_J(p + flow_K_to_J(p))| over visible pixels, after T, is
  within a tolerance of the same before T (the tolerances are argued where they are set);
- reprojection: p, depth, intrinsics and world_to_camera of frame K, projected by frame J's
  camera, land at p + flow_K_to_J(p) on static surfaces, after T as before;
- labels and masks: surface_class and reliable_K_to_J are, pixel for pixel, those of the pixel
  (and frame pair) each pixel came from, as a probe in ``id`` traces it;
- identities: flips twice, time reversal twice, the full-window crop, and jitter on the
  non-colour buffers.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from quintet import transforms as T
from quintet.dataset import NO_ID, QuintupletDataset



# ---------------------------------------------------------------------------------------------
# Measurements


def bilinear(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """image (H, W[, C]) at continuous index coordinates (pixel centres at integers), clamped."""
    h, w = image.shape[:2]
    x = np.clip(x, 0, w - 1)
    y = np.clip(y, 0, h - 1)
    x0 = np.clip(np.floor(x).astype(int), 0, max(w - 2, 0))
    y0 = np.clip(np.floor(y).astype(int), 0, max(h - 2, 0))
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = x - x0, y - y0
    if image.ndim == 3:
        fx, fy = fx[..., None], fy[..., None]
    top = image[y0, x0] * (1 - fx) + image[y0, x1] * fx
    bottom = image[y1, x0] * (1 - fx) + image[y1, x1] * fx
    return top * (1 - fy) + bottom * fy


def pairs(item):
    return [(int(k), int(j)) for k in item["frames"] for j in item["frames"] if k != j]


def warp_error_maps(item, key="color"):
    """{(K, J): (H, W) |frame_K(p) - frame_J(p + flow)|, mean over channels, NaN where not visible
    (or where the target is within half a pixel of frame J's border)."""
    index = {int(k): f for f, k in enumerate(item["frames"])}
    h, w = item[key].shape[1:3]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    maps = {}
    for k, j in pairs(item):
        flow = item[f"flow_{k}_to_{j}"].astype(np.float64)
        tx, ty = xx + flow[..., 0], yy + flow[..., 1]
        warped = bilinear(item[key][index[j]].astype(np.float64), tx, ty)
        error = np.abs(item[key][index[k]] - warped).mean(-1)
        # Only targets whose four bilinear neighbours are all in frame J count (no clamping).
        inside = (tx >= 0) & (tx <= w - 1) & (ty >= 0) & (ty <= h - 1)
        maps[(k, j)] = np.where(item[f"visible_{k}_to_{j}"] & inside, error, np.nan)
    return maps


def warp_error(item, key="color"):
    """The mean of warp_error_maps over every pair's visible pixels."""
    values = np.concatenate([m[np.isfinite(m)] for m in warp_error_maps(item, key).values()])
    return float(values.mean())


def reprojection_error(item, static=None):
    """The largest |project_J(backproject_K(p, depth)) - (p + flow_K_to_J(p))| in pixels over the
    surface pixels of every pair (where ``static`` (F, H, W), if given, is True)."""
    index = {int(k): f for f, k in enumerate(item["frames"])}
    h, w = item["depth"].shape[1:3]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    pix = np.stack([xx + 0.5, yy + 0.5, np.ones_like(xx)], -1)
    worst = 0.0
    for k, j in pairs(item):
        a, b = index[k], index[j]
        mask = item["depth_valid"][a] if static is None else item["depth_valid"][a] & static[a]
        intr = item["intrinsics"].astype(np.float64)
        w2c = item["world_to_camera"].astype(np.float64)
        cam = (pix @ np.linalg.inv(intr[a]).T) * item["depth"][a][..., None]
        world = (cam - w2c[a][:3, 3]) @ np.linalg.inv(w2c[a][:3, :3]).T
        cam_j = world @ w2c[b][:3, :3].T + w2c[b][:3, 3]
        proj = cam_j @ intr[b].T
        target = proj[..., :2] / proj[..., 2:]
        flow = item[f"flow_{k}_to_{j}"].astype(np.float64)
        error = np.linalg.norm(target - pix[..., :2] - flow, axis=-1)
        if mask.any():
            worst = max(worst, float(error[mask].max()))
    return worst


def flow_gradient(item):
    """The 99th percentile over every pair of |flow(p) - flow(neighbour)| (either component)
    between neighbouring surface pixels: how fast flow changes per pixel, in px/px."""
    index = {int(k): f for f, k in enumerate(item["frames"])}
    values = []
    for k, j in pairs(item):
        flow, valid = item[f"flow_{k}_to_{j}"], item["depth_valid"][index[k]]
        values.append(np.abs(np.diff(flow, axis=1)).max(-1)[valid[:, 1:] & valid[:, :-1]])
        values.append(np.abs(np.diff(flow, axis=0)).max(-1)[valid[1:] & valid[:-1]])
    return float(np.percentile(np.concatenate(values), 99))


def resize_reprojection_tolerance(before, after):
    """Resizing takes depth and flow of a new pixel p' from the nearest source pixel c, whose
    centre lies up to half a source pixel (0.5 s new pixels, s the size ratio) from p' on each
    axis. Reprojecting p' at c's depth lands where c's point does, moved by (J - I)(p' - s c),
    J the frame-to-frame map at fixed depth, whose departure from I is of the order of the flow's
    own gradient G (px/px, the same in old and new pixels): so sqrt(2) G 0.5 s per axis, both
    axes adding, sqrt(2) G s in all."""
    w0, h0 = before["depth"].shape[2], before["depth"].shape[1]
    w1, h1 = after["depth"].shape[2], after["depth"].shape[1]
    scale = max(w1 / w0, h1 / h0, 1.0)
    return np.sqrt(2) * flow_gradient(before) * scale


# ---------------------------------------------------------------------------------------------
# The transforms under test: name -> factory(seed) -> transform. Compositions included.


def _composed(*factories):
    return lambda seed: T.Compose([f(None) for f in factories], seed=seed)


TRANSFORMS = {
    "crop": lambda seed: T.RandomCrop(36, 24, seed=seed),
    "hflip": lambda seed: T.HorizontalFlip(p=1.0, seed=seed),
    "vflip": lambda seed: T.VerticalFlip(p=1.0, seed=seed),
    "reverse": lambda seed: T.TimeReversal(p=1.0, seed=seed),
    "resize_down": lambda seed: T.Resize(36, 24),
    "resize_up": lambda seed: T.Resize(72, 48),
    "resize_random": lambda seed: T.Resize(scale=(0.6, 1.4), seed=seed),
    "jitter": lambda seed: T.ColorJitter(0.3, 0.3, 0.3, 0.3, seed=seed),
    "crop+hflip": _composed(lambda s: T.RandomCrop(40, 28), lambda s: T.HorizontalFlip(p=1.0)),
    "reverse+vflip+crop": _composed(lambda s: T.TimeReversal(p=1.0), lambda s: T.VerticalFlip(p=1.0),
                                    lambda s: T.RandomCrop(32, 20)),
    "resize+hflip+reverse+jitter": _composed(lambda s: T.Resize(scale=(0.7, 1.3)), lambda s: T.HorizontalFlip(p=1.0),
                                             lambda s: T.TimeReversal(p=1.0), lambda s: T.ColorJitter()),
    "all_random": _composed(lambda s: T.TimeReversal(), lambda s: T.HorizontalFlip(), lambda s: T.VerticalFlip(),
                            lambda s: T.Resize(scale=(0.75, 1.25)), lambda s: T.RandomCrop(32, 20),
                            lambda s: T.ColorJitter()),
}
SEEDS = (0, 1, 2)
HAS_JITTER = {"jitter", "resize+hflip+reverse+jitter", "all_random"}
HAS_RESIZE = {"resize_down", "resize_up", "resize_random", "resize+hflip+reverse+jitter", "all_random"}


# ---------------------------------------------------------------------------------------------
# The analytic item


def test_the_analytic_item_is_exact(analytic_item):
    """The baseline the property tests compare with: reprojection to float precision, warp
    residue small (bilinear interpolation of a smooth texture, plus plane/sky edges)."""
    assert reprojection_error(analytic_item) < 2e-3
    assert warp_error(analytic_item, "albedo") < 0.01
    assert warp_error(analytic_item, "color") < 0.01
    visible = np.mean([analytic_item[f"visible_{k}_to_{j}"].mean() for k, j in pairs(analytic_item)])
    assert 0.5 < visible < 1.0  # some pixels leave the frame or are hidden: visibility matters


def probe(item):
    """The item with ``id`` replaced by (frame position, pixel) codes: transforms move ids as
    whole pixels (nearest), so after a transform the probe's ids say where each pixel came from."""
    f, h, w = item["id"].shape
    return {**item, "id": np.arange(f * h * w, dtype=np.uint32).reshape(f, h, w)}


def matched_before(item, before_maps, probed):
    """For each pair of the transformed item: the before-transform warp residue of the pixel
    (and frame pair) that each of its pixels came from, per the probe."""
    h, w = item["id"].shape[1:]
    frames = [int(k) for k in item["frames"]]
    index = {k: a for a, k in enumerate(probed["frames"])}
    matched = {}
    for k, j in pairs(probed):
        codes = probed["id"][index[k]].astype(np.int64)
        source_k = frames[int(codes.flat[0]) // (h * w)]
        source_j = frames[int(probed["id"][index[j]].flat[0]) // (h * w)]
        matched[(k, j)] = before_maps[(source_k, source_j)].reshape(-1)[codes % (h * w)].reshape(codes.shape)
    return matched


def assert_moved_with_the_pixels(item, out, probed):
    """``surface_class`` and every ``reliable_K_to_J`` of ``out`` are exactly those of the pixel
    each of its pixels came from (per ``probed``, the same transform run on ``probe(item)``):
    moved as the pixels of their frame K, never blended, never recomputed. Keys the item lacks (a
    dataset written before them) are checked to stay absent."""
    for key in ("surface_class",) + tuple(f"reliable_{k}_to_{j}" for k, j in pairs(item)):
        assert (key in out) == (key in item), key
    if "surface_class" in item:
        assert out["surface_class"].dtype == np.uint32
        codes = probed["id"].astype(np.int64)
        np.testing.assert_array_equal(out["surface_class"], item["surface_class"].reshape(-1)[codes])
    reliable = {(k, j): item[f"reliable_{k}_to_{j}"] for k, j in pairs(item) if f"reliable_{k}_to_{j}" in item}
    if reliable:
        for (k, j), want in matched_before(item, reliable, probed).items():
            assert out[f"reliable_{k}_to_{j}"].dtype == bool
            np.testing.assert_array_equal(out[f"reliable_{k}_to_{j}"], want, err_msg=f"reliable_{k}_to_{j}")


def assert_geometry_kept(item, name, seed, static=None):
    """The property: after TRANSFORMS[name](seed), warping still matches and cameras still
    reproject, as well as before.

    Warp residue is compared pixel by pixel with the residue, before, of the pixel it came from
    (a probe run of the same transform, seeded alike, says which), because residue differs
    from pixel to pixel (edges, shading) and a crop keeping a busier window must not look like
    a loss. Transforms that move whole pixels (crops, flips, time reversal) must keep each
    pixel's residue to float rounding (1e-5). Resizing resamples (colour filtered, the rest
    nearest), which changes the residue itself at edges (a nearest-sampled edge is a staircase
    that bilinear warping smears): on the mean, at most 3x before + 0.005 (measured worst: 2.5x
    at a 1.5x upscale of the analytic item's plane/sky edge). A flow that was not scaled, or
    scaled the wrong way, moves targets by whole pixels and gives residues an order of magnitude
    above that. Colour jitter rescales colour differences, so with it only albedo is compared
    (the jitter leaves albedo bit-identical)."""
    out = TRANSFORMS[name](seed)(item)
    probed = TRANSFORMS[name](seed)(probe(item))
    np.testing.assert_array_equal(probed["albedo"], out["albedo"])  # the probe drew the same
    assert_moved_with_the_pixels(item, out, probed)
    # Reprojection: float precision for whole-pixel moves, plus the nearest-offset bound for resizing.
    before_static = None if static is None else static(item)
    after_static = None if static is None else static(out)
    tol = resize_reprojection_tolerance(item, out) if name in HAS_RESIZE else 2e-3
    assert reprojection_error(out, after_static) <= reprojection_error(item, before_static) + tol
    for key in ("albedo",) if name in HAS_JITTER else ("color", "albedo"):
        after_maps = warp_error_maps(out, key)
        matched = matched_before(item, warp_error_maps(item, key), probed)
        seen = np.concatenate([np.isfinite(after_maps[p]).reshape(-1) for p in after_maps])
        after = np.concatenate([after_maps[p].reshape(-1) for p in after_maps])[seen]
        reference = np.concatenate([matched[p].reshape(-1) for p in after_maps])[seen]
        if name in HAS_RESIZE:
            reference = reference[np.isfinite(reference)]  # nearest may take a neighbour's visibility
            assert after.mean() <= 3 * reference.mean() + 0.005, (key, after.mean(), reference.mean())
        else:
            assert np.isfinite(reference).all(), "a pixel became visible"
            np.testing.assert_allclose(after, reference, atol=1e-5, err_msg=key)
    for key in ("color", "albedo", "normal", "depth"):
        assert np.isfinite(out[key]).all(), key
    assert out["depth"][~out["depth_valid"]].max(initial=0) == 0
    assert (out["id"][~out["depth_valid"]] == NO_ID).all()
    norms = np.linalg.norm(out["normal"][out["depth_valid"]], axis=-1)
    np.testing.assert_allclose(norms, 1.0, atol=2e-3)
    return out


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", sorted(TRANSFORMS))
def test_analytic_geometry_survives(name, seed, analytic_item):
    assert_geometry_kept(analytic_item, name, seed)


@pytest.mark.parametrize("name", sorted(TRANSFORMS))
def test_an_item_without_the_newer_channels_transforms_without_them(name, analytic_item):
    """Items of datasets written before surface_class and flow_to_J.reliable lack those keys:
    every transform works on them and adds none."""
    older = {k: v for k, v in analytic_item.items() if k != "surface_class" and not k.startswith("reliable_")}
    out = TRANSFORMS[name](0)(older)
    assert "surface_class" not in out and not [k for k in out if k.startswith("reliable_")]
    assert_moved_with_the_pixels(older, out, TRANSFORMS[name](0)(probe(older)))


@pytest.mark.parametrize("size", [(36, 24), (72, 48), (29, 19)])
def test_resize_matches_rendering_at_the_new_size(size, analytic_item, make_analytic_item):
    """The analytic scene rendered directly at the new size, with the intrinsics resize computes,
    has the flows resize gives, to the nearest-sampling bound, on pixels both see the plane."""
    out = T.resize(analytic_item, *size)
    direct = make_analytic_item(size=size)
    np.testing.assert_allclose(out["intrinsics"], direct["intrinsics"], rtol=1e-6)
    both = out["depth_valid"] & direct["depth_valid"]
    bound = resize_reprojection_tolerance(analytic_item, out)
    for k, j in pairs(out):
        diff = np.linalg.norm(out[f"flow_{k}_to_{j}"] - direct[f"flow_{k}_to_{j}"], axis=-1)
        assert diff[both[k]].max() <= bound, (k, j, diff[both[k]].max())
    assert both.mean() > 0.9 * direct["depth_valid"].mean()


# ---------------------------------------------------------------------------------------------
# Identities and specific semantics


def assert_items_equal(a, b, atol_cameras=0.0):
    assert set(a) == set(b)
    for key in a:
        if key in ("intrinsics", "world_to_camera", "normal", "time") and atol_cameras:
            np.testing.assert_allclose(a[key], b[key], atol=atol_cameras, err_msg=key)
        elif isinstance(a[key], np.ndarray):
            assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        else:
            assert a[key] == b[key], key


@pytest.mark.parametrize("flip", [T.hflip, T.vflip])
def test_flip_twice_is_the_identity(flip, analytic_item):
    # Images and flows exactly; normals and cameras pass through a reflection matrix twice
    # (float64, stored float32), so to float32 rounding.
    assert_items_equal(flip(flip(analytic_item)), analytic_item, atol_cameras=1e-5)
    images = {k for k in analytic_item if k not in ("intrinsics", "world_to_camera", "normal", "time")}
    assert_items_equal({k: v for k, v in flip(flip(analytic_item)).items() if k in images},
                       {k: v for k, v in analytic_item.items() if k in images})


def test_time_reversal_twice_and_full_crop_are_the_identity(analytic_item):
    assert_items_equal(T.reverse_time(T.reverse_time(analytic_item)), analytic_item)
    assert_items_equal(T.crop(analytic_item, 0, 0, 48, 32), analytic_item)
    assert_items_equal(T.resize(analytic_item, 48, 32), analytic_item)


def test_jitter_touches_colour_only(analytic_item):
    out = T.ColorJitter(0.5, 0.5, 0.5, 0.5, seed=3)(analytic_item)
    for key, value in analytic_item.items():
        if key in ("color", "noisy"):
            assert out[key].dtype == value.dtype and out[key].shape == value.shape
            assert not np.array_equal(out[key], value) and np.isfinite(out[key]).all() and out[key].min() >= 0
        elif isinstance(value, np.ndarray):
            assert out[key].dtype == value.dtype and out[key].tobytes() == value.tobytes(), key
        else:
            assert out[key] == value
    assert T.jitter_colour(analytic_item)["color"].tobytes() == analytic_item["color"].tobytes()


def test_hflip_negates_u_mirrors_normals_in_camera_space_and_moves_cx(analytic_item):
    out = T.hflip(analytic_item)
    np.testing.assert_array_equal(out["flow_0_to_4"][:, ::-1, 0], -analytic_item["flow_0_to_4"][..., 0])
    np.testing.assert_array_equal(out["flow_0_to_4"][:, ::-1, 1], analytic_item["flow_0_to_4"][..., 1])
    np.testing.assert_allclose(out["intrinsics"][:, 0, 2], 48 - analytic_item["intrinsics"][:, 0, 2], atol=1e-5)
    ref = len(analytic_item["frames"]) // 2
    rot = analytic_item["world_to_camera"][ref, :3, :3].astype(np.float64)
    cam_before = analytic_item["normal"][ref] @ rot.T
    cam_after = out["normal"][ref][:, ::-1] @ out["world_to_camera"][ref, :3, :3].astype(np.float64).T
    np.testing.assert_allclose(cam_after[..., 0], -cam_before[..., 0], atol=1e-5)
    np.testing.assert_allclose(cam_after[..., 1:], cam_before[..., 1:], atol=1e-5)
    for m in out["world_to_camera"].astype(np.float64):  # cameras stay proper rotations
        np.testing.assert_allclose(np.linalg.det(m[:3, :3]), 1.0, atol=1e-5)
    np.testing.assert_array_equal(out["depth"], analytic_item["depth"][:, :, ::-1])


def test_time_reversal_remaps_flows_and_times(analytic_item, make_analytic_item):
    out = T.reverse_time(analytic_item)
    np.testing.assert_array_equal(out["frames"], analytic_item["frames"])
    np.testing.assert_array_equal(out["color"][0], analytic_item["color"][4])
    np.testing.assert_array_equal(out["flow_0_to_1"], analytic_item["flow_4_to_3"])
    np.testing.assert_array_equal(out["visible_1_to_4"], analytic_item["visible_3_to_0"])
    np.testing.assert_allclose(out["time"], [0, 0.25, 0.5, 0.75, 1.0])
    three = make_analytic_item(frames=(0, 1, 2))
    out3 = T.reverse_time(three)
    np.testing.assert_array_equal(out3["flow_0_to_2"], three["flow_2_to_0"])
    np.testing.assert_allclose(out3["time"], [0, 0.25, 0.5])


def test_crop_shifts_the_principal_point_and_clears_visibility_that_left_the_window(analytic_item):
    out = T.crop(analytic_item, 5, 3, 30, 20)
    np.testing.assert_allclose(out["intrinsics"][:, :2, 2], analytic_item["intrinsics"][:, :2, 2] - [5, 3])
    np.testing.assert_array_equal(out["flow_2_to_0"], analytic_item["flow_2_to_0"][3:23, 5:35])
    yy, xx = np.mgrid[0:20, 0:30] + 0.5
    flow = out["flow_2_to_0"]
    tx, ty = xx + flow[..., 0], yy + flow[..., 1]
    inside = (tx >= 0) & (tx < 30) & (ty >= 0) & (ty < 20)
    assert not (out["visible_2_to_0"] & ~inside).any()
    np.testing.assert_array_equal(out["visible_2_to_0"], analytic_item["visible_2_to_0"][3:23, 5:35] & inside)
    with pytest.raises(ValueError, match="not inside"):
        T.crop(analytic_item, 20, 0, 30, 20)


def test_crop_cuts_labels_and_reliability_but_clears_only_visibility(analytic_item):
    """Reliability is the pixel's own (its surface and lighting), not where its flow lands: a crop
    cuts it with the pixels and leaves it set where visibility is cleared."""
    out = T.crop(analytic_item, 5, 3, 30, 20)
    np.testing.assert_array_equal(out["surface_class"], analytic_item["surface_class"][:, 3:23, 5:35])
    for k, j in pairs(analytic_item):
        np.testing.assert_array_equal(out[f"reliable_{k}_to_{j}"], analytic_item[f"reliable_{k}_to_{j}"][3:23, 5:35])
    cleared = analytic_item["visible_2_to_0"][3:23, 5:35] & ~out["visible_2_to_0"]
    assert (cleared & out["reliable_2_to_0"]).any()  # the case where the two masks part


@pytest.mark.parametrize("flip, axis", [(T.hflip, 2), (T.vflip, 1)])
def test_flips_mirror_labels_and_reliability(flip, axis, analytic_item):
    out = flip(analytic_item)
    np.testing.assert_array_equal(out["surface_class"], np.flip(analytic_item["surface_class"], axis))
    np.testing.assert_array_equal(out["reliable_1_to_3"], np.flip(analytic_item["reliable_1_to_3"], axis - 1))


def test_time_reversal_takes_each_pairs_reliability_with_its_flow(analytic_item):
    out = T.reverse_time(analytic_item)
    np.testing.assert_array_equal(out["surface_class"], analytic_item["surface_class"][::-1])
    np.testing.assert_array_equal(out["reliable_0_to_1"], analytic_item["reliable_4_to_3"])
    np.testing.assert_array_equal(out["reliable_3_to_2"], analytic_item["reliable_1_to_2"])


@pytest.mark.parametrize("size", [(24, 16), (72, 48), (29, 19)])
def test_resize_takes_labels_and_reliability_nearest(size, analytic_item):
    """No code between two classes, no fractional mask: each new pixel has its source pixel's."""
    out = T.resize(analytic_item, *size)
    rows, cols = T._nearest_index(32, size[1]), T._nearest_index(48, size[0])
    assert out["surface_class"].shape == (5, size[1], size[0]) and out["surface_class"].dtype == np.uint32
    np.testing.assert_array_equal(out["surface_class"], analytic_item["surface_class"][:, rows][:, :, cols])
    np.testing.assert_array_equal(out["reliable_4_to_0"], analytic_item["reliable_4_to_0"][rows][:, cols])
    assert out["reliable_4_to_0"].dtype == bool
    if size == (24, 16):
        np.testing.assert_array_equal(out["surface_class"], analytic_item["surface_class"][:, 1::2, 1::2])


def test_resize_scales_flow_and_intrinsics_and_keeps_ids_nearest(analytic_item):
    out = T.resize(analytic_item, 24, 16)
    assert out["color"].shape == (5, 16, 24, 3) and out["id"].dtype == np.uint32
    np.testing.assert_allclose(out["intrinsics"][:, 0, 0], analytic_item["intrinsics"][:, 0, 0] / 2)
    np.testing.assert_array_equal(out["flow_1_to_3"], analytic_item["flow_1_to_3"][1::2, 1::2] / 2)
    np.testing.assert_array_equal(out["id"], analytic_item["id"][:, 1::2, 1::2])
    np.testing.assert_allclose(out["color"][0, 0, 0], analytic_item["color"][0, :2, :2].mean((0, 1)), rtol=1e-6)
    assert set(np.unique(out["id"])) <= set(np.unique(analytic_item["id"]))


def test_seeded_transforms_repeat_and_differ(analytic_item):
    make = TRANSFORMS["all_random"]
    a, b, c = make(5)(analytic_item), make(5)(analytic_item), make(6)(analytic_item)
    assert_items_equal(a, b)
    runs = [make(seed)(analytic_item) for seed in range(8)]
    assert len({(r["color"].shape, r["color"].tobytes()) for r in runs}) == 8
    assert a["color"].shape != c["color"].shape or not np.array_equal(a["color"], c["color"])
    generator = np.random.default_rng(1)
    assert T.RandomCrop(10, 10, seed=generator).rng is generator


def test_flip_without_cameras_but_with_normals_is_refused(analytic_item):
    del analytic_item["world_to_camera"]
    with pytest.raises(ValueError, match="world_to_camera"):
        T.hflip(analytic_item)
    del analytic_item["normal"]
    assert T.hflip(analytic_item)["color"].shape == (5, 32, 48, 3)


# ---------------------------------------------------------------------------------------------
# A real dataset rendered by the binary


REAL_KEYS = ("color", "albedo", "normal", "depth", "id", "surface_class", "flow")


@pytest.fixture(scope="module")
def real_items(real_root):
    """Every sample of the generated dataset with all five frames, and its static-surface mask."""
    data = QuintupletDataset(real_root, frames=(0, 1, 2, 3, 4), keys=REAL_KEYS)
    items = []
    for i, entry in enumerate(data.entries):
        meta = json.loads((Path(real_root) / entry["path"] / "sample.json").read_text())
        items.append((data[i], [n for n, o in enumerate(meta["objects"]) if o["moving"]]))
    return items


def static_mask(item, moving):
    return ~np.isin(item["id"], np.array(moving, dtype=np.uint32))


@pytest.mark.parametrize("name", sorted(TRANSFORMS))
def test_real_geometry_survives(name, real_items):
    """The same property on rendered samples (static surfaces only for reprojection: the
    recipe's added objects move)."""
    for item, moving in real_items:
        for seed in SEEDS:
            assert_geometry_kept(item, name, seed, static=lambda it, m=moving: static_mask(it, m))


@pytest.mark.parametrize("op", ["hflip", "vflip", "reverse", "crop"])
def test_real_warp_errors_move_with_the_pixels(op, real_items):
    """Transforms that move whole pixels move the per-pixel warp residue with them, exactly."""
    for item, _ in real_items:
        before = warp_error_maps(item)
        if op == "hflip":
            out, expect = T.hflip(item), {p: m[:, ::-1] for p, m in before.items()}
        elif op == "vflip":
            out, expect = T.vflip(item), {p: m[::-1] for p, m in before.items()}
        elif op == "reverse":
            out = T.reverse_time(item)
            expect = {(k, j): before[(4 - k, 4 - j)] for (k, j) in before}
        else:
            out = T.crop(item, 7, 5, 40, 30)
            expect = {p: m[5:35, 7:47] for p, m in before.items()}
        after = warp_error_maps(out)
        for pair, m in after.items():
            seen = np.isfinite(m)
            assert not (seen & ~np.isfinite(expect[pair])).any(), pair  # nothing became visible
            compare = seen
            if op == "crop":
                # Bilinear sampling within a pixel of the window's border reads a neighbour that
                # the crop removed (clamped instead); compare the rest.
                flow = out[f"flow_{pair[0]}_to_{pair[1]}"]
                yy, xx = np.mgrid[0:30, 0:40] + 0.5
                tx, ty = xx + flow[..., 0], yy + flow[..., 1]
                compare = seen & (tx >= 1) & (tx < 39) & (ty >= 1) & (ty < 29)
            np.testing.assert_allclose(m[compare], expect[pair][compare], atol=1e-6, err_msg=str(pair))
            if op != "crop":
                assert seen.sum() == np.isfinite(expect[pair]).sum()


def test_real_identities(real_items):
    for item, _ in real_items:
        assert_items_equal(T.hflip(T.hflip(item)), item, atol_cameras=1e-5)
        assert_items_equal(T.reverse_time(T.reverse_time(item)), item)
        assert_items_equal(T.crop(item, 0, 0, 64, 40), item)
        out = T.ColorJitter(seed=1)(item)
        for key in item:
            if key != "color" and isinstance(item[key], np.ndarray):
                assert out[key].tobytes() == item[key].tobytes(), key
