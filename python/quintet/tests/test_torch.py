"""PyTorch on a dataset rendered by the binary (conftest.real_root): DataLoader with two workers,
transforms in the workers, the tensor adapter. torch must be installed: no skip."""

import numpy as np
import torch
import torch.utils.data

from quintet import transforms as T
from quintet.dataset import NO_ID, SURFACE_CLASSES, QuintupletDataset

KEYS = ("color", "albedo", "normal", "depth", "id", "surface_class", "flow")


def test_real_batches_through_two_workers(real_root):
    data = QuintupletDataset(real_root, split="train", keys=KEYS).as_torch()
    assert len(data) == 2
    batch = next(iter(torch.utils.data.DataLoader(data, batch_size=2, num_workers=2)))
    assert sorted(batch["sample"]) == ["kitchen-0000", "living-room-0000"]
    for key in ("color", "albedo", "normal"):
        assert batch[key].shape == (2, 3, 3, 40, 64) and batch[key].dtype == torch.float32
    assert batch["depth"].shape == (2, 3, 1, 40, 64) and batch["depth_valid"].dtype == torch.bool
    assert batch["flow_0_to_4"].shape == (2, 2, 40, 64) and batch["flow_0_to_4"].dtype == torch.float32
    for key, value in batch.items():
        if isinstance(value, torch.Tensor) and value.is_floating_point():
            assert not torch.isnan(value).any() and torch.isfinite(value).all(), key
    valid = batch["depth_valid"]
    assert (batch["depth"][~valid] == 0).all() and (batch["depth"][valid] > 0).all()
    assert (batch["id"][~valid] == NO_ID).all() and (batch["id"][valid] != NO_ID).all()
    classes = batch["surface_class"]
    assert classes.shape == (2, 3, 1, 40, 64) and classes.dtype == torch.int64
    # The contract: environment exactly where no surface was hit.
    assert ((classes == SURFACE_CLASSES["environment"]) == ~valid).all()
    assert set(classes.unique().tolist()) <= set(SURFACE_CLASSES.values())
    normals = batch["normal"].permute(0, 1, 3, 4, 2)[valid[:, :, 0]]
    torch.testing.assert_close(normals.norm(dim=-1), torch.ones(len(normals)), atol=2e-3, rtol=0)


def test_transforms_run_in_workers_and_each_worker_draws_its_own(real_root):
    augment = T.Compose([T.RandomCrop(48, 32), T.HorizontalFlip(), T.TimeReversal(), T.ColorJitter()], seed=3)
    data = QuintupletDataset(real_root, keys=KEYS, transform=augment).as_torch()
    many = torch.utils.data.ConcatDataset([data] * 4)  # 12 items, the same 3 samples
    loader = torch.utils.data.DataLoader(many, batch_size=3, num_workers=2, worker_init_fn=T.worker_init_fn,
                                         generator=torch.Generator().manual_seed(0))
    batches = list(loader)
    assert len(batches) == 4
    for batch in batches:
        assert batch["color"].shape == (3, 3, 3, 32, 48) and torch.isfinite(batch["color"]).all()
        assert batch["intrinsics"].shape == (3, 3, 3, 3)
    # Batches 0 and 1 come from different workers and hold the same samples: their crops and
    # jitter must differ.
    assert not torch.equal(batches[0]["color"], batches[1]["color"])


def test_the_tensor_adapter_matches_the_numpy_transform(real_root):
    plain = QuintupletDataset(real_root, keys=KEYS)
    tensors = plain.as_torch()[0]
    out = T.on_tensors(T.Compose([T.RandomCrop(40, 24), T.VerticalFlip(p=1.0), T.Resize(20, 12)], seed=9))(tensors)
    ref = T.Compose([T.RandomCrop(40, 24), T.VerticalFlip(p=1.0), T.Resize(20, 12)], seed=9)(plain[0])
    assert out["color"].shape == (3, 3, 12, 20) and out["depth"].shape == (3, 1, 12, 20)
    assert out["id"].dtype == torch.int64 and out["visible_0_to_2"].dtype == torch.bool
    np.testing.assert_array_equal(out["color"].numpy(), np.moveaxis(ref["color"], -1, -3))
    np.testing.assert_array_equal(out["flow_4_to_0"].numpy(), np.moveaxis(ref["flow_4_to_0"], -1, -3))
    np.testing.assert_array_equal(out["id"][:, 0].numpy(), ref["id"].astype(np.int64))
    assert out["surface_class"].dtype == torch.int64 and out["surface_class"].shape == (3, 1, 12, 20)
    np.testing.assert_array_equal(out["surface_class"][:, 0].numpy(), ref["surface_class"].astype(np.int64))


def test_torch_is_really_here():
    assert torch.__version__.startswith("2.")
    x = torch.nn.functional.grid_sample(torch.ones(1, 1, 4, 4), torch.zeros(1, 2, 2, 2), align_corners=False)
    assert x.shape == (1, 1, 2, 2)
