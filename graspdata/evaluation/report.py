"""``summary.json``, ``report.md`` and plots of an evaluation, in seed 000's terms.

Per method (a row of seed 000's Tables IV and V): **SR** (%) = successes / every grasp
given, invalid ones included (a model that emits an unusable grasp has failed it);
**penetration depth** (cm) and **volume** (cm³, 0.5 cm voxels) = means over the grasps
the trial settled (every valid grasp that closed; a pre-grasp collision or an invalid
row has no settled grasp); **generated depth** (cm) = the mean, over the valid grasps, of
the depth of the generated pose as given, before the back-off and the trial (a generator
whose hands go into the object is seen here: the trial's approach stops at first contact
and closing pushes the object away, so the settled depth hides it). The same per object
set (the object table's ``source``: ``ycb-like`` seen, ``egad-like`` unseen, or whatever
the objects carry) and per object;
failure reasons; the invalid rows by the kind of their reason (``invalid_kinds``: a count
and the first row's reason, values included); contacts per finger of the successes; and
the **diversity** of the successful grasps as DexGraspNet measures it: per joint, the
entropy (nats) of the histogram of the generated angles over 100 equal bins of the joint's
range, then the mean over the hand's independent joints (``graspdata.sim.diversity.entropy_joints``;
0: every success has the same θ; ln 100 = 4.6 at most; null, "–", without a success).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

import graspdata.evaluation.predictions as preds
from graspdata.atomic import write_bytes_atomic, write_json_atomic
from graspdata.release.datacard import legend_if_labelled, markdown_table, save_png
from graspdata.sim.diversity import ENTROPY_BINS, joint_entropy, mean_entropy

SUMMARY = "summary.json"
REPORT = "report.md"
PLOTS = {"success_by_object": "plots/success_by_object.png", "depth": "plots/penetration.png"}


def _mean(values: Sequence[float | None]) -> float | None:
    present = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(present)) if present else None


def _metrics(rows: list[dict[str, Any]]) -> dict[str, Any]:
    settled = [r for r in rows if r["settled_joint_angles"] is not None]
    depth = _mean([r["penetration_depth_m"] for r in settled])
    volume = _mean([r["penetration_volume_m3"] for r in settled])
    generated = _mean([r["generated_penetration_depth_m"] for r in rows if r["valid"]])
    generated_volume = _mean([r["generated_penetration_volume_m3"] for r in rows if r["valid"]])
    n_success = sum(r["success"] for r in rows)
    return {
        "n_grasps": len(rows),
        "n_invalid": sum(not r["valid"] for r in rows),
        "n_success": n_success,
        "success_rate": n_success / len(rows) if rows else None,
        "penetration_depth_cm": None if depth is None else 100 * depth,
        "penetration_volume_cm3": None if volume is None else 1e6 * volume,
        "generated_penetration_depth_cm": None if generated is None else 100 * generated,
        "generated_penetration_volume_cm3": (
            None if generated_volume is None else 1e6 * generated_volume
        ),
    }


def invalid_kinds(invalid: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Invalid rows grouped by their reason's kind (``predictions.invalid_kind``), the most
    frequent first: how many, and the first row of each with its reason and values. A
    reason holds the row's values, so a diverged model's rows would each be a group."""
    kinds: dict[str, dict[str, Any]] = {}
    for r in invalid:
        reason = str(r["invalid_reason"])
        kind = kinds.setdefault(
            preds.invalid_kind(reason), {"grasps": 0, "example_row": r["row"], "example": reason}
        )
        kind["grasps"] += 1
    return dict(sorted(kinds.items(), key=lambda item: (-item[1]["grasps"], item[0])))


def summarize(
    outcomes: pa.Table,
    object_sets: dict[str, str],
    finger_names: Sequence[str],
    joint_limits: tuple[np.ndarray, np.ndarray],
    protocol: dict[str, Any],
    entropy_joints: Sequence[int] | None = None,
) -> dict[str, Any]:
    """Everything ``summary.json`` holds (see the module docstring).

    ``entropy_joints``: the joints the mean entropy is over (default: all;
    ``graspdata.sim.diversity.entropy_joints`` gives a hand's independent ones).
    """
    if entropy_joints is None:
        entropy_joints = range(len(joint_limits[0]))
    rows = outcomes.to_pylist()
    methods = list(dict.fromkeys(r["method"] for r in rows))
    result: dict[str, Any] = {"protocol": protocol, "methods": {}}
    for method in methods:
        mine = [r for r in rows if r["method"] == method]
        successes = [r for r in mine if r["success"]]
        n_joints = len(joint_limits[0])
        theta = np.array([r["joint_angles"] for r in successes], dtype=np.float64)
        # no success: no distribution to measure (0 would read "all alike"), so None
        entropies = (
            joint_entropy(theta.reshape(len(successes), n_joints), *joint_limits)
            if successes
            else None
        )
        contacts = np.array(
            [r["contacts_per_finger"] for r in successes if r["contacts_per_finger"]]
        )
        sets = sorted({object_sets.get(r["object_id"], "unknown") for r in mine})
        objects = list(dict.fromkeys(r["object_id"] for r in mine))
        result["methods"][method] = {
            **_metrics(mine),
            "by_set": {
                s: _metrics([r for r in mine if object_sets.get(r["object_id"], "unknown") == s])
                for s in sets
            },
            "by_object": {o: _metrics([r for r in mine if r["object_id"] == o]) for o in objects},
            "failure_reasons": dict(
                sorted(Counter(r["failure_reason"] for r in mine if not r["success"]).items())
            ),
            "invalid_reasons": dict(
                sorted(Counter(r["invalid_reason"] for r in mine if not r["valid"]).items())
            ),
            "invalid_kinds": invalid_kinds([r for r in mine if not r["valid"]]),
            "contacts_per_finger": {
                f: {
                    "mean": float(contacts[:, i].mean()) if len(contacts) else None,
                    "touching_share": float((contacts[:, i] > 0).mean()) if len(contacts) else None,
                }
                for i, f in enumerate(finger_names)
            },
            "diversity": {
                "joint_entropy_nats_mean": (
                    None if entropies is None else mean_entropy(entropies, list(entropy_joints))
                ),
                "joint_entropy_nats": (
                    None if entropies is None else [round(e, 6) for e in entropies]
                ),
                "mean_over_joints": list(entropy_joints),
                "bins": ENTROPY_BINS,
            },
        }
    return result


def _percent(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.1f}"


def _table_rows(metrics: dict[str, dict[str, Any]]) -> list[tuple[Any, ...]]:
    return [
        (
            name,
            m["penetration_depth_cm"],
            m["penetration_volume_cm3"],
            m["generated_penetration_depth_cm"],
            _percent(m["success_rate"]),
            m["n_grasps"],
        )
        for name, m in metrics.items()
    ]


HEADER = [
    "method",
    "depth (cm) ↓",
    "volume (cm³) ↓",
    "generated depth (cm) ↓",
    "SR (%) ↑",
    "grasps",
]


def methods_table(summary: dict[str, Any]) -> str:
    """Seed 000's table: one row per method, over all objects (Markdown)."""
    return markdown_table(HEADER, _table_rows(summary["methods"]))


def render_report(summary: dict[str, Any]) -> str:
    """``report.md``: seed 000's table for all methods, then per set, object and reason."""
    methods = summary["methods"]
    lines = [
        "# Grasp evaluation",
        "",
        "Seed 000's protocol (§V-C): approach and close, gravity, shake; the source's "
        "meshes, hand and trial parameters. SR counts every grasp given; depth and volume "
        "are means over the grasps that settled, generated depth over the valid grasps as "
        "given (before the back-off and the trial). The derived pre-grasp and the metric "
        "definitions: `graspdata/evaluation/pregrasp.py`, `graspdata/evaluation/report.py`.",
        "",
        "## All objects",
        "",
        methods_table(summary),
        "",
    ]
    sets = sorted({s for m in methods.values() for s in m["by_set"]})
    for object_set in sets:
        per_set = {
            n: m["by_set"][object_set] for n, m in methods.items() if object_set in m["by_set"]
        }
        lines += [
            f"## Object set: {object_set}",
            "",
            markdown_table(HEADER, _table_rows(per_set)),
            "",
        ]
    for name, m in methods.items():
        by_object = [
            (o, _percent(v["success_rate"]), v["n_grasps"]) for o, v in m["by_object"].items()
        ]
        reasons = list(m["failure_reasons"].items()) or [("none", 0)]
        fingers = [
            (f, v["mean"], _percent(v["touching_share"]))
            for f, v in m["contacts_per_finger"].items()
        ]
        diversity = m["diversity"]
        entropy = diversity["joint_entropy_nats_mean"]
        entropy_text = (
            "– (no successful grasp)"
            if entropy is None
            else f"{entropy:.3f} nats over {len(diversity['mean_over_joints'])} of the "
            f"{len(diversity['joint_entropy_nats'])} joints ({diversity['bins']} bins per "
            f"joint range, at most {math.log(diversity['bins']):.2f})"
        )
        lines += [
            f"## {name}",
            "",
            markdown_table(["object", "SR (%)", "grasps"], by_object),
            "",
            markdown_table(["failure reason", "grasps"], reasons),
            "",
            "Contacts per finger of the successful grasps:",
            "",
            markdown_table(["finger", "contacts (mean)", "touching (%)"], fingers),
            "",
            f"Diversity of the successful grasps: mean joint-angle entropy {entropy_text}.",
            "",
        ]
        if m["invalid_kinds"]:  # by kind: each row's own reason is in outcomes.parquet
            invalid = [
                (kind, v["grasps"], f"row {v['example_row']}: {v['example']}")
                for kind, v in m["invalid_kinds"].items()
            ]
            lines += [markdown_table(["invalid input", "grasps", "first (row: reason)"], invalid)]
            lines += [
                "",
                "Each invalid row's own reason: `invalid_reason` in `outcomes.parquet`.",
                "",
            ]
    lines += [f"![success by object]({PLOTS['success_by_object']})", ""]
    lines += [f"![penetration depth, settled and as generated]({PLOTS['depth']})", ""]
    return "\n".join(lines)


def write_plots(out_dir: Path, summary: dict[str, Any], outcomes: pa.Table) -> None:
    """Success rate per object and method; penetration depth, settled and as generated."""
    from matplotlib.figure import Figure

    methods = summary["methods"]
    figure = Figure(figsize=(8, 3.5))
    axes = figure.subplots()
    objects = list(dict.fromkeys(o for m in methods.values() for o in m["by_object"]))
    width = 0.8 / max(1, len(methods))
    for k, (name, m) in enumerate(methods.items()):
        rates = [100 * (m["by_object"].get(o, {}).get("success_rate") or 0.0) for o in objects]
        axes.bar(np.arange(len(objects)) + k * width, rates, width, label=name)
    axes.set_xticks(
        np.arange(len(objects)) + 0.4 - width / 2, objects, rotation=60, ha="right", fontsize=6
    )
    axes.set_ylabel("success rate (%)")
    legend_if_labelled(axes, fontsize=7)
    figure.tight_layout()
    save_png(figure, Path(out_dir) / PLOTS["success_by_object"])
    save_png(depth_figure(list(methods), outcomes), Path(out_dir) / PLOTS["depth"])


DEPTH_BINS = 30
# (column, legend label, histogram style): the settled grasps filled, the generated poses
# outlined in the same colour, so a method's two distributions read as one pair
_DEPTH_KINDS = (
    ("penetration_depth_m", "settled", {"histtype": "stepfilled", "alpha": 0.45}),
    (
        "generated_penetration_depth_m",
        "generated, as given",
        {"histtype": "step", "linewidth": 1.5, "linestyle": "--"},
    ),
)


def depth_figure(methods: Sequence[str], outcomes: pa.Table) -> Any:
    """Histograms of each method's penetration depth (cm): of the settled grasps and of the
    generated poses as given (before the back-off and the trial), on one set of bins.

    The settled depth alone hides a generator whose hands go into the object (the approach
    stops at first contact, closing pushes the object away); its generated depth shows it.
    """
    from matplotlib.figure import Figure

    figure = Figure(figsize=(5, 3))
    axes = figure.subplots()
    columns = [column for column, _, _ in _DEPTH_KINDS]
    rows = outcomes.select(["method", *columns]).to_pylist()
    depths_cm = {
        (name, column): [
            100 * r[column] for r in rows if r["method"] == name and r[column] is not None
        ]
        for name in methods
        for column in columns
    }
    every = [d for values in depths_cm.values() for d in values]
    bins = np.histogram_bin_edges(every, bins=DEPTH_BINS) if every else DEPTH_BINS
    for k, name in enumerate(methods):
        for column, kind, style in _DEPTH_KINDS:
            values = depths_cm[(name, column)]
            if values:
                axes.hist(values, bins=bins, color=f"C{k % 10}", label=f"{name}: {kind}", **style)
    axes.set_xlabel("penetration depth (cm)")
    axes.set_ylabel("grasps")
    legend_if_labelled(axes, fontsize=7)  # nothing measured (--no-penetration): no legend
    figure.tight_layout()
    return figure


def write_report(out_dir: Path, summary: dict[str, Any], outcomes: pa.Table) -> None:
    """Write ``summary.json``, ``report.md`` and the plots into ``out_dir``."""
    write_json_atomic(Path(out_dir) / SUMMARY, summary)
    write_plots(out_dir, summary, outcomes)
    write_bytes_atomic(Path(out_dir) / REPORT, render_report(summary).encode())
