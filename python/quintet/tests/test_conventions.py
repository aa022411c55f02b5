"""docs/conventions.md's conversions applied to the generated test dataset: every surface pixel of
frame K seen in frame J is taken back to the world with sample.json's camera and depth (camera z),
moved with its object, and projected into frame J with OpenCV's camera (cv2.projectPoints, the
principal point shifted by −0.5), with Kubric's (Blender camera axes, normalised intrinsics) and
Sintel's (M, N); each must land where `flow_to_J` says. Kubric's depth (distance to the camera
centre) is checked against the camera's position. Needs $QUINTET_BIN (the `real_root` fixture) and
opencv-python-headless.
"""

import json

import cv2
import numpy as np
import pytest

from quintet.dataset import read_frame

PAIRS = [(2, 0), (2, 4), (0, 4)]
# Flow and depth are float32 in the frames: a few thousandths of a pixel at most.
ATOL_PX = 2e-3


def samples(root):
    return sorted((root / "samples").iterdir())


def camera(meta, k):
    cam = meta["frames"][k]["camera"]
    return np.array(cam["intrinsics"], dtype=np.float64), np.array(cam["world_to_camera"], dtype=np.float64)


def world_points(meta, frame, k, j):
    """Pixel indices (x, y) of frame K's surface pixels that frame J sees, their points in the
    world at frame J's time (moved with their object), and their depth."""
    depth = frame["depth"].astype(np.float64)
    ids = frame["id"]
    visible = frame["flows"][j]["visible"] > 0.5
    y, x = np.nonzero(np.isfinite(depth) & visible)
    z = depth[y, x]
    K, w2c = camera(meta, k)
    # The contract's pixel centre is (x + 0.5, y + 0.5) in the continuous coordinates of K.
    rays = np.stack([x + 0.5, y + 0.5, np.ones_like(z)], -1) @ np.linalg.inv(K).T
    cam_points = rays * z[:, None]  # depth is camera z, so the ray scaled to z = 1 times Z
    c2w = np.linalg.inv(w2c)
    world = cam_points @ c2w[:3, :3].T + c2w[:3, 3]
    names = [o["name"] for o in meta["objects"]]
    moved = world.copy()
    for i in np.unique(ids[y, x]):
        pose_k = np.array(meta["frames"][k]["object_to_world"][names[i]])
        pose_j = np.array(meta["frames"][j]["object_to_world"][names[i]])
        motion = pose_j @ np.linalg.inv(pose_k)
        sel = ids[y, x] == i
        moved[sel] = world[sel] @ motion[:3, :3].T + motion[:3, 3]
    return x, y, moved, world, z


@pytest.mark.parametrize("k,j", PAIRS)
def test_opencv_kubric_and_sintel_cameras_reproject_onto_the_flow(real_root, k, j):
    checked = 0
    for sample in samples(real_root):
        meta = json.loads((sample / "sample.json").read_text())
        width, height = meta["resolution"]
        frame = read_frame(sample / f"frame_{k}.exr")
        flow = frame["flows"][j]["flow"].astype(np.float64)
        x, y, points_j, points_k, z = world_points(meta, frame, k, j)
        assert len(x) > 100, f"{sample.name}: too few pixels of frame {k} seen in frame {j}"
        # Where the flow says: the pixel centre plus the flow, continuous coordinates of J.
        target = np.stack([x + 0.5 + flow[y, x, 0], y + 0.5 + flow[y, x, 1]], -1)
        K_j, w2c_j = camera(meta, j)

        # OpenCV: the same world_to_camera; integer coordinates are pixel centres, so cx, cy − 0.5.
        K_cv = K_j.copy()
        K_cv[0, 2] -= 0.5
        K_cv[1, 2] -= 0.5
        rvec, _ = cv2.Rodrigues(w2c_j[:3, :3])
        projected, _ = cv2.projectPoints(points_j.reshape(-1, 1, 3), rvec, w2c_j[:3, 3], K_cv, None)
        np.testing.assert_allclose(projected.reshape(-1, 2), target - 0.5, rtol=0, atol=ATOL_PX)

        # Kubric: camera x right, y up, looking down −z (Blender), matrix_world = camera to world;
        # intrinsics on a unit image, (0, 0) the top left corner; world z up.
        y_up_to_z_up = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)
        matrix_world = y_up_to_z_up @ np.linalg.inv(np.diag([1.0, -1.0, -1.0, 1.0]) @ w2c_j)
        kubric_intrinsics = np.array([[K_j[0, 0] / width, 0, -K_j[0, 2] / width],
                                      [0, -K_j[1, 1] / height, -K_j[1, 2] / height], [0, 0, -1]])
        kubric_world = points_j @ y_up_to_z_up[:3, :3].T
        homogeneous = np.concatenate([kubric_world, np.ones((len(x), 1))], -1)
        projected = (np.hstack([kubric_intrinsics, np.zeros((3, 1))]) @ np.linalg.inv(matrix_world)
                     @ homogeneous.T).T
        image = projected[:, :2] / projected[:, 2:3]  # in [0, 1]²
        np.testing.assert_allclose(image * [width, height], target, rtol=0, atol=ATOL_PX)
        # Kubric's depth is the distance to the camera centre, not z.
        K_k, w2c_k = camera(meta, k)
        rays = np.stack([(x + 0.5 - K_k[0, 2]) / K_k[0, 0], (y + 0.5 - K_k[1, 2]) / K_k[1, 1], np.ones_like(z)], -1)
        distance = z * np.linalg.norm(rays, axis=-1)
        position = np.array(meta["frames"][k]["camera"]["position"])
        np.testing.assert_allclose(distance, np.linalg.norm(points_k - position, axis=-1), rtol=1e-6)
        # Kubric's flow is (Δrow, Δcolumn): the contract's (Y, X).
        kubric_flow = np.stack([flow[y, x, 1], flow[y, x, 0]], -1)
        np.testing.assert_allclose(kubric_flow[:, ::-1] + np.stack([x + 0.5, y + 0.5], -1), target)

        # Sintel: M = OpenCV's intrinsics, N = world_to_camera's top 3 rows; flow as the .flo export.
        M, N = K_cv, w2c_j[:3]
        p = (M @ N @ np.concatenate([points_j, np.ones((len(x), 1))], -1).T).T
        np.testing.assert_allclose(p[:, :2] / p[:, 2:3], target - 0.5, rtol=0, atol=ATOL_PX)
        checked += len(x)
    assert checked > 0
