"""Reads quintet's quintuplet datasets (docs/dataset-format.md, "quintuplet/1") into numpy.

A dataset directory holds ``manifest.jsonl`` and ``samples/<id>/`` with ``sample.json`` and
``frame_0.exr`` … ``frame_4.exr``. Three levels of access:

    from quintet.dataset import read_frame, read_quintuplet, QuintupletDataset
    frame = read_frame("OUT/samples/kitchen-0042/frame_2.exr")
    frame["color"].shape, frame["flows"][0]["flow"].shape      # (H, W, 3), (H, W, 2)
    sample = read_quintuplet("OUT/samples/kitchen-0042", verify=True)
    data = QuintupletDataset("OUT", split="train")             # items: dicts of numpy arrays
    loader = torch.utils.data.DataLoader(data.as_torch(), batch_size=4)   # CHW tensors

Depth: ``read_frame`` keeps the contract's ``+inf`` (no surface) in ``depth``; dataset items
replace it by 0 so that arithmetic and batching stay finite, and carry ``depth_valid`` (True where
a surface was hit) to say which zeros are real. Only numpy is needed to import this module;
OpenEXR is imported on the first frame read and torch only by ``as_torch``.
"""

from __future__ import annotations

import hashlib
import io
import json
import re
from functools import lru_cache
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

FORMAT = "quintuplet/1"
# The newest `contract_version` of sample.json, dataset.json, manifest and rejection lines this
# reader knows (crates/contract's CONTRACT_VERSION; tests/test_contract.py holds it to
# `quintet contract --json`). A record without the field predates it: version 0, same shape.
CONTRACT_VERSION = 1
FRAME_COUNT = 5
NO_ID = 4294967295  # the `id` channel's value where no surface was hit

# Per-frame buffers: the item key, the EXR channel names (looked up by name, never by position).
# They are crates/contract's channel table; tests/test_contract.py holds them to
# `quintet contract --json`.
_VECTOR_BUFFERS = {
    "color": ("R", "G", "B"),
    "noisy": ("noisy.R", "noisy.G", "noisy.B"),
    "albedo": ("albedo.R", "albedo.G", "albedo.B"),
    "normal": ("normal.X", "normal.Y", "normal.Z"),
}
_DEPTH = "Z"
_ID = "id"
_SURFACE_CLASS = "surface_class"
# The surface_class codes, by name (crates/contract's SurfaceClass).
SURFACE_CLASSES = {"environment": 0, "opaque": 1, "specular": 2, "transmissive": 3, "emissive": 4}
_RELIABLE = "reliable"  # flow_to_J.reliable, beside the flow's X, Y and V
_FLOW_PREFIX = "flow_to_"
_FLOW_AXES = "XYV"  # flow x, flow y, visibility
_FLOW_CHANNEL = re.compile(rf"^{_FLOW_PREFIX}(\d+)\.([{_FLOW_AXES}]|{_RELIABLE})$")
ITEM_KEYS = ("color", "noisy", "albedo", "normal", "depth", "id", "surface_class", "flow")
# How an item's per-pixel values may be resampled, decided here for the loader, ``to_chw`` and
# quintet.transforms alike. Labels are uint32 codes per frame, (F, H, W): a code is a category,
# so they are only ever moved as whole pixels (never interpolated) and widened to int64 for torch.
LABEL_KEYS = ("id", "surface_class")
# Masks of frame K's pixels, one per ordered pair, ``<mask>_K_to_J`` (H, W) bool, beside
# ``flow_K_to_J``: visible (where the flow lands in frame J unoccluded) and reliable (where the
# motion carries the colour; absent in datasets written before it).
PAIR_MASKS = ("visible", "reliable")
# Why an item key may be missing from a frame, for the error that says so.
_ABSENT_BECAUSE = {"surface_class": "the dataset was written before the surface_class channel existed "
                                    "(docs/dataset-format.md, \"Versions\"); generate it again to have it"}
DEFAULT_FRAMES = (0, 2, 4)  # the key frames around the middle target
DEFAULT_KEYS = ("color", "albedo", "normal", "depth")


class FormatError(ValueError):
    """A file does not follow the quintuplet/1 contract (version, layout, channels, sizes)."""


class ChecksumError(ValueError):
    """A file's size or sha256 differs from what its sample.json records."""


def _open_exr(source, path) -> Dict[str, np.ndarray]:
    """Reads every channel of a single-part EXR as its own (H, W) array, keyed by channel name.

    ``source`` is the file's path, or its bytes (a shard member; OpenEXR 3.5 reads a stream);
    ``path`` names it in errors. ``separate_channels=True`` matters: by default OpenEXR merges
    R/G/B (and ``noisy.R/G/B``…) into one (H, W, 3) channel named "RGB" (and "noisy"), which
    would hide the contract's names.
    """
    try:
        import OpenEXR
    except ImportError as error:
        raise ImportError(
            "reading quintuplet frames needs the OpenEXR package: pip install -r python/requirements-loader.txt"
        ) from error
    if isinstance(source, bytes):
        exr = OpenEXR.File(io.BytesIO(source), separate_channels=True)
    elif not Path(source).is_file():
        raise FileNotFoundError(f"frame file missing: {path}")
    else:
        exr = OpenEXR.File(str(source), separate_channels=True)
    if len(exr.parts) != 1:
        raise FormatError(f"{path}: {len(exr.parts)} parts, the contract has one")
    origin = exr.header()["dataWindow"][0]
    if tuple(int(v) for v in origin) != (0, 0):
        raise FormatError(f"{path}: data window starts at {tuple(origin)}, the contract has (0, 0)")
    return {name: channel.pixels for name, channel in exr.channels().items()}


def _stack(channels: Dict[str, np.ndarray], names: Sequence[str], path: Path) -> Optional[np.ndarray]:
    """The named channels as one (H, W, len(names)) float32 array; None when all are absent."""
    present = [name for name in names if name in channels]
    if not present:
        return None
    if len(present) != len(names):
        missing = sorted(set(names) - set(present))
        raise FormatError(f"{path}: has {present} but not {missing}")
    return np.stack([channels[name].astype(np.float32) for name in names], axis=-1)


def _flows(channels: Dict[str, np.ndarray], path: Path) -> Dict[int, Dict[str, np.ndarray]]:
    """Every ``flow_to_J`` group: {J: {"flow": (H, W, 2) float32 pixels, "visible": (H, W) bool,
    and "reliable": (H, W) bool where the file has it}}."""
    targets = sorted({int(m.group(1)) for m in map(_FLOW_CHANNEL.match, channels) if m})
    flows = {}
    for j in targets:
        names = _flow_names(j)
        missing = [name for name in names if name not in channels]
        if missing:
            raise FormatError(f"{path}: flow to frame {j} lacks {missing}")
        flows[j] = {
            "flow": _stack(channels, names[:2], path),
            "visible": channels[names[2]] > 0.5,
        }
        reliable = _reliable_name(j)
        if reliable in channels:
            flows[j]["reliable"] = channels[reliable] > 0.5
    return flows


def _flow_names(j: int) -> List[str]:
    """The channels of the motion to frame ``j``: ``flow_to_J.X``, ``.Y`` and ``.V``."""
    return [f"{_FLOW_PREFIX}{j}.{axis}" for axis in _FLOW_AXES]


def _reliable_name(j: int) -> str:
    """``flow_to_J.reliable``: where the motion to frame ``j`` carries the colour."""
    return f"{_FLOW_PREFIX}{j}.{_RELIABLE}"


def read_frame(path, data: Optional[bytes] = None) -> Dict[str, object]:
    """Reads one ``frame_K.exr`` into numpy arrays, returning only the buffers the file has.
    With ``data``, the file's bytes are those (a shard member) and ``path`` only names it.

    Keys: ``color``, ``noisy``, ``albedo``, ``normal`` (H, W, 3) float32; ``depth`` (H, W) float32
    with the contract's +inf kept where no surface was hit, and ``depth_valid`` = isfinite(depth);
    ``id`` (H, W) uint32 (NO_ID for none); ``surface_class`` (H, W) uint32 (``SURFACE_CLASSES``);
    ``flows`` {J: {"flow", "visible", "reliable"}}, empty if none. ``surface_class`` and
    ``reliable`` are absent in datasets written before them.
    Channels the contract does not name are ignored.
    """
    channels = _open_exr(data if data is not None else Path(path), path)
    frame: Dict[str, object] = {}
    for key, names in _VECTOR_BUFFERS.items():
        stacked = _stack(channels, names, path)
        if stacked is not None:
            frame[key] = stacked
    if _DEPTH in channels:
        frame["depth"] = channels[_DEPTH].astype(np.float32)
        frame["depth_valid"] = np.isfinite(frame["depth"])
    if _ID in channels:
        if channels[_ID].dtype != np.uint32:
            raise FormatError(f"{path}: channel {_ID} is {channels[_ID].dtype}, the contract has uint")
        frame["id"] = channels[_ID]
    if _SURFACE_CLASS in channels:
        if channels[_SURFACE_CLASS].dtype != np.uint32:
            raise FormatError(f"{path}: channel {_SURFACE_CLASS} is {channels[_SURFACE_CLASS].dtype}, the contract has uint")
        frame["surface_class"] = channels[_SURFACE_CLASS]
    frame["flows"] = _flows(channels, path)
    return frame


def check_version(record: Dict[str, object], path) -> Dict[str, object]:
    """``record`` unless its ``contract_version`` is newer than this reader's CONTRACT_VERSION
    (then a FormatError naming ``path``); a record without one predates the field and is read."""
    found = record.get("contract_version", 0) if isinstance(record, dict) else 0
    if not isinstance(found, int) or isinstance(found, bool) or found < 0:
        raise FormatError(f"{path}: contract_version {found!r} is not a whole number")
    if found > CONTRACT_VERSION:
        raise FormatError(
            f"{path}: contract version {found}, but this quintet loader reads contract versions up to "
            f"{CONTRACT_VERSION} (docs/dataset-format.md, \"Versions\"); install a quintet package that "
            f"knows version {found}, or generate the dataset again with this one")
    return record


def read_meta(sample_dir) -> Dict[str, object]:
    """Reads ``sample.json`` and checks that its format is the one this reader knows."""
    path = Path(sample_dir) / "sample.json"
    if not path.is_file():
        raise FileNotFoundError(f"sample.json missing: {path}")
    return parse_meta(path.read_bytes(), path)


def parse_meta(data: bytes, path) -> Dict[str, object]:
    """``sample.json`` from its bytes (``path`` names it in errors), its version and format checked."""
    meta = check_version(json.loads(data), path)
    if meta.get("format") != FORMAT:
        raise FormatError(f"{path}: format {meta.get('format')!r}, this reader knows {FORMAT!r}")
    return meta


def _sha256(path: Path) -> str:
    """Hex sha256 of a file, read in 1 MiB blocks so large frames do not sit in memory twice."""
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def verify_files(sample_dir, meta: Dict[str, object]) -> None:
    """Checks every file listed in ``meta["files"]`` against its recorded size and sha256."""
    sample_dir = Path(sample_dir)
    for name, expected in meta.get("files", {}).items():
        path = sample_dir / name
        if not path.is_file():
            raise FileNotFoundError(f"file listed in sample.json missing: {path}")
        check_file(path, path.stat().st_size, lambda: _sha256(path), expected)


def check_file(path, size: int, sha256: Callable[[], str], expected: Dict[str, object]) -> None:
    """Compares a file's size, then its sha256 (computed only when the size agrees), with what
    sample.json records for it; ChecksumError names ``path``."""
    if size != expected["bytes"]:
        raise ChecksumError(f"{path}: {size} bytes, sample.json records {expected['bytes']}")
    actual = sha256()
    if actual != expected["sha256"]:
        raise ChecksumError(f"{path}: sha256 {actual}, sample.json records {expected['sha256']}")


def check_resolution(frame: Dict[str, object], meta: Dict[str, object], path) -> None:
    """Every image of a frame must be (h, w) for sample.json's resolution [w, h]."""
    width, height = meta["resolution"]
    for key in ("color", "noisy", "albedo", "normal", "depth") + LABEL_KEYS:
        if key in frame and frame[key].shape[:2] != (height, width):
            raise FormatError(f"{path}: {key} is {frame[key].shape[:2]}, sample.json says (h, w) = ({height}, {width})")


def read_sample_frame(sample_dir, meta: Dict[str, object], index: int) -> Dict[str, object]:
    """Reads ``frame_<index>.exr`` of a sample and checks its size against ``meta``."""
    path = Path(sample_dir) / f"frame_{index}.exr"
    frame = read_frame(path)
    check_resolution(frame, meta, path)
    return frame


def read_quintuplet(sample_dir, verify: bool = False) -> Dict[str, object]:
    """Reads a whole sample: {"meta": sample.json, "frames": [read_frame of frame 0 … 4]}.

    With ``verify=True`` every file listed in sample.json is first checked by size and sha256
    (ChecksumError names the file), which catches truncated copies and bit rot.
    """
    meta = read_meta(sample_dir)
    if verify:
        verify_files(sample_dir, meta)
    frames = [read_sample_frame(sample_dir, meta, k) for k in range(FRAME_COUNT)]
    return {"meta": meta, "frames": frames}


def read_manifest(root) -> List[Dict[str, object]]:
    """The manifest's entries in file order; each has at least id, scene, split and path."""
    path = Path(root) / "manifest.jsonl"
    if not path.is_file():
        raise FileNotFoundError(f"no manifest.jsonl in {root}: not a quintet dataset directory")
    entries = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        entry = check_version(json.loads(line), f"{path}:{number}")
        missing = [key for key in ("id", "scene", "split", "path") if key not in entry]
        if missing:
            raise FormatError(f"{path}:{number}: entry lacks {missing}")
        entries.append(entry)
    return entries


def _frame_item(frames: List[Dict[str, object]], key: str, sample_id: str, indices: Sequence[int]):
    """One key over the chosen frames, stacked on a leading frame axis; an error if any lacks it."""
    for frame, index in zip(frames, indices):
        if key not in frame:
            why = _ABSENT_BECAUSE.get(key, "the recipe did not write it")
            raise FormatError(f"sample {sample_id} frame {index} has no {key!r} buffer ({why})")
    return np.stack([frame[key] for frame in frames])


def _flow_items(frames, sample_id: str, indices: Sequence[int]) -> Dict[str, np.ndarray]:
    """``flow_K_to_J`` (H, W, 2) and ``visible_K_to_J`` (H, W) for each ordered pair of chosen frames,
    and ``reliable_K_to_J`` (H, W) for each pair whose frame K has it (datasets written before the
    channel lack it, and an item simply has no such key: there is no value that would not lie)."""
    items = {}
    for frame, k in zip(frames, indices):
        for j in indices:
            if j == k:
                continue
            if j not in frame["flows"]:
                raise FormatError(f"sample {sample_id} frame {k} has no flow_to_{j} channels")
            items[f"flow_{k}_to_{j}"] = frame["flows"][j]["flow"]
            items[f"visible_{k}_to_{j}"] = frame["flows"][j]["visible"]
            if "reliable" in frame["flows"][j]:
                items[f"reliable_{k}_to_{j}"] = frame["flows"][j]["reliable"]
    return items


class QuintupletDataset:
    """Map-style dataset over ``root/manifest.jsonl``, optionally one split ("train", "eval").

    An item is a dict of numpy arrays for the chosen ``frames`` (default the key frames 0, 2, 4
    around the middle target), each buffer stacked on a leading frame axis F:
    ``color``/``noisy``/``albedo``/``normal`` (F, H, W, 3) float32; ``depth`` (F, H, W) float32
    with +inf (no surface) replaced by 0, always with ``depth_valid`` (F, H, W) bool; ``id``
    (F, H, W) uint32; ``surface_class`` (F, H, W) uint32 (codes in ``SURFACE_CLASSES``; asking for
    it from a dataset written before the channel is a FormatError); for "flow", ``flow_K_to_J``
    (H, W, 2) and ``visible_K_to_J`` (H, W) bool between every two chosen frames, with
    ``reliable_K_to_J`` (H, W) bool (where the motion carries the colour) when the frames have it,
    absent when not. Also ``sample`` (its id), ``frames`` (F,) int64 and ``time``
    (F,) float32 from sample.json, and each chosen frame's camera: ``intrinsics`` (F, 3, 3) and
    ``world_to_camera`` (F, 4, 4) float32 (the contract's conventions: pixel centres at x + 0.5,
    camera x right, y down, z forward). ``transform`` gets the item and returns the item to use
    (``quintet.transforms`` has ones that keep all of this consistent).
    Plain Python (``__len__``/``__getitem__``); ``as_torch()`` gives a torch Dataset of tensors laid
    out by ``to_chw``.
    """

    def __init__(
        self,
        root,
        split: Optional[str] = None,
        frames: Sequence[int] = DEFAULT_FRAMES,
        keys: Sequence[str] = DEFAULT_KEYS,
        transform: Optional[Callable[[Dict[str, object]], Dict[str, object]]] = None,
        verify: bool = False,
    ):
        self.root = Path(root)
        self.frames = tuple(int(k) for k in frames)
        self.keys = tuple(keys)
        self.transform = transform
        self.verify = verify
        check_choice(self.frames, self.keys)
        self.card = _read_card(self.root)
        entries = read_manifest(self.root)
        if split is not None:
            _check_split(split, self.card, entries, self.root)
            entries = [e for e in entries if e["split"] == split]
        self.entries = entries

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, i: int) -> Dict[str, object]:
        entry = self.entries[i]
        sample_dir = self.root / entry["path"]
        meta = read_meta(sample_dir)
        if self.verify:
            verify_files(sample_dir, meta)
        loaded = [read_sample_frame(sample_dir, meta, k) for k in self.frames]
        item = make_item(entry["id"], meta, loaded, self.frames, self.keys)
        return self.transform(item) if self.transform is not None else item

    def as_torch(self):
        """This dataset as a ``torch.utils.data.Dataset`` of tensors in CHW layout (imports torch)."""
        return _torch_class()(self)


def make_item(sample_id: str, meta, loaded, frames: Sequence[int], keys: Sequence[str]) -> Dict[str, object]:
    """The item of a sample (see QuintupletDataset) from its sample.json and its chosen frames
    as ``read_frame`` gives them (``loaded``, in the order of ``frames``)."""
    cameras = [meta["frames"][k]["camera"] for k in frames]
    item: Dict[str, object] = {
        "sample": sample_id,
        "frames": np.array(frames, dtype=np.int64),
        "time": np.array([meta["frames"][k]["time"] for k in frames], dtype=np.float32),
        "intrinsics": np.array([c["intrinsics"] for c in cameras], dtype=np.float32),
        "world_to_camera": np.array([c["world_to_camera"] for c in cameras], dtype=np.float32),
    }
    for key in keys:
        if key == "flow":
            item.update(_flow_items(loaded, sample_id, frames))
        elif key == "depth":
            depth = _frame_item(loaded, "depth", sample_id, frames)
            valid = np.isfinite(depth)
            item["depth"] = np.where(valid, depth, np.float32(0))
            item["depth_valid"] = valid
        else:
            item[key] = _frame_item(loaded, key, sample_id, frames)
    return item


def check_choice(frames: Sequence[int], keys: Sequence[str]) -> None:
    """Rejects frame indices outside 0…4 and keys this loader does not produce."""
    bad_frames = [k for k in frames if not 0 <= k < FRAME_COUNT]
    if bad_frames or len(set(frames)) != len(frames) or not frames:
        raise ValueError(f"frames must be distinct indices in 0..{FRAME_COUNT - 1}, got {tuple(frames)}")
    bad_keys = [key for key in keys if key not in ITEM_KEYS]
    if bad_keys:
        raise ValueError(f"unknown keys {bad_keys}; known: {ITEM_KEYS}")


def _read_card(root: Path) -> Optional[Dict[str, object]]:
    """dataset.json when present (the loader needs only the manifest), else None."""
    path = root / "dataset.json"
    return check_version(json.loads(path.read_text()), path) if path.is_file() else None


def _check_split(split: str, card, entries, root: Path) -> None:
    """An unknown split name is an error rather than an empty dataset (a typo like "val")."""
    known = set(card.get("split", {})) if card else set()
    known |= {e["split"] for e in entries}
    if split not in known:
        raise ValueError(f"split {split!r} not in {root}; known splits: {sorted(known)}")


# Keys whose last axis is channels, moved to CHW for torch; per-pixel scalars get a channel axis.
_CHANNELS_LAST = ("color", "noisy", "albedo", "normal", "flow_")
_SCALAR_IMAGES = ("depth", "depth_valid") + LABEL_KEYS + tuple(f"{mask}_" for mask in PAIR_MASKS)


def to_chw(item: Dict[str, object]) -> Dict[str, object]:
    """An item with its images in CHW layout: (F, H, W, 3) -> (F, 3, H, W), (F, H, W) -> (F, 1, H, W),
    (H, W, 2) flows -> (2, H, W), (H, W) masks (visible, reliable) -> (1, H, W); uint32 labels (id,
    surface_class) become int64 (torch's uint32 supports few operations). Other values are
    returned as they are.
    """
    out = {}
    for key, value in item.items():
        if isinstance(value, np.ndarray):
            if value.dtype == np.uint32:
                value = value.astype(np.int64)
            if key.startswith(_CHANNELS_LAST):
                value = np.moveaxis(value, -1, -3)
            elif key.startswith(_SCALAR_IMAGES):
                value = value[..., None, :, :]
            value = np.ascontiguousarray(value)
        out[key] = value
    return out


def from_chw(item: Dict[str, object]) -> Dict[str, object]:
    """The inverse of ``to_chw``: CHW arrays (or torch tensors, moved to numpy) back to the
    loader's layout, int64 labels back to uint32. Lets numpy transforms run on torch items."""
    out = {}
    for key, value in item.items():
        if hasattr(value, "detach") and hasattr(value, "numpy"):  # a torch tensor
            value = value.detach().cpu().numpy()
        if isinstance(value, np.ndarray):
            if key.startswith(_CHANNELS_LAST):
                value = np.moveaxis(value, -3, -1)
            elif key.startswith(_SCALAR_IMAGES):
                value = value[..., 0, :, :]
            if key in LABEL_KEYS:
                value = value.astype(np.uint32)
            value = np.ascontiguousarray(value)
        out[key] = value
    return out


@lru_cache(maxsize=None)
def _torch_class():
    """Builds the torch Dataset subclass on first use, so importing this module never loads torch.

    It is published as ``quintet.dataset.TorchQuintupletDataset`` (via ``__getattr__``), so
    DataLoader workers started by spawn can unpickle it.
    """
    import torch
    import torch.utils.data

    class TorchQuintupletDataset(torch.utils.data.Dataset):
        """A QuintupletDataset whose items are torch tensors, laid out by ``to_chw``."""

        def __init__(self, dataset: QuintupletDataset):
            self.dataset = dataset

        def __len__(self) -> int:
            return len(self.dataset)

        def __getitem__(self, i: int) -> Dict[str, object]:
            item = to_chw(self.dataset[i])
            return {k: torch.from_numpy(v) if isinstance(v, np.ndarray) else v for k, v in item.items()}

    TorchQuintupletDataset.__module__ = __name__
    TorchQuintupletDataset.__qualname__ = "TorchQuintupletDataset"
    return TorchQuintupletDataset


def __getattr__(name: str):
    """Module attribute ``TorchQuintupletDataset``, created (importing torch) when first asked for."""
    if name == "TorchQuintupletDataset":
        return _torch_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _frame_channels(path: Path) -> List[str]:
    """The channel names of one EXR, in the file's (sorted) order."""
    import OpenEXR

    return sorted(OpenEXR.File(str(path), separate_channels=True).channels())


def summarize(root) -> Dict[str, object]:
    """A dataset's summary as plain data: samples per split and scene, resolutions, frames,
    the channels of the first sample's frame_0.exr, and the counts (planned, accepted,
    rejected by reason) from dataset.json, or from rejected.jsonl when there is no card."""
    root = Path(root)
    entries = read_manifest(root)
    card = _read_card(root) or {}
    per_split: Dict[str, Dict[str, int]] = {}
    for entry in entries:
        scenes = per_split.setdefault(entry["split"], {})
        scenes[entry["scene"]] = scenes.get(entry["scene"], 0) + 1
    resolutions: Dict[str, int] = {}
    times = None
    for entry in entries:
        meta = read_meta(root / entry["path"])
        width, height = meta["resolution"]
        resolutions[f"{width}x{height}"] = resolutions.get(f"{width}x{height}", 0) + 1
        if times is None:
            times = [frame["time"] for frame in meta["frames"]]
    channels = _frame_channels(root / entries[0]["path"] / "frame_0.exr") if entries else []
    counts = dict(card.get("counts", {}))
    if not counts:
        rejected_path = root / "rejected.jsonl"
        lines = rejected_path.read_text().splitlines() if rejected_path.is_file() else []
        reasons: Dict[str, int] = {}
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            reason = check_version(json.loads(line), f"{rejected_path}:{number}").get("reason", "unknown")
            reasons[reason] = reasons.get(reason, 0) + 1
        counts = {"accepted": len(entries), "rejected": sum(reasons.values()), "rejected_by_reason": reasons}
    return {
        "root": str(root),
        "format": FORMAT,
        "samples": len(entries),
        "splits": {split: {"samples": sum(s.values()), "scenes": dict(sorted(s.items()))}
                   for split, s in sorted(per_split.items())},
        "resolutions": resolutions,
        "frames": FRAME_COUNT,
        "frame_times": times,
        "channels": channels,
        "counts": counts,
        "renderer": card.get("renderer"),
    }


def format_summary(summary: Dict[str, object]) -> str:
    """``summarize``'s result as the lines ``python -m quintet.dataset`` prints."""
    lines = [f"{summary['root']}: {summary['samples']} samples ({summary['format']})"]
    for split, info in summary["splits"].items():
        scenes = ", ".join(f"{scene} {n}" for scene, n in info["scenes"].items())
        lines.append(f"  {split}: {info['samples']} samples ({scenes})")
    lines.append("  resolution: " + (", ".join(
        f"{res} ({n} samples)" if len(summary["resolutions"]) > 1 else res
        for res, n in summary["resolutions"].items()) or "-"))
    times = summary["frame_times"]
    lines.append(f"  frames: {summary['frames']}" + (f" at times {times}" if times else ""))
    channels = summary["channels"]
    flow_channels = [c.split(".", 1) for c in channels if c.startswith(_FLOW_PREFIX)]
    flows = sorted({group for group, _ in flow_channels})
    # The parts the flow groups have, in the contract's order (reliable only in newer datasets).
    parts = [part for part in (*_FLOW_AXES, _RELIABLE) if part in {p for _, p in flow_channels}]
    plain = [c for c in channels if not c.startswith(_FLOW_PREFIX)]
    lines.append(f"  channels ({len(channels)}): {' '.join(plain)}"
                 + (f" + {'/'.join(flows)}.{'/'.join(parts)}" if flows else ""))
    counts = summary["counts"]
    known = [f"{key} {counts[key]}" for key in ("planned", "accepted", "rejected") if key in counts]
    lines.append("  counts: " + (", ".join(known) or "-"))
    for reason, n in sorted(counts.get("rejected_by_reason", {}).items()):
        lines.append(f"    rejected {reason}: {n}")
    renderer = summary.get("renderer")
    if renderer:
        lines.append("  renderer: " + " ".join(str(renderer[k]) for k in ("backend", "backend_version", "variant") if k in renderer))
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m quintet.dataset DIR [--json]``: prints a summary of a dataset."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m quintet.dataset", description="Summarize a quintet dataset.")
    parser.add_argument("root", help="dataset directory (with manifest.jsonl)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args(argv)
    summary = summarize(args.root)
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
