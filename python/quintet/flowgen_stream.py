"""Live samples from ``quintet flowgen --stream``, without files.

The generator runs as a child process and writes samples to its stdout in the stream framing
of docs/flowgen.md::

    header:  b"QFLOWSTR", u32 version (1), u32 width, u32 height, u32 channel count C,
             C x (u16 name length, UTF-8 name, u8 storage in the EXR files: 0 half, 1 float)
    sample:  u64 index, then C planes of height x width little-endian float32

Only numpy is needed. ``torch_dataset`` wraps the stream as a ``torch.utils.data.IterableDataset``
(torch is imported only when it is called) that shards indices over DataLoader workers.

    from quintet.flowgen_stream import FlowgenStream
    for sample in FlowgenStream(count=1000, seed=1):
        sample["index"], sample["It.R"].shape      # (384, 512) float32
        grouped = group(sample)                    # "It": (3, H, W), "flow_0_to_t": (2, H, W), ...
"""

from __future__ import annotations

import os
import struct
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

MAGIC = b"QFLOWSTR"
VERSION = 1


@dataclass
class StreamHeader:
    """What the stream's header says: sample size and the channel names in plane order."""

    version: int
    width: int
    height: int
    channels: List[Tuple[str, str]]  # (name, "half" or "float" as stored in the EXR files)


def _read_exact(f: IO[bytes], n: int) -> Optional[bytes]:
    """Reads exactly n bytes; None at a clean end of stream, an error on a torn one."""
    data = f.read(n)
    if not data:
        return None
    while len(data) < n:
        more = f.read(n - len(data))
        if not more:
            raise EOFError(f"flowgen stream ended inside a record ({len(data)} of {n} bytes)")
        data += more
    return data


def read_header(f: IO[bytes]) -> StreamHeader:
    """Parses the stream header."""
    head = _read_exact(f, 24)
    if head is None or head[:8] != MAGIC:
        raise ValueError("not a flowgen stream (bad magic); is the command `quintet flowgen --stream`?")
    version, width, height, count = struct.unpack("<4I", head[8:])
    if version != VERSION:
        raise ValueError(f"flowgen stream version {version}, this reader knows {VERSION}")
    channels = []
    for _ in range(count):
        (length,) = struct.unpack("<H", _read_exact(f, 2))
        name = _read_exact(f, length).decode("utf-8")
        (storage,) = _read_exact(f, 1)
        channels.append((name, "float" if storage == 1 else "half"))
    return StreamHeader(version, width, height, channels)


def read_samples(f: IO[bytes], header: StreamHeader) -> Iterator[Dict[str, object]]:
    """Yields samples as dicts: "index" and one (height, width) float32 array per channel."""
    plane = header.width * header.height
    size = 8 + 4 * plane * len(header.channels)
    while True:
        record = _read_exact(f, size)
        if record is None:
            return
        (index,) = struct.unpack("<Q", record[:8])
        planes = np.frombuffer(record, dtype="<f4", offset=8).reshape(len(header.channels), header.height, header.width)
        sample: Dict[str, object] = {"index": index}
        for k, (name, _) in enumerate(header.channels):
            sample[name] = planes[k]
        yield sample


def group(sample: Dict[str, object]) -> Dict[str, np.ndarray]:
    """Stacks a sample's channels into (C, H, W) arrays: "I0", "It", "I1", "A0.albedo", ...,
    "A0.Z", ..., "A0.normal" (when present), "flow_0_to_t", "flow_1_to_t", "mask_t"."""
    groups: Dict[str, List[np.ndarray]] = {}
    for name, value in sample.items():
        if name == "index":
            continue
        prefix, _, last = name.rpartition(".")
        # Components of colours and vectors group under their prefix; depth ("A0.Z") stands alone.
        vector = last in ("R", "G", "B", "X", "Y") or (last == "Z" and prefix.endswith("normal"))
        groups.setdefault(prefix if vector else name, []).append(value)  # order R,G,B / X,Y,Z
    return {k: np.stack(v) for k, v in groups.items()}


def default_command() -> List[str]:
    """The generator command: $QUINTET_BIN (or `quintet` on PATH) plus the `flowgen`
    subcommand, which is left out when the binary itself is the stand-alone `flowgen` example."""
    binary = os.environ.get("QUINTET_BIN", "quintet")
    return [binary] if Path(binary).stem == "flowgen" else [binary, "flowgen"]


class FlowgenStream:
    """An iterable over samples start .. start + count, generated live by a child process.

    Each iteration starts a fresh generator process; leaving the loop early stops it.
    Samples are dicts as from :func:`read_samples`; identical to the EXR files' contents
    before half rounding, and a pure function of (recipe, seed, index).
    """

    def __init__(
        self,
        count: int,
        *,
        start: int = 0,
        seed: int = 0,
        resolution: Tuple[int, int] = (512, 384),
        source: Optional[str] = None,
        coco: Optional[str] = None,
        recipe: Optional[str] = None,
        jobs: Optional[int] = None,
        command: Optional[Sequence[str]] = None,
    ):
        self.count, self.start, self.seed = count, start, seed
        self.resolution = resolution
        self.source, self.coco, self.recipe, self.jobs = source, coco, recipe, jobs
        self.command = list(command) if command is not None else default_command()

    def args(self) -> List[str]:
        """The full command line of the generator process."""
        w, h = self.resolution
        args = self.command + ["--stream", "--count", str(self.count), "--start", str(self.start)]
        args += ["--seed", str(self.seed), "--resolution", f"{w}x{h}"]
        for flag, value in (("--source", self.source), ("--coco", self.coco), ("--recipe", self.recipe), ("--jobs", self.jobs)):
            if value is not None:
                args += [flag, str(value)]
        return args

    def __len__(self) -> int:
        return self.count

    def __iter__(self) -> Iterator[Dict[str, object]]:
        proc = subprocess.Popen(self.args(), stdout=subprocess.PIPE, bufsize=1 << 20)
        finished = False
        try:
            header = read_header(proc.stdout)
            yield from read_samples(proc.stdout, header)
            finished = True
        finally:
            if not finished:
                proc.kill()
            proc.stdout.close()
            code = proc.wait()
        if code != 0:
            raise RuntimeError(f"`{' '.join(self.args())}` exited with status {code}")


def torch_dataset(count: int, **kwargs):
    """A ``torch.utils.data.IterableDataset`` over the stream: every DataLoader worker streams
    its own contiguous share of the indices, so no sample is produced twice. Samples are
    dicts of (C, H, W) float tensors as from :func:`group`, plus "index"."""
    import torch
    from torch.utils.data import IterableDataset, get_worker_info

    start = kwargs.pop("start", 0)

    class FlowgenDataset(IterableDataset):
        def __len__(self):
            return count

        def __iter__(self):
            info = get_worker_info()
            workers, worker = (1, 0) if info is None else (info.num_workers, info.id)
            share = (count + workers - 1) // workers
            first = min(count, worker * share)
            stream = FlowgenStream(min(share, count - first), start=start + first, **kwargs)
            for sample in stream:
                item = {k: torch.from_numpy(v.copy()) for k, v in group(sample).items()}
                item["index"] = sample["index"]
                yield item

    return FlowgenDataset()
