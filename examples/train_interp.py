#!/usr/bin/env python3
"""A reference training run: a small interpolation network trained on a quintet dataset in two
configurations that differ only in their input, scored by `quintet eval --predictions`.

The network interpolates frame k (1, 2 or 3) of a quintuplet from the key frames 0 and 4, as
`quintet eval` does. Its inputs, per configuration:

  colour  the key frames and the `color-flow` method's interpolation of frame k: flow estimated
          from the keys' colour alone by quintet's classical estimator, projected to time k
          (`quintet interp --method color-flow`, computed once per frame and cached);
  aux     the key frames, both warped to frame k by frame k's rendered motion (the contract's
          flow_to_0 and flow_to_4 of frame k, with their visibility), and frame k's albedo,
          normal (turned into camera space) and depth, plus how far each warped key's albedo is
          from frame k's albedo.

Everything else is the same: a small U-Net that outputs, per pixel, softmax weights over its
candidate images (colour: the two keys and the colour-flow frame; aux: the two keys and the two
warped keys) and a residual; L1 loss on colour tonemapped by quintet's fixed operator (the space
the metrics compare in); Adam with a cosine schedule; the same seed. Predictions of the eval
split are written as linear EXR in the `--predictions` layout (docs/training.md, "Evaluating
your model") and scored with `quintet eval --frames all --predictions`, next to the built-in
methods.

    python examples/train_interp.py DATASET --out DIR [--steps 600] [--batch 8] [--width 16]

The quintet binary is --quintet, else $QUINTET_BIN, else `quintet` on PATH. DIR gets
color-flow/ (the cached estimates), <config>/predictions/, <config>/eval/ (report.json,
report.md, pictures/) and summary.json; the results table goes to stdout. Needs torch, numpy,
OpenEXR and the quintet package (pip install "./python[torch]").
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import OpenEXR
import torch
import torch.nn as nn
import torch.nn.functional as F

from quintet.dataset import QuintupletDataset, read_manifest

CONFIGS = ("colour", "aux")
FRAMES = (1, 2, 3)  # the in-between frames, from the keys 0 and 4
KEYS = (0, 4)


# ---------------------------------------------------------------------------------------------
# quintet's fixed tonemap (crates/interp/src/tonemap.rs) and its inverse


def tonemap(linear: torch.Tensor) -> torch.Tensor:
    """Linear colour to display values in [0, 1]: exposure 1, ACES fitted (Narkowicz 2015), sRGB
    OETF, clamp; the operator `quintet eval` scores in."""
    x = torch.nan_to_num(linear, nan=0.0).clamp(0.0, 1.0e4)
    a = ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
    return torch.where(a <= 0.0031308, 12.92 * a, 1.055 * a.clamp_min(1e-12).pow(1 / 2.4) - 0.055)


def untonemap(display: torch.Tensor) -> torch.Tensor:
    """The linear colour whose tonemap is `display` (in [0, 1]): the sRGB decoding, then the
    non-negative root of the ACES fit's quadratic (2.43a − 2.51)x² + (0.59a − 0.03)x + 0.14a = 0,
    so predictions made in display space can be written as the linear EXR the layout asks for."""
    y = display.double().clamp(0.0, 1.0)
    a = torch.where(y <= 0.04045, y / 12.92, ((y + 0.055) / 1.055).pow(2.4))
    qa, qb, qc = 2.43 * a - 2.51, 0.59 * a - 0.03, 0.14 * a
    return ((-qb - (qb * qb - 4 * qa * qc).clamp_min(0).sqrt()) / (2 * qa)).float()


# ---------------------------------------------------------------------------------------------
# Inputs


def warp(image: torch.Tensor, flow: torch.Tensor) -> torch.Tensor:
    """Backward warp: out(p) = image(p + flow(p)), bilinear, edges replicated. image (C, H, W),
    flow (2, H, W) in pixels (x right, y down), the contract's pixel-centre convention."""
    _, h, w = image.shape
    ys, xs = torch.meshgrid(torch.arange(h) + 0.5, torch.arange(w) + 0.5, indexing="ij")
    grid = torch.stack([(xs + flow[0]) * 2 / w - 1, (ys + flow[1]) * 2 / h - 1], -1)
    return F.grid_sample(image[None], grid[None], mode="bilinear", padding_mode="border", align_corners=False)[0]


def chw(array: np.ndarray) -> torch.Tensor:
    """(H, W, C) or (H, W) numpy to a (C, H, W) float tensor."""
    tensor = torch.from_numpy(np.ascontiguousarray(array)).float()
    return tensor.permute(2, 0, 1) if tensor.dim() == 3 else tensor[None]


def read_exr_color(path: Path) -> torch.Tensor:
    channels = OpenEXR.File(str(path), separate_channels=True).channels()
    return torch.stack([torch.from_numpy(channels[c].pixels.astype(np.float32)) for c in "RGB"])


def write_exr_color(path: Path, color: torch.Tensor) -> None:
    """Linear colour (3, H, W) as float R, G, B (the `--predictions` layout)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    channels = {c: np.ascontiguousarray(color[i].numpy().astype(np.float32)) for i, c in enumerate("RGB")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, channels) as exr:
        exr.write(str(path))


def features(config: str, item: dict, color_flow: torch.Tensor | None):
    """(inputs (C, H, W), candidates (N, 3, H, W), target (3, H, W)) for one triplet; an item of
    QuintupletDataset with frames (0, k, 4). Images are display values (tonemapped)."""
    k = int(item["frames"][1])
    t = (k - KEYS[0]) / (KEYS[1] - KEYS[0])
    color = [tonemap(chw(c)) for c in item["color"]]
    key_a, target, key_b = color
    h, w = target.shape[-2:]
    time_plane = torch.full((1, h, w), t)
    if config == "colour":
        estimate = tonemap(color_flow)
        candidates = [key_a, key_b, estimate]
        return torch.cat(candidates + [time_plane]), torch.stack(candidates), target
    flow_a, flow_b = chw(item[f"flow_{k}_to_{KEYS[0]}"]), chw(item[f"flow_{k}_to_{KEYS[1]}"])
    seen_a, seen_b = chw(item[f"visible_{k}_to_{KEYS[0]}"]), chw(item[f"visible_{k}_to_{KEYS[1]}"])
    warped_a, warped_b = warp(key_a, flow_a), warp(key_b, flow_b)
    albedo = [chw(a) for a in item["albedo"]]
    albedo_gap = [(warp(albedo[i], f) - albedo[1]).abs().mean(0, keepdim=True) for i, f in ((0, flow_a), (2, flow_b))]
    # World-space normals into frame k's camera space, so that they mean the same in every scene.
    rotation = torch.from_numpy(item["world_to_camera"][1][:3, :3]).float()
    normal = torch.einsum("ij,jhw->ihw", rotation, chw(item["normal"][1]))
    depth, valid = chw(item["depth"][1]), chw(item["depth_valid"][1])
    scale = depth[valid > 0].median() if valid.any() else torch.tensor(1.0)
    candidates = [key_a, key_b, warped_a, warped_b]
    inputs = candidates + [seen_a, seen_b, albedo[1], normal, depth / scale, valid] + albedo_gap + [time_plane]
    return torch.cat(inputs), torch.stack(candidates), target


class Triplets(torch.utils.data.Dataset):
    """(sample, in-between frame k) pairs of one split, as features of one configuration; with
    `cache`, each is computed once and kept (small datasets), else loaded every time (large ones,
    with DataLoader workers); `crop` > 0 takes a random crop of that size for training."""

    def __init__(self, root: Path, split: str, config: str, color_flow_dir: Path, cache: bool, crop: int = 0):
        keys = ("color",) if config == "colour" else ("color", "albedo", "normal", "depth", "flow")
        self.data = {k: QuintupletDataset(root, split=split, frames=(KEYS[0], k, KEYS[1]), keys=keys) for k in FRAMES}
        self.pairs = [(i, k) for i in range(len(self.data[FRAMES[0]])) for k in FRAMES]
        self.config, self.color_flow_dir, self.crop = config, color_flow_dir, crop
        self.cache = {} if cache else None

    def __len__(self) -> int:
        return len(self.pairs)

    def sample_id(self, index: int) -> str:
        i, _ = self.pairs[index]
        return self.data[FRAMES[0]].entries[i]["id"]

    def full(self, index: int):
        if self.cache is not None and index in self.cache:
            return self.cache[index]
        i, k = self.pairs[index]
        item = self.data[k][i]
        estimate = read_exr_color(self.color_flow_dir / item["sample"] / f"frame_{k}.exr") if self.config == "colour" else None
        result = features(self.config, item, estimate)
        if self.cache is not None:
            self.cache[index] = result
        return result

    def __getitem__(self, index: int):
        inputs, candidates, target = self.full(index)
        h, w = target.shape[-2:]
        if self.crop and (h > self.crop or w > self.crop):
            # torch's generator: DataLoader seeds it per worker (numpy's would repeat across workers).
            y, x = (int(torch.randint(0, max(1, n - self.crop + 1), ())) for n in (h, w))
            window = (slice(None), slice(y, y + self.crop), slice(x, x + self.crop))
            inputs, candidates, target = inputs[window], candidates[(slice(None),) + window], target[window]
        return inputs, candidates, target


def color_flow_estimates(quintet: str, root: Path, out: Path) -> int:
    """Runs `quintet interp --method color-flow` for every sample and in-between frame not yet in
    `out`; returns how many it computed."""
    computed = 0
    for entry in read_manifest(root):
        for k in FRAMES:
            path = out / entry["id"] / f"frame_{k}.exr"
            if path.is_file():
                continue
            path.parent.mkdir(parents=True, exist_ok=True)
            cmd = [quintet, "interp", str(root / entry["path"]), "--method", "color-flow", "--frame", str(k), "--out", str(path)]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            computed += 1
    return computed


# ---------------------------------------------------------------------------------------------
# The network


def block(inputs: int, outputs: int) -> nn.Module:
    return nn.Sequential(nn.Conv2d(inputs, outputs, 3, padding=1), nn.LeakyReLU(0.1),
                         nn.Conv2d(outputs, outputs, 3, padding=1), nn.LeakyReLU(0.1))


class BlendNet(nn.Module):
    """A three-level U-Net; per pixel it weighs the candidate images (softmax) and adds a
    residual. The head starts at zero: the first prediction is the candidates' plain average."""

    def __init__(self, inputs: int, candidates: int, width: int):
        super().__init__()
        c1, c2, c3 = width, 2 * width, 3 * width
        self.enc1, self.enc2, self.enc3 = block(inputs, c1), block(c1, c2), block(c2, c3)
        self.dec2, self.dec1 = block(c3 + c2, c2), block(c2 + c1, c1)
        self.head = nn.Conv2d(c1, candidates + 3, 3, padding=1)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)
        self.candidates = candidates

    def forward(self, inputs: torch.Tensor, candidates: torch.Tensor) -> torch.Tensor:
        e1 = self.enc1(inputs)
        e2 = self.enc2(F.avg_pool2d(e1, 2, ceil_mode=True))
        e3 = self.enc3(F.avg_pool2d(e2, 2, ceil_mode=True))
        up = lambda x, like: F.interpolate(x, size=like.shape[-2:], mode="bilinear", align_corners=False)  # noqa: E731
        d2 = self.dec2(torch.cat([up(e3, e2), e2], 1))
        d1 = self.dec1(torch.cat([up(d2, e1), e1], 1))
        out = self.head(d1)
        weights = out[:, : self.candidates].softmax(1)
        return (weights[:, :, None] * candidates).sum(1) + out[:, self.candidates :]


# ---------------------------------------------------------------------------------------------
# Training and evaluation


def train(config: str, args, device: torch.device, root: Path, out: Path) -> dict:
    torch.manual_seed(args.seed)
    data = Triplets(root, "train", config, out / "color-flow", cache=not args.no_cache, crop=args.crop)
    inputs, candidates, _ = data[0]
    model = BlendNet(inputs.shape[0], candidates.shape[0], args.width).to(device)
    params = sum(p.numel() for p in model.parameters())
    optimizer = torch.optim.Adam(model.parameters(), lr=args.lr)
    schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: 0.5 * (1 + math.cos(math.pi * s / args.steps)))
    loader = torch.utils.data.DataLoader(data, batch_size=args.batch, shuffle=True, drop_last=len(data) > args.batch,
                                         num_workers=args.workers, generator=torch.Generator().manual_seed(args.seed))
    print(f"{config}: {len(data)} training triplets, {inputs.shape[0]} input channels, {candidates.shape[0]} candidates, "
          f"{params} parameters", flush=True)
    losses, step, start, cpu_start = [], 0, time.monotonic(), time.process_time()
    while step < args.steps:
        for inputs, candidates, target in loader:
            inputs, candidates, target = inputs.to(device), candidates.to(device), target.to(device)
            loss = F.l1_loss(model(inputs, candidates), target)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            schedule.step()
            losses.append(loss.item())
            step += 1
            if step % args.log_every == 0 or step == args.steps:
                print(f"{config}: step {step}/{args.steps} loss {np.mean(losses[-args.log_every:]):.4f} "
                      f"({time.monotonic() - start:.0f} s)", flush=True)
            if step == args.steps:
                break
    seconds, cpu_seconds = time.monotonic() - start, time.process_time() - cpu_start
    window = max(1, min(10, len(losses) // 4))
    return {"model": model, "params": params, "triplets": len(data), "seconds": seconds, "cpu_seconds": cpu_seconds,
            "losses": losses,
            "loss_first": float(np.mean(losses[:window])), "loss_last": float(np.mean(losses[-window:]))}


@torch.no_grad()
def predict(config: str, model: nn.Module, device: torch.device, root: Path, out: Path) -> Path:
    """Writes every eval-split in-between frame as DIR/<config>/predictions/<id>/frame_<k>.exr."""
    data = Triplets(root, "eval", config, out / "color-flow", cache=False)
    folder = out / config / "predictions"
    shutil.rmtree(folder, ignore_errors=True)
    model.eval()
    for index in range(len(data)):
        inputs, candidates, _ = data[index]
        display = model(inputs[None].to(device), candidates[None].to(device))[0].clamp(0, 1).cpu()
        write_exr_color(folder / data.sample_id(index) / f"frame_{data.pairs[index][1]}.exr", untonemap(display))
    return folder


def evaluate(quintet: str, root: Path, predictions: Path, report: Path) -> dict:
    cmd = [quintet, "eval", str(root), "--split", "eval", "--frames", "all", "--out", str(report),
           "--predictions", str(predictions)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return json.loads((report / "report.json").read_text())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dataset", type=Path, help="a quintet dataset with train and eval splits")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--configs", default=",".join(CONFIGS), help="which configurations, comma-separated")
    parser.add_argument("--steps", type=int, default=600, help="optimizer steps per configuration")
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--lr", type=float, default=2e-3)
    parser.add_argument("--width", type=int, default=16, help="channels of the U-Net's first level (then 2x, 3x)")
    parser.add_argument("--crop", type=int, default=0, help="train on random crops of this size (0: whole frames)")
    parser.add_argument("--workers", type=int, default=0, help="DataLoader workers (with --no-cache)")
    parser.add_argument("--no-cache", action="store_true", help="load every triplet from disk each time (large datasets)")
    parser.add_argument("--device", default="auto", help="cpu, cuda, or auto (cuda when available)")
    parser.add_argument("--threads", type=int, help="torch's CPU threads (default: torch's choice); 1 where the "
                        "cores are shared, since waiting threads spin")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--log-every", type=int, default=50)
    parser.add_argument("--quintet", default=os.environ.get("QUINTET_BIN", "quintet"), help="the quintet binary")
    args = parser.parse_args(argv)
    configs = [c for c in args.configs.split(",") if c]
    unknown = sorted(set(configs) - set(CONFIGS))
    if unknown:
        parser.error(f"unknown configurations {unknown}; known: {list(CONFIGS)}")
    if shutil.which(args.quintet) is None:
        parser.error(f"no quintet binary at {args.quintet!r}: give --quintet or set QUINTET_BIN")
    device = torch.device(("cuda" if torch.cuda.is_available() else "cpu") if args.device == "auto" else args.device)
    if args.threads:
        torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)

    start = time.monotonic()
    computed = color_flow_estimates(args.quintet, args.dataset, args.out / "color-flow") if "colour" in configs else 0
    print(f"color-flow estimates: {computed} computed in {time.monotonic() - start:.0f} s", flush=True)
    summary = {"dataset": str(args.dataset), "device": str(device), "torch_threads": torch.get_num_threads(),
               "settings": {k: v for k, v in vars(args).items() if k not in ("dataset", "out")}, "configs": {}}
    summary["settings"]["out"] = str(args.out)
    for config in configs:
        result = train(config, args, device, args.dataset, args.out)
        report = evaluate(args.quintet, args.dataset, predict(config, result.pop("model"), device, args.dataset, args.out),
                          args.out / config / "eval")
        scored = report["methods"]["predictions"]
        summary["configs"][config] = {**{k: v for k, v in result.items() if k != "losses"},
                                      "loss_curve": result["losses"], "psnr": scored["psnr"], "ssim": scored["ssim"],
                                      "flip": scored["flip"]}
        summary["eval"] = {"samples": report["samples"], "frames": report["frames"],
                           "builtin": {name: {"psnr": m["psnr"], "ssim": m["ssim"]} for name, m in report["methods"].items()
                                       if name != "predictions"}}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")

    print(f"\n{summary['eval']['samples']} eval samples x frames {summary['eval']['frames']} "
          f"(quintet eval --frames all); training on {device}:\n")
    print("| model | input | parameters | steps | train s (CPU s) | loss first -> last | PSNR (dB) | SSIM |")
    print("| --- | --- | ---: | ---: | ---: | --- | ---: | ---: |")
    for config, r in summary["configs"].items():
        print(f"| net | {config} | {r['params']} | {args.steps} | {r['seconds']:.0f} ({r['cpu_seconds']:.0f}) | "
              f"{r['loss_first']:.4f} -> {r['loss_last']:.4f} | {r['psnr']:.2f} | {r['ssim']:.4f} |")
    for name, m in summary["eval"]["builtin"].items():
        print(f"| {name} (built-in) | | | | | | {m['psnr']:.2f} | {m['ssim']:.4f} |")
    if set(CONFIGS) <= set(summary["configs"]):
        gap = summary["configs"]["aux"]["psnr"] - summary["configs"]["colour"]["psnr"]
        print(f"\naux - colour: {gap:+.2f} dB PSNR (the seed paper: +7.2 dB, 38.5 vs 31.3, on its data)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
