"""Visual-tactile trials for training: a map-style torch ``Dataset`` over a release split.

A sample is a dict of tensors for a visual-tactile-intrinsic model (seed 002):

- ``images`` float32 ``(views, phases, 3, H, W)`` in [0, 1] (I_b and I_d of each view);
- ``depth`` float32 ``(views, phases, H, W)`` in metres, 0 where nothing was hit;
- ``tactile`` float32 ``(T, taxels)`` N, ``joints`` ``(T, 20)`` rad,
  ``actuator_force`` ``(T, 15)`` N·m, ``time_s`` ``(T,)``: the sequences for an LSTM;
- ``weight`` float32 ``()`` kg (the object intrinsic w), ``label`` float32 ``()`` (1 =
  success), ``slip_onset_s`` and ``drop_s`` float32 ``()`` (NaN when absent), ``row``
  int64 ``()`` (the trial's row in ``trials.parquet``).

Names follow ``graspdata.stream``: ``split``, ``seed``, ``epoch`` (``set_epoch``). With
``flip`` a sample's images are mirrored left-right with probability 1/2 (seed 002's
augmentation), drawn from ``SeedSequence([seed, epoch, row])``: the same for a trial in
an epoch whatever the worker or order of access. Arrays are read one trial chunk at a
time; the Zarr handle is opened lazily in each worker.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from graspdata.release.integrity import read_parquet
from graspdata.release.paths import listed_file_problem, path_problem
from graspdata.stream.shared_epoch import SharedEpoch, SharedEpochDataset
from graspdata.tactile import layout
from graspdata.tactile.manifest_model import TactileManifest, parse_tactile_manifest

_FLOAT_SEQUENCES = ("tactile", "joints", "actuator_force")


class TactileReleaseError(ValueError):
    """A folder that is not a readable visual-tactile release; the message names the file."""


def read_tactile_manifest(release: Path) -> TactileManifest:
    """The typed manifest of a visual-tactile release, after the checks a reader needs."""
    path = Path(release) / layout.MANIFEST
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise TactileReleaseError(f"{path}: cannot be read ({error})") from None
    if not isinstance(data, dict) or data.get("kind") != layout.KIND:
        raise TactileReleaseError(f"{path}: not a {layout.KIND} release")
    major = str(data.get("format_version", "")).split(".")[0]
    if major != layout.FORMAT_VERSION.split(".")[0]:
        raise TactileReleaseError(f"{path}: layout {data.get('format_version')} not readable")
    manifest, problems = parse_tactile_manifest(data)
    if manifest is None:
        raise TactileReleaseError(f"{path}: breaks its schema: {'; '.join(problems[:3])}")
    for key in ("trials", "arrays"):
        problem = path_problem(Path(release), getattr(manifest.layout, key))
        if problem:
            raise TactileReleaseError(f"{path}: layout.{key}: {problem}")
    _check_listed_files(Path(release), manifest)
    return manifest


def _check_listed_files(root: Path, manifest: TactileManifest) -> None:
    """The table and every array chunk the manifest lists exist with their listed size.

    Zarr reads a missing chunk as its fill value: a trial copied in part would come back
    as zeros, a success with no contact. Sizes only (``graspdata check`` hashes them).
    """
    arrays = manifest.layout.arrays.rstrip("/") + "/"
    for relpath, entry in manifest.files.items():
        if relpath == manifest.layout.trials or relpath.startswith(arrays):
            problem = listed_file_problem(root, relpath, entry.bytes)
            if problem is not None:
                raise TactileReleaseError(problem)


def read_trial(group: Any, name: str, row: int, where: Path) -> np.ndarray:
    """Array ``name`` of trial ``row``; a damaged chunk is named, not a codec traceback."""
    try:
        return np.asarray(group[name][row])
    except Exception as error:  # zarr and numcodecs raise many kinds for a damaged chunk
        raise TactileReleaseError(
            f"{where}/{name}: trial row {row} cannot be read ({type(error).__name__}: "
            f"{error}); 'graspdata check' names the damaged file"
        ) from None


class TactileTrialDataset(SharedEpochDataset, Dataset):
    """The trials of one split of a visual-tactile release (see the module docstring)."""

    def __init__(
        self,
        release: Path,
        split: str = "train",
        seed: int = 0,
        epoch: int = 0,
        flip: bool = False,
        with_depth: bool = True,
    ) -> None:
        if split not in layout.SPLITS:
            raise ValueError(f"split must be one of {layout.SPLITS}, got {split!r}")
        if seed < 0 or epoch < 0:
            raise ValueError(f"seed and epoch must be >= 0, got {seed}, {epoch}")
        self.root = Path(release)
        self.manifest = read_tactile_manifest(self.root)
        columns = ["row", "split", "mass_kg", "success", "slip_onset_s", "drop_s"]
        table = read_parquet(self.root / self.manifest.layout.trials, columns=columns)
        rows = [r for r in table.to_pylist() if r["split"] == split]
        self.split = split
        self.seed = seed
        self._epoch = SharedEpoch(epoch)
        self.flip = flip
        self.with_depth = with_depth
        self._rows = rows
        self._arrays: Any = None
        self._time_s: torch.Tensor | None = None

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def labels(self) -> np.ndarray:
        """1 for a successful trial, 0 otherwise, in dataset order (no array reads)."""
        return np.array([float(r["success"]) for r in self._rows], dtype=np.float32)

    def _group(self) -> Any:
        if self._arrays is None:
            import zarr

            self._arrays = zarr.open_group(self.root / self.manifest.layout.arrays, mode="r")
            time_s = np.asarray(self._arrays[layout.TIME_ARRAY][:], dtype=np.float32)
            self._time_s = torch.from_numpy(time_s)
        return self._arrays

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        meta = self._rows[index]
        row = int(meta["row"])
        group = self._group()
        where = self.root / self.manifest.layout.arrays
        images = read_trial(group, "images", row, where).astype(np.float32) / 255.0
        depth = read_trial(group, "depth", row, where).astype(np.float32) / 1000.0
        if self.flip and np.random.default_rng([self.seed, self.epoch, row]).random() < 0.5:
            images, depth = images[..., ::-1, :], depth[..., ::-1]
        sample = {
            "images": torch.from_numpy(np.ascontiguousarray(np.moveaxis(images, -1, -3))),
            "weight": torch.tensor(meta["mass_kg"], dtype=torch.float32),
            "label": torch.tensor(float(meta["success"]), dtype=torch.float32),
            "slip_onset_s": torch.tensor(_or_nan(meta["slip_onset_s"]), dtype=torch.float32),
            "drop_s": torch.tensor(_or_nan(meta["drop_s"]), dtype=torch.float32),
            "row": torch.tensor(row, dtype=torch.int64),
            "time_s": self._time_s,
        }
        if self.with_depth:
            sample["depth"] = torch.from_numpy(np.ascontiguousarray(depth))
        for name in _FLOAT_SEQUENCES:
            values = read_trial(group, name, row, where).astype(np.float32, copy=False)
            sample[name] = torch.from_numpy(values)
        return sample

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_arrays"] = state["_time_s"] = None  # each worker opens its own handle
        return state


def _or_nan(value: float | None) -> float:
    return float("nan") if value is None else float(value)
