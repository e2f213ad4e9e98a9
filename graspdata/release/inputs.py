"""Cache keys of the filter and split stages: a hash of everything they read.

The two stages write whole tables (``WORKDIR/dataset/objects.parquet``, ``splits.parquet``)
from the object table, the trial files and their config sections. Each table carries the
key of its inputs in its Parquet schema metadata, so a rerun with unchanged inputs keeps
the split table as it is (reading every trial row is the costly part at full size), and
``graspdata status`` can tell an up-to-date table from a stale one. A trial file is
represented by the simulation stage's cache key, or by its bytes' sha256 when it has
none (trials written by other tools).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from graspdata.atomic import sha256_file, sha256_json
from graspdata.config import FilterStageConfig, PipelineConfig
from graspdata.objects.table import read_records
from graspdata.release.split import SplitSettings
from graspdata.release.trials import TRIAL_PARAMS_NAME
from graspdata.workdir import (
    CACHE_KEY_METADATA,
    read_cache_key,
    trial_path,
    trials_dir,
    with_cache_key,
)

# Bump when filter or split change their output for the same inputs.
DATASET_STAGE_VERSION = 1


def _trials_fingerprint(path: Path) -> str | None:
    """The file's cache key, else its bytes' sha256 (an unreadable file too: it is no
    state a table was built from, so status calls the tables stale, it does not crash)."""
    if not path.is_file():
        return None
    try:
        metadata = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowInvalid):
        return f"unreadable:sha256:{sha256_file(path)}"
    key = metadata.get(CACHE_KEY_METADATA)
    return key.decode() if key else f"sha256:{sha256_file(path)}"


def dataset_inputs(workdir: Path) -> dict[str, Any]:
    """The objects (id, status, cache key), each object's trials and the trial params."""
    records = read_records(workdir)
    params = trials_dir(workdir) / TRIAL_PARAMS_NAME
    return {
        "objects": [[r["object_id"], r["status"], r["cache_key"]] for r in records],
        "trials": {
            r["object_id"]: _trials_fingerprint(trial_path(workdir, r["object_id"]))
            for r in records
        },
        "trial_params": sha256_file(params) if params.is_file() else None,
    }


def dataset_stage_key(
    workdir: Path, config: PipelineConfig, settings: SplitSettings, stage: str
) -> str:
    """Key of the ``filter`` or ``split`` table: the inputs, ``[filter]`` and the split rule.

    Both depend on both sections: the filter table carries each kept object's split sizes
    (so the split stage rewrites it when the rule changes).
    """
    section = (config.filter or FilterStageConfig()).model_dump(mode="json")
    rule = {
        "ratios": settings.ratios.model_dump(mode="json"),
        "seed": settings.seed,
        "include_failures": settings.include_failures,
    }
    return sha256_json(
        {
            "version": DATASET_STAGE_VERSION,
            "stage": stage,
            "inputs": dataset_inputs(workdir),
            "filter": section,
            "split": rule,
        }
    )


# The filter and split tables carry their key like every stage output.
with_key = with_cache_key
table_key = read_cache_key
