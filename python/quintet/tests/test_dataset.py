"""The quintuplet loader on a small dataset that the tests write themselves per the contract.

Two 8x6 samples: kitchen-0000 (train, keeps noisy.*) and attic-0001 (eval, no noisy.*). Every
buffer is a known function of (sample, frame, pixel), so the tests check values, not just shapes.
The same two samples are written without surface_class and flow_to_J.reliable too (``old_root``),
as datasets made before those channels are.
Needs OpenEXR and, for the torch tests, torch (python/requirements-test.txt): without them the
tests fail rather than skip, so that CI cannot pass without running them.
"""

import hashlib
import io
import json
import os
import re
import subprocess
import sys
import tarfile
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from quintet.dataset import (
    CONTRACT_VERSION,
    NO_ID,
    SURFACE_CLASSES,
    ChecksumError,
    FormatError,
    QuintupletDataset,
    format_summary,
    read_frame,
    read_quintuplet,
    summarize,
    to_chw,
)
from quintet.shards import QuintupletShards

W, H = 8, 6
YY, XX = np.mgrid[0:H, 0:W].astype(np.float32)
ENV = (YY == 0) | ((XX == W - 1) & (YY == H - 1))  # pixels that see the environment (no surface)
SAMPLES = [("kitchen-0000", "kitchen", "train", True), ("attic-0001", "attic", "eval", False)]


def expected(sample: int, k: int) -> dict:
    """The buffers of frame k of sample number `sample`, as the contract stores them (pre-cast)."""
    color = np.stack([k + XX / 8 + sample, YY / 8, np.full_like(XX, 0.5)], axis=-1)
    albedo = np.where(ENV[..., None], 0, np.stack([np.full_like(XX, 0.25), XX / 8, YY / 8], -1))
    normal = np.where(ENV[..., None], 0, np.stack([np.zeros_like(XX), np.zeros_like(XX), np.ones_like(XX)], -1))
    depth = np.where(ENV, np.inf, 1 + k + XX + 0.5 * YY + sample).astype(np.float32)
    ids = np.where(ENV, np.uint32(NO_ID), (XX + W * YY).astype(np.uint32))  # ints: NO_ID is not a float32
    classes = np.where(ENV, 0, 1 + (XX + YY + k + sample) % 4).astype(np.uint32)  # every code, 0 on the environment
    flows = {}
    for j in range(5):
        if j != k:
            flow = np.stack([(j - k) * 1.5 + XX * 0.001, np.full_like(XX, -(j - k) * 0.25)], -1)
            flows[j] = {"flow": flow.astype(np.float32), "visible": XX < W - abs(j - k),
                        "reliable": (XX + 2 * YY + k + 2 * j) % 3 != 0}  # unlike visible, per pair
    return {"color": color, "noisy": color + 0.125, "albedo": albedo, "normal": normal,
            "depth": depth, "id": ids, "surface_class": classes, "flows": flows}


def exr_channels(buffers: dict, noisy: bool, newer: bool = True) -> dict:
    """Contract channel names and types (half / float / uint) for the buffers of one frame;
    without ``newer``, as written before surface_class and flow_to_J.reliable."""
    half = np.float16
    channels = {}
    groups = [("", "RGB", "color"), ("albedo.", "RGB", "albedo"), ("normal.", "XYZ", "normal")]
    if noisy:
        groups.append(("noisy.", "RGB", "noisy"))
    for prefix, axes, key in groups:
        for c, axis in enumerate(axes):
            channels[prefix + axis] = buffers[key][..., c].astype(half)
    channels["Z"] = buffers["depth"]
    channels["id"] = buffers["id"]
    if newer:
        channels["surface_class"] = buffers["surface_class"]
    for j, motion in buffers["flows"].items():
        channels[f"flow_to_{j}.X"] = np.ascontiguousarray(motion["flow"][..., 0])
        channels[f"flow_to_{j}.Y"] = np.ascontiguousarray(motion["flow"][..., 1])
        channels[f"flow_to_{j}.V"] = motion["visible"].astype(half)
        if newer:
            channels[f"flow_to_{j}.reliable"] = motion["reliable"].astype(half)
    return channels


def write_exr(path: Path, channels: dict, header: dict = None) -> None:
    """A single-part scanline ZIP EXR, data window at (0, 0)."""
    head = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, **(header or {})}
    OpenEXR.File(head, channels).write(str(path))


def file_entry(path: Path) -> dict:
    data = path.read_bytes()
    return {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data)}


def sample_json(number: int, sample_id: str, scene: str, split: str, files: dict) -> dict:
    """A sample.json with every field of the contract (values small but plausible)."""
    fx = (W / 2) / np.tan(np.radians(30))
    camera = {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, 1, 0], "fov_x_deg": 60.0,
              "world_to_camera": [[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
              "intrinsics": [[fx, 0, W / 2], [0, fx, H / 2], [0, 0, 1]]}
    identity = np.eye(4).tolist()
    return {
        "format": "quintuplet/1", "id": sample_id, "scene": scene, "variant": number, "split": split,
        "seed": 1234 + number, "resolution": [W, H], "camera_path": "move_camera",
        "frames": [{"index": k, "time": k / 4, "camera": camera, "object_to_world": {"box-1": identity}}
                   for k in range(5)],
        "objects": [{"name": "box-1", "source": "scene", "moving": False}],
        "randomization": {"fov_x_deg": 60.0},
        "render": {"backend": "test", "backend_version": "0", "variant": "none", "spp": 1,
                   "denoiser": None, "seconds_per_frame": [0, 0, 0, 0, 0]},
        "stats": {"clamped_pixels": 0, "environment_fraction": float(ENV.mean()), "max_flow_px": 6.0},
        "files": files,
    }


def write_dataset(tmp_path: Path, newer: bool = True) -> Path:
    """A dataset directory with the two samples, manifest.jsonl, rejected.jsonl and dataset.json;
    without ``newer``, its frames lack surface_class and flow_to_J.reliable."""
    manifest = []
    for number, (sample_id, scene, split, noisy) in enumerate(SAMPLES):
        sample_dir = tmp_path / "samples" / sample_id
        sample_dir.mkdir(parents=True)
        files = {}
        for k in range(5):
            path = sample_dir / f"frame_{k}.exr"
            write_exr(path, exr_channels(expected(number, k), noisy, newer))
            files[path.name] = file_entry(path)
        meta = sample_json(number, sample_id, scene, split, files)
        (sample_dir / "sample.json").write_text(json.dumps(meta, indent=2))
        manifest.append({"id": sample_id, "scene": scene, "split": split, "path": f"samples/{sample_id}"})
    (tmp_path / "manifest.jsonl").write_text("".join(json.dumps(e) + "\n" for e in manifest))
    (tmp_path / "rejected.jsonl").write_text(json.dumps({"id": "attic-0002", "reason": "empty_view"}) + "\n")
    card = {"seed": 1, "counts": {"planned": 3, "accepted": 2, "rejected": 1},
            "split": {"train": ["kitchen"], "eval": ["attic"]},
            "conventions": {"flow": "pixels, x right, y down, from this frame to frame J", "depth": "camera z"}}
    (tmp_path / "dataset.json").write_text(json.dumps(card))
    return tmp_path


@pytest.fixture
def root(tmp_path: Path) -> Path:
    """The test dataset with every channel of the contract."""
    return write_dataset(tmp_path)


@pytest.fixture
def old_root(tmp_path: Path) -> Path:
    """The test dataset as written before surface_class and flow_to_J.reliable existed."""
    return write_dataset(tmp_path / "old", newer=False)  # beside root, which is tmp_path itself


def frame_path(root: Path, sample: int, k: int) -> Path:
    return root / "samples" / SAMPLES[sample][0] / f"frame_{k}.exr"


def test_read_frame_gives_every_buffer_with_contract_shapes_dtypes_and_values(root):
    frame = read_frame(frame_path(root, 0, 2))
    want = expected(0, 2)
    assert set(frame) == {"color", "noisy", "albedo", "normal", "depth", "depth_valid", "id", "surface_class",
                          "flows"}
    for key in ("color", "noisy", "albedo", "normal"):
        assert frame[key].shape == (H, W, 3) and frame[key].dtype == np.float32, key
        np.testing.assert_array_equal(frame[key], want[key].astype(np.float16).astype(np.float32), err_msg=key)
    assert frame["depth"].shape == (H, W) and frame["depth"].dtype == np.float32
    np.testing.assert_array_equal(frame["depth"], want["depth"])
    assert frame["id"].shape == (H, W) and frame["id"].dtype == np.uint32
    np.testing.assert_array_equal(frame["id"], want["id"])
    assert frame["id"][0, 0] == NO_ID
    assert frame["surface_class"].shape == (H, W) and frame["surface_class"].dtype == np.uint32
    np.testing.assert_array_equal(frame["surface_class"], want["surface_class"])


def test_depth_keeps_inf_and_the_valid_mask_marks_surfaces(root):
    frame = read_frame(frame_path(root, 1, 0))
    assert frame["depth_valid"].dtype == bool
    np.testing.assert_array_equal(frame["depth_valid"], ~ENV)
    assert np.isposinf(frame["depth"][ENV]).all()
    assert np.isfinite(frame["depth"][~ENV]).all()


def test_flows_go_to_every_other_frame_with_pixels_and_visibility(root):
    for k in range(5):
        frame = read_frame(frame_path(root, 0, k))
        want = expected(0, k)["flows"]
        assert sorted(frame["flows"]) == [j for j in range(5) if j != k]
        for j, motion in frame["flows"].items():
            assert motion["flow"].shape == (H, W, 2) and motion["flow"].dtype == np.float32
            assert motion["visible"].shape == (H, W) and motion["visible"].dtype == bool
            assert motion["reliable"].shape == (H, W) and motion["reliable"].dtype == bool
            np.testing.assert_array_equal(motion["flow"], want[j]["flow"])
            np.testing.assert_array_equal(motion["visible"], want[j]["visible"])
            np.testing.assert_array_equal(motion["reliable"], want[j]["reliable"])


def test_absent_buffers_are_absent_not_zero(root):
    frame = read_frame(frame_path(root, 1, 3))
    assert "noisy" not in frame and "color" in frame
    path = root / "only_depth.exr"
    write_exr(path, {"Z": expected(0, 0)["depth"]})
    assert set(read_frame(path)) == {"depth", "depth_valid", "flows"}
    assert read_frame(path)["flows"] == {}


def test_partial_channel_group_and_shifted_data_window_are_format_errors(root):
    path = root / "partial.exr"
    write_exr(path, {"R": np.zeros((H, W), np.float16), "G": np.zeros((H, W), np.float16)})
    with pytest.raises(FormatError, match=r"not \['B'\]"):
        read_frame(path)
    write_exr(path, {"Z": np.zeros((H, W), np.float32)},
              {"dataWindow": (np.array([1, 0], np.int32), np.array([W, H - 1], np.int32))})
    with pytest.raises(FormatError, match="data window starts at"):
        read_frame(path)


def test_read_quintuplet_reads_meta_and_five_frames(root):
    sample = read_quintuplet(root / "samples" / "kitchen-0000")
    assert sample["meta"]["id"] == "kitchen-0000" and sample["meta"]["resolution"] == [W, H]
    assert len(sample["frames"]) == 5
    for k, frame in enumerate(sample["frames"]):
        np.testing.assert_array_equal(frame["depth"], expected(0, k)["depth"])


def test_verify_accepts_intact_files_and_names_a_corrupted_one(root):
    sample_dir = root / "samples" / "attic-0001"
    assert len(read_quintuplet(sample_dir, verify=True)["frames"]) == 5
    path = sample_dir / "frame_3.exr"
    data = bytearray(path.read_bytes())
    data[-10] ^= 0xFF  # same size, different bytes
    path.write_bytes(bytes(data))
    with pytest.raises(ChecksumError, match=r"frame_3\.exr: sha256"):
        read_quintuplet(sample_dir, verify=True)
    path.write_bytes(bytes(data[:-1]))
    with pytest.raises(ChecksumError, match=r"frame_3\.exr: \d+ bytes"):
        read_quintuplet(sample_dir, verify=True)
    with pytest.raises(ChecksumError, match="frame_3"):
        QuintupletDataset(root, split="eval", verify=True)[0]


def test_wrong_format_version_is_named(root):
    meta_path = root / "samples" / "kitchen-0000" / "sample.json"
    meta = json.loads(meta_path.read_text())
    meta["format"] = "quintuplet/2"
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(FormatError, match=r"'quintuplet/2', this reader knows 'quintuplet/1'"):
        read_quintuplet(meta_path.parent)


def _set_version(path: Path, version: int, line: int = None) -> None:
    """Sets ``contract_version`` of a JSON file, or of one line of a JSON-lines file."""
    if line is None:
        record = json.loads(path.read_text())
        record["contract_version"] = version
        path.write_text(json.dumps(record, indent=2))
        return
    lines = path.read_text().splitlines()
    record = json.loads(lines[line])
    record["contract_version"] = version
    lines[line] = json.dumps(record)
    path.write_text("\n".join(lines) + "\n")


def test_records_without_a_contract_version_still_load(root):
    """The fixture's files have no contract_version, as datasets written before it: version 0."""
    assert "contract_version" not in json.loads((root / "samples" / "kitchen-0000" / "sample.json").read_text())
    assert QuintupletDataset(root, split="train")[0]["sample"] == "kitchen-0000"
    assert summarize(root)["counts"]["accepted"] == 2
    for path in (root / "samples" / "kitchen-0000" / "sample.json", root / "dataset.json"):
        _set_version(path, CONTRACT_VERSION)
    _set_version(root / "manifest.jsonl", CONTRACT_VERSION, line=0)
    assert QuintupletDataset(root, split="train")[0]["sample"] == "kitchen-0000"


@pytest.mark.parametrize("file, line", [("samples/kitchen-0000/sample.json", None), ("manifest.jsonl", 0),
                                        ("dataset.json", None), ("rejected.jsonl", 0)])
def test_a_newer_contract_version_is_refused_with_the_file_and_versions(root, file, line):
    newer = CONTRACT_VERSION + 1
    _set_version(root / file, newer, line)
    where = re.escape(str(root / file)) + (f":{line + 1}" if line is not None else "")
    message = rf"{where}: contract version {newer}, but this quintet loader reads contract versions up to {CONTRACT_VERSION}"
    with pytest.raises(FormatError, match=message):
        if file == "rejected.jsonl":
            (root / "dataset.json").unlink()  # the summary counts rejected.jsonl only without a card
            summarize(root)
        else:
            QuintupletDataset(root, split="train")[0]


def test_missing_frame_file_is_named(root):
    frame_path(root, 0, 1).unlink()
    with pytest.raises(FileNotFoundError, match=r"frame file missing: .*kitchen-0000/frame_1\.exr"):
        read_quintuplet(root / "samples" / "kitchen-0000")
    with pytest.raises(FileNotFoundError, match=r"frame_1\.exr"):
        read_quintuplet(root / "samples" / "kitchen-0000", verify=True)


def test_resolution_mismatch_with_sample_json_is_a_format_error(root):
    meta_path = root / "samples" / "kitchen-0000" / "sample.json"
    meta = json.loads(meta_path.read_text())
    meta["resolution"] = [W, H + 1]
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(FormatError, match=r"\(h, w\) = \(7, 8\)"):
        read_quintuplet(meta_path.parent)


def test_missing_manifest_is_a_clear_error(root):
    (root / "manifest.jsonl").unlink()
    with pytest.raises(FileNotFoundError, match="no manifest.jsonl in .*not a quintet dataset directory"):
        QuintupletDataset(root)


def test_split_filtering_follows_the_manifest(root):
    assert [e["id"] for e in QuintupletDataset(root).entries] == ["kitchen-0000", "attic-0001"]
    assert [e["id"] for e in QuintupletDataset(root, split="train").entries] == ["kitchen-0000"]
    assert [QuintupletDataset(root, split="eval")[i]["sample"] for i in range(1)] == ["attic-0001"]
    assert len(QuintupletDataset(root, split="eval")) == 1
    with pytest.raises(ValueError, match=r"split 'val' not in .*known splits: \['eval', 'train'\]"):
        QuintupletDataset(root, split="val")


def test_dataset_item_stacks_the_chosen_frames_with_depth_zeroed_and_masked(root):
    item = QuintupletDataset(root, split="train")[0]
    assert set(item) == {"sample", "frames", "time", "intrinsics", "world_to_camera", "color", "albedo", "normal",
                         "depth", "depth_valid"}
    assert item["sample"] == "kitchen-0000"
    np.testing.assert_array_equal(item["frames"], [0, 2, 4])
    np.testing.assert_array_equal(item["time"], np.array([0, 0.5, 1], np.float32))
    for key in ("color", "albedo", "normal"):
        assert item[key].shape == (3, H, W, 3) and item[key].dtype == np.float32, key
    np.testing.assert_array_equal(item["color"][1], expected(0, 2)["color"])
    assert item["depth"].shape == item["depth_valid"].shape == (3, H, W)
    assert np.isfinite(item["depth"]).all()
    assert (item["depth"][:, ENV] == 0).all()
    np.testing.assert_array_equal(item["depth"][2][~ENV], expected(0, 4)["depth"][~ENV])
    np.testing.assert_array_equal(item["depth_valid"], np.broadcast_to(~ENV, (3, H, W)))


def test_dataset_optional_keys_flows_and_transform(root):
    data = QuintupletDataset(root, frames=(1, 3), keys=("noisy", "id", "flow"),
                             transform=lambda item: {**item, "seen": True})
    item = data[0]
    assert item["seen"] and item["noisy"].shape == (2, H, W, 3) and item["id"].dtype == np.uint32
    assert sorted(k for k in item if k.startswith(("flow_", "visible_", "reliable_"))) == [
        "flow_1_to_3", "flow_3_to_1", "reliable_1_to_3", "reliable_3_to_1", "visible_1_to_3", "visible_3_to_1"]
    np.testing.assert_array_equal(item["flow_3_to_1"], expected(0, 3)["flows"][1]["flow"])
    np.testing.assert_array_equal(item["visible_1_to_3"], expected(0, 1)["flows"][3]["visible"])
    assert item["reliable_3_to_1"].shape == (H, W) and item["reliable_3_to_1"].dtype == bool
    np.testing.assert_array_equal(item["reliable_3_to_1"], expected(0, 3)["flows"][1]["reliable"])
    with pytest.raises(FormatError, match=r"sample attic-0001 frame 1 has no 'noisy' buffer"):
        data[1]


def test_surface_class_items_stack_the_chosen_frames_like_ids(root):
    item = QuintupletDataset(root, split="eval", frames=(0, 2, 4), keys=("id", "surface_class"))[0]
    assert item["surface_class"].shape == item["id"].shape == (3, H, W)
    assert item["surface_class"].dtype == np.uint32
    for f, k in enumerate((0, 2, 4)):
        np.testing.assert_array_equal(item["surface_class"][f], expected(1, k)["surface_class"])
    assert (item["surface_class"][:, ENV] == SURFACE_CLASSES["environment"]).all()
    assert set(np.unique(item["surface_class"])) == set(SURFACE_CLASSES.values())


def test_a_dataset_older_than_the_new_channels_loads_unless_surface_class_is_asked_for(old_root):
    """surface_class and flow_to_J.reliable are additions (docs/dataset-format.md, "Versions"): a
    dataset written before them reads as before, with no reliable_K_to_J keys; asking for
    surface_class is an error that names the sample, the frame and why."""
    frame = read_frame(frame_path(old_root, 0, 2))
    assert "surface_class" not in frame and all("reliable" not in m for m in frame["flows"].values())
    item = QuintupletDataset(old_root, keys=("color", "depth", "id", "flow"))[0]
    assert sorted(k for k in item if k.startswith(("flow_", "visible_", "reliable_"))) == sorted(
        f"{kind}_{k}_to_{j}" for kind in ("flow", "visible") for k in (0, 2, 4) for j in (0, 2, 4) if j != k)
    assert "surface_class" not in item and item["id"].shape == (3, H, W)
    with pytest.raises(FormatError, match=r"sample kitchen-0000 frame 0 has no 'surface_class' buffer "
                                          r"\(the dataset was written before the surface_class channel existed"):
        QuintupletDataset(old_root, keys=("color", "surface_class"))[0]


def test_the_summary_names_the_flow_parts_a_dataset_has(root, old_root):
    assert "surface_class + flow_to_1/flow_to_2/flow_to_3/flow_to_4.X/Y/V/reliable" in format_summary(summarize(root))
    assert "normal.Z + flow_to_1/flow_to_2/flow_to_3/flow_to_4.X/Y/V\n" in format_summary(summarize(old_root))


def test_shards_of_the_samples_give_the_folder_items_with_the_new_channels(root, old_root):
    """quintet.shards decodes the same bytes through make_item: a tar of each sample's members
    (as `quintet export` writes them) yields the folder items, reliable_K_to_J included."""
    keys = ("color", "id", "surface_class", "flow")
    for dataset_root, choice in ((root, keys), (old_root, ("color", "id", "flow"))):
        stream = io.BytesIO()
        with tarfile.open(fileobj=stream, mode="w") as tar:
            for sample_id, *_ in SAMPLES:
                for name in ["sample.json"] + [f"frame_{k}.exr" for k in range(5)]:
                    tar.add(dataset_root / "samples" / sample_id / name, arcname=f"{sample_id}.{name}")
        stream.seek(0)
        got = list(QuintupletShards([stream], frames=(0, 2, 4), keys=choice))
        data = QuintupletDataset(dataset_root, frames=(0, 2, 4), keys=choice)
        assert len(got) == len(data) == 2
        for a, b in zip(got, (data[0], data[1])):
            assert a.keys() == b.keys()
            assert bool([k for k in a if k.startswith("reliable_")]) == (dataset_root == root)
            for key, value in b.items():
                if isinstance(value, np.ndarray):
                    assert a[key].dtype == value.dtype, key
                    np.testing.assert_array_equal(a[key], value, err_msg=key)


def test_bad_frames_or_keys_are_rejected_up_front(root):
    with pytest.raises(ValueError, match="distinct indices in 0..4"):
        QuintupletDataset(root, frames=(0, 5))
    with pytest.raises(ValueError, match=r"unknown keys \['rgb'\]"):
        QuintupletDataset(root, keys=("rgb",))


def test_importing_the_loader_loads_neither_torch_nor_openexr():
    code = ("import sys, quintet, quintet.dataset, quintet.transforms; "
            "print('torch' in sys.modules, 'OpenEXR' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ), capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == ["False", "False"]


def test_to_chw_moves_channels_first_and_widens_ids(root):
    item = QuintupletDataset(root, keys=("color", "depth", "id", "surface_class", "flow"))[0]
    chw = to_chw(item)
    assert chw["color"].shape == (3, 3, H, W) and chw["color"].flags["C_CONTIGUOUS"]
    np.testing.assert_array_equal(chw["color"][1, 0], item["color"][1, ..., 0])
    assert chw["depth"].shape == chw["depth_valid"].shape == chw["id"].shape == (3, 1, H, W)
    assert chw["id"].dtype == np.int64 and chw["id"][0, 0, 0, 0] == NO_ID
    assert chw["surface_class"].shape == (3, 1, H, W) and chw["surface_class"].dtype == np.int64
    np.testing.assert_array_equal(chw["surface_class"][:, 0], item["surface_class"])
    assert chw["flow_0_to_2"].shape == (2, H, W) and chw["visible_0_to_2"].shape == (1, H, W)
    assert chw["reliable_0_to_2"].shape == (1, H, W) and chw["reliable_0_to_2"].dtype == bool
    np.testing.assert_array_equal(chw["reliable_0_to_2"][0], item["reliable_0_to_2"])
    np.testing.assert_array_equal(chw["flow_0_to_2"][1], item["flow_0_to_2"][..., 1])
    assert chw["sample"] == "kitchen-0000" and chw["time"].shape == (3,)


def test_torch_wrapper_gives_chw_tensors(root):
    import torch

    data = QuintupletDataset(root, keys=("color", "depth", "id", "surface_class", "flow")).as_torch()
    assert isinstance(data, torch.utils.data.Dataset) and len(data) == 2
    item = data[0]
    assert item["color"].shape == (3, 3, H, W) and item["color"].dtype == torch.float32
    assert item["depth"].shape == item["depth_valid"].shape == (3, 1, H, W)
    assert item["depth_valid"].dtype == torch.bool and item["id"].dtype == torch.int64
    assert item["flow_0_to_2"].shape == (2, H, W) and item["visible_0_to_2"].shape == (1, H, W)
    assert item["surface_class"].shape == (3, 1, H, W) and item["surface_class"].dtype == torch.int64
    assert item["reliable_0_to_2"].shape == (1, H, W) and item["reliable_0_to_2"].dtype == torch.bool
    batch = next(iter(torch.utils.data.DataLoader(data, batch_size=2)))
    assert batch["color"].shape == (2, 3, 3, H, W) and batch["sample"] == ["kitchen-0000", "attic-0001"]


def test_items_carry_each_chosen_frames_camera(root):
    item = QuintupletDataset(root, frames=(1, 4))[0]
    meta = json.loads((root / "samples" / "kitchen-0000" / "sample.json").read_text())
    assert item["intrinsics"].shape == (2, 3, 3) and item["intrinsics"].dtype == np.float32
    assert item["world_to_camera"].shape == (2, 4, 4) and item["world_to_camera"].dtype == np.float32
    np.testing.assert_allclose(item["intrinsics"][1], meta["frames"][4]["camera"]["intrinsics"], rtol=1e-6)
    np.testing.assert_array_equal(item["world_to_camera"][0], meta["frames"][1]["camera"]["world_to_camera"])


def test_from_chw_undoes_to_chw(root):
    from quintet.dataset import from_chw

    item = QuintupletDataset(root, keys=("color", "depth", "id", "surface_class", "flow", "normal"))[0]
    assert "reliable_0_to_2" in item
    back = from_chw(to_chw(item))
    assert set(back) == set(item)
    for key, value in item.items():
        if isinstance(value, np.ndarray):
            assert back[key].dtype == value.dtype and back[key].shape == value.shape, key
            np.testing.assert_array_equal(back[key], value, err_msg=key)


def test_torch_dataloader_with_two_workers_gives_finite_batches_and_masked_depth(root):
    import torch
    import torch.utils.data

    data = QuintupletDataset(root, keys=("color", "albedo", "normal", "depth", "id", "surface_class",
                                         "flow")).as_torch()
    loader = torch.utils.data.DataLoader(data, batch_size=2, num_workers=2)
    batches = list(loader)
    assert len(batches) == 1
    batch = batches[0]
    assert batch["sample"] == ["kitchen-0000", "attic-0001"]
    for key in ("color", "albedo", "normal"):
        assert batch[key].shape == (2, 3, 3, H, W) and batch[key].dtype == torch.float32, key
    assert batch["depth"].shape == batch["depth_valid"].shape == (2, 3, 1, H, W)
    assert batch["depth"].dtype == torch.float32 and batch["depth_valid"].dtype == torch.bool
    assert batch["id"].dtype == torch.int64 and batch["flow_2_to_4"].shape == (2, 2, H, W)
    assert batch["visible_2_to_4"].dtype == torch.bool and batch["visible_2_to_4"].shape == (2, 1, H, W)
    assert batch["reliable_2_to_4"].dtype == torch.bool and batch["reliable_2_to_4"].shape == (2, 1, H, W)
    assert batch["surface_class"].dtype == torch.int64 and batch["surface_class"].shape == (2, 3, 1, H, W)
    assert batch["intrinsics"].shape == (2, 3, 3, 3) and batch["world_to_camera"].shape == (2, 3, 4, 4)
    for key, value in batch.items():
        if isinstance(value, torch.Tensor) and value.is_floating_point():
            assert torch.isfinite(value).all(), key  # no NaN, no inf: the environment's +inf is masked
    env = torch.from_numpy(ENV)
    # Environment pixels: depth 0 and masked out, their ids NO_ID; surfaces keep their depth.
    assert (batch["depth"][:, :, 0][:, :, env] == 0).all()
    assert not batch["depth_valid"][:, :, 0][:, :, env].any() and batch["depth_valid"][:, :, 0][:, :, ~env].all()
    assert (batch["id"][:, :, 0][:, :, env] == NO_ID).all()
    assert (batch["surface_class"][:, :, 0][:, :, env] == SURFACE_CLASSES["environment"]).all()
    np.testing.assert_array_equal(batch["depth"][1, 2, 0].numpy()[~ENV], expected(1, 4)["depth"][~ENV])
