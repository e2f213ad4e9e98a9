"""``data_card.md`` of a visual-tactile release: Datasheets-for-Datasets sections with
Hugging Face YAML front matter, every number computed from the trials being released.

The same seven datasheet sections and front-matter keys as the grasp card
(``graspdata.checks.assets`` checks both kinds alike); tables and plot files are drawn
with the grasp card's helpers. No date, so the card hashes the same for the same inputs.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from graspdata.release.datacard import (
    legend_if_labelled,
    markdown_table,
    save_png,
    yaml_front_matter,
)
from graspdata.tactile import layout
from graspdata.tactile.manifest_model import TactileManifest

PLOT_FILES = {
    "conditions": f"{layout.PLOTS_DIR}/success_by_condition.png",
    "slip": f"{layout.PLOTS_DIR}/slip_onset.png",
}


def _front_matter(m: TactileManifest, license_id: str) -> str:
    return yaml_front_matter(
        f"{m.name} {m.version}: visual-tactile grasp trials of the {m.hand.name}",
        license_id,
        ("grasping", "tactile", "grasp-stability", "mujoco", "multimodal"),
        m.counts.trials,
        [("trials", layout.TRIALS_TABLE)],
    )


def _rates(
    rows: list[dict[str, Any]], key: str, values: list[Any]
) -> list[tuple[Any, int, int, float]]:
    out = []
    for value in values:
        chosen = [r for r in rows if r[key] == value]
        n_ok = sum(r["success"] for r in chosen)
        out.append((value, len(chosen), n_ok, n_ok / len(chosen) if chosen else None))
    return out


def _statistics(m: TactileManifest, rows: list[dict[str, Any]], prefix: str) -> str:
    conditions = m.conditions
    levels = list(conditions.weight_levels)
    forces = list(conditions.force_levels_ma)
    grid = []
    for level in levels:
        cells = []
        for force in forces:
            chosen = [r for r in rows if r["weight_level"] == level and r["force_level"] == force]
            cells.append(sum(r["success"] for r in chosen) / len(chosen) if chosen else None)
        grid.append((level, *cells))
    reasons = Counter(r["failure_reason"] for r in rows if not r["success"])
    slipped = [r for r in rows if r["slip_onset_s"] is not None]
    lift_start = m.phase_bounds_s()["lift"][0]
    dropped = [r for r in rows if r["drop_s"] is not None]
    lags = [r["drop_s"] - r["slip_onset_s"] for r in dropped if r["slip_onset_s"] is not None]
    first = sum(lag > 0 for lag in lags)
    counts = m.counts
    return "\n".join(
        [
            "## Statistics",
            "",
            markdown_table(
                ["split", "trials", "successes"],
                [
                    (
                        s,
                        getattr(counts.trials_per_split, s),
                        sum(r["success"] for r in rows if r["split"] == s),
                    )
                    for s in layout.SPLITS
                ]
                + [("all", counts.trials, counts.success)],
            ),
            "",
            "### Success rate by weight level and force level",
            "",
            markdown_table(["weight \\ force", *[f"{f} mA" for f in forces]], grid),
            "",
            "### Success rate by direction and by object",
            "",
            markdown_table(
                ["direction", "trials", "successes", "rate"],
                _rates(rows, "direction", list(conditions.directions)),
            ),
            "",
            markdown_table(
                ["object", "trials", "successes", "rate"],
                _rates(rows, "object_id", list(m.objects)),
            ),
            "",
            f"![success by condition]({prefix}{PLOT_FILES['conditions']})",
            "",
            "### Failures and slip",
            "",
            markdown_table(["failure reason", "trials"], sorted(reasons.items()) or [("none", 0)]),
            "",
            f"{len(slipped)} trials slipped (the lift starts at {lift_start:g} s). In {first} "
            f"of {len(dropped)} dropped trials the slip onset came before the drop, by "
            f"{np.median(lags) if lags else 0:.2f} s at the median. Numerically unstable trials "
            f"left out: {counts.unstable_dropped}.",
            "",
            f"![slip onset]({prefix}{PLOT_FILES['slip']})",
            "",
        ]
    )


def _structure(m: TactileManifest) -> str:
    sensors = m.sensors
    n_taxels = len(sensors.taxels.names)
    width, height = sensors.image_size_px
    rows = [
        (
            f"`{layout.MANIFEST}`",
            "identity, provenance, sensor layout, conditions, sha256 of every file",
        ),
        (
            f"`{layout.TRIALS_TABLE}`",
            "one row per trial: factors, label, slip and drop times, split",
        ),
        (f"`{layout.TRIALS_ZARR}`", "Zarr v3, first axis = trial row, one chunk per trial"),
        (f"`{layout.MESHES_DIR}/<object_id>/`", "mesh.obj, hull_*.stl, object.xml (MuJoCo)"),
        (
            f"`{layout.HAND_DIR}/`",
            f"the hand model and its sensorised MJCF (`{m.hand.tactile_mjcf}`)",
        ),
        (f"`{layout.PARAMS_FILE}`", "trial protocol and physics settings (hashed in the manifest)"),
        (f"`{layout.DATA_CARD}`, `{layout.PLOTS_DIR}/`", "this card and its plots"),
    ]
    arrays = [
        ("tactile", f"(trials, T, {n_taxels}) float32, N per taxel"),
        ("joints", f"(trials, T, {len(sensors.joint_names)}) float32, rad"),
        ("actuator_force", f"(trials, T, {len(sensors.actuator_names)}) float32, N·m"),
        ("slip_m, object_rise_m", "(trials, T) float32, m"),
        (
            "images",
            f"(trials, {len(sensors.views)} views, 2 phases, {height}, {width}, 3) uint8",
        ),
        ("depth", f"(trials, views, phases, {height}, {width}) uint16, mm (0 = no return)"),
        ("time_s", f"(T,) float64, s; {sensors.sample_rate_hz:g} Hz"),
    ]
    return "\n".join(
        [
            "## Dataset structure",
            "",
            markdown_table(["path", "content"], rows),
            "",
            markdown_table(["trials.zarr array", "shape, unit"], arrays),
            "",
            f"Views: {', '.join(sensors.views)}; phases: before the grasp (I_b) and at the end "
            "of the lift (I_d). Taxel names, bodies and positions are in `manifest.json` "
            "`sensors.taxels`; joints follow `sensors.joint_names`.",
            "",
            "```python",
            "import pandas as pd, zarr",
            "",
            f'trials = pd.read_parquet("{layout.TRIALS_TABLE}")',
            f'arrays = zarr.open_group("{layout.TRIALS_ZARR}", mode="r")',
            'tactile = arrays["tactile"][trials.row[0]]  # (T, taxels) of the first trial',
            "```",
            "",
        ]
    )


def _datasheet(m: TactileManifest, license_id: str) -> str:
    c, counts = m.conditions, m.counts
    test = m.split.test_fraction
    fill = c.fill
    empty = (
        f"{fill.empty_mass_kg:g} kg"
        if fill.empty_mass_kg is not None
        else "the object table's mass"
    )
    return "\n".join(
        [
            "## Motivation",
            "",
            "- **Purpose.** Predicting grasp stability from vision, touch and object intrinsics "
            "(seed 002, visual-tactile fusion): images before and during the grasp, tactile "
            "sequences for a sequence model, the object's weight, and a success label with the "
            "slip onset time.",
            f"- **Creators and funding.** Generated by graspdata {m.software.graspdata} "
            f"(pipeline `{m.pipeline_config['pipeline']['name']}`, config sha256 "
            f"`{m.pipeline_config_sha256[:16]}…`). Authorship and funding are not recorded by "
            "the pipeline.",
            "",
            "## Composition",
            "",
            f"- **Instances.** {counts.trials} simulated grasp trials of the "
            f"{m.hand.name} hand on {counts.objects} objects: weight levels "
            f"{', '.join(c.weight_levels)}, "
            f"force levels {', '.join(str(f) for f in c.force_levels_ma)} mA, directions "
            f"{', '.join(c.directions)}, {c.trials_per_condition} trials each.",
            "- **Labels.** `success`, `failure_reason`, `slip_onset_s`, `drop_s` (all from the "
            "object's motion relative to the hand, see Collection process).",
            f"- **Splits.** train/test {1 - test:g}:{test:g} per object, stratified by success, "
            f"seed {m.split.seed}.",
            "- **Missing values.** `slip_onset_s` is null when the object never slipped, "
            "`drop_s` and `failure_reason` for successes.",
            "- **Confidential or personal data.** None: objects are meshes, trials are simulated.",
            "",
            "## Collection process",
            "",
            f"- MuJoCo {m.software.mujoco}; protocol and physics in `{layout.PARAMS_FILE}` "
            f"(protocol sha256 `{m.protocol.protocol_sha256[:16]}…`). Phases: "
            + ", ".join(
                f"{name} {end - start:g} s" for name, (start, end) in m.phase_bounds_s().items()
            )
            + ".",
            "- The object is put on the table, the hand approaches at half height with a seeded "
            "±5 mm position error, closes under position control with the force level's torque "
            f"limits, waits {_phase_s(m, 'wait'):g} s, lifts for {_phase_s(m, 'lift'):g} s "
            f"(speed and height in `{layout.PARAMS_FILE}`) and holds. Weight levels add a fill of "
            f"{fill.density_kg_m3:g} kg/m³ filling up to {fill.volume_fraction:g} of the "
            f"object's volume, as a bottom slab (lower centre of mass); empty mass: {empty}.",
            f"- Sensors at {m.sensors.sample_rate_hz:g} Hz: "
            f"{len(m.sensors.taxels.names)} taxels (MuJoCo touch sensors on the finger "
            "pads and the palm), joint angles, actuator forces; RGB-D images from two cameras.",
            "",
            "## Preprocessing, cleaning and labelling",
            "",
            "- Slip onset: first time after the lift starts that the object moved relative to the "
            "hand beyond the slip threshold; drop: beyond the drop threshold, which fails the "
            f"trial. Thresholds in `{layout.PARAMS_FILE}`.",
            f"- Numerically unstable trials are left out ({counts.unstable_dropped}).",
            "",
            "## Uses",
            "",
            "- **Intended.** Training and evaluating grasp-stability and slip predictors from "
            "images, tactile sequences and weight; studying force and weight effects.",
            "- **Not suitable for.** Claims about a real hand's success rates or real tactile "
            "signals: contacts are MuJoCo's, taxels sum normal forces, images are rendered.",
            "",
            "## Distribution",
            "",
            f"- License: {license_id}. Files: Parquet (zstd), Zarr v3, OBJ/STL, MJCF, PNG.",
            f"- Integrity: `{layout.MANIFEST}` lists the sha256 and size of every file; run "
            "`graspdata check <release>` to verify.",
            "",
            "## Maintenance",
            "",
            f"- Versioned; version {m.version} is immutable. Release layout format "
            f"{m.format_version} ({layout.KIND}).",
            "",
        ]
    )


def _phase_s(manifest: TactileManifest, name: str) -> float:
    """How long phase ``name`` lasted, as simulated (s)."""
    start, end = manifest.phase_bounds_s()[name]
    return end - start


def render_card(
    manifest: TactileManifest, table: pa.Table, license_id: str, plot_prefix: str = ""
) -> str:
    """The card's Markdown; ``plot_prefix`` is prepended to the plot links.

    ``manifest`` may have no ``files`` yet: the card is written before they are hashed.
    """
    rows = table.to_pylist()
    counts = manifest.counts
    summary = [
        f"# {manifest.name} {manifest.version}",
        "",
        f"{counts.trials} visual-tactile grasp trials of the {manifest.hand.name} hand "
        f"on {counts.objects} objects ({counts.success} successful, {counts.failure} "
        f"failed), simulated in MuJoCo after seed 002's protocol.",
        "",
    ]
    return (
        _front_matter(manifest, license_id)
        + "\n".join(summary)
        + "\n"
        + _structure(manifest)
        + "\n"
        + _statistics(manifest, rows, plot_prefix)
        + "\n"
        + _datasheet(manifest, license_id)
    )


def write_plots(root: Path, table: pa.Table) -> list[str]:
    """Success rate per condition and the slip-onset distribution, as PNGs under ``root``."""
    from matplotlib.figure import Figure

    rows = table.to_pylist()
    levels = list(dict.fromkeys(r["weight_level"] for r in rows))
    forces = sorted({r["force_level"] for r in rows})
    directions = list(dict.fromkeys(r["direction"] for r in rows))
    figure = Figure(figsize=(8, 3.2), layout="constrained")
    left, right = figure.subplots(1, 2)
    for offset, level in enumerate(levels):
        rates = []
        for force in forces:
            chosen = [r for r in rows if r["weight_level"] == level and r["force_level"] == force]
            rates.append(np.mean([r["success"] for r in chosen]) if chosen else 0.0)
        x = np.arange(len(forces)) + (offset - (len(levels) - 1) / 2) * 0.8 / len(levels)
        left.bar(x, rates, width=0.8 / len(levels), label=level)
    left.set_xticks(np.arange(len(forces)), [f"{f} mA" for f in forces])
    left.set_ylim(0, 1)
    left.set_ylabel("success rate")
    left.set_title("by weight and force level")
    left.legend(fontsize=8)
    rates = [np.mean([r["success"] for r in rows if r["direction"] == d]) for d in directions]
    right.bar(directions, rates, color="#55a868")
    right.set_ylim(0, 1)
    right.set_title("by direction")
    save_png(figure, root / PLOT_FILES["conditions"])

    figure = Figure(figsize=(5, 3.2), layout="constrained")
    axes = figure.subplots()
    for label, success, colour in (("successful", True, "#55a868"), ("failed", False, "#c44e52")):
        onsets = [
            r["slip_onset_s"]
            for r in rows
            if r["success"] is success and r["slip_onset_s"] is not None
        ]
        if onsets:
            axes.hist(onsets, bins=30, alpha=0.7, label=label, color=colour)
    drops = [r["drop_s"] for r in rows if r["drop_s"] is not None]
    if drops:
        axes.hist(drops, bins=30, histtype="step", color="black", label="drop (failed)")
    axes.set_xlabel("time from the start of the approach (s)")
    axes.set_ylabel("trials")
    axes.set_title("Slip onset and drop times")
    legend_if_labelled(axes, fontsize=8)
    save_png(figure, root / PLOT_FILES["slip"])
    return list(PLOT_FILES.values())
