"""The two training examples (examples/train_interp.py, examples/pretrain_flow.py) run for a few
steps and their loss falls. They are scripts of the repository, not of the package: the tests find
them through $QUINTET_EXAMPLES (scripts/test.sh sets it), else beside $QUINTET_BIN's target/
folder, and skip when neither is set (these tests run from a copy of the tests folder)."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

BIN = os.environ.get("QUINTET_BIN")


def examples_dir() -> Path:
    if os.environ.get("QUINTET_EXAMPLES"):
        return Path(os.environ["QUINTET_EXAMPLES"])
    if BIN:
        # QUINTET_BIN is <repo>/target/<profile>/quintet.
        return Path(BIN).resolve().parents[2] / "examples"
    pytest.skip("set QUINTET_EXAMPLES (or QUINTET_BIN) to run the examples")


def run_example(name: str, *args: str) -> str:
    script = examples_dir() / name
    assert script.is_file(), f"{script} missing"
    # -P as the tests run: the installed quintet package, not the source tree.
    result = subprocess.run([sys.executable, "-P", str(script), *args], capture_output=True, text=True,
                            env={**os.environ, "QUINTET_BIN": BIN or "quintet"})
    assert result.returncode == 0, f"{name} {' '.join(args)} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result.stdout


def test_train_interp_runs_both_configs_and_scores_them_with_quintet_eval(real_root, tmp_path):
    if not BIN:
        pytest.skip("set QUINTET_BIN")
    out = tmp_path / "run"
    stdout = run_example("train_interp.py", str(real_root), "--out", str(out), "--steps", "12", "--batch", "6",
                         "--width", "8", "--log-every", "4", "--threads", "1")
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["configs"]) == {"colour", "aux"}
    for config, result in summary["configs"].items():
        assert len(result["loss_curve"]) == 12
        assert result["loss_last"] < result["loss_first"], (config, result["loss_curve"])
        assert math.isfinite(result["psnr"]) and result["psnr"] > 10, (config, result["psnr"])
        for k in (1, 2, 3):
            assert (out / config / "predictions" / "study-0000" / f"frame_{k}.exr").is_file()
        report = json.loads((out / config / "eval" / "report.json").read_text())
        assert report["methods"]["predictions"]["psnr"] == result["psnr"]
        assert report["frames"] == [1, 2, 3]
    assert set(summary["eval"]["builtin"]) == {"blend", "color-flow", "aux-mv", "aux-flow"}
    assert "| net | aux |" in stdout and "aux - colour:" in stdout


def test_pretrain_flow_is_fed_by_the_stream_and_its_loss_falls(tmp_path):
    if not BIN:
        pytest.skip("set QUINTET_BIN")
    summary = tmp_path / "flow.json"
    stdout = run_example("pretrain_flow.py", "--steps", "12", "--batch", "4", "--resolution", "64x48", "--jobs", "1",
                         "--probe", "8", "--log-every", "4", "--threads", "1", "--summary", str(summary))
    result = json.loads(summary.read_text())
    assert len(result["loss_curve"]) == 12
    # The loss over that of zero flow on the same batch: how far things move differs more from
    # batch to batch than 12 steps improve the raw loss.
    assert result["relative_last"] < result["relative_first"], (result["loss_curve"], result["zero_flow_curve"])
    assert result["stream_alone_samples_per_s"] > 0 and result["consumed_samples_per_s"] > 0
    assert result["waited_s"] >= 0 and "the stream" in stdout
