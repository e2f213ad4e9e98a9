"""Streaming the release for a visual-tactile-intrinsic model, and a learnability baseline."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn
from torch.utils.data import DataLoader

from graspdata.tactile import layout
from graspdata.tactile.stream import TactileReleaseError, TactileTrialDataset


def test_samples_are_dicts_of_tensors_with_the_documented_shapes(tactile_release):
    train = TactileTrialDataset(tactile_release, "train")
    test = TactileTrialDataset(tactile_release, "test")
    assert len(train) + len(test) == 108 and len(test) > 0
    sample = train[0]
    views, phases = len(layout.VIEWS), len(layout.PHASES)
    assert sample["images"].shape == (views, phases, 3, 48, 64)
    assert sample["images"].dtype == torch.float32 and 0.0 <= sample["images"].min()
    assert sample["images"].max() <= 1.0
    assert sample["depth"].shape == (views, phases, 48, 64)
    steps = sample["time_s"].shape[0]
    assert sample["tactile"].shape == (steps, 166) and sample["joints"].shape == (steps, 20)
    assert sample["actuator_force"].shape == (steps, 15)
    assert sample["weight"].item() > 0.0 and sample["label"].item() in (0.0, 1.0)
    batch = next(iter(DataLoader(train, batch_size=4)))
    assert batch["tactile"].shape == (4, steps, 166) and batch["label"].shape == (4,)


def test_flips_depend_on_seed_epoch_and_trial_only(tactile_release):
    a = TactileTrialDataset(tactile_release, "train", seed=3, flip=True)
    b = TactileTrialDataset(tactile_release, "train", seed=3, flip=True)
    plain = TactileTrialDataset(tactile_release, "train")
    flipped = [not torch.equal(a[i]["images"], plain[i]["images"]) for i in range(len(a))]
    assert 0 < sum(flipped) < len(a)
    assert all(torch.equal(a[i]["images"], b[i]["images"]) for i in range(5))
    first = flipped
    a.set_epoch(1)
    second = [not torch.equal(a[i]["images"], plain[i]["images"]) for i in range(len(a))]
    assert first != second
    index = first.index(True)
    assert torch.equal(
        a.__class__(tactile_release, "train", seed=3, flip=True)[index]["images"],
        plain[index]["images"].flip(-1),
    )


def test_a_grasp_release_is_refused(tmp_path):
    (tmp_path / "manifest.json").write_text('{"name": "grasps"}')
    with pytest.raises(TactileReleaseError, match="not a visual-tactile release"):
        TactileTrialDataset(tmp_path)


class TinyFusion(nn.Module):
    """Images (a conv and a pool), the tactile sequence (an LSTM) and the weight, fused."""

    def __init__(self, n_parts: int) -> None:
        super().__init__()
        self.vision = nn.Sequential(
            nn.Conv2d(3, 4, 5, stride=4), nn.ReLU(), nn.AdaptiveAvgPool2d(1)
        )
        self.touch = nn.LSTM(n_parts, 16, batch_first=True)
        self.head = nn.Linear(4 * 4 + 16 + 1, 1)

    def forward(
        self, images: torch.Tensor, touch: torch.Tensor, weight: torch.Tensor
    ) -> torch.Tensor:
        batch = images.shape[0]
        vision = self.vision(images.flatten(0, 2)).reshape(batch, -1)
        _, (hidden, _) = self.touch(touch)
        return self.head(torch.cat([vision, hidden[-1], weight[:, None]], dim=1))[:, 0]


def _features(dataset, parts):
    batch = next(iter(DataLoader(dataset, batch_size=len(dataset))))
    tactile = batch["tactile"][:, ::10]  # 10 Hz is enough for a baseline
    per_part = torch.stack([tactile[..., parts == p].sum(-1) for p in np.unique(parts)], -1)
    return batch["images"], torch.log1p(per_part), batch["weight"], batch["label"]


def test_a_tiny_fusion_classifier_beats_chance_on_held_out_trials(tactile_release):
    torch.manual_seed(0)
    train = TactileTrialDataset(tactile_release, "train")
    test = TactileTrialDataset(tactile_release, "test")
    parts = np.asarray(train.manifest.sensors.taxels.part)
    images, touch, weight, label = _features(train, parts)
    model = TinyFusion(len(np.unique(parts)))
    optimiser = torch.optim.Adam(model.parameters(), lr=0.01)
    for _ in range(120):
        optimiser.zero_grad()
        loss = nn.functional.binary_cross_entropy_with_logits(model(images, touch, weight), label)
        loss.backward()
        optimiser.step()
    images, touch, weight, label = _features(test, parts)
    with torch.no_grad():
        predicted = (model(images, touch, weight) > 0).float()
    accuracy = float((predicted == label).float().mean())
    chance = max(float(label.mean()), 1.0 - float(label.mean()))  # always the majority label
    assert accuracy > chance, (accuracy, chance)


def _copy_release(tactile_release, tmp_path):
    import shutil

    return shutil.copytree(tactile_release, tmp_path / "copy")


def test_a_missing_or_cut_chunk_is_refused_when_the_release_opens(tactile_release, tmp_path):
    """Zarr would read a missing chunk as zeros: a success with no contact."""
    root = _copy_release(tactile_release, tmp_path)
    chunk = next(
        p
        for p in (root / "trials.zarr" / "tactile").rglob("*")
        if p.is_file() and p.name != "zarr.json"
    )
    content = chunk.read_bytes()
    chunk.unlink()
    with pytest.raises(TactileReleaseError, match="listed in manifest.json but missing"):
        TactileTrialDataset(root, "train")
    chunk.write_bytes(content[:-5])
    with pytest.raises(TactileReleaseError, match=r"bytes, manifest.json says"):
        TactileTrialDataset(root, "test")
    chunk.write_bytes(content)
    (root / "trials.parquet").unlink()
    with pytest.raises(TactileReleaseError, match="trials.parquet: listed in manifest.json"):
        TactileTrialDataset(root, "train")


def test_a_damaged_chunk_of_its_size_names_the_array_and_the_trial(tactile_release, tmp_path):
    from graspdata.tactile.tsinghua import export_tsinghua

    root = _copy_release(tactile_release, tmp_path)
    dataset = TactileTrialDataset(root, "train")
    row = int(dataset._rows[0]["row"])
    chunk = root / "trials.zarr" / "tactile" / "c" / str(row) / "0" / "0"
    chunk.write_bytes(bytes(len(chunk.read_bytes())))
    with pytest.raises(TactileReleaseError, match=rf"trials.zarr/tactile: trial row {row} cannot"):
        dataset[0]
    with pytest.raises(TactileReleaseError, match="'graspdata check' names the damaged file"):
        export_tsinghua(root, tmp_path / "export", "train")


def test_the_export_refuses_an_unknown_split(tactile_release, tmp_path):
    from graspdata.tactile.tsinghua import export_tsinghua

    with pytest.raises(ValueError, match=r"split must be one of \('train', 'test'\), got 'val'"):
        export_tsinghua(tactile_release, tmp_path / "export", "val")


def test_set_epoch_reaches_persistent_dataloader_workers(tactile_release):
    dataset = TactileTrialDataset(tactile_release, "train", seed=3, flip=True, with_depth=False)
    loader = DataLoader(dataset, batch_size=8, num_workers=1, persistent_workers=True)
    for epoch in (0, 1):
        dataset.set_epoch(epoch)
        images = torch.cat([batch["images"] for batch in loader])
        assert torch.equal(images, torch.stack([dataset[i]["images"] for i in range(len(dataset))]))
