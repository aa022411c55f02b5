#!/usr/bin/env python3
"""Pretrains a tiny optical-flow network on the live `quintet flowgen --stream` and says whether
the stream keeps the training loop fed.

The network sees frames 0 and t of each layered synthetic sample (docs/flowgen.md) and predicts
flow_0_to_t (I0(p) = It(p + flow_0_to_t(p))); the loss is the mean endpoint error in pixels.
Samples come straight from the generator's stdout through quintet.flowgen_stream, read by one
thread into a small queue (the generator itself runs --jobs worker threads), so nothing touches
the disk. Before training, the stream is timed alone for a few samples.

The paper's motions are in pixels of 512x384 samples (uniform flow lengths ~ Gamma(1.2, 25) px,
local ones ~ Gamma(1.1, 15) px); at a smaller --resolution they would cross much of the image, so
both scales are multiplied by width / 512 (a --recipe for the generator, written to a temporary
file) unless --paper-motion is given.

    python examples/pretrain_flow.py [--steps 200] [--batch 8] [--resolution 128x96] [--jobs N]

It prints the loss, then: samples/s the stream produces alone, samples/s the loop consumed,
and how long the loop waited on the stream (after its first batch). The quintet binary is
--quintet, else $QUINTET_BIN, else `quintet` on PATH. --summary FILE writes the figures and the
loss curve as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from quintet.flowgen_stream import FlowgenStream, group


class FlowNet(nn.Module):
    """A one-level PWC-style net: shared features of both frames at half resolution, their local
    correlation over displacements of ±RADIUS (±2 RADIUS pixels at full resolution), the
    correlation's soft-argmax as a first flow, and a small decoder that refines it. Tried here at
    64x48 for 400-800 steps: a plain U-Net of about the same size, and this net at quarter
    resolution, learned nothing better than predicting zero flow; this one goes below it."""

    RADIUS = 4

    def __init__(self, width: int):
        super().__init__()
        conv = lambda i, o, s=1: nn.Sequential(nn.Conv2d(i, o, 3, s, 1), nn.LeakyReLU(0.1))  # noqa: E731
        self.features = nn.Sequential(conv(3, width, 2), conv(width, width), conv(width, 2 * width), conv(2 * width, 2 * width))
        displacements = (2 * self.RADIUS + 1) ** 2
        self.decoder = nn.Sequential(conv(displacements + 2 * width + 2, 2 * width), conv(2 * width, 2 * width),
                                     nn.Conv2d(2 * width, 2, 3, 1, 1))
        r = torch.arange(-self.RADIUS, self.RADIUS + 1, dtype=torch.float32)
        dy, dx = torch.meshgrid(r, r, indexing="ij")
        self.register_buffer("offsets", torch.stack([dx.flatten(), dy.flatten()]).view(1, 2, -1, 1, 1))

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        # Unit feature vectors, so that the correlation is a cosine and its softmax is peaked (×10)
        # from the start: with raw features it is nearly uniform and the soft-argmax stays at zero.
        f0, ft = (F.normalize(self.features(x), dim=1) for x in (frames[:, :3], frames[:, 3:]))
        h, w = f0.shape[-2:]
        padded = F.pad(ft, [self.RADIUS] * 4)
        size = 2 * self.RADIUS + 1
        # corr[:, d](p) = <f0(p), ft(p + d)>: frame 0's pixel p is seen at p + flow_0_to_t(p) in frame t.
        corr = 10 * torch.stack([(f0 * padded[:, :, y:y + h, x:x + w]).sum(1) for y in range(size) for x in range(size)], 1)
        first = (corr.softmax(1)[:, None] * self.offsets).sum(2)  # in half-resolution pixels
        coarse = first + self.decoder(torch.cat([corr, f0, first], 1))
        scale = frames.shape[-1] / w
        return scale * F.interpolate(coarse, size=frames.shape[-2:], mode="bilinear", align_corners=False)


def batch_of(samples) -> tuple[torch.Tensor, torch.Tensor]:
    grouped = [group(s) for s in samples]
    frames = torch.from_numpy(np.stack([np.concatenate([g["I0"], g["It"]]) for g in grouped]))
    flow = torch.from_numpy(np.stack([g["flow_0_to_t"] for g in grouped]))
    return frames, flow


def scaled_recipe(width: int) -> str:
    """A generator recipe with the paper's flow magnitudes scaled from 512 pixels wide to `width`."""
    factor = width / 512
    recipe = {"uniform_magnitude": {"shape": 1.2, "scale": 25.0 * factor},
              "local": {"probability": 0.5, "grid": {"min": 2, "max": 5}, "magnitude": {"shape": 1.1, "scale": 15.0 * factor}}}
    file = tempfile.NamedTemporaryFile("w", prefix="flowgen-recipe-", suffix=".json", delete=False)
    with file:
        json.dump(recipe, file)
    return file.name


def stream(args, count: int, seed: int) -> FlowgenStream:
    return FlowgenStream(count, seed=seed, resolution=args.resolution, jobs=args.jobs, recipe=args.recipe,
                         command=args.command)


def stream_alone(args, count: int) -> float:
    """Samples per second of the stream read with nothing else running (start-up excluded)."""
    first = None
    for n, _ in enumerate(stream(args, count + 1, args.seed + 1)):
        if first is None:
            first = time.monotonic()
    return n / (time.monotonic() - first) if n else float("nan")


def reader(stream: FlowgenStream, out: queue.Queue, failure: list) -> None:
    try:
        for sample in stream:
            out.put(sample)
    except Exception as error:  # handed to the training loop, which re-raises it
        failure.append(error)
    finally:
        out.put(None)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--resolution", default="128x96", help="WIDTHxHEIGHT of the generated samples")
    parser.add_argument("--jobs", type=int, default=None, help="generator threads (default: all cores)")
    parser.add_argument("--width", type=int, default=16, help="channels of the first level")
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--prefetch", type=int, default=32, help="samples the reader thread may hold")
    parser.add_argument("--probe", type=int, default=32, help="samples timed with the stream alone")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--log-every", type=int, default=20)
    parser.add_argument("--device", default="auto", help="cpu, cuda, or auto (cuda when available)")
    parser.add_argument("--threads", type=int, help="torch's CPU threads (default: torch's choice); 1 where the "
                        "cores are shared, since waiting threads spin")
    parser.add_argument("--quintet", default=os.environ.get("QUINTET_BIN", "quintet"), help="the quintet binary")
    parser.add_argument("--paper-motion", action="store_true", help="keep the paper's flow lengths in pixels")
    parser.add_argument("--summary", type=Path, help="write the figures and the loss curve here as JSON")
    args = parser.parse_args(argv)
    args.resolution = tuple(int(v) for v in args.resolution.lower().split("x"))
    args.recipe = None if args.paper_motion else scaled_recipe(args.resolution[0])
    args.command = [args.quintet] if Path(args.quintet).stem == "flowgen" else [args.quintet, "flowgen"]
    device = torch.device(("cuda" if torch.cuda.is_available() else "cpu") if args.device == "auto" else args.device)
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)

    alone = stream_alone(args, args.probe) if args.probe else float("nan")
    print(f"stream alone: {alone:.1f} samples/s at {args.resolution[0]}x{args.resolution[1]} "
          f"(jobs {args.jobs or 'all cores'})", flush=True)

    model = FlowNet(args.width).to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=args.lr)
    samples: queue.Queue = queue.Queue(maxsize=args.prefetch)
    failure: list = []
    live = stream(args, args.steps * args.batch, args.seed)
    threading.Thread(target=reader, args=(live, samples, failure), daemon=True).start()

    losses, zero, waited, waits, start = [], [], 0.0, 0, time.monotonic()
    fed = None  # when the first batch was complete: the stream's start-up is not counted as waiting
    for step in range(1, args.steps + 1):
        batch = []
        while len(batch) < args.batch:
            if fed is not None and samples.empty():
                waits += 1
            before = time.monotonic()
            sample = samples.get()
            if fed is not None:
                waited += time.monotonic() - before
            if sample is None:
                raise RuntimeError(f"the flowgen stream ended early: {failure[0] if failure else 'no error given'}")
            batch.append(sample)
        if fed is None:
            fed = time.monotonic()
        frames, flow = (t.to(device) for t in batch_of(batch))
        loss = (model(frames) - flow).norm(dim=1).mean()
        zero.append(flow.norm(dim=1).mean().item())
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
        if step % args.log_every == 0 or step == args.steps:
            print(f"step {step}/{args.steps} endpoint error {np.mean(losses[-args.log_every:]):.3f} px "
                  f"(zero flow: {np.mean(zero[-args.log_every:]):.3f}; {time.monotonic() - start:.0f} s)", flush=True)
    end = time.monotonic()
    relative = [loss / z for loss, z in zip(losses, zero)]
    consumed = (args.steps - 1) * args.batch / (end - fed) if args.steps > 1 else float("nan")
    window = max(1, min(10, len(losses) // 4))
    result = {
        "resolution": list(args.resolution), "steps": args.steps, "batch": args.batch, "jobs": args.jobs,
        "device": str(device), "parameters": sum(p.numel() for p in model.parameters()),
        "stream_alone_samples_per_s": alone, "consumed_samples_per_s": consumed,
        "startup_s": fed - start, "loop_s": end - fed, "waited_s": waited, "waits": waits,
        "loss_first": float(np.mean(losses[:window])), "loss_last": float(np.mean(losses[-window:])),
        "zero_flow_first": float(np.mean(zero[:window])), "zero_flow_last": float(np.mean(zero[-window:])),
        # The endpoint error over that of zero flow on the same batch: batches differ in how far
        # things move, and this ratio takes that out (below 1: better than predicting nothing).
        "relative_first": float(np.mean(relative[:window])), "relative_last": float(np.mean(relative[-window:])),
        "loss_curve": losses, "zero_flow_curve": zero,
    }
    verdict = "kept the loop fed" if waited < 0.05 * (end - fed) else "did NOT keep the loop fed"
    print(f"\nstream alone {alone:.1f} samples/s; the loop consumed {consumed:.1f} samples/s over {end - fed:.1f} s "
          f"after a {fed - start:.1f} s start-up; it waited {waited:.2f} s on the stream ({waits} times): "
          f"the stream {verdict}. Endpoint error {result['loss_first']:.3f} -> {result['loss_last']:.3f} px "
          f"(predicting zero flow: {result['zero_flow_first']:.3f} -> {result['zero_flow_last']:.3f} px on the same batches; "
          f"their ratio {result['relative_first']:.3f} -> {result['relative_last']:.3f}).")
    if args.summary:
        args.summary.write_text(json.dumps(result, indent=1) + "\n")
    if args.recipe:
        os.unlink(args.recipe)
    return 0


if __name__ == "__main__":
    sys.exit(main())
