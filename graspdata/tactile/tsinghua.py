"""Export a visual-tactile release to the layout of the public Tsinghua dataset.

``tsinghua-rll/Visual-Tactile_Dataset`` (the data of seed 002; reference:
dataset-formats.md §5) stores one folder per trial,
``<Object>/<a_b>/<direction>/<trial>/``, with ``tactile.txt`` (T × taxels, readable by
``np.loadtxt``), ``pos.txt`` (T × joints), ``label.txt`` and the images ``front_0.jpg``,
``front_1.jpg``, ``left_0.jpg``, ``left_1.jpg`` (before and after). Where the reference
leaves the meaning open, this export chooses, and says so:

- ``a_b`` is ``<force level mA>_<mass g>`` (the sample folder ``100_432`` reads naturally
  as 100 mA and 432 g; the reference marks the meaning unknown);
- ``label.txt`` holds four integers: the sample index at which the lift starts, of the
  slip onset and of the drop (-1 when absent), and 1 for success / 0 for failure (the
  reference reads its sample ``69 103 153 1`` as three frame indices and a flag);
- ``left`` is this project's lateral camera; depth goes to ``front_depth_<i>.png`` and
  ``left_depth_<i>.png`` (16-bit PNG, mm) since there are no videos;
- ``tactile.txt`` has this hand's 166 taxels, ``pos.txt`` its 20 joint angles (the
  Tsinghua hand has 16 and 8).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from graspdata.release.integrity import read_parquet
from graspdata.tactile import layout
from graspdata.tactile.stream import read_tactile_manifest, read_trial

_VIEW_NAMES = {"front": "front", "lateral": "left"}
NO_EVENT = -1


def trial_folder(row: dict) -> Path:
    """``<object>/<force mA>_<mass g>/<direction>/<trial>`` of a trial row."""
    a_b = f"{row['force_level']}_{round(row['mass_kg'] * 1000)}"
    return Path(row["object_id"]) / a_b / row["direction"] / str(row["trial_index"])


def _sample_index(time_s: np.ndarray, event_s: float | None) -> int:
    if event_s is None:
        return NO_EVENT
    return int(np.argmin(np.abs(time_s - event_s)))


def export_tsinghua(release: Path, out_dir: Path, split: str | None = None) -> list[Path]:
    """Write every trial (of ``split``, if given) as a Tsinghua trial folder; return them."""
    import zarr

    release, out_dir = Path(release), Path(out_dir)
    if split is not None and split not in layout.SPLITS:
        raise ValueError(f"split must be one of {layout.SPLITS}, got {split!r}")
    manifest = read_tactile_manifest(release)
    table = read_parquet(release / manifest.layout.trials).to_pylist()
    where = release / manifest.layout.arrays
    arrays = zarr.open_group(where, mode="r")
    time_s = np.asarray(arrays[layout.TIME_ARRAY][:])
    lift_start_s = manifest.phase_bounds_s()["lift"][0]
    views = manifest.sensors.views
    written: list[Path] = []
    for row in table:
        if split is not None and row["split"] != split:
            continue
        folder = out_dir / trial_folder(row)
        if folder in written:
            raise ValueError(f"{folder}: two trials map to one Tsinghua folder ({row['trial_id']})")
        folder.mkdir(parents=True, exist_ok=True)
        index = row["row"]
        np.savetxt(folder / "tactile.txt", read_trial(arrays, "tactile", index, where), fmt="%.5g")
        np.savetxt(folder / "pos.txt", read_trial(arrays, "joints", index, where), fmt="%.6g")
        label = [
            _sample_index(time_s, lift_start_s),
            _sample_index(time_s, row["slip_onset_s"]),
            _sample_index(time_s, row["drop_s"]),
            int(row["success"]),
        ]
        (folder / "label.txt").write_text(" ".join(str(v) for v in label) + "\n")
        images = read_trial(arrays, "images", index, where)
        depth = read_trial(arrays, "depth", index, where)
        for v, view in enumerate(views):
            name = _VIEW_NAMES.get(view, view)
            for phase in range(images.shape[1]):
                Image.fromarray(images[v, phase]).save(folder / f"{name}_{phase}.jpg", quality=95)
                Image.fromarray(depth[v, phase]).save(folder / f"{name}_depth_{phase}.png")
        written.append(folder)
    return written
