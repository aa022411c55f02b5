"""`quintet export --format flo|kitti|pfm` of the generated test dataset, read back with OpenCV
(`cv2.readOpticalFlow` for .flo, `cv2.imread(..., IMREAD_UNCHANGED)` for KITTI's 16-bit PNG) and
numpy (PFM), against the frames' own `flow_to_J` read by `quintet.dataset.read_frame`. Needs
$QUINTET_BIN (the `real_root` fixture) and opencv-python-headless
(python/requirements-test-extra.txt).
"""

import json
import os
import subprocess
from pathlib import Path

import cv2  # opencv-python-headless, python/requirements-test-extra.txt
import numpy as np

from quintet.dataset import read_frame


def export(root: Path, out: Path, fmt: str, *args: str) -> dict:
    cmd = [os.environ["QUINTET_BIN"], "export", str(root), "--format", fmt, "--out", str(out), *args]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, f"{' '.join(cmd)} failed:\n{result.stderr[-3000:]}"
    return json.loads((out / "index.json").read_text())


def exr_flow(root: Path, sample_id: str, k: int, j: int):
    frame = read_frame(root / "samples" / sample_id / f"frame_{k}.exr")
    flow = frame["flows"][j]
    return np.asarray(flow["flow"], dtype=np.float32), np.asarray(flow["visible"]) > 0.5


def test_flo_reads_with_opencv_as_the_exr_flow(real_root, tmp_path):
    index = export(real_root, tmp_path / "flo", "flo")
    assert index["format"] == "quintet-flow/1" and index["flow_format"] == "flo"
    checked = 0
    for sample in index["samples"]:
        # Default: every flow each sample carries, 20 pairs of a quintuplet.
        assert len(sample["files"]) == 20
        for entry in sample["files"]:
            got = cv2.readOpticalFlow(str(tmp_path / "flo" / entry["path"]))
            want, _ = exr_flow(real_root, sample["id"], entry["from"], entry["to"])
            assert got is not None and got.dtype == np.float32 and got.shape == want.shape
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
            checked += 1
    assert checked == 20 * len(index["samples"])


def test_kitti_png_decodes_within_a_64th_of_a_pixel(real_root, tmp_path):
    index = export(real_root, tmp_path / "kitti", "kitti", "--pairs", "2:0,2:4")
    for sample in index["samples"]:
        assert [(e["from"], e["to"]) for e in sample["files"]] == [(2, 0), (2, 4)]
        for entry in sample["files"]:
            png = cv2.imread(str(tmp_path / "kitti" / entry["path"]), cv2.IMREAD_UNCHANGED)
            assert png is not None and png.dtype == np.uint16 and png.shape[2] == 3
            # OpenCV gives BGR: B = u, G = v, R = valid in the file's RGB order reversed.
            u = (png[..., 2].astype(np.float64) - 2**15) / 64.0
            v = (png[..., 1].astype(np.float64) - 2**15) / 64.0
            valid = png[..., 0]
            want, visible = exr_flow(real_root, sample["id"], entry["from"], entry["to"])
            in_range = np.all(np.abs(want) < 511.9, axis=-1)
            np.testing.assert_array_equal(valid == 1, visible & in_range)
            assert set(np.unique(valid)) <= {0, 1}
            assert np.all(np.abs(u - want[..., 0])[in_range] <= 1 / 64)
            assert np.all(np.abs(v - want[..., 1])[in_range] <= 1 / 64)
            assert visible.any(), "a sample whose middle frame sees nothing of frame 0 tests nothing"


def test_pfm_is_the_flow_bottom_row_first(real_root, tmp_path):
    index = export(real_root, tmp_path / "pfm", "pfm", "--pairs", "0:4")
    for sample in index["samples"]:
        (entry,) = sample["files"]
        data = (tmp_path / "pfm" / entry["path"]).read_bytes()
        header, rest = data.split(b"\n", 1)
        size, rest = rest.split(b"\n", 1)
        scale, body = rest.split(b"\n", 1)
        width, height = map(int, size.split())
        assert header == b"PF" and float(scale) < 0  # little-endian
        pfm = np.frombuffer(body, dtype="<f4").reshape(height, width, 3)[::-1]
        want, _ = exr_flow(real_root, sample["id"], 0, 4)
        np.testing.assert_array_equal(pfm[..., :2], want)
        assert np.all(pfm[..., 2] == 0)


def test_a_pair_outside_the_quintuplet_is_refused(real_root, tmp_path):
    cmd = [os.environ["QUINTET_BIN"], "export", str(real_root), "--format", "flo", "--out", str(tmp_path / "x"),
           "--pairs", "2:7"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode != 0 and "2:7" in result.stderr
