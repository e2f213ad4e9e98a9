"""The experience order e_1 ... e_n: which object the continual learner sees when.

Seed 000 models its dataset as an ordered sequence of per-object experiences; the
order changes what is forgotten, so it is part of the release and configurable:

- ``listed``: the object table's order, or an explicit ``object_ids`` list;
- ``shuffle``: a permutation of the listed order seeded by the order seed;
- ``sorted``: by a column of the release objects table (``yield``, ``family`` for EGAD
  difficulty cells, ``n_success``, ...), ties kept in listed order.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from graspdata.config import ExperienceOrderConfig
from graspdata.stage import StageInputError

# Stream name mixed into the shuffle seed so the order and the splits draw independently.
_ORDER_STREAM = 0x6F72646572


class OrderError(StageInputError):
    """An order config that does not fit the kept objects."""


def experience_order(
    kept: Sequence[Mapping[str, Any]], config: ExperienceOrderConfig, seed: int
) -> list[str]:
    """object_ids of the kept release-object rows (given in listed order) in stream order."""
    listed = [row["object_id"] for row in kept]
    if config.mode == "listed":
        return _explicit(listed, config.object_ids) if config.object_ids else listed
    if config.mode == "shuffle":
        rng = np.random.default_rng(np.random.SeedSequence([seed, _ORDER_STREAM]))
        return [listed[i] for i in rng.permutation(len(listed))]
    return _sorted(kept, config.column or "", config.descending)


def order_rule(config: ExperienceOrderConfig, pipeline_seed: int | None) -> dict[str, Any]:
    """The effective rule a release records as its manifest's ``order``: the shuffle seed
    resolved (the pipeline seed where the order has none), no seed for other modes."""
    seed = config.seed if config.seed is not None else pipeline_seed
    return {
        "mode": config.mode,
        "column": config.column,
        "descending": config.descending,
        "seed": seed if config.mode == "shuffle" else None,
    }


def _explicit(listed: list[str], object_ids: list[str]) -> list[str]:
    kept = set(listed)
    if len(set(object_ids)) != len(object_ids):
        raise OrderError("order.object_ids lists an object more than once")
    missing = [oid for oid in listed if oid not in set(object_ids)]
    if missing:
        raise OrderError(f"order.object_ids misses kept objects: {', '.join(missing[:5])}")
    # Listed objects that were dropped by the filter simply do not become experiences.
    return [oid for oid in object_ids if oid in kept]


def _sorted(kept: Sequence[Mapping[str, Any]], column: str, descending: bool) -> list[str]:
    if kept and column not in kept[0]:
        raise OrderError(f"order.column {column!r} is not a column of the release objects table")
    values = [row[column] for row in kept]
    nulls = [row["object_id"] for row, v in zip(kept, values, strict=True) if v is None]
    if nulls:
        raise OrderError(f"order.column {column!r} is null for {', '.join(nulls[:5])}")
    if any(isinstance(v, list | dict) for v in values):
        raise OrderError(f"order.column {column!r} is not a scalar column")
    # sorted() is stable also with reverse=True: ties stay in listed order.
    positions = sorted(range(len(kept)), key=lambda i: values[i], reverse=descending)
    return [kept[i]["object_id"] for i in positions]
