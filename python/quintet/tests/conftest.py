"""Shared fixtures: a real dataset made by the quintet binary, and an analytic item with exact
geometry (a textured tilted plane and a sky, seen by a camera that moves and turns).

The tests import the installed package (scripts/test.sh installs ./python into the test venv and
runs pytest with the source tree off sys.path); run them by hand the same way, or with
PYTHONPATH=python for a quick check of the source.
"""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

NO_ID = 4294967295


@pytest.fixture(scope="session")
def real_root(tmp_path_factory) -> Path:
    """`quintet generate --variants 1 --resolution 64x40 --spp 4`: three samples (kitchen,
    living-room train, study eval) rendered by Mitsuba, about a minute; made once per session."""
    binary = os.environ.get("QUINTET_BIN")
    if not binary:
        pytest.skip("set QUINTET_BIN to a built quintet binary to test on a generated dataset")
    out = tmp_path_factory.mktemp("generated") / "data"
    cmd = [binary, "generate", "--variants", "1", "--resolution", "64x40", "--spp", "4", "--out", str(out)]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, f"{' '.join(cmd)} failed:\n{result.stderr[-3000:]}"
    return out


# ---------------------------------------------------------------------------------------------
# The analytic item

AW, AH = 48, 32
FX = 40.0
PLANE_N = np.array([0.15, -0.25, -1.0])  # world plane n . X = PLANE_C, facing the cameras
PLANE_C = -5.0
PLANE_TOP = 1.1  # the plane exists where world y < PLANE_TOP; above it is the sky


def _rotation_y(degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def analytic_cameras(frames, size=(AW, AH)):
    """(intrinsics (F, 3, 3), world_to_camera (F, 4, 4)) of a camera that slides right and down
    and turns about y as time goes on; world = camera 2's frame up to that motion."""
    intrinsics, w2c = [], []
    for k in frames:
        t = (k - 2) / 4
        rot = _rotation_y(6.0 * t)
        pos = np.array([0.6 * t, 0.15 * t, 0.1 * t])
        m = np.eye(4)
        m[:3, :3] = rot
        m[:3, 3] = -rot @ pos
        w2c.append(m)
        sx, sy = size[0] / AW, size[1] / AH  # other sizes: the same view, pixels scaled
        intrinsics.append([[FX * sx, 0.0, (AW / 2 + 0.3) * sx], [0.0, FX * 1.05 * sy, (AH / 2 - 0.2) * sy],
                           [0.0, 0.0, 1.0]])
    return np.array(intrinsics), np.array(w2c)


def _trace(intrinsics, w2c, u, v):
    """For continuous pixel coordinates (u, v) of one camera: the world hit point (…, 3), whether
    it is on the plane, camera z, and the world ray direction."""
    d_cam = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(intrinsics).T
    rot, trans = w2c[:3, :3], w2c[:3, 3]
    origin = -rot.T @ trans
    d_world = d_cam @ rot  # rot.T @ d for each ray
    s = (PLANE_C - PLANE_N @ origin) / (d_world @ PLANE_N)
    point = origin + s[..., None] * d_world
    hit = (s > 0) & (point[..., 1] < PLANE_TOP)
    depth = s  # d_cam has z = 1, so the ray parameter is camera z
    return point, hit, depth, d_world


def _project(intrinsics, w2c, point):
    cam = point @ w2c[:3, :3].T + w2c[:3, 3]
    pix = cam @ intrinsics.T
    return pix[..., 0] / pix[..., 2], pix[..., 1] / pix[..., 2], cam[..., 2]


def _project_direction(intrinsics, w2c, direction):
    cam = direction @ w2c[:3, :3].T
    pix = cam @ intrinsics.T
    return pix[..., 0] / pix[..., 2], pix[..., 1] / pix[..., 2], cam[..., 2]


def _surface_colour(point):
    x, y = point[..., 0], point[..., 1]
    return np.stack([0.5 + 0.3 * np.sin(2.1 * x) * np.cos(1.7 * y), 0.4 + 0.2 * np.cos(1.3 * x + 0.8 * y),
                     0.3 + 0.25 * np.sin(0.9 * y - 0.5 * x)], -1)


def _sky_colour(direction):
    d = direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    return np.stack([0.2 + 0.1 * d[..., 0], 0.3 + 0.2 * d[..., 1], np.full(d.shape[:-1], 0.9)], -1)


def _surface_class(point):
    """A class code painted on the plane in bands, so that it moves with the surface: 1 opaque,
    2 specular, 3 transmissive, 4 emissive."""
    return (1 + np.floor(1.3 * point[..., 0] + 0.7 * point[..., 1]) % 4).astype(np.uint32)


def make_analytic_item(frames=(0, 1, 2, 3, 4), size=(AW, AH)) -> dict:
    """An item laid out as QuintupletDataset gives it (keys color, noisy, albedo, normal, depth,
    depth_valid, id, surface_class, every flow_K_to_J / visible_K_to_J / reliable_K_to_J),
    computed from the scene above: flows are exact projections, visibility is in-frame and not
    occluded (the sky is never in front of the plane, and the plane does not hide itself), colour
    is view independent. surface_class is 0 (environment) on the sky and bands of the other codes
    on the plane; reliable_K_to_J is the contract's classes (environment, opaque, emissive) less
    a pattern of pixels that differs from pair to pair (standing in for moving shadows), so that
    a transform that moved it unlike frame K's pixels, or took another pair's, shows."""
    frames = tuple(frames)
    intrinsics, w2c = analytic_cameras(frames, size)
    width, height = size
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float64)
    u, v = xx + 0.5, yy + 0.5
    item = {"sample": "analytic-0000", "frames": np.array(frames, dtype=np.int64),
            "time": np.array([k / 4 for k in frames], dtype=np.float32),
            "intrinsics": intrinsics.astype(np.float32), "world_to_camera": w2c.astype(np.float32)}
    per_frame = {key: [] for key in ("color", "noisy", "albedo", "normal", "depth", "depth_valid", "id",
                                     "surface_class")}
    traced = []
    normal = PLANE_N / np.linalg.norm(PLANE_N)
    for f in range(len(frames)):
        point, hit, depth, d_world = _trace(intrinsics[f], w2c[f], u, v)
        traced.append((point, hit, d_world))
        colour = np.where(hit[..., None], _surface_colour(point), _sky_colour(d_world))
        per_frame["color"].append(colour)
        per_frame["noisy"].append(colour + 0.01 * np.sin(37 * u + 11 * v)[..., None])
        per_frame["albedo"].append(np.where(hit[..., None], 0.8 * _surface_colour(point), 0.0))
        per_frame["normal"].append(np.where(hit[..., None], normal, 0.0))
        per_frame["depth"].append(np.where(hit, depth, 0.0))
        per_frame["depth_valid"].append(hit)
        per_frame["id"].append(np.where(hit, 0, NO_ID).astype(np.uint32))
        per_frame["surface_class"].append(np.where(hit, _surface_class(point), 0).astype(np.uint32))
    for key, values in per_frame.items():
        dtype = {"depth_valid": bool, "id": np.uint32, "surface_class": np.uint32}.get(key, np.float32)
        item[key] = np.stack(values).astype(dtype)
    for a, k in enumerate(frames):
        point, hit, d_world = traced[a]
        for b, j in enumerate(frames):
            if j == k:
                continue
            su, sv, sz = _project(intrinsics[b], w2c[b], point)
            du, dv, dz = _project_direction(intrinsics[b], w2c[b], d_world)
            tu, tv = np.where(hit, su, du), np.where(hit, sv, dv)
            inside = (tu >= 0) & (tu < width) & (tv >= 0) & (tv < height) & np.where(hit, sz > 0, dz > 0)
            # Not occluded: frame J's own ray through the target sees the same kind of thing
            # (plane or sky); a plane point never hides another plane point.
            _, hit_j, _, _ = _trace(intrinsics[b], w2c[b], tu, tv)
            item[f"flow_{k}_to_{j}"] = np.stack([tu - u, tv - v], -1).astype(np.float32)
            item[f"visible_{k}_to_{j}"] = inside & (hit_j == hit)
            carried = np.isin(item["surface_class"][a], [0, 1, 4])
            item[f"reliable_{k}_to_{j}"] = carried & ((xx + 2 * yy + k + 3 * j) % 5 != 0)
    return item


@pytest.fixture
def analytic_item() -> dict:
    return make_analytic_item()


@pytest.fixture(name="make_analytic_item")
def make_analytic_item_fixture():
    """make_analytic_item itself, for tests that want other frames (test modules cannot import
    conftest under --import-mode=importlib)."""
    return make_analytic_item
