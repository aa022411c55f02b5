"""Write the metric fixtures of crates/interp: image pairs and reference numbers.

The Rust tests in crates/interp/tests/metrics_reference.rs read the PNG pairs this
script writes and check quintet's PSNR, SSIM, SMAPE and FLIP against the numbers
computed here by scikit-image and NVIDIA's flip-evaluator. CI never runs this script;
the committed fixtures carry the numbers. Rerun it (deterministic, seed below) only
when the set of pairs changes:

    python3 -m venv /tmp/qref && /tmp/qref/bin/pip install -r python/reference/requirements.txt
    /tmp/qref/bin/python python/reference/make_metric_fixtures.py
"""

import importlib.metadata
import json
import pathlib
import sys

import flip_evaluator
import numpy as np
import skimage
from PIL import Image
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

WIDTH, HEIGHT = 64, 48
SEED = 20240605
# SMAPE's epsilon; must equal quintet_interp::metrics::SMAPE_EPSILON.
SMAPE_EPSILON = 1e-2

OUT = pathlib.Path(__file__).resolve().parents[2] / "crates" / "interp" / "tests" / "fixtures"


def to_u8(image):
    """Quantise a float image in [0, 1] to 8 bits, the form the fixtures are stored in."""
    return np.clip(np.round(image * 255.0), 0, 255).astype(np.uint8)


def pairs(rng):
    """Yield (name, reference, test) float images in [0, 1], shape HxWx3."""
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH].astype(np.float64)
    gradient = np.stack([x / WIDTH, y / HEIGHT, 0.5 * (x + y) / (WIDTH + HEIGHT)], axis=-1)
    yield "gradient_noise", gradient, gradient + rng.normal(0.0, 0.05, gradient.shape)

    checker = (((x // 4) + (y // 4)) % 2)[..., None] * np.array([0.9, 0.6, 0.2]) + 0.05
    yield "checker_shift", checker, np.roll(checker, 1, axis=1)

    noise = rng.uniform(0.0, 1.0, (HEIGHT, WIDTH, 3))
    blurred = (noise + np.roll(noise, 1, 0) + np.roll(noise, 1, 1) + np.roll(noise, (1, 1), (0, 1))) / 4
    yield "noise_blur", noise, blurred

    waves = 0.5 + 0.5 * np.stack(
        [np.sin(x / 3.0 + y / 7.0), np.sin(x / 5.0 - y / 4.0), np.cos((x * y) / 90.0)], axis=-1
    )
    yield "waves_identical", waves, waves

    yield "black_dark", np.zeros_like(waves), np.full_like(waves, 0.02)

    yield "waves_quantised", waves, np.round(waves * 6.0) / 6.0


def reference_numbers(reference, test):
    """Every metric between two float images in [0, 1] (already 8-bit quantised)."""
    psnr = peak_signal_noise_ratio(reference, test, data_range=1.0)
    ssim = structural_similarity(
        reference,
        test,
        gaussian_weights=True,
        sigma=1.5,
        use_sample_covariance=False,
        data_range=1.0,
        channel_axis=-1,
    )
    smape = np.mean(2.0 * np.abs(test - reference) / (np.abs(test) + np.abs(reference) + SMAPE_EPSILON))
    _, flip, _ = flip_evaluator.evaluate(
        reference.astype(np.float32), test.astype(np.float32), "LDR", applyMagma=False
    )
    return {
        "psnr": "inf" if np.isinf(psnr) else float(psnr),
        "ssim": float(ssim),
        "smape": float(smape),
        "flip": float(flip),
    }


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(SEED)
    entries = []
    for name, reference, test in pairs(rng):
        reference, test = to_u8(np.clip(reference, 0, 1)), to_u8(np.clip(test, 0, 1))
        files = {}
        for role, image in (("reference", reference), ("test", test)):
            files[role] = f"{name}_{role}.png"
            Image.fromarray(image, "RGB").save(OUT / files[role])
        numbers = reference_numbers(reference / 255.0, test / 255.0)
        entries.append({"name": name, **files, **numbers})
    document = {
        "generated_by": "python/reference/make_metric_fixtures.py",
        "versions": {
            "python": sys.version.split()[0],
            "numpy": np.__version__,
            "scikit-image": skimage.__version__,
            "flip-evaluator": importlib.metadata.version("flip-evaluator"),
        },
        "smape_epsilon": SMAPE_EPSILON,
        "pairs": entries,
    }
    (OUT / "metrics.json").write_text(json.dumps(document, indent=2) + "\n")
    print(json.dumps(document, indent=2))


if __name__ == "__main__":
    main()
