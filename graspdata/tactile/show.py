"""``graspdata tactile show``: one trial as a picture a person can check at a glance.

Top: both camera views before the grasp and at the end of the lift. Below: the tactile
sequence (the force on each finger's and the palm's taxels over time, and every taxel
as a heat map), and the object's displacement relative to the hand with the slip and
drop thresholds; the phases are shaded and the slip onset and the drop are marked.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.compute as pc

from graspdata.release.integrity import read_parquet
from graspdata.tactile import layout
from graspdata.tactile.stream import TactileReleaseError, read_tactile_manifest, read_trial

_PHASE_COLOURS = ("#f2f2f2", "#e3ecf7", "#f2f2f2", "#fdf0dc", "#e8f4e8")


def tactile_releases(releases_dir: Path) -> list[Path]:
    """Visual-tactile release folders under ``RELEASES/<name>/<version>``, sorted."""
    found = []
    for manifest in sorted(Path(releases_dir).glob(f"*/*/{layout.MANIFEST}")):
        try:
            read_tactile_manifest(manifest.parent)
        except TactileReleaseError:
            continue
        found.append(manifest.parent)
    return found


def find_trial(releases: list[Path], trial_id: str) -> tuple[Path, dict[str, Any]]:
    """The last release (in the given order) holding ``trial_id``, and the trial's row."""
    for release in reversed(releases):
        manifest = read_tactile_manifest(release)
        table = read_parquet(release / manifest.layout.trials)
        hits = table.filter(pc.equal(table.column("trial_id"), trial_id))
        if hits.num_rows:
            return release, hits.to_pylist()[0]
    raise KeyError(f"trial {trial_id!r} is in none of {len(releases)} visual-tactile release(s)")


def _part_sums(tactile: np.ndarray, parts: list[str]) -> dict[str, np.ndarray]:
    names = list(dict.fromkeys(parts))
    index = np.asarray(parts)
    return {name: tactile[:, index == name].sum(axis=1) for name in names}


def render_trial_png(release: Path, trial_id: str, png_path: Path) -> Path:
    """Write the picture of ``trial_id`` of ``release`` to ``png_path``."""
    import zarr
    from matplotlib.figure import Figure

    from graspdata.release.datacard import save_png

    release = Path(release)
    manifest = read_tactile_manifest(release)
    _, row = find_trial([release], trial_id)
    arrays = zarr.open_group(release / manifest.layout.arrays, mode="r")
    protocol = json.loads((release / manifest.protocol.file).read_text())["protocol"]
    time_s = np.asarray(arrays[layout.TIME_ARRAY][:])
    index = row["row"]
    where = release / manifest.layout.arrays
    images = read_trial(arrays, "images", index, where)
    tactile = read_trial(arrays, "tactile", index, where).astype(np.float64)
    slip = read_trial(arrays, "slip_m", index, where).astype(np.float64)
    views, phases = manifest.sensors.views, manifest.sensors.phases

    figure = Figure(figsize=(12, 9.5), layout="constrained")
    grid = figure.add_gridspec(3, len(views) * len(phases), height_ratios=[1.1, 1.0, 0.8])
    for v, view in enumerate(views):
        for p, phase in enumerate(phases):
            axes = figure.add_subplot(grid[0, v * len(phases) + p])
            axes.imshow(images[v, p])
            axes.set_title(f"{view}, {phase}", fontsize=9)
            axes.set_axis_off()
    sums = figure.add_subplot(grid[1, :2])
    heat = figure.add_subplot(grid[1, 2:])
    motion = figure.add_subplot(grid[2, :])
    for axes in (sums, motion):
        for k, (name, (start, end)) in enumerate(manifest.phase_bounds_s().items()):
            axes.axvspan(start, end, color=_PHASE_COLOURS[k % len(_PHASE_COLOURS)], zorder=0)
            axes.text(start + 0.02, 0.02, name, transform=axes.get_xaxis_transform(), fontsize=7)
    for part, values in _part_sums(tactile, manifest.sensors.taxels.part).items():
        sums.plot(time_s, values, label=part, linewidth=1.0)
    sums.set_ylabel("tactile force (N)")
    sums.legend(fontsize=7, ncol=2, loc="upper left")
    extent = (time_s[0], time_s[-1], tactile.shape[1] - 0.5, -0.5)
    image = heat.imshow(
        tactile.T, aspect="auto", extent=extent, cmap="magma", interpolation="nearest"
    )
    heat.set_ylabel("taxel")
    heat.set_xlabel("time (s)")
    figure.colorbar(image, ax=heat, label="N")
    motion.plot(time_s, slip * 1000.0, color="black", linewidth=1.2, label="displacement in hand")
    motion.axhline(
        protocol["slip_threshold_m"] * 1000.0,
        color="#dd8452",
        linestyle=":",
        label="slip threshold",
    )
    motion.axhline(
        protocol["drop_threshold_m"] * 1000.0,
        color="#c44e52",
        linestyle=":",
        label="drop threshold",
    )
    for axes in (sums, heat, motion):
        if row["slip_onset_s"] is not None:
            axes.axvline(row["slip_onset_s"], color="#dd8452", linestyle="--", linewidth=1.5)
        if row["drop_s"] is not None:
            axes.axvline(row["drop_s"], color="#c44e52", linestyle="-", linewidth=1.5)
    motion.set_ylim(0.0, max(3 * protocol["drop_threshold_m"] * 1000.0, 1.0))
    motion.set_ylabel("object vs hand (mm)")
    motion.set_xlabel("time (s)")
    motion.legend(fontsize=7, loc="upper left")
    outcome = "success" if row["success"] else f"failure ({row['failure_reason']})"
    slip_text = (
        "no slip" if row["slip_onset_s"] is None else f"slip onset {row['slip_onset_s']:.2f} s"
    )
    figure.suptitle(
        f"{trial_id}: {outcome}, {slip_text}; {row['mass_kg']:.3f} kg, "
        f"{row['force_level']} mA ({row['grip_force_n']:.1f} N), {row['direction']}",
        fontsize=10,
    )
    png_path = Path(png_path)
    save_png(figure, png_path)
    return png_path
