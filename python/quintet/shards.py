"""Reads the tar shards of ``quintet export --format webdataset`` (docs/dataset-format.md,
"Shards") into the same items as ``quintet.dataset.QuintupletDataset``, sequentially, from a
path or any binary stream read front to back: a local file, ``fsspec.open(url)``,
``smart_open``, the stdout of ``curl`` or ``aws s3 cp URL -``.

    from quintet.shards import QuintupletShards, decode_sample
    for item in QuintupletShards.from_index("EXPORT", split="train"):     # this package alone
        ...

    import functools, webdataset as wds                                    # webdataset's pipeline
    data = wds.WebDataset("EXPORT/train/shard-{000000..000009}.tar", shardshuffle=100)
    data = data.shuffle(1000).map(functools.partial(decode_sample, frames=(0, 2, 4)))

A shard holds one key per sample: ``<key>.sample.json`` (the sample's own, unchanged) and
``<key>.frame_0.exr`` … ``<key>.frame_4.exr``; the key is the sample id with ``%`` written
``%25`` and ``.`` written ``%2E``. ``decode_sample`` checks every member against the size and
sha256 sample.json records (``verify=True``; the bytes are in memory already, so it costs one
hash and no reading) and decodes only the chosen frames. Only numpy and OpenEXR (3.5 or later,
which reads an EXR from memory) are needed; ``webdataset`` is not.
"""

from __future__ import annotations

import hashlib
import json
import os
import tarfile
from typing import Callable, Dict, Iterable, Iterator, Optional, Sequence

from .dataset import (
    DEFAULT_FRAMES,
    DEFAULT_KEYS,
    FormatError,
    check_choice,
    check_file,
    check_resolution,
    make_item,
    parse_meta,
    read_frame,
)

INDEX_FORMAT = "quintet-webdataset/1"
META = "sample.json"


def sample_id(key: str) -> str:
    """The sample id of a shard key (``%2E`` back to ``.``, then ``%25`` back to ``%``)."""
    return key.replace("%2E", ".").replace("%25", "%")


def iter_samples(source, name: Optional[str] = None) -> Iterator[Dict[str, object]]:
    """The samples of one shard, in order, as webdataset groups them before decoding:
    ``{"__key__": key, "__url__": name, "sample.json": bytes, "frame_0.exr": bytes, …}``.

    ``source`` is a path or a binary stream; it is read sequentially (never seeks), so pipes
    work. ``name`` names the shard in errors (default: the path, or the stream's ``name``).
    """
    if isinstance(source, (str, os.PathLike)):
        with open(source, "rb") as stream:
            yield from iter_samples(stream, name or os.fspath(source))
        return
    own = getattr(source, "name", None)  # a pipe's is its file descriptor, which names nothing
    label = name or (own if isinstance(own, str) else "<stream>")
    current: Optional[Dict[str, object]] = None
    seen = set()
    with tarfile.open(fileobj=source, mode="r|") as tar:
        for member in tar:
            key, dot, extension = member.name.partition(".")
            if not member.isfile() or not dot or "/" in member.name:
                raise FormatError(f"{label}: member {member.name!r} is not a file named <key>.<name>: not a quintet shard")
            if current is None or key != current["__key__"]:
                if current is not None:
                    yield current
                if key in seen:
                    raise FormatError(f"{label}: the members of key {key!r} are not consecutive")
                seen.add(key)
                current = {"__key__": key, "__url__": label}
            if extension in current:
                raise FormatError(f"{label}: key {key!r} has {extension!r} twice")
            current[extension] = tar.extractfile(member).read()
    if current is not None:
        yield current


def decode_sample(
    sample: Dict[str, object],
    frames: Sequence[int] = DEFAULT_FRAMES,
    keys: Sequence[str] = DEFAULT_KEYS,
    verify: bool = True,
    transform: Optional[Callable[[Dict[str, object]], Dict[str, object]]] = None,
) -> Dict[str, object]:
    """The item (as QuintupletDataset gives it, with the same ``frames``, ``keys`` and
    ``transform``) of one raw sample: a dict from ``iter_samples`` or from ``webdataset``'s
    ``WebDataset`` before decoding (``__key__``, and the member bytes by name)."""
    frames = tuple(int(k) for k in frames)
    check_choice(frames, keys)
    label = f"{sample.get('__url__', '<shard>')}:{sample['__key__']}"
    if META not in sample:
        raise FormatError(f"{label}: no {META} member")
    meta = parse_meta(sample[META], f"{label}.{META}")
    if meta["id"] != sample_id(sample["__key__"]):
        raise FormatError(f"{label}.{META}: id {meta['id']!r} is not the key's {sample_id(sample['__key__'])!r}")
    if verify:
        _verify_members(sample, meta, label)
    loaded = []
    for k in frames:
        name = f"frame_{k}.exr"
        if name not in sample:
            raise FormatError(f"{label}: no {name} member")
        frame = read_frame(f"{label}.{name}", sample[name])
        check_resolution(frame, meta, f"{label}.{name}")
        loaded.append(frame)
    item = make_item(meta["id"], meta, loaded, frames, tuple(keys))
    return transform(item) if transform is not None else item


def _verify_members(sample: Dict[str, object], meta: Dict[str, object], label: str) -> None:
    """Every member but sample.json against the size and sha256 sample.json records for it."""
    files = meta.get("files", {})
    for name, data in sample.items():
        if name.startswith("__") or name == META:
            continue
        if name not in files:
            raise FormatError(f"{label}.{name}: not listed in sample.json's files")
        check_file(f"{label}.{name}", len(data), lambda: hashlib.sha256(data).hexdigest(), files[name])


def _local(path) -> object:
    return open(path, "rb")


def _join(root, relative: str) -> str:
    """``relative`` under ``root``, a folder or a URL prefix."""
    root = os.fspath(root)
    return f"{root.rstrip('/')}/{relative}" if "://" in root else os.path.join(root, relative)


def read_index(root, opener: Callable[[str], object] = _local) -> Dict[str, object]:
    """An export's ``index.json`` (``root``: its folder, or a URL prefix that ``opener`` opens),
    refused when it is not a finished export of the layout this reader knows."""
    path = _join(root, "index.json")
    with opener(path) as stream:
        index = json.loads(stream.read())
    if index.get("format") != INDEX_FORMAT:
        raise FormatError(f"{path}: format {index.get('format')!r}, this reader knows {INDEX_FORMAT!r}")
    if not index.get("complete"):
        raise FormatError(f"{path}: the export is not complete; rerun the same `quintet export` to finish it")
    return index


class QuintupletShards:
    """An iterable over the items of shards, in order; each shard is a path, a URL that
    ``opener`` opens (``lambda url: fsspec.open(url, "rb")``), or an open binary stream (read
    once). ``frames``, ``keys``, ``transform`` as for QuintupletDataset; ``verify`` checks each
    member's sha256. For a DataLoader with several workers use the webdataset package, which
    splits shards between workers and nodes (docs/training.md)."""

    def __init__(
        self,
        shards: Iterable,
        frames: Sequence[int] = DEFAULT_FRAMES,
        keys: Sequence[str] = DEFAULT_KEYS,
        transform: Optional[Callable[[Dict[str, object]], Dict[str, object]]] = None,
        verify: bool = True,
        opener: Callable[[str], object] = _local,
    ):
        self.shards = list(shards)
        self.frames = tuple(int(k) for k in frames)
        self.keys = tuple(keys)
        check_choice(self.frames, self.keys)
        self.transform = transform
        self.verify = verify
        self.opener = opener

    @classmethod
    def from_index(cls, root, split: str, opener: Callable[[str], object] = _local, **options) -> "QuintupletShards":
        """The shards of one split of an export, as its index.json lists them; ``root`` is the
        export's folder or URL prefix (the split's sample count is in ``read_index``)."""
        index = read_index(root, opener)
        if split not in index["splits"]:
            raise ValueError(f"split {split!r} not in {_join(root, 'index.json')}; known: {sorted(index['splits'])}")
        shards = [_join(root, shard["path"]) for shard in index["splits"][split]["shards"]]
        return cls(shards, opener=opener, **options)

    def __iter__(self) -> Iterator[Dict[str, object]]:
        for shard in self.shards:
            if hasattr(shard, "read"):
                yield from self._items(iter_samples(shard))
            else:
                with self.opener(shard) as stream:
                    yield from self._items(iter_samples(stream, os.fspath(shard)))

    def _items(self, samples: Iterator[Dict[str, object]]) -> Iterator[Dict[str, object]]:
        for sample in samples:
            yield decode_sample(sample, self.frames, self.keys, self.verify, self.transform)
