"""Continual learning of a small grasp generator over a release's experience stream.

    python examples/train_stream.py releases/quickstart/1.0.0 --experiences 5 --steps 20

A client of ``graspdata.stream``: a PointNet-style encoder of the object's cloud and a
conditional VAE over the grasp g = (wrist translation, wrist quaternion, θ) - the
shape of seed 000's variational grasp generator, at toy size - trained on the first K
experiences one after another with

- **Finetune**: plain training on each new experience (seed 000's lower bound);
- **ER**: experience replay - each batch of the current experience is merged with a
  batch retrieved from a reservoir buffer (Vitter's algorithm R) and augmented with
  seed 000's jitter, dropout and rotation of cloud and wrist pose (ER-DA).

After each experience the test loss on every experience learnt so far fills a row of
the loss matrix; the script prints L_i per experience, mAL and F (seed 000's Eq. 7-8,
``graspdata.metrics``) per strategy, and with ``--json`` one JSON line of them.

With ``--evaluate N`` the loop is closed as seed 000 closes it (§V-C): each trained
strategy's CVAE samples N grasps per object from the object's complete cloud, and
``graspdata.evaluate`` runs them through the MuJoCo protocol. *Seen* objects are the
K experiences trained on (Table IV), *unseen* the release's other objects, or those of
``--unseen SOURCE`` (a workdir or release, e.g. of ``pipelines/egad-eval.toml``; Table V).
At quickstart size, in minutes::

    python examples/train_stream.py releases/quickstart/1.0.0 --experiences 6 --steps 60 \
        --evaluate 20 --evaluate-out eval/
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

import graspdata
from graspdata import metrics
from graspdata.stream import ExperienceStream, Release, open_release
from graspdata.transforms import Augmentation, ReservoirBuffer

LATENT = 8
FEATURE = 64


class PointNetEncoder(nn.Module):
    """Shared per-point MLP and a max pool: a permutation-invariant cloud feature."""

    def __init__(self, feature: int = FEATURE) -> None:
        super().__init__()
        self.point_mlp = nn.Sequential(
            nn.Linear(3, 32), nn.ReLU(), nn.Linear(32, feature), nn.ReLU()
        )

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """``(M, N, 3)`` clouds -> ``(M, feature)``."""
        return self.point_mlp(points).max(dim=1).values


class GraspCVAE(nn.Module):
    """q(z | cloud, g) and p(g | cloud, z) over g = (t, q, θ); the loss is the negative ELBO."""

    def __init__(self, n_joints: int, latent: int = LATENT, feature: int = FEATURE) -> None:
        super().__init__()
        self.grasp_size = 3 + 4 + n_joints
        self.encoder = PointNetEncoder(feature)
        self.posterior = nn.Sequential(
            nn.Linear(feature + self.grasp_size, 64), nn.ReLU(), nn.Linear(64, 2 * latent)
        )
        self.decoder = nn.Sequential(
            nn.Linear(feature + latent, 64), nn.ReLU(), nn.Linear(64, self.grasp_size)
        )

    def loss(self, batch: dict[str, torch.Tensor], kl_weight: float = 0.01) -> torch.Tensor:
        """Translation and θ squared error, quaternion 1 - |<q, q'>|, plus a weighted KL."""
        cloud = self.encoder(batch["points"])[batch["cloud_index"]]
        grasp = torch.cat(
            [batch["wrist_translation"], batch["wrist_quaternion_wxyz"], batch["joint_angles"]],
            dim=1,
        )
        mean, log_var = self.posterior(torch.cat([cloud, grasp], dim=1)).chunk(2, dim=1)
        z = mean + torch.randn_like(mean) * (0.5 * log_var).exp()
        out = self.decoder(torch.cat([cloud, z], dim=1))
        translation, quaternion, theta = out[:, :3], out[:, 3:7], out[:, 7:]
        quaternion = nn.functional.normalize(quaternion, dim=1)
        # Squared position error in dm²: 1 cm off costs 0.01, as much as a 16° rotation error.
        position = ((translation - batch["wrist_translation"]) ** 2).sum(1) * 100.0
        rotation = 1.0 - (quaternion * batch["wrist_quaternion_wxyz"]).sum(1).abs()
        joints = ((theta - batch["joint_angles"]) ** 2).mean(1)
        kl = -0.5 * (1 + log_var - mean**2 - log_var.exp()).sum(1)
        return (position + rotation + joints + kl_weight * kl).mean()


@dataclass(frozen=True)
class Settings:
    experiences: int
    steps: int
    batch_size: int
    buffer: int
    seed: int
    learning_rate: float = 2e-3


def replay_batch(
    release: Release,
    buffer: ReservoirBuffer,
    size: int,
    augmentation: Augmentation,
    rng: np.random.Generator,
) -> dict[str, torch.Tensor]:
    """A batch retrieved from the reservoir, augmented (cloud and pose rotated together)."""
    rows = buffer.sample(size)
    present, cloud_index = np.unique(rows["experience"], return_inverse=True)
    experiences = release.experiences()
    clouds = np.stack([experiences[int(index)].points for index in present])
    points, translation, quaternion = augmentation(
        clouds, cloud_index, rows["wrist_translation"], rows["wrist_quaternion_wxyz"], rng
    )
    return {
        "points": torch.from_numpy(np.ascontiguousarray(points, dtype=np.float32)),
        "cloud_index": torch.from_numpy(cloud_index.astype(np.int64)),
        "wrist_translation": torch.from_numpy(np.ascontiguousarray(translation)),
        "wrist_quaternion_wxyz": torch.from_numpy(np.ascontiguousarray(quaternion)),
        "joint_angles": torch.from_numpy(rows["joint_angles"]),
    }


def merge(current: dict[str, Any], replay: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """B_n ∪ B_m: one batch whose second half points at the replayed clouds."""
    offset = len(current["points"])
    merged = {
        name: torch.cat([current[name], replay[name]])
        for name in ("points", "wrist_translation", "wrist_quaternion_wxyz", "joint_angles")
    }
    merged["cloud_index"] = torch.cat([current["cloud_index"], replay["cloud_index"] + offset])
    return merged


@torch.no_grad()
def test_loss(model: GraspCVAE, release: Release, experience: int, seed: int) -> float:
    """Mean loss over an experience's whole test split (fixed latent noise per call)."""
    torch.manual_seed(seed)
    stream = ExperienceStream(
        release, "test", shuffle=False, experiences=[experience], batch_size=256
    )
    total, count = 0.0, 0
    for batch in stream:
        size = len(batch["experience"])
        total += float(model.loss(batch)) * size
        count += size
    return total / count if count else math.nan


def train(release: Release, settings: Settings, strategy: str) -> dict[str, Any]:
    """Train one strategy over the first K experiences; the loss matrix and metrics."""
    torch.manual_seed(settings.seed)
    rng = np.random.default_rng(settings.seed)
    model = GraspCVAE(len(release.joint_names))
    optimiser = torch.optim.Adam(model.parameters(), lr=settings.learning_rate)
    buffer = ReservoirBuffer(settings.buffer, seed=settings.seed)
    augmentation = Augmentation()
    k = settings.experiences
    losses = np.full((k, k), np.nan)
    for i in range(k):
        stream = ExperienceStream(
            release, "train", seed=settings.seed, experiences=[i], batch_size=settings.batch_size
        )
        step, epoch = 0, 0
        while step < settings.steps:
            stream.set_epoch(epoch)
            for batch in stream:
                inputs = batch
                if strategy == "er" and len(buffer):
                    replay = replay_batch(release, buffer, settings.batch_size, augmentation, rng)
                    inputs = merge(batch, replay)
                optimiser.zero_grad()
                model.loss(inputs).backward()
                optimiser.step()
                if strategy == "er":
                    fields = ("experience", "wrist_translation", "wrist_quaternion_wxyz")
                    buffer.add({name: batch[name] for name in (*fields, "joint_angles")})
                step += 1
                if step == settings.steps:
                    break
            epoch += 1
        for j in range(i + 1):
            losses[i, j] = test_loss(model, release, j, settings.seed + j)
    sizes = [release.experiences()[j].num_grasps("test") for j in range(k)]
    summary = metrics.loss_summary(losses, test_sizes=sizes)
    return {"strategy": strategy, "loss_matrix": losses.tolist(), **summary, "model": model}


def sample_grasps(model: GraspCVAE, points: np.ndarray, n: int, seed: int) -> np.ndarray:
    """``n`` grasps (t, q, θ) decoded from the prior for one object's cloud ``(N, 3)``."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        feature = model.encoder(torch.tensor(np.array(points), dtype=torch.float32)[None])
        z = torch.randn(n, LATENT, generator=generator)
        out = model.decoder(torch.cat([feature.expand(n, -1), z], dim=1)).double()
    out[:, 3:7] = nn.functional.normalize(out[:, 3:7], dim=1)
    return out.numpy()


def unseen_clouds(source: Path) -> dict[str, np.ndarray]:
    """Object clouds of another release, or of a workdir's accepted objects."""
    if (source / "manifest.json").is_file():
        return {e.object_id: e.points for e in open_release(source).experiences()}
    from graspdata.objects.table import read_records
    from graspdata.workdir import objects_dir

    clouds = {}
    for record in read_records(source):
        if record["status"] != "rejected":
            with np.load(objects_dir(source) / record["object_id"] / "cloud.npz") as cloud:
                clouds[record["object_id"]] = cloud["points"]
    return clouds


def evaluate_strategies(
    results: list[dict[str, Any]],
    clouds: dict[str, np.ndarray],
    source: Path,
    n: int,
    out: Path,
    seed: int,
) -> Any:
    """Each strategy's sampled grasps of ``clouds``' objects through ``graspdata.evaluate``."""
    import pyarrow as pa

    tables = []
    for result in results:
        rows = []
        for k, (object_id, points) in enumerate(sorted(clouds.items())):
            for grasp in sample_grasps(result["model"], points, n, seed + k):
                rows.append(
                    {
                        "object_id": object_id,
                        "wrist_translation": grasp[:3].tolist(),
                        "wrist_quaternion_wxyz": grasp[3:7].tolist(),
                        "joint_angles": grasp[7:].tolist(),
                        "method": result["strategy"],
                    }
                )
        tables.append(pa.Table.from_pylist(rows))
    return graspdata.evaluate(tables, source, out, methods=[r["strategy"] for r in results])


def report(result: dict[str, Any]) -> None:
    """L_i per experience, mAL and F of one strategy."""
    print(f"{result['strategy']}:")
    for i, value in enumerate(result["average_loss"], start=1):
        print(f"  L_{i} = {value:.4f}")
    forgetting = result["forgetting"]
    print(f"  mAL = {result['mal']:.4f}")
    print(f"  F = {forgetting:.4f}" if forgetting is not None else "  F = n/a (one experience)")


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("release", type=Path)
    parser.add_argument("--experiences", type=int, default=5, help="K: train on e_1 ... e_K")
    parser.add_argument("--steps", type=int, default=20, help="optimiser steps per experience")
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--buffer", type=int, default=200, help="reservoir capacity (ER)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--strategies", nargs="+", default=["finetune", "er"], choices=["finetune", "er"]
    )
    parser.add_argument("--json", action="store_true", help="end with one JSON line")
    parser.add_argument("--evaluate", type=int, default=0, metavar="N", help="grasps per object")
    parser.add_argument("--unseen", type=Path, help="workdir or release of unseen objects")
    parser.add_argument("--evaluate-out", type=Path, default=Path("evaluation"))
    args = parser.parse_args(argv)
    release = open_release(args.release)
    k = min(args.experiences, len(release.experiences()))
    settings = Settings(k, args.steps, args.batch_size, args.buffer, args.seed)
    results = [train(release, settings, strategy) for strategy in args.strategies]
    for result in results:
        report(result)
    if args.evaluate:
        trained = {e.object_id for e in release.experiences()[:k]}
        every = {e.object_id: e.points for e in release.experiences()}
        sets = {"seen": ({o: c for o, c in every.items() if o in trained}, args.release)}
        if args.unseen is not None:
            sets["unseen"] = (unseen_clouds(args.unseen), args.unseen)
        elif len(every) > len(trained):
            sets["unseen"] = ({o: c for o, c in every.items() if o not in trained}, args.release)
        for table, (name, (clouds, source)) in zip(("IV", "V"), sets.items(), strict=False):
            evaluation = evaluate_strategies(
                results, clouds, source, args.evaluate, args.evaluate_out / name, args.seed
            )
            print(f"Table {table} ({name} objects, {args.evaluate} grasps each):")
            print(evaluation.table())
            for result in results:
                result[f"success_rate_{name}"] = evaluation.success_rate(result["strategy"])
    if args.json:
        print(
            json.dumps(
                {
                    r["strategy"]: {
                        "mal": r["mal"],
                        "forgetting": r["forgetting"],
                        "average_loss": r["average_loss"],
                        **{k: v for k, v in r.items() if k.startswith("success_rate_")},
                    }
                    for r in results
                }
            )
        )
    return results


if __name__ == "__main__":
    main()
