"""Augmentations for quintuplet items that keep the geometry true (docs/training.md).

They work on the dict a ``QuintupletDataset`` item is (numpy, frames stacked on axis 0, images
H x W x C) and return a new dict; the input is never modified. After any of them, and any
composition, the item still follows the contract: ``p + flow_K_to_J(p)`` is where frame J sees the
surface point that frame K sees at pixel centre ``p``; ``visible_K_to_J`` is 1 only where that point
is inside frame J (the new frame) and not occluded; ``reliable_K_to_J`` is 1 where the motion from
that pixel carries its colour; ``depth`` is camera z; ``normal`` is a world-space unit normal;
``id`` and ``surface_class`` are the first hit's; ``intrinsics`` and ``world_to_camera`` project
world points to the new pixels.

    from quintet.dataset import QuintupletDataset
    from quintet.transforms import Compose, RandomCrop, HorizontalFlip, TimeReversal, ColorJitter
    augment = Compose([RandomCrop(48, 32), HorizontalFlip(), TimeReversal(), ColorJitter()], seed=7)
    data = QuintupletDataset("OUT", split="train", keys=("color", "depth", "normal", "flow"),
                             transform=augment)

Deterministic operations are functions (``crop``, ``hflip``, ``vflip``, ``reverse_time``,
``resize``, ``jitter_colour``); the random ones are classes that take a seed (an int, a
``numpy.random.Generator`` or None) and draw from their own generator at each call. ``Compose``
runs a list of them and can reseed them all from one seed; in DataLoader workers pass
``worker_init_fn=quintet.transforms.worker_init_fn`` so that each worker (and epoch) draws
differently. ``on_tensors(transform)`` runs a transform on a torch item in CHW layout (what
``QuintupletDataset.as_torch()`` yields).

What the geometric transforms do to each buffer:

- crop: every image is cut to the same window; flows keep their values (a translation of both
  frames cancels); visibility is cleared where the target falls outside the window on a side
  that was cut; reliability is only cut (below); cx, cy shift by the window's origin.
- flips: images, labels and masks mirrored; the flow component along the flipped axis negated;
  cx -> W - cx (cy -> H - cy), skew negated. A flipped image is what a proper camera sees of a
  mirrored world, so the world is mirrored through the plane x = 0 (y = 0 for a vertical flip)
  of the reference camera (the middle chosen frame): world-space normals become ``S n``, with
  ``S`` that reflection, so in the reference camera's space their x (y) component is negated;
  every frame's ``world_to_camera`` becomes ``D . world_to_camera . S`` (D = diag(-1, 1, 1) or
  diag(1, -1, 1)), which stays a rotation and translation; depth is unchanged.
- time reversal: the chosen frames in reverse order (the ``frames`` indices stay, the content
  behind them is reversed: frame frames[i] now holds what frames[F-1-i] held); each
  ``flow_A_to_B`` (and its ``visible_``, ``reliable_``) becomes the old ``flow_pi(A)_to_pi(B)``;
  times become t[0] + t[F-1] - t.
- resize: colour by area averaging (downscale) or bilinear interpolation (upscale); every other
  buffer (albedo, normal, depth, depth_valid, the labels id and surface_class, flow, visibility,
  reliability) by nearest pixel, so that no value is a blend of two surfaces (the contract's
  "first hit through the pixel centre") and no label a code between two; flows scaled by the
  size ratio; fx, skew, cx scaled by the x ratio, fy, cy by the y ratio.
- colour jitter: brightness, contrast, saturation, gamma on ``color`` and ``noisy`` only, with the
  same parameters for every frame of the item; nothing else is touched.

Labels and masks (``quintet.dataset.LABEL_KEYS``, ``PAIR_MASKS``): ``id`` and ``surface_class``
are categories of each frame's pixels, moved as whole pixels and never interpolated. The masks
``visible_K_to_J`` and ``reliable_K_to_J`` belong to frame K's pixels and move exactly as those
pixels do, but they say different things. Visibility is about where the flow lands, so a crop
clears it where the target left the new frame J. Reliability is about the pixel's own surface
point: its class (opaque, emissive or environment) and whether its direct lighting is the same
in frame J (no shadow or light moving across it). None of the transforms changes that, so it is
never recomputed: a crop only cuts it (where a target left the window the pixel is no longer
visible, yet its motion would still carry its colour: the masks are independent, and a loss
that wants both multiplies them, as the contract says); a flip
mirrors the world together with its lights, which leaves the lighting of every point as it was;
time reversal takes the old ``reliable_pi(K)_to_pi(J)`` with its flow; colour jitter maps every
frame's colour by the same function, so colour that moved with a point still does. A resize
takes each new pixel's reliability from the same source pixel as its flow and class; when
shrinking, its colour is an average over several source pixels while the mask is the centre
one's, so along the edge of an unreliable region (a mirror, a moving shadow) a pixel may be
marked reliable whose colour is partly unreliable, as its flow is partly another pixel's.

Keys this module does not know are passed through unchanged.
"""

from __future__ import annotations

import re
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .dataset import LABEL_KEYS, PAIR_MASKS

Item = Dict[str, object]
Seed = Union[None, int, np.random.Generator, np.random.SeedSequence]

# Per-frame images: (F, H, W, 3) and (F, H, W). Colour is the photometric part.
COLOUR_KEYS = ("color", "noisy")
FRAME_VECTOR_KEYS = ("color", "noisy", "albedo", "normal")
FRAME_SCALAR_KEYS = ("depth", "depth_valid") + LABEL_KEYS
_PAIR_KEY = re.compile(rf"^(flow|{'|'.join(PAIR_MASKS)})_(\d+)_to_(\d+)$")
# Rec. 709 luminance of linear-light RGB, for saturation and contrast.
_LUMA = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


# ---------------------------------------------------------------------------------------------
# Helpers


def _rng(seed: Seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def image_size(item: Item) -> Tuple[int, int]:
    """(width, height) of an item's images."""
    for key in FRAME_VECTOR_KEYS + FRAME_SCALAR_KEYS:
        if key in item:
            shape = np.shape(item[key])
            return int(shape[2]), int(shape[1])
    for key, value in item.items():
        if _PAIR_KEY.match(key):
            shape = np.shape(value)
            return int(shape[1]), int(shape[0])
    raise ValueError("the item has no image buffer (color, albedo, normal, depth, id, surface_class, flow_K_to_J …)")


def _pairs(item: Item) -> List[Tuple[int, int]]:
    """The (K, J) of every flow_K_to_J in the item."""
    pairs = []
    for key in item:
        match = _PAIR_KEY.match(key)
        if match and match.group(1) == "flow":
            pairs.append((int(match.group(2)), int(match.group(3))))
    return sorted(pairs)


def _masks(item: Item, k: int, j: int) -> List[Tuple[str, str]]:
    """(mask kind, key) of each of pair (K, J)'s masks the item has (``PAIR_MASKS``)."""
    return [(mask, f"{mask}_{k}_to_{j}") for mask in PAIR_MASKS if f"{mask}_{k}_to_{j}" in item]


def _centres(height: int, width: int) -> Tuple[np.ndarray, np.ndarray]:
    """Pixel centre coordinates (x + 0.5, y + 0.5), each (H, W) float64."""
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float64)
    return xx + 0.5, yy + 0.5


# ---------------------------------------------------------------------------------------------
# Deterministic operations


def crop(item: Item, x: int, y: int, width: int, height: int) -> Item:
    """The window [x, x + width) x [y, y + height) of every image (see the module docstring)."""
    full_w, full_h = image_size(item)
    if not (0 <= x and 0 <= y and width > 0 and height > 0 and x + width <= full_w and y + height <= full_h):
        raise ValueError(f"crop window x={x} y={y} {width}x{height} is not inside the {full_w}x{full_h} image")
    out = dict(item)
    for key in FRAME_VECTOR_KEYS + FRAME_SCALAR_KEYS:
        if key in item:
            out[key] = np.ascontiguousarray(item[key][:, y:y + height, x:x + width])
    cx, cy = _centres(full_h, full_w)
    for k, j in _pairs(item):
        flow = item[f"flow_{k}_to_{j}"]
        out[f"flow_{k}_to_{j}"] = np.ascontiguousarray(flow[y:y + height, x:x + width])
        for mask, key in _masks(item, k, j):
            value = item[key]
            if mask == "visible":  # where the flow lands: cleared where it leaves the window
                tx, ty = cx + flow[..., 0], cy + flow[..., 1]
                inside = np.ones(tx.shape, dtype=bool)
                if x > 0:
                    inside &= tx >= x
                if x + width < full_w:
                    inside &= tx < x + width
                if y > 0:
                    inside &= ty >= y
                if y + height < full_h:
                    inside &= ty < y + height
                value = value & inside
            out[key] = np.ascontiguousarray(value[y:y + height, x:x + width])
    if "intrinsics" in item:
        k = np.array(item["intrinsics"], dtype=np.float64)
        k[:, 0, 2] -= x
        k[:, 1, 2] -= y
        out["intrinsics"] = k.astype(np.asarray(item["intrinsics"]).dtype)
    return out


def _flip(item: Item, axis: int) -> Item:
    """Mirror along x (axis 0) or y (axis 1); see ``hflip``."""
    width, height = image_size(item)
    extent = (width, height)[axis]
    out = dict(item)
    # Image axes: per-frame buffers (F, H, W, …) have x at 2 and y at 1; pair buffers (H, W, …)
    # have x at 1 and y at 0.
    frame_axis, pair_axis = (2, 1) if axis == 0 else (1, 0)
    for key in FRAME_VECTOR_KEYS + FRAME_SCALAR_KEYS:
        if key in item:
            out[key] = np.ascontiguousarray(np.flip(item[key], axis=frame_axis))
    for k, j in _pairs(item):
        flow = np.flip(item[f"flow_{k}_to_{j}"], axis=pair_axis).copy()
        flow[..., axis] = -flow[..., axis]
        out[f"flow_{k}_to_{j}"] = flow
        for _, key in _masks(item, k, j):
            out[key] = np.ascontiguousarray(np.flip(item[key], axis=pair_axis))
    if "intrinsics" in item:
        k = np.array(item["intrinsics"], dtype=np.float64)
        k[:, axis, 2] = extent - k[:, axis, 2]
        k[:, 0, 1] = -k[:, 0, 1]
        out["intrinsics"] = k.astype(np.asarray(item["intrinsics"]).dtype)
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0] if axis == 0 else [1.0, -1.0, 1.0, 1.0])
    if "world_to_camera" in item:
        w2c = np.asarray(item["world_to_camera"], dtype=np.float64)
        ref = w2c[len(w2c) // 2]
        # S: the reflection of the world through the reference camera's plane x = 0 (y = 0).
        reflect = np.linalg.inv(ref) @ mirror @ ref
        out["world_to_camera"] = (mirror @ w2c @ reflect).astype(np.asarray(item["world_to_camera"]).dtype)
        if "normal" in item:
            normal = np.asarray(out["normal"])
            out["normal"] = np.ascontiguousarray((normal.astype(np.float64) @ reflect[:3, :3].T).astype(normal.dtype))
    elif "normal" in item:
        raise ValueError("a flip mirrors world-space normals through the camera, and this item has no "
                         "world_to_camera (QuintupletDataset items have it)")
    return out


def hflip(item: Item) -> Item:
    """Left-right mirror: x -> W - x, flow x negated, normals and cameras mirrored (module docstring)."""
    return _flip(item, 0)


def vflip(item: Item) -> Item:
    """Top-bottom mirror: y -> H - y, flow y negated, normals and cameras mirrored (module docstring)."""
    return _flip(item, 1)


def reverse_time(item: Item) -> Item:
    """The chosen frames in reverse order, flows remapped (module docstring)."""
    out = dict(item)
    for key in FRAME_VECTOR_KEYS + FRAME_SCALAR_KEYS + ("intrinsics", "world_to_camera"):
        if key in item:
            out[key] = np.ascontiguousarray(np.asarray(item[key])[::-1])
    if "time" in item:
        time = np.asarray(item["time"])
        out["time"] = (time[0] + time[-1] - time[::-1]).astype(time.dtype)
    if "frames" in item:
        indices = [int(k) for k in item["frames"]]
    else:
        indices = sorted({k for pair in _pairs(item) for k in pair})
    partner = dict(zip(indices, indices[::-1]))
    for key in item:
        match = _PAIR_KEY.match(key)
        if match:
            kind, k, j = match.group(1), int(match.group(2)), int(match.group(3))
            if k not in partner or j not in partner:
                raise ValueError(f"{key}: frames {k} and {j} are not among the item's frames {indices}")
            out[key] = item[f"{kind}_{partner[k]}_to_{partner[j]}"]
    return out


def _resample_matrix(n_in: int, n_out: int) -> np.ndarray:
    """(n_out, n_in) weights: box-filter area averaging when shrinking, bilinear (pixel centres,
    edges clamped) when growing or keeping the size."""
    scale = n_out / n_in
    weights = np.zeros((n_out, n_in), dtype=np.float64)
    if scale < 1:
        for o in range(n_out):
            lo, hi = o / scale, (o + 1) / scale
            for i in range(int(np.floor(lo)), min(int(np.ceil(hi)), n_in)):
                weights[o, i] = max(0.0, min(hi, i + 1) - max(lo, i))
        weights /= weights.sum(axis=1, keepdims=True)
    else:
        src = np.clip((np.arange(n_out) + 0.5) / scale - 0.5, 0, n_in - 1)
        lo = np.floor(src).astype(int)
        hi = np.minimum(lo + 1, n_in - 1)
        frac = src - lo
        weights[np.arange(n_out), lo] += 1 - frac
        weights[np.arange(n_out), hi] += frac
    return weights


def _nearest_index(n_in: int, n_out: int) -> np.ndarray:
    """The input pixel whose area holds each output pixel's centre."""
    return np.minimum(np.floor((np.arange(n_out) + 0.5) * n_in / n_out).astype(int), n_in - 1)


def resize(item: Item, width: int, height: int) -> Item:
    """Every image at width x height (module docstring: colour filtered, the rest nearest)."""
    full_w, full_h = image_size(item)
    if width <= 0 or height <= 0:
        raise ValueError(f"resize to {width}x{height}: sizes must be positive")
    sx, sy = width / full_w, height / full_h
    rows, cols = _nearest_index(full_h, height), _nearest_index(full_w, width)
    wy, wx = _resample_matrix(full_h, height), _resample_matrix(full_w, width)
    out = dict(item)
    for key in FRAME_VECTOR_KEYS + FRAME_SCALAR_KEYS:
        if key not in item:
            continue
        value = np.asarray(item[key])
        if key in COLOUR_KEYS:
            filtered = np.einsum("oh,fhwc,pw->fopc", wy, value.astype(np.float64), wx)
            out[key] = np.ascontiguousarray(filtered.astype(value.dtype))
        else:
            out[key] = np.ascontiguousarray(value[:, rows][:, :, cols])
    for k, j in _pairs(item):
        flow = np.asarray(item[f"flow_{k}_to_{j}"])[rows][:, cols].astype(np.float64)
        flow[..., 0] *= sx
        flow[..., 1] *= sy
        out[f"flow_{k}_to_{j}"] = np.ascontiguousarray(flow.astype(item[f"flow_{k}_to_{j}"].dtype))
        for _, key in _masks(item, k, j):
            out[key] = np.ascontiguousarray(np.asarray(item[key])[rows][:, cols])
    if "intrinsics" in item:
        k = np.array(item["intrinsics"], dtype=np.float64)
        k[:, 0, :] *= sx
        k[:, 1, :] *= sy
        out["intrinsics"] = k.astype(np.asarray(item["intrinsics"]).dtype)
    return out


def jitter_colour(item: Item, brightness: float = 1.0, contrast: float = 1.0, saturation: float = 1.0,
                  gamma: float = 1.0) -> Item:
    """Photometric change of ``color`` and ``noisy`` (linear light), the same for every frame:
    x * brightness; contrast about the item's mean luminance (one value for all frames, so frames
    stay consistent with one another); saturation as a blend with each pixel's luminance;
    then x ** gamma. Results are clipped at 0 (light is not negative). Other keys are the same
    objects as in the input."""
    out = dict(item)
    present = [key for key in COLOUR_KEYS if key in item]
    for key in present:
        value = np.asarray(item[key])
        x = value.astype(np.float64) * brightness
        mean = float((x @ _LUMA).mean())
        x = mean + contrast * (x - mean)
        luma = (x @ _LUMA)[..., None]
        x = luma + saturation * (x - luma)
        x = np.maximum(x, 0.0) ** gamma
        out[key] = np.ascontiguousarray(x.astype(value.dtype))
    return out


# ---------------------------------------------------------------------------------------------
# Random transforms


class Transform:
    """Base class: ``transform(item) -> item``; ``reseed(seed)`` restarts its random draws."""

    def __init__(self, seed: Seed = None):
        self.rng = _rng(seed)

    def reseed(self, seed: Seed) -> None:
        self.rng = _rng(seed)

    def __call__(self, item: Item) -> Item:  # pragma: no cover - abstract
        raise NotImplementedError

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={v!r}" for k, v in vars(self).items() if k != "rng")
        return f"{type(self).__name__}({fields})"


class RandomCrop(Transform):
    """A width x height window at a uniformly drawn position (the same for all frames and buffers)."""

    def __init__(self, width: int, height: int, seed: Seed = None):
        super().__init__(seed)
        self.width, self.height = int(width), int(height)

    def __call__(self, item: Item) -> Item:
        full_w, full_h = image_size(item)
        if self.width > full_w or self.height > full_h:
            raise ValueError(f"crop {self.width}x{self.height} is larger than the {full_w}x{full_h} image")
        x = int(self.rng.integers(0, full_w - self.width + 1))
        y = int(self.rng.integers(0, full_h - self.height + 1))
        return crop(item, x, y, self.width, self.height)


class HorizontalFlip(Transform):
    """``hflip`` with probability p."""

    def __init__(self, p: float = 0.5, seed: Seed = None):
        super().__init__(seed)
        self.p = float(p)

    def __call__(self, item: Item) -> Item:
        return hflip(item) if self.rng.random() < self.p else item


class VerticalFlip(Transform):
    """``vflip`` with probability p."""

    def __init__(self, p: float = 0.5, seed: Seed = None):
        super().__init__(seed)
        self.p = float(p)

    def __call__(self, item: Item) -> Item:
        return vflip(item) if self.rng.random() < self.p else item


class TimeReversal(Transform):
    """``reverse_time`` with probability p."""

    def __init__(self, p: float = 0.5, seed: Seed = None):
        super().__init__(seed)
        self.p = float(p)

    def __call__(self, item: Item) -> Item:
        return reverse_time(item) if self.rng.random() < self.p else item


class Resize(Transform):
    """``resize`` to a fixed width x height; with ``scale=(lo, hi)`` instead, a size drawn as
    round(W * s) x round(H * s) with s uniform in [lo, hi]."""

    def __init__(self, width: Optional[int] = None, height: Optional[int] = None,
                 scale: Optional[Tuple[float, float]] = None, seed: Seed = None):
        super().__init__(seed)
        if (scale is None) == (width is None or height is None):
            raise ValueError("Resize takes either width and height, or scale=(lo, hi)")
        self.width, self.height, self.scale = width, height, scale

    def __call__(self, item: Item) -> Item:
        if self.scale is None:
            return resize(item, int(self.width), int(self.height))
        full_w, full_h = image_size(item)
        s = float(self.rng.uniform(*self.scale))
        return resize(item, max(1, round(full_w * s)), max(1, round(full_h * s)))


class ColorJitter(Transform):
    """``jitter_colour`` with factors drawn uniformly in [1 - a, 1 + a] for each of brightness,
    contrast, saturation and gamma (a = the argument; 0 turns that one off)."""

    def __init__(self, brightness: float = 0.2, contrast: float = 0.2, saturation: float = 0.2,
                 gamma: float = 0.2, seed: Seed = None):
        super().__init__(seed)
        for name, amount in (("brightness", brightness), ("contrast", contrast),
                             ("saturation", saturation), ("gamma", gamma)):
            if not 0 <= amount < 1:
                raise ValueError(f"{name} amount must be in [0, 1), got {amount}")
        self.brightness, self.contrast, self.saturation, self.gamma = brightness, contrast, saturation, gamma

    def draw(self) -> Dict[str, float]:
        """The next call's factors (drawn from this transform's generator)."""
        return {name: float(self.rng.uniform(1 - a, 1 + a))
                for name, a in (("brightness", self.brightness), ("contrast", self.contrast),
                                ("saturation", self.saturation), ("gamma", self.gamma))}

    def __call__(self, item: Item) -> Item:
        return jitter_colour(item, **self.draw())


class Compose(Transform):
    """Runs transforms in order. With ``seed``, reseeds each from its own child of that seed
    (numpy SeedSequence.spawn), so one number fixes the whole pipeline."""

    def __init__(self, transforms: Sequence[Callable[[Item], Item]], seed: Seed = None):
        self.transforms = list(transforms)
        self.rng = _rng(None)
        if seed is not None:
            self.reseed(seed)

    def reseed(self, seed: Seed) -> None:
        if isinstance(seed, np.random.Generator):
            seed = int(seed.integers(2**63))
        sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        for transform, child in zip(self.transforms, sequence.spawn(len(self.transforms))):
            if hasattr(transform, "reseed"):
                transform.reseed(np.random.default_rng(child))

    def __call__(self, item: Item) -> Item:
        for transform in self.transforms:
            item = transform(item)
        return item

    def __repr__(self) -> str:
        return f"Compose({self.transforms!r})"


# ---------------------------------------------------------------------------------------------
# torch


def on_tensors(transform: Callable[[Item], Item]) -> Callable[[Item], Item]:
    """A transform for torch items in CHW layout (``QuintupletDataset.as_torch()``'s): tensors to
    numpy (``from_chw``), the transform, back to CHW tensors (``to_chw``). Runs on the CPU."""
    from .dataset import from_chw, to_chw

    def apply(item: Item) -> Item:
        import torch

        result = to_chw(transform(from_chw(item)))
        return {k: torch.from_numpy(v) if isinstance(v, np.ndarray) else v for k, v in result.items()}

    return apply


def worker_init_fn(worker_id: int) -> None:
    """For ``DataLoader(worker_init_fn=...)``: reseeds the dataset's transform in each worker from
    torch's per-worker seed (different per worker and per epoch), so workers do not repeat one
    another's augmentations."""
    import torch.utils.data

    info = torch.utils.data.get_worker_info()
    seen = set()
    pending = [info.dataset]
    while pending:  # TorchQuintupletDataset -> QuintupletDataset, Subset, ConcatDataset, wrappers
        dataset = pending.pop()
        if dataset is None or id(dataset) in seen:
            continue
        seen.add(id(dataset))
        transform = getattr(dataset, "transform", None)
        if hasattr(transform, "reseed") and id(transform) not in seen:
            seen.add(id(transform))
            transform.reseed((info.seed + len(seen)) % 2**63)
        pending.append(getattr(dataset, "dataset", None))
        pending.extend(getattr(dataset, "datasets", None) or [])
