"""Issue 25: how often two datasets of the same recipe and seed (e.g. `generate --backend
mitsuba` and `--backend blender`) give a pixel the same `surface_class`, over every frame of the
samples they share, and whether the ids differ where the classes do.

  PYTHONPATH=python python scripts/class_agreement.py DATASET_A DATASET_B
"""

import json
import sys
from pathlib import Path

import numpy as np

from quintet.dataset import FRAME_COUNT, SURFACE_CLASSES, read_frame


def sample_ids(root: Path):
    return {json.loads(line)["id"] for line in (root / "manifest.jsonl").read_text().splitlines() if line}


def main(a: Path, b: Path) -> None:
    names = {code: name for name, code in SURFACE_CLASSES.items()}
    total = same = ids_differ = 0
    counts = {name: [0, 0] for name in SURFACE_CLASSES}
    for sample in sorted(sample_ids(a) & sample_ids(b)):
        for k in range(FRAME_COUNT):
            fa, fb = (read_frame(root / "samples" / sample / f"frame_{k}.exr") for root in (a, b))
            ca, cb = fa["surface_class"], fb["surface_class"]
            total += ca.size
            same += int((ca == cb).sum())
            ids_differ += int(((ca != cb) & (fa["id"] != fb["id"])).sum())
            for side, classes in enumerate((ca, cb)):
                for code, name in names.items():
                    counts[name][side] += int((classes == code).sum())
    print(f"{same} of {total} pixels agree ({100 * same / max(total, 1):.4f} %); "
          f"the ids differ too at {ids_differ} of the {total - same} that do not")
    for name, (in_a, in_b) in counts.items():
        print(f"  {name}: {in_a} / {in_b}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
