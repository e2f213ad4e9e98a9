"""``data_card.md``: a Datasheets-for-Datasets card with Hugging Face YAML front matter.

Every number in the card is computed from the release being written (objects kept and
dropped, grasps per split, success rate per family, penetration distributions); the
plots are PNGs in ``plots/`` beside it. Questions the pipeline cannot answer (who funds
the work, consent of people: there are none in the data) are stated as such rather
than guessed. The card carries no date, so it hashes the same for the same inputs.
"""

from __future__ import annotations

import io
import json
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from graspdata.release.layout import (
    CLOUDS,
    DATA_CARD,
    GRASPS_DIR,
    HAND_DIR,
    MANIFEST,
    MESHES_DIR,
    OBJECTS_TABLE,
    PLOTS_DIR,
    SPLITS,
    TRIAL_PARAMS,
)
from graspdata.release.stats import GraspStats, quantiles

PLOT_FILES = {
    "success_by_family": f"{PLOTS_DIR}/success_rate_by_family.png",
    "penetration": f"{PLOTS_DIR}/penetration_depth.png",
    "grasps_per_experience": f"{PLOTS_DIR}/grasps_per_experience.png",
}
_QUANTILES = (0.5, 0.9, 0.99, 1.0)


@dataclass(frozen=True)
class CardFacts:
    """What the card describes: the manifest (without ``files``), objects and statistics."""

    manifest: Mapping[str, Any]
    objects: Sequence[Mapping[str, Any]]
    stats: GraspStats
    license: str
    trial_params: Mapping[str, Any]


def size_category(n: int) -> str:
    """The Hugging Face size category of a dataset of ``n`` records."""
    bounds = [(1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K")]
    bounds += [(1_000_000, "100K<n<1M"), (10_000_000, "1M<n<10M"), (100_000_000, "10M<n<100M")]
    return next((label for bound, label in bounds if n < bound), "n>100M")


def yaml_front_matter(
    pretty_name: str,
    license_id: str,
    tags: Sequence[str],
    n_records: int,
    configs: Sequence[tuple[str, str]],
) -> str:
    """Hugging Face dataset-card YAML of any release kind (strings JSON-quoted, which YAML
    reads as such); ``configs`` are (config name, data files), the first the default."""
    q = json.dumps
    lines = ["---", f"pretty_name: {q(pretty_name)}", f"license: {q(license_id)}"]
    lines += ["task_categories:", "- robotics", "tags:", *[f"- {t}" for t in tags]]
    lines += ["size_categories:", f"- {size_category(n_records)}", "configs:"]
    for index, (name, files) in enumerate(configs):
        lines += [f"- config_name: {name}", *(["  default: true"] if index == 0 else [])]
        lines.append(f"  data_files: {q(files)}")
    return "\n".join([*lines, "---"]) + "\n"


def front_matter(facts: CardFacts) -> str:
    """The grasp card's front matter."""
    m = facts.manifest
    hand = m["hand"]["name"]
    tags = ("grasping", "dexterous-grasping", "continual-learning", "mujoco", "point-cloud")
    return yaml_front_matter(
        f"{m['name']} {m['version']}: {hand} grasps validated in MuJoCo",
        facts.license,
        [*tags, json.dumps(hand)],
        m["counts"]["grasps_total"],
        [("grasps", f"{GRASPS_DIR}/part-*.parquet"), ("objects", OBJECTS_TABLE)],
    )


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table as every card draws it: None as –, floats to 4 digits."""

    def cell(value: Any) -> str:
        if value is None:
            return "–"
        if isinstance(value, float):
            return f"{value:.4g}"
        return str(value).replace("|", "\\|")

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def family_success(objects: Sequence[Mapping[str, Any]]) -> list[tuple[str, int, int, int, int]]:
    """(family, objects with trials, kept, candidates, successes) per family, by name."""
    totals: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0, 0])
    for row in objects:
        if row["n_candidates"]:
            entry = totals[row["family"]]
            entry[0] += 1
            entry[1] += int(row["kept"])
            entry[2] += row["n_candidates"]
            entry[3] += row["n_success"]
    return [(family, v[0], v[1], v[2], v[3]) for family, v in sorted(totals.items())]


def _statistics(facts: CardFacts, plot_prefix: str) -> str:
    m, stats = facts.manifest, facts.stats
    counts = m["counts"]
    dropped = [(r, n) for r, n in counts["drop_reasons"].items() if n]
    parts = [
        "## Statistics",
        "",
        "### Objects",
        "",
        markdown_table(
            ["objects", "count"],
            [("total", counts["objects_total"]), ("kept (experiences)", counts["objects_kept"])]
            + [(f"dropped: {reason}", n) for reason, n in dropped],
        ),
        "",
        f"Filter: at least {m['filter']['min_successes']} successful grasp(s) and a yield of at "
        f"least {m['filter']['min_yield']:g} per object.",
        "",
        "### Grasps per split",
        "",
        markdown_table(
            ["split", "grasps", "share"],
            [
                (s, counts["grasps"][s], counts["grasps"][s] / max(counts["grasps_total"], 1))
                for s in SPLITS
            ]
            + [("all", counts["grasps_total"], 1.0 if counts["grasps_total"] else None)],
        ),
        "",
        f"Released: {counts['grasps_success']} successful and {counts['grasps_failure']} failed "
        f"grasps.",
        "",
        "### Success rate per object family",
        "",
        "Over every simulated candidate of the objects that have trials (kept or not).",
        "",
        markdown_table(
            ["family", "objects", "kept", "candidates", "successes", "success rate"],
            [(*row, row[4] / row[3]) for row in family_success(facts.objects)],
        ),
        "",
        f"![success rate per family]({plot_prefix}{PLOT_FILES['success_by_family']})",
        "",
        "### Penetration of the released grasps",
        "",
        _penetration_table(stats),
        "",
        f"![penetration depth]({plot_prefix}{PLOT_FILES['penetration']})",
        "",
        "### Failure reasons (all trials of kept objects)",
        "",
        markdown_table(
            ["reason", "trials"], sorted(stats.failure_reasons.items()) or [("none", 0)]
        ),
        "",
        "### Grasps per experience",
        "",
        f"![grasps per experience]({plot_prefix}{PLOT_FILES['grasps_per_experience']})",
        "",
    ]
    return "\n".join(parts)


def _penetration_table(stats: GraspStats) -> str:
    depth_m, volume_m3, success = stats.penetration()
    rows = []
    groups = [("successful", success), ("failed", ~success)]
    for label, mask in groups:
        if np.isfinite(depth_m[mask]).any():
            depth = quantiles(depth_m[mask] * 1e3, _QUANTILES)
            volume = quantiles(volume_m3[mask] * 1e9, _QUANTILES)
            rows.append((f"{label}: depth (mm)", *depth))
            rows.append((f"{label}: volume (mm³)", *volume))
    if not rows:
        return "Penetration was not measured (simulate.penetration = false)."
    return markdown_table(["grasps", "median", "p90", "p99", "max"], rows)


def _structure(m: Mapping[str, Any]) -> str:
    hand = m["hand"]
    rows = [
        (f"`{MANIFEST}`", "identity, provenance, counts, experience order, sha256 of every file"),
        (f"`{OBJECTS_TABLE}`", "one row per object: kept, drop_reason, yield, experience_index"),
        (f"`{GRASPS_DIR}/part-*.parquet`", "one row per grasp, one row group per object and split"),
        (f"`{CLOUDS}`", "Zarr v3: points, normals (n_kept, N, 3) float32, object_row"),
        (f"`{MESHES_DIR}/<object_id>/`", "mesh.obj, hull_*.stl, object.xml (MuJoCo)"),
        (f"`{HAND_DIR}/`", f"the hand model used (`{hand['mjcf']}`)"),
        (f"`{TRIAL_PARAMS}`", "trial protocol settings (their sha256 is params_sha256)"),
        (f"`{DATA_CARD}`, `{PLOTS_DIR}/`", "this card and its plots"),
    ]
    return "\n".join(
        [
            "## Dataset structure",
            "",
            markdown_table(["path", "content"], rows),
            "",
            "A grasp row holds `grasp_id`, `object_id`, `split` (train/val/test), the settled "
            "wrist pose in the object frame (`wrist_translation` in m, `wrist_quaternion_wxyz`) "
            f"and `joint_angles` ({len(hand['joint_names'])} values in rad, in the order of "
            "`manifest.json` `hand.joint_names`), the pre-grasp and the closing target, "
            "`success` and `failure_reason`, penetration depth and volume, object drift per "
            "phase, contacts per finger, and the trial's seed and parameter hash. The wrist pose "
            f"is the pose of body `{hand['root_body']}`.",
            "",
            "```python",
            "import pandas as pd, duckdb, zarr",
            "",
            f'grasps = pd.read_parquet("{GRASPS_DIR}")',
            f'objects = pd.read_parquet("{OBJECTS_TABLE}")',
            f"duckdb.sql(\"SELECT split, count(*) FROM '{GRASPS_DIR}/*.parquet' GROUP BY split\")",
            f'points = zarr.open_group("{CLOUDS}", mode="r")["points"][0]  # experience 0',
            "```",
            "",
        ]
    )


def _settings(params: Mapping[str, Any], limit: int = 16) -> str:
    """The scalar top-level trial settings, ``key = value``; nested ones are named only."""
    items = []
    for key, value in sorted(params.items()):
        shown = json.dumps(value) if isinstance(value, str | int | float | bool) else "{…}"
        items.append(f"`{key}` = {shown}")
    more = f", … ({len(items) - limit} more)" if len(items) > limit else ""
    return ", ".join(items[:limit]) + more if items else "none recorded"


def _audit_lines(audit: Mapping[str, Any] | None) -> list[str]:
    """The label audits (half timestep; hold with the hand fixed), where they were run."""
    keys = ("n_trials", "audit_timestep_s", "n_success_agree", "n_label_agree")
    if not audit or not all(audit.get(k) is not None for k in keys) or not audit["n_trials"]:
        return []
    lines = [
        f"- Label audit: {audit['n_trials']} random trials re-run at half the timestep "
        f"({audit['audit_timestep_s']:g} s); success labels agree on "
        f"{audit['n_success_agree']}, full labels (with failure reason) on "
        f"{audit['n_label_agree']}."
    ]
    hold = audit.get("hold")
    if hold:
        lines.append(
            f"- Hold audit: {hold['n_grasps']} random successes re-simulated from rest with "
            f"the hand fixed for {hold['duration_s']:g} s: {hold['n_held_palm_down']} held "
            f"palm down, {hold['n_held_palm_up']} palm up."
        )
    return lines


def _hull_gap(objects: Sequence[Mapping[str, Any]]) -> str:
    """The worst mesh-to-hull gap of the kept objects, where the release measured it."""
    gaps = [
        (row["hull_gap_m"], row["object_id"])
        for row in objects
        if row.get("kept") and row.get("hull_gap_m") is not None
    ]
    if not gaps:
        return ""
    gap_m, object_id = max(gaps)
    return (
        f" Measured at the mesh vertices and 20,000 surface samples per object, the mesh "
        f"is at most {gap_m * 1000:.2f} mm outside the hulls (`hull_gap_m`, largest on "
        f"`{object_id}`)."
    )


def _datasheet(facts: CardFacts) -> str:
    m = facts.manifest
    counts, hand, split = m["counts"], m["hand"], m["split"]
    sources = sorted({r["source"] for r in facts.objects})
    statuses = defaultdict(int)
    for row in facts.objects:
        statuses[row["status"]] += 1
    ratios = split["ratios"]
    released = "successful and failed" if split["include_failures"] else "successful"
    stratified = " stratified by success" if split["stratified_by_success"] else ""
    types = ", ".join(f"{t} {n}" for t, n in sorted(facts.stats.grasp_types.items()))
    sections = [
        "## Motivation",
        "",
        "- **Purpose.** Continual learning of anthropomorphic grasping: each kept object is one "
        "learning experience, presented in a fixed order, with its grasps split into train, "
        "validation and test sets (the construction of the CLFAG dataset: objects with few "
        "effective grasps removed, 6:2:2 per object, an ordered stream of experiences).",
        f"- **Creators and funding.** Generated by graspdata {m['software']['graspdata']} from "
        f"pipeline `{m['pipeline_config']['pipeline']['name']}` (config sha256 "
        f"`{m['pipeline_config_sha256'][:16]}…`). Authorship and funding are not recorded by "
        "the pipeline; the publisher states them where the release is distributed.",
        "",
        "## Composition",
        "",
        f"- **Instances.** {counts['grasps_total']} grasps of a {hand['name']} hand "
        f"({len(hand['joint_names'])} joints) on {counts['objects_kept']} objects; each grasp "
        "is a wrist pose and joint configuration validated in simulation. Object sources: "
        f"{', '.join(sources)}.",
        f"- **Labels.** `success` (held under gravity and shaking) and `failure_reason`; "
        f"{released} trials are released.",
        f"- **Splits.** Per object {ratios['train']:g}:{ratios['val']:g}:{ratios['test']:g} "
        f"(train:val:test){stratified}, seed {split['seed']}, largest-remainder counts.",
        "- **Missing values.** Settled-pose, penetration and contact columns are null only for "
        "trials that stopped before the grasp settled; drift of a phase is null when the "
        "trial ended before it. Successful grasps have every column.",
        "- **Confidential or personal data.** None: objects are meshes, grasps are simulated.",
        "",
        "## Collection process",
        "",
        f"- Grasp candidates were simulated in MuJoCo "
        f"{', '.join(m['simulation']['mujoco_versions'])} with the hand model in `{HAND_DIR}/` "
        f"(model sha256 `{hand['model_sha256'][:16]}…`). Each trial settles the grasp, "
        "applies gravity, then shakes the wrist; its settings are in "
        f"`{TRIAL_PARAMS}` (sha256 `{m['simulation']['params_sha256'][:16]}…`).",
        f"- Trial settings (`{TRIAL_PARAMS}`): {_settings(facts.trial_params['params'])}.",
        f"- Released grasps by preshape type: {types or 'none'}.",
        "- Every trial records its seed; with the parameters, the meshes and the hand model "
        "it can be re-simulated.",
        "",
        "## Preprocessing, cleaning and labelling",
        "",
        "- Object meshes were validated and repaired, centred at the centre of mass and "
        "decomposed into convex hulls for collision (object stage; statuses: "
        + ", ".join(f"{s} {n}" for s, n in sorted(statuses.items()))
        + ")."
        + _hull_gap(facts.objects),
        f"- Objects need at least {m['filter']['min_successes']} successful grasp(s) and a "
        f"yield of at least {m['filter']['min_yield']:g}; {counts['objects_dropped']} of "
        f"{counts['objects_total']} were dropped, each with its reason in `{OBJECTS_TABLE}`.",
        *_audit_lines(m["simulation"].get("label_audit")),
        "- The raw per-trial files stay in the generating workdir"
        + ("." if split["include_failures"] else "; failed trials are not released."),
        "",
        "## Uses",
        "",
        "- **Intended.** Training and evaluating grasp-synthesis models on point clouds, "
        "continually over the experience stream; re-simulating grasps with the shipped "
        "meshes and hand model.",
        "- **Not suitable for.** Claims about real-robot success rates: labels come from one "
        "simulator and one trial protocol, and objects may be procedural stand-ins.",
        "",
        "## Distribution",
        "",
        f"- License: {facts.license}. Files: Parquet (zstd), Zarr v3, OBJ/STL, MJCF.",
        f"- Integrity: `{MANIFEST}` lists the sha256 and size of every file; run "
        "`graspdata check <release>` to verify.",
        "",
        "## Maintenance",
        "",
        f"- Versioned with semantic versions; version {m['version']} is immutable. Corrections "
        "are published as new versions; `graspdata diff A B` lists what changed.",
        f"- Release layout format {m['format_version']}.",
        "",
    ]
    return "\n".join(sections)


def render_data_card(facts: CardFacts, plot_prefix: str = "") -> str:
    """The card's Markdown; ``plot_prefix`` is prepended to the plot links."""
    m, counts = facts.manifest, facts.manifest["counts"]
    order = m["experience_order"]
    shown = ", ".join(f"`{o}`" for o in order[:10]) + (" …" if len(order) > 10 else "")
    summary = [
        f"# {m['name']} {m['version']}",
        "",
        f"{counts['grasps_total']} grasps of the {m['hand']['name']} hand on "
        f"{counts['objects_kept']} objects ({counts['objects_total']} simulated), validated in "
        f"MuJoCo and split per object into train/val/test "
        f"({counts['grasps']['train']}/{counts['grasps']['val']}/{counts['grasps']['test']}). "
        f"The objects form a stream of {counts['objects_kept']} experiences, ordered "
        f"`{m['order']['mode']}`: {shown}.",
        "",
    ]
    return (
        front_matter(facts)
        + "\n".join(summary)
        + "\n"
        + _structure(m)
        + "\n"
        + _statistics(facts, plot_prefix)
        + "\n"
        + _datasheet(facts)
    )


def save_png(figure: Any, path: Path) -> None:
    """A matplotlib figure as PNG bytes without a software/date stamp, so they hash the same
    every run."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100, metadata={"Software": None})
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(buffer.getvalue())


def write_plots(root: Path, facts: CardFacts) -> list[str]:
    """Render the card's PNG plots under ``root``; returns their relative paths."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    families = family_success(facts.objects)
    figure = Figure(figsize=(max(5.0, 0.5 * len(families) + 2), 3.2), layout="constrained")
    axes = figure.subplots()
    axes.bar([f[0] for f in families], [f[4] / f[3] for f in families], color="#4c72b0")
    axes.set_ylim(0, 1)
    axes.set_ylabel("success rate (all candidates)")
    axes.set_title("Success rate per object family")
    axes.tick_params(axis="x", rotation=45)
    save_png(figure, root / PLOT_FILES["success_by_family"])

    depth_m, _, success = facts.stats.penetration()
    figure = Figure(figsize=(5, 3.2), layout="constrained")
    axes = figure.subplots()
    for label, mask, colour in (
        ("successful", success, "#55a868"),
        ("failed", ~success, "#c44e52"),
    ):
        values = depth_m[mask]
        values = values[np.isfinite(values)] * 1e3
        if values.size:
            axes.hist(values, bins=40, alpha=0.7, label=label, color=colour)
    axes.set_xlabel("penetration depth (mm)")
    axes.set_ylabel("grasps")
    axes.set_title("Penetration depth of the released grasps")
    legend_if_labelled(axes)
    save_png(figure, root / PLOT_FILES["penetration"])

    kept = sorted((r for r in facts.objects if r["kept"]), key=lambda r: int(r["experience_index"]))
    figure = Figure(figsize=(6, 3.2), layout="constrained")
    axes = figure.subplots()
    index = np.arange(len(kept))
    bottom = np.zeros(len(kept))
    for split, colour in zip(SPLITS, ("#4c72b0", "#dd8452", "#55a868"), strict=True):
        values = np.array([r[f"n_{split}"] for r in kept], dtype=float)
        axes.bar(index, values, bottom=bottom, label=split, color=colour, width=1.0)
        bottom += values
    axes.set_xlabel("experience index")
    axes.xaxis.set_major_locator(MaxNLocator(integer=True))
    axes.set_ylabel("grasps")
    axes.set_title("Grasps per experience and split")
    axes.legend(loc="upper right", fontsize=8)
    save_png(figure, root / PLOT_FILES["grasps_per_experience"])
    return list(PLOT_FILES.values())


def legend_if_labelled(axes: Any, **options: Any) -> None:
    """Draw the legend only when something was plotted with a label: an empty legend is an
    empty box and a matplotlib warning (a release without failures, a trial set without slip)."""
    if axes.get_legend_handles_labels()[0]:
        axes.legend(**options)
