"""Sanity of the evaluation protocol on a release: known-good, degraded and bad grasps.

    python benchmarks/evaluate_sanity.py RELEASE OUT [--workers 2]

Methods, each a row of one evaluation (seed 000's table):

- ``own``: the release's test-split grasps as predictions (settled pose and θ only);
- ``noise_5mm`` … ``noise_50mm``: the same with Gaussian wrist noise (σ per axis);
- ``open_hand``: the same poses with θ at the hand's lower limits (an open hand);
- ``random``: uniformly random orientations and θ, the palm 2-12 cm from the object's
  centre of mass along a random direction (as many as ``own``).

Prints the table and writes OUT/report.md (``graspdata.evaluate``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pyarrow as pa

import graspdata
from graspdata.hands.spec import load_hand_spec
from graspdata.release.reader import open_release
from graspdata.rotations import rotate

COLUMNS = ["object_id", "wrist_translation", "wrist_quaternion_wxyz", "joint_angles"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("release", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    release = open_release(args.release)
    hand = load_hand_spec(release.hand_dir)
    own = pa.concat_tables([e.read_grasps(COLUMNS, split="test") for e in release.experiences()])
    rng = np.random.default_rng(0)
    tables = {"own": own}
    base = np.stack(own.column("wrist_translation").to_numpy(zero_copy_only=False))
    for noise_mm in (5, 10, 20, 50):
        moved = base + rng.normal(0.0, noise_mm / 1000, base.shape)
        tables[f"noise_{noise_mm}mm"] = own.set_column(
            1, "wrist_translation", pa.array(moved.tolist(), pa.list_(pa.float64()))
        )
    lower, upper = hand.joint_limits_rad
    tables["open_hand"] = own.set_column(
        3, "joint_angles", pa.array([lower.tolist()] * own.num_rows, pa.list_(pa.float64()))
    )
    quats = rng.normal(size=(own.num_rows, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    directions = rng.normal(size=(own.num_rows, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    distance = rng.uniform(0.02, 0.12, own.num_rows)[:, None]
    palm = np.asarray(hand.palm_pos_m)
    wrists = [d * r - rotate(q, palm) for d, r, q in zip(directions, distance, quats, strict=True)]
    theta = rng.uniform(lower, upper, size=(own.num_rows, len(lower)))
    tables["random"] = pa.table(
        {
            "object_id": own.column("object_id"),
            "wrist_translation": pa.array([w.tolist() for w in wrists], pa.list_(pa.float64())),
            "wrist_quaternion_wxyz": pa.array(quats.tolist(), pa.list_(pa.float64())),
            "joint_angles": pa.array(theta.tolist(), pa.list_(pa.float64())),
        }
    )
    report = graspdata.evaluate(
        list(tables.values()), args.release, args.out, methods=list(tables), workers=args.workers
    )
    print(report.table())
    for name in tables:
        reasons = report.summary["methods"][name]["failure_reasons"]
        print(name, dict(reasons))


if __name__ == "__main__":
    main()
