"""`quintet export --format webdataset` of the generated test dataset, read back with the
`webdataset` package and with `quintet.shards`: the same items, arrays equal, as the folder
dataset's (QuintupletDataset), from files, a pipe and URLs; damaged members and shards that are
not quintet's are errors. Needs $QUINTET_BIN (the `real_root` fixture) and webdataset
(python/requirements-test.txt): without it the tests fail rather than skip.
"""

import functools
import io
import json
import os
import shutil
import subprocess
import tarfile
from pathlib import Path

import numpy as np
import pytest
import webdataset as wds

from quintet.dataset import ChecksumError, FormatError, QuintupletDataset, to_chw
from quintet.shards import QuintupletShards, decode_sample, iter_samples, read_index

# Every buffer the generated dataset has (it keeps no noisy frames), all five frames.
CHOICE = {"frames": (0, 1, 2, 3, 4), "keys": ("color", "albedo", "normal", "depth", "id", "surface_class", "flow")}


def export(root: Path, out: Path, *args: str) -> Path:
    cmd = [os.environ["QUINTET_BIN"], "export", str(root), "--format", "webdataset", "--out", str(out), *args]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, f"{' '.join(cmd)} failed:\n{result.stderr[-3000:]}"
    return out


@pytest.fixture(scope="session")
def exported(real_root, tmp_path_factory) -> Path:
    """The test dataset exported one sample per shard: train has two shards, eval one."""
    return export(real_root, tmp_path_factory.mktemp("export") / "shards", "--shard-samples", "1")


def assert_same_items(got, want) -> None:
    assert len(got) == len(want) > 0
    for a, b in zip(got, want):
        assert a.keys() == b.keys(), b["sample"]
        for key, value in b.items():
            if isinstance(value, np.ndarray):
                assert a[key].dtype == value.dtype and a[key].shape == value.shape, (b["sample"], key)
                np.testing.assert_array_equal(a[key], value, err_msg=f"{b['sample']} {key}")
            else:
                assert a[key] == value, (b["sample"], key)


def folder_items(root: Path, split: str):
    data = QuintupletDataset(root, split=split, **CHOICE)
    return [data[i] for i in range(len(data))]


@pytest.mark.parametrize("split", ["train", "eval"])
def test_the_webdataset_package_reads_the_folder_items(real_root, exported, split):
    index = read_index(exported)
    urls = str(exported / index["splits"][split]["urls"])
    data = wds.WebDataset(urls, shardshuffle=False).map(functools.partial(decode_sample, **CHOICE))
    items = list(data)
    # webdataset's map puts the key back into every dict it returns.
    assert [item.pop("__key__") for item in items] == [item["sample"] for item in items]
    assert_same_items(items, folder_items(real_root, split))
    assert len(items) == index["splits"][split]["samples"]


def test_a_torch_dataloader_over_the_webdataset_pipeline_gives_chw_batches(real_root, exported):
    """The pipeline docs/training.md shows: decode, to_chw, a DataLoader whose two workers share
    the two train shards."""
    import torch

    urls = str(exported / read_index(exported)["splits"]["train"]["urls"])
    decode = functools.partial(decode_sample, frames=(0, 2, 4), keys=("color", "depth", "flow"))
    data = wds.WebDataset(urls, shardshuffle=False).map(decode).map(to_chw)
    batches = list(torch.utils.data.DataLoader(data, batch_size=1, num_workers=2))
    ids = [entry["id"] for entry in QuintupletDataset(real_root, split="train").entries]
    assert sorted(batch["sample"][0] for batch in batches) == sorted(ids)
    for batch in batches:
        assert batch["color"].shape == (1, 3, 3, 40, 64) and batch["color"].dtype == torch.float32
        assert batch["depth_valid"].shape == (1, 3, 1, 40, 64) and batch["flow_0_to_4"].shape == (1, 2, 40, 64)


@pytest.mark.parametrize("split", ["train", "eval"])
def test_quintet_shards_reads_the_folder_items_from_files_and_pipes(real_root, exported, split):
    want = folder_items(real_root, split)
    assert_same_items(list(QuintupletShards.from_index(exported, split, **CHOICE)), want)
    # As from `curl URL` or `aws s3 cp URL -`: a stream that cannot seek.
    paths = [exported / s["path"] for s in read_index(exported)["splits"][split]["shards"]]
    pipes = [subprocess.Popen(["cat", str(path)], stdout=subprocess.PIPE) for path in paths]
    assert_same_items(list(QuintupletShards([p.stdout for p in pipes], **CHOICE)), want)
    for pipe in pipes:
        pipe.stdout.close()
        assert pipe.wait() == 0
    # As from object storage: a URL prefix and an opener (here one that maps it to the folder).
    def opener(url):
        return open(url.replace("mem://bucket", str(exported)), "rb")

    assert_same_items(list(QuintupletShards.from_index("mem://bucket/", split, opener=opener, **CHOICE)), want)


def test_the_default_item_is_the_folder_datasets(real_root, exported):
    (item,) = list(QuintupletShards.from_index(exported, "eval"))
    assert_same_items([item], [QuintupletDataset(real_root, split="eval")[0]])
    assert set(item) == {"sample", "frames", "time", "intrinsics", "world_to_camera", "color", "albedo", "normal",
                         "depth", "depth_valid"}


def test_an_id_with_a_dot_keeps_it_through_the_key(real_root, tmp_path):
    """webdataset cuts member names at the first dot: the key escapes it, the item keeps the id."""
    root = tmp_path / "data"
    shutil.copytree(real_root, root)
    old = QuintupletDataset(root, split="eval").entries[0]["id"]
    new = old.replace("-", ".v2-", 1)
    (root / "samples" / old).rename(root / "samples" / new)
    meta = json.loads((root / "samples" / new / "sample.json").read_text())
    meta["id"] = new
    (root / "samples" / new / "sample.json").write_text(json.dumps(meta))
    manifest = (root / "manifest.jsonl").read_text().replace(f'"{old}"', f'"{new}"').replace(f"/{old}\"", f"/{new}\"")
    (root / "manifest.jsonl").write_text(manifest)
    out = export(root, tmp_path / "shards")
    raw = list(wds.WebDataset(str(out / "eval/shard-000000.tar"), shardshuffle=False))
    assert [s["__key__"] for s in raw] == [new.replace(".", "%2E")]
    assert sorted(k for k in raw[0] if not k.startswith("__")) == ["frame_0.exr", "frame_1.exr", "frame_2.exr",
                                                                   "frame_3.exr", "frame_4.exr", "sample.json"]
    (item,) = [decode_sample(s, **CHOICE) for s in raw]
    assert item["sample"] == new
    assert_same_items([item], folder_items(root, "eval"))


def test_a_damaged_member_is_a_checksum_error_naming_it(exported, tmp_path):
    shard = exported / "eval/shard-000000.tar"
    data = bytearray(shard.read_bytes())
    with tarfile.open(shard) as tar:
        member = tar.getmember(next(n for n in tar.getnames() if n.endswith(".frame_3.exr")))
    data[member.offset_data + member.size // 2] ^= 0x10
    damaged = tmp_path / "damaged.tar"
    damaged.write_bytes(bytes(data))
    with pytest.raises(ChecksumError, match=r"damaged\.tar:.*\.frame_3\.exr: sha256 "):
        list(QuintupletShards([damaged], **CHOICE))
    with pytest.raises(ChecksumError, match=r"frame_3\.exr: sha256 "):
        list(wds.WebDataset(str(damaged), shardshuffle=False).map(decode_sample))


def tar_of(members) -> io.BytesIO:
    stream = io.BytesIO()
    with tarfile.open(fileobj=stream, mode="w") as tar:
        for name, data in members:
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    stream.seek(0)
    return stream


def test_shards_that_are_not_quintets_are_format_errors():
    scattered = tar_of([("a.sample.json", b"{}"), ("b.sample.json", b"{}"), ("a.frame_0.exr", b"")])
    with pytest.raises(FormatError, match="members of key 'a' are not consecutive"):
        list(iter_samples(scattered, "scattered.tar"))
    with pytest.raises(FormatError, match="is not a file named <key>.<name>"):
        list(iter_samples(tar_of([("noextension", b"")])))
    (sample,) = iter_samples(tar_of([("a.sample.json", json.dumps({"format": "quintuplet/1", "id": "b"}).encode())]))
    with pytest.raises(FormatError, match="id 'b' is not the key's 'a'"):
        decode_sample(sample)
    with pytest.raises(FormatError, match="format 'quintuplet/2'"):
        decode_sample({"__key__": "a", "sample.json": b'{"format": "quintuplet/2"}'})


def test_an_unfinished_export_is_refused(exported, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(exported, copy)
    index = json.loads((copy / "index.json").read_text())
    index["complete"] = False
    (copy / "index.json").write_text(json.dumps(index))
    with pytest.raises(FormatError, match="not complete; rerun the same `quintet export`"):
        QuintupletShards.from_index(copy, "train")
    with pytest.raises(ValueError, match="split 'val' not in"):
        QuintupletShards.from_index(exported, "val")
