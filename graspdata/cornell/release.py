"""The Cornell-benchmark release kind: the pipeline's CL benchmarks as a versioned release.

``RELEASES/<name>/<version>/`` (``name`` defaults to ``<pipeline name>-cornell``) holds:

- ``benchmarks/<benchmark>/tasks.parquet`` and ``benchmarks/<benchmark>/manifest.json``,
  exactly as ``graspdata cornell build`` writes a benchmark folder (so
  :func:`graspdata.cornell.stream.benchmark_experiences` reads either), the source named
  by its workdir path ``cornell/data`` rather than an absolute one;
- ``data_card.md`` and ``manifest.json`` (kind ``cornell-benchmarks``, a typed model
  from which ``schemas/cornell-manifest.schema.json`` is generated).

The images are not copied: a benchmark is a partition of an image dataset, here the one
synthesized into ``WORKDIR/cornell/data``, identified by its synthesis key. Publishing is
the path every kind shares (:mod:`graspdata.release.publish`); the content checks are in
:mod:`graspdata.cornell.checks`.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field

from graspdata.atomic import sha256_json
from graspdata.cornell import card
from graspdata.cornell.benchmarks import MANIFEST, TASK_TABLE
from graspdata.release.manifest import software_versions
from graspdata.release.manifest_model import (
    SEMVER,
    Count,
    FileEntry,
    Name,
    NonEmpty,
    ReleaseIdentity,
    ReleasePath,
    Sha256,
    _Model,
    parse_model,
)
from graspdata.release.publish import BuiltRelease

KIND = "cornell-benchmarks"
# 1.1.0: the task tables carry Parquet page checksums (graspdata.release.integrity).
FORMAT_VERSION = "1.1.0"
MANIFEST_SCHEMA = "cornell-manifest"
BENCHMARKS_DIR = "benchmarks"
DATA_CARD = "data_card.md"
SOURCE_LABEL = "cornell/data"  # the synthesized dataset, relative to the workdir


class CornellSourceFacts(_Model):
    """The image dataset the benchmarks partition."""

    root: Annotated[str, Field(description="Where the images are, relative to the workdir.")]
    synthesis_key: Annotated[Sha256, Field(description="Hash of what made the images.")]
    images: Count
    seed: Count


class BenchmarkSummary(_Model):
    """One benchmark: its tasks in stream order and its split sizes."""

    task_order: Annotated[list[NonEmpty], Field(min_length=1)]
    images: Count
    train: Count
    val: Count
    seed: Count
    train_fraction: Annotated[float, Field(gt=0, le=1)]


class CornellLayout(_Model):
    benchmarks: Annotated[list[ReleasePath], Field(min_length=1)]
    data_card: ReleasePath


class CornellManifest(ReleaseIdentity):
    """``RELEASE/manifest.json`` of a Cornell-benchmark release."""

    kind: Literal["cornell-benchmarks"]
    format_version: Annotated[str, Field(pattern=SEMVER)]
    source: CornellSourceFacts
    benchmarks: dict[Name, BenchmarkSummary]
    layout: CornellLayout
    files: dict[ReleasePath, FileEntry]


def parse_cornell_manifest(data: Any) -> tuple[CornellManifest | None, list[str]]:
    """The typed manifest, or None with every way ``data`` breaks the model."""
    return parse_model(CornellManifest, data)


def benchmark_path(name: str) -> str:
    """Release-relative folder of one benchmark."""
    return f"{BENCHMARKS_DIR}/{name}"


def _summary(benchmark_dir: Path) -> dict[str, Any]:
    info = json.loads((benchmark_dir / MANIFEST).read_text())
    return {
        "task_order": info["task_order"],
        "images": info["counts"]["images_in_tasks"],
        "train": info["counts"]["train"],
        "val": info["counts"]["val"],
        "seed": info["seed"],
        "train_fraction": info["train_fraction"],
    }


def build_cornell_release(
    root: Path,
    name: str,
    version: str,
    license_id: str,
    benchmark_dirs: dict[str, Path],
    synthesis: dict[str, Any],
    pipeline_config: dict[str, Any],
) -> BuiltRelease:
    """Copy the built benchmark folders into ``root``; return the manifest and the card."""
    for benchmark, folder in benchmark_dirs.items():
        target = root / benchmark_path(benchmark)
        target.mkdir(parents=True)
        for file in (TASK_TABLE, MANIFEST):
            shutil.copyfile(folder / file, target / file)
    manifest = {
        "kind": KIND,
        "format_version": FORMAT_VERSION,
        "name": name,
        "version": version,
        "software": software_versions(),
        "pipeline_config": pipeline_config,
        "pipeline_config_sha256": sha256_json(pipeline_config),
        "source": {
            "root": SOURCE_LABEL,
            "synthesis_key": synthesis["synthesis_key"],
            "images": len(synthesis["images"]),
            "seed": synthesis["seed"],
        },
        "benchmarks": {b: _summary(folder) for b, folder in benchmark_dirs.items()},
        "layout": {
            "benchmarks": [benchmark_path(b) for b in benchmark_dirs],
            "data_card": DATA_CARD,
        },
    }
    text = card.render_card(manifest, root, license_id)  # no plots: the same text anywhere
    return BuiltRelease(manifest, lambda _prefix: text)
