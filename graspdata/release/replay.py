"""Re-run one recorded trial from files alone and say whether it reproduces.

A record carries its pre-grasp, closing target and seed; the trial parameters sit
beside the records (``trial_params.json``) and the object's MuJoCo assets in its
folder. Replaying those inputs must give the same label and the same settled
grasp, bit for bit (compared at the float32 precision the records store).

A grasp is found in a workdir or, through the one release reader
(:class:`graspdata.release.reader.Release`), in a published release; either way the
result is a :class:`GraspSource`, which :func:`replay` simulates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import pyarrow.compute as pc
import pyarrow.parquet as pq

from graspdata.hands import get_hand
from graspdata.hands.spec import load_hand_spec
from graspdata.release import layout
from graspdata.release.reader import Release, open_release
from graspdata.sim.object_trials import ObjectTrials, float32_list, trial_outcome
from graspdata.trial_params import read_sim_params
from graspdata.workdir import objects_dir, trials_dir

SETTLED_COLUMNS = ("wrist_translation", "wrist_quaternion_wxyz", "joint_angles")


@dataclass(frozen=True)
class GraspSource:
    """Where one recorded grasp and everything needed to re-simulate it live.

    ``hand_dir`` is the hand model folder shipped with a release; None means the
    package's own copy of the hand the record names.
    """

    record: dict[str, Any]
    object_dir: Path
    params_dir: Path
    hand_dir: Path | None = None


@dataclass(frozen=True)
class ReplayReport:
    """The stored and the replayed outcome of one grasp."""

    grasp_id: str
    stored: dict[str, Any]
    replayed: dict[str, Any]

    @property
    def reproduced(self) -> bool:
        return self.stored == self.replayed


def object_id_of(grasp_id: str) -> str:
    """The object part of ``<object_id>-<index>``."""
    object_id, _, index = grasp_id.rpartition("-")
    if not object_id or not index.isdigit():
        raise ValueError(f"{grasp_id!r} is not a grasp id of the form <object_id>-<index>")
    return object_id


def find_in_workdir(workdir: Path, grasp_id: str) -> GraspSource:
    """Locate a grasp in a workdir's trials (``WORKDIR/trials/<object_id>.parquet``)."""
    object_id = object_id_of(grasp_id)
    path = trials_dir(workdir) / f"{object_id}.parquet"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no trials for object {object_id!r}")
    table = pq.read_table(path)
    rows = table.filter(pc.equal(table.column("grasp_id"), grasp_id)).to_pylist()
    if not rows:
        raise KeyError(f"{path}: no grasp {grasp_id!r}")
    return GraspSource(rows[0], objects_dir(workdir) / object_id, trials_dir(workdir))


def find_in_release(release: Path | Release, grasp_id: str) -> GraspSource:
    """Locate a grasp in a published release (its own meshes, hand and trial parameters)."""
    object_id = object_id_of(grasp_id)  # "mug_00" is no grasp id, not an object ''
    opened = release if isinstance(release, Release) else open_release(release)
    record = opened.find_grasp(grasp_id)
    return GraspSource(
        record,
        opened.object_dir(object_id),
        opened.trial_params_path.parent,
        hand_dir=opened.hand_dir,
    )


def find_grasp(path: Path, grasp_id: str) -> GraspSource:
    """A grasp in a release (a folder with ``manifest.json``) or in a workdir."""
    if (Path(path) / layout.MANIFEST).is_file():
        return find_in_release(path, grasp_id)
    return find_in_workdir(path, grasp_id)


def _outcome(record: dict[str, Any]) -> dict[str, Any]:
    return {
        "success": bool(record["success"]),
        "failure_reason": record["failure_reason"],
        **{column: float32_list(record[column]) for column in SETTLED_COLUMNS},
    }


def replay(source: GraspSource) -> ReplayReport:
    """Simulate the recorded inputs again and compare with the record."""
    record = source.record
    params = read_sim_params(source.params_dir)
    if params.params_hash() != record["params_sha256"]:
        raise ValueError(
            f"{record['grasp_id']}: trial parameters {params.params_hash()[:12]} differ from "
            f"the record's {record['params_sha256'][:12]}"
        )
    if record["mujoco_version"] != mujoco.__version__:
        raise ValueError(
            f"{record['grasp_id']} was simulated with MuJoCo {record['mujoco_version']}, "
            f"this is {mujoco.__version__}: outcomes are only reproducible on the same version"
        )
    hand = load_hand_spec(source.hand_dir) if source.hand_dir else get_hand(record["hand_name"])
    if hand.name != record["hand_name"] or hand.version != record["hand_version"]:
        raise ValueError(
            f"{record['grasp_id']} used {hand.name} {record['hand_version']}, "
            f"this package has {hand.version}"
        )
    trials = ObjectTrials(hand, source.object_dir, params)
    replayed = trial_outcome(trials.run(record))
    return ReplayReport(record["grasp_id"], _outcome(record), replayed)
