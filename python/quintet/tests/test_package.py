"""The installed package: where it is imported from, its version, what it ships, its CLI."""

import json
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

import quintet
from quintet import dataset


@pytest.mark.skipif(not os.environ.get("QUINTET_TEST_INSTALLED"),
                    reason="scripts/test.sh sets QUINTET_TEST_INSTALLED when it tests the installed package")
def test_quintet_is_imported_from_the_installed_package_not_the_source_tree():
    here = Path(quintet.__file__).resolve()
    assert "site-packages" in here.parts and Path(sys.prefix).resolve() in here.parents, here
    assert metadata.distribution("quintet").locate_file("quintet/__init__.py").resolve() == here
    files = [str(f) for f in metadata.files("quintet")]
    assert "quintet/transforms.py" in files and "quintet/flowgen_stream.py" in files and "quintet/shards.py" in files
    assert not [f for f in files if f.startswith(("quintet_worker", "quintet_metrics", "reference", "quintet/tests"))]


def test_version_carries_the_contract():
    assert quintet.CONTRACT_VERSION == dataset.FORMAT == "quintuplet/1"
    major = int(quintet.__version__.split(".")[0])
    assert quintet.CONTRACT_VERSION == f"quintuplet/{major}"
    if os.environ.get("QUINTET_TEST_INSTALLED"):
        assert metadata.version("quintet") == quintet.__version__
        requires = [r.lower().replace('"', "'") for r in metadata.requires("quintet")]
        assert any(r.startswith("numpy>=") for r in requires) and any(r.startswith("openexr>=") for r in requires)
        assert any(r.startswith("torch>=") and "extra == 'torch'" in r for r in requires)


def test_package_exports_the_loader_lazily():
    assert quintet.QuintupletDataset is dataset.QuintupletDataset
    assert "read_frame" in dir(quintet)
    with pytest.raises(AttributeError):
        quintet.nothing_here


def test_summary_of_a_generated_dataset(real_root):
    out = subprocess.run([sys.executable, "-m", "quintet.dataset", str(real_root)], capture_output=True,
                         text=True, check=True)
    text = out.stdout
    assert out.stderr == ""
    assert "3 samples (quintuplet/1)" in text
    assert "train: 2 samples (kitchen 1, living-room 1)" in text and "eval: 1 samples (study 1)" in text
    assert "resolution: 64x40" in text and "frames: 5 at times [0.0, 0.25, 0.5, 0.75, 1.0]" in text
    # 24 channels, or 28 from a binary that writes flow_to_J.reliable (4 more in frame 0).
    reliable = "reliable" in " ".join(dataset._frame_channels(real_root / "samples" / "kitchen-0000" / "frame_0.exr"))
    assert (f"channels ({28 if reliable else 24}): B G R Z albedo.B albedo.G albedo.R id normal.X normal.Y normal.Z "
            "surface_class + flow_to_1/flow_to_2/flow_to_3/flow_to_4.X/Y/V" + ("/reliable" if reliable else "\n")) in text
    assert "counts: planned 3, accepted 3, rejected 0" in text
    as_json = json.loads(subprocess.run([sys.executable, "-m", "quintet.dataset", str(real_root), "--json"],
                                        capture_output=True, text=True, check=True).stdout)
    assert as_json["splits"]["train"]["scenes"] == {"kitchen": 1, "living-room": 1}
    assert as_json["counts"]["accepted"] == 3


def test_summary_counts_rejections_by_reason(tmp_path):
    (tmp_path / "manifest.jsonl").write_text("")
    (tmp_path / "dataset.json").write_text(json.dumps(
        {"counts": {"planned": 4, "accepted": 0, "rejected": 4,
                    "rejected_by_reason": {"empty_view": 3, "object_interpenetration": 1}}}))
    text = dataset.format_summary(dataset.summarize(tmp_path))
    assert "0 samples" in text and "counts: planned 4, accepted 0, rejected 4" in text
    assert "rejected empty_view: 3" in text and "rejected object_interpenetration: 1" in text
    (tmp_path / "dataset.json").unlink()
    (tmp_path / "rejected.jsonl").write_text('{"id": "a-0000", "reason": "empty_view"}\n')
    assert dataset.summarize(tmp_path)["counts"]["rejected_by_reason"] == {"empty_view": 1}
