"""Reads a few live samples from `quintet flowgen --stream` (needs $QUINTET_BIN, else skipped)."""

import os
from pathlib import Path

import numpy as np
import pytest

from quintet.flowgen_stream import FlowgenStream, group

BIN = os.environ.get("QUINTET_BIN")
pytestmark = pytest.mark.skipif(not BIN or not Path(BIN).exists(), reason="set QUINTET_BIN to a built quintet binary")


def test_stream_samples_have_the_contract_shapes_and_are_finite():
    stream = FlowgenStream(3, start=5, seed=2, resolution=(64, 48), jobs=2)
    samples = list(stream)
    assert [s["index"] for s in samples] == [5, 6, 7]
    for s in samples:
        g = group(s)
        for name in ("I0", "It", "I1", "A0.albedo", "At.albedo", "A1.albedo"):
            assert g[name].shape == (3, 48, 64), name
        for name in ("A0.Z", "At.Z", "A1.Z", "mask_t"):
            assert g[name].shape == (1, 48, 64), name
        assert g["flow_0_to_t"].shape == (2, 48, 64)
        assert g["flow_1_to_t"].shape == (2, 48, 64)
        for name, value in g.items():
            assert value.dtype == np.float32 and np.isfinite(value).all(), name
        assert 0.0 <= g["mask_t"].min() and g["mask_t"].max() <= 1.0


def test_stream_is_deterministic_and_can_stop_early():
    a = next(iter(FlowgenStream(100, seed=4, resolution=(32, 24))))
    b = next(iter(FlowgenStream(1, seed=4, resolution=(32, 24), jobs=1)))
    assert a["index"] == b["index"] == 0
    for name, value in a.items():
        if name != "index":
            assert np.array_equal(value, b[name]), name


def test_torch_dataset_shares_indices_over_two_workers():
    import torch
    import torch.utils.data

    from quintet.flowgen_stream import torch_dataset

    data = torch_dataset(4, seed=3, resolution=(32, 24), jobs=1)
    batches = list(torch.utils.data.DataLoader(data, batch_size=1, num_workers=2))
    assert sorted(int(b["index"]) for b in batches) == [0, 1, 2, 3]
    for b in batches:
        assert b["I0"].shape == (1, 3, 24, 32) and b["I0"].dtype == torch.float32
        assert torch.isfinite(b["flow_0_to_t"]).all()
