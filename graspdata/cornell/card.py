"""``data_card.md`` of a Cornell-benchmark release: the datasheet sections, from its files.

The same seven Datasheets-for-Datasets sections and Hugging Face front-matter keys as
the other kinds' cards (``graspdata.checks.assets.check_data_card`` checks them all
alike). Every number comes from the benchmark manifests being released; no date.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from graspdata.cornell.benchmarks import MANIFEST
from graspdata.release.datacard import markdown_table, yaml_front_matter


def _front_matter(m: Mapping[str, Any], license_id: str) -> str:
    return yaml_front_matter(
        f"{m['name']} {m['version']}: Cornell continual-learning grasp benchmarks",
        license_id,
        ("grasping", "continual-learning", "cornell", "benchmark"),
        m["source"]["images"],
        [
            (name, f"{path}/tasks.parquet")
            for name, path in zip(m["benchmarks"], m["layout"]["benchmarks"], strict=True)
        ],
    )


def _benchmark_section(name: str, info: Mapping[str, Any]) -> str:
    rows = [(t["index"], t["name"], t["n_images"], t["n_train"], t["n_val"]) for t in info["tasks"]]
    excluded = info["counts"]["excluded"]
    lines = [
        f"### {name}",
        "",
        markdown_table(["task", "name", "images", "train", "val"], rows),
        "",
        "Left out: "
        + (", ".join(f"{reason} ({n})" for reason, n in excluded.items()) or "nothing")
        + ".",
        "",
        "Rules (reconstructions, where the paper is silent, are marked):",
        "",
        *[
            f"- {'(reconstruction) ' if rule['reconstruction'] else ''}{rule['name']}: "
            f"{rule['text']}"
            for rule in info["rules"]
        ],
        "",
    ]
    return "\n".join(lines)


def render_card(manifest: Mapping[str, Any], root: Path, license_id: str) -> str:
    """The card's Markdown for the release being built in ``root``."""
    infos = {
        name: json.loads((root / path / MANIFEST).read_text())
        for name, path in zip(manifest["benchmarks"], manifest["layout"]["benchmarks"], strict=True)
    }
    source = manifest["source"]
    summary = [
        (name, len(b["task_order"]), b["images"], b["train"], b["val"])
        for name, b in manifest["benchmarks"].items()
    ]
    sections = [
        _front_matter(manifest, license_id),
        f"# {manifest['name']} {manifest['version']}",
        "",
        "## Motivation",
        "",
        "Continual-learning benchmarks for grasp detection after Auddy et al. 2022: the "
        "images of a Cornell-format dataset partitioned into tasks learnt one after another "
        "(Shape, Width-5, Width-10, Object), each task split into train and validation.",
        "",
        "## Composition",
        "",
        markdown_table(["benchmark", "tasks", "images", "train", "val"], summary),
        "",
        *[_benchmark_section(name, info) for name, info in infos.items()],
        "## Collection process",
        "",
        f"The images are Cornell-format renderings synthesized offline from the pipeline's "
        f"own objects ({source['images']} images, seed {source['seed']}, synthesis key "
        f"`{source['synthesis_key'][:12]}`), in `WORKDIR/{source['root']}`. They are not part "
        "of this release; the synthesis key identifies them.",
        "",
        "## Preprocessing, cleaning and labelling",
        "",
        "Task membership follows the rules listed per benchmark. Rectangles with NaN "
        "corners are skipped when widths are measured; images left out are listed with "
        "their reason in each benchmark's `manifest.json`.",
        "",
        "## Uses",
        "",
        "Train a grasp detector on the tasks in order (e.g. with "
        "`graspdata.cornell.stream.benchmark_experiences`) and report accuracy on every "
        "task's validation images after each task.",
        "",
        "## Distribution",
        "",
        f"License: {license_id}. Every file is listed with its sha256 in `manifest.json`; "
        "`graspdata check` verifies the release.",
        "",
        "## Maintenance",
        "",
        "Published versions are immutable; a changed benchmark is a new version.",
        "",
    ]
    return "\n".join(sections)
