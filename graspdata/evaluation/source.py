"""Where the objects, the hand and the protocol of an evaluation come from.

A **release** carries everything: meshes, hulls and MJCF per object, the hand model and
the trial parameters (read through the one release reader). A **workdir** has the
objects stage's folders, the trial parameters beside the trials, and the hand the
workdir's pipeline config names. Either way the protocol is the one that labelled the
data, so a model's grasps are judged exactly as the training grasps were.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from graspdata.atomic import sha256_json
from graspdata.hands import DEFAULT_HAND, HandSpec, get_hand
from graspdata.hands.spec import load_hand_spec
from graspdata.objects.table import read_records, table_path
from graspdata.release import layout
from graspdata.release.reader import ReleaseFormatError, open_release
from graspdata.stage import StageInputError
from graspdata.trial_params import SimParams, read_sim_params
from graspdata.workdir import RESOLVED_CONFIG, objects_dir, trials_dir


class SourceError(StageInputError):
    """A source folder that is neither a release nor a simulated workdir."""


@dataclass(frozen=True)
class ObjectSource:
    """Objects, hand and trial parameters to evaluate against; picklable."""

    root: Path
    kind: str  # "release" or "workdir"
    object_dirs: dict[str, Path]
    object_sets: dict[str, str]  # object_id -> its set (the object table's ``source``)
    object_radii_m: dict[str, float]  # object_id -> its bounding radius (``bounding_radius_m``)
    hand_dir: Path | None  # a release's own hand folder; None: the package's hand
    hand_name: str
    params: SimParams
    identity: str  # what the cache keys hash: the release content or the object keys
    label: str  # what reports name: "release NAME VERSION" or "workdir FOLDER" (no path)

    def hand(self) -> HandSpec:
        return load_hand_spec(self.hand_dir) if self.hand_dir else get_hand(self.hand_name)


def bounding_radius_m(extents_m: object) -> float:
    """A radius about the object's frame origin that holds all of it (m), from the object
    table's ``extents_m``: the diagonal of its axis-aligned box, since the origin (the
    centre of mass) lies inside that box. ``math.inf`` without extents (no bound)."""
    try:
        radius_m = float(np.linalg.norm(np.asarray(extents_m, dtype=np.float64)))
    except (TypeError, ValueError):
        return math.inf
    return radius_m if math.isfinite(radius_m) and np.size(extents_m) == 3 else math.inf


def open_source(path: Path) -> ObjectSource:
    """The source at ``path``: a release (a folder with ``manifest.json``) or a workdir."""
    path = Path(path).resolve()
    try:
        if (path / layout.MANIFEST).is_file():
            return _release_source(path)
        if table_path(path).is_file():
            return _workdir_source(path)
    except (ReleaseFormatError, KeyError, TypeError, ValueError, OSError) as error:
        if isinstance(error, SourceError):
            raise
        raise SourceError(f"{path}: cannot be used ({type(error).__name__}: {error})") from None
    raise SourceError(f"{path}: neither a release (manifest.json) nor a workdir (objects/)")


def _release_source(path: Path) -> ObjectSource:
    release = open_release(path)
    rows = release.object_rows()
    kept = release.manifest.experience_order
    return ObjectSource(
        root=release.root,
        kind="release",
        object_dirs={oid: release.object_dir(oid) for oid in kept},
        object_sets={oid: str(rows[oid].get("source") or "objects") for oid in kept},
        object_radii_m={oid: bounding_radius_m(rows[oid].get("extents_m")) for oid in kept},
        hand_dir=release.hand_dir,
        hand_name=release.manifest.hand.name,
        params=read_sim_params(release.trial_params_path.parent),
        identity=release.content_sha256,
        label=f"release {release.manifest.name} {release.manifest.version}",
    )


def _workdir_source(path: Path) -> ObjectSource:
    accepted = [r for r in read_records(path) if r.get("status") in ("ok", "repaired")]
    if not (trials_dir(path) / "trial_params.json").is_file():
        raise SourceError(f"{path}: no trial parameters yet (run the simulate stage first)")
    hand_name = DEFAULT_HAND
    resolved = path / RESOLVED_CONFIG
    if resolved.is_file():
        sample = json.loads(resolved.read_text()).get("sample") or {}
        hand_name = sample.get("hand", DEFAULT_HAND)
    return ObjectSource(
        root=path,
        kind="workdir",
        object_dirs={r["object_id"]: objects_dir(path) / r["object_id"] for r in accepted},
        object_sets={r["object_id"]: str(r.get("source") or "objects") for r in accepted},
        object_radii_m={r["object_id"]: bounding_radius_m(r.get("extents_m")) for r in accepted},
        hand_dir=None,
        hand_name=hand_name,
        params=read_sim_params(trials_dir(path)),
        identity=sha256_json({r["object_id"]: r.get("cache_key") for r in accepted}),
        label=f"workdir {path.name}",
    )
