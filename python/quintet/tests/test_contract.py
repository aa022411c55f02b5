"""The loader's channel names and constants against crates/contract's, as `quintet contract
--json` prints them: a channel added or renamed there fails here until the loader knows it."""

import json
import os
import subprocess

import numpy as np
import pytest

from quintet import dataset, flowgen_stream


@pytest.fixture(scope="module")
def contract():
    binary = os.environ.get("QUINTET_BIN")
    if not binary:
        pytest.skip("set QUINTET_BIN to a built quintet binary to check the loader against its contract")
    result = subprocess.run([binary, "contract", "--json"], capture_output=True, text=True, check=True)
    return json.loads(result.stdout)


def groups(contract, product):
    return {group["key"]: group for group in contract[product]["channels"]}


def test_constants(contract):
    quintuplet = contract["quintuplet"]
    assert dataset.FORMAT == quintuplet["format"]
    assert dataset.FRAME_COUNT == quintuplet["frame_count"]
    assert dataset.NO_ID == quintuplet["no_id"]
    assert dataset.CONTRACT_VERSION == contract["contract_version"]


def test_the_loader_reads_every_quintuplet_channel(contract):
    table = groups(contract, "quintuplet")
    assert set(table) == set(dataset._VECTOR_BUFFERS) | {"depth", "id", "surface_class", "flow", "visible", "reliable"}
    for key, names in dataset._VECTOR_BUFFERS.items():
        assert tuple(table[key]["names"]) == names, key
    assert table["depth"]["names"] == [dataset._DEPTH]
    assert (table["id"]["names"], table["id"]["type"]) == ([dataset._ID], "uint")
    assert (table["surface_class"]["names"], table["surface_class"]["type"]) == ([dataset._SURFACE_CLASS], "uint")
    classes = {c["name"]: c["code"] for c in contract["quintuplet"]["surface_classes"]}
    assert dataset.SURFACE_CLASSES == classes


def test_flow_names(contract):
    table = groups(contract, "quintuplet")
    for j in range(dataset.FRAME_COUNT):
        expected = [name.replace("{J}", str(j)) for name in table["flow"]["names"] + table["visible"]["names"]]
        assert dataset._flow_names(j) == expected
        assert all(dataset._FLOW_CHANNEL.match(name) for name in expected)
        assert [dataset._reliable_name(j)] == [name.replace("{J}", str(j)) for name in table["reliable"]["names"]]
        assert dataset._FLOW_CHANNEL.match(dataset._reliable_name(j))


def test_flowgen_stream_groups_every_flow_set_channel(contract):
    """`group` stacks a multi-channel group under its prefix and leaves a single channel alone."""
    names, expected = [], {}
    for group in contract["flowset"]["channels"]:
        frames = group["frames"]
        tags = frames["tagged"] if isinstance(frames, dict) else [None]
        for tag in tags:
            members = [name.replace("{F}", tag) if tag else name for name in group["names"]]
            names += members
            key = members[0] if len(members) == 1 else members[0].rpartition(".")[0]
            expected[key] = len(members)
    grouped = flowgen_stream.group({name: np.zeros((2, 3), np.float32) for name in names})
    assert {key: value.shape for key, value in grouped.items()} == {key: (n, 2, 3) for key, n in expected.items()}
