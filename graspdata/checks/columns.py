"""Row rules of a table schema applied column by column (vectorised).

``graspdata.schemas.table_problems`` validates rows one by one with jsonschema, which
is right for small tables but takes minutes for a million grasps. This module applies
the same per-property keywords (``x-nullable``, ``enum``, ``pattern``, ``minLength``,
``minimum``/``maximum`` and their exclusive forms, ``minItems``/``maxItems``, ``items``
bounds, and null items where ``items`` admits no null: pandas writes a NaN inside a list
as null) with pyarrow compute, and reports the offending rows.
Cross-column rules (``allOf`` / ``if``-``then``) are not interpreted here; callers
check those explicitly.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from graspdata.schemas import arrow_schema, load_schema

_BOUNDS = {
    "minimum": (pc.less, "is below the minimum"),
    "maximum": (pc.greater, "is above the maximum"),
    "exclusiveMinimum": (pc.less_equal, "is not above the exclusive minimum"),
    "exclusiveMaximum": (pc.greater_equal, "is not below the exclusive maximum"),
}


@dataclass(frozen=True)
class RuleViolation:
    """Rows of one column that break one rule; ``rows`` are the first few offenders."""

    column: str
    rule: str
    rows: tuple[int, ...]
    count: int


def arrow_schema_problems(
    schema: pa.Schema, name: str, format_version: str | None = None
) -> list[str]:
    """Column names, order, types and nullability of ``schema`` against table ``name``.

    ``format_version``: the release's, so columns a later format added are not asked for.
    """
    expected = arrow_schema(name, format_version)
    problems = []
    if schema.names != expected.names:
        missing = [n for n in expected.names if n not in schema.names]
        extra = [n for n in schema.names if n not in expected.names]
        problems.append(
            f"columns differ from schemas/{name}.schema.json (missing {missing}, extra {extra})"
            if missing or extra
            else f"columns are not in the order of schemas/{name}.schema.json"
        )
    for field in expected:
        if field.name in schema.names:
            actual = schema.field(field.name)
            if actual.type != field.type:
                problems.append(f"column {field.name!r}: type {actual.type} != {field.type}")
    return problems


def flags(mask: pa.Array | pa.ChunkedArray) -> np.ndarray:
    """A boolean Arrow array as numpy booleans, null as False."""
    return np.asarray(pc.fill_null(mask, False).to_numpy(zero_copy_only=False), dtype=bool)


def _rows(mask: pa.Array | pa.ChunkedArray, limit: int) -> tuple[tuple[int, ...], int]:
    indices = np.flatnonzero(flags(mask))
    return tuple(int(i) for i in indices[:limit]), int(indices.size)


def _element_rows(
    column: pa.ChunkedArray, element_mask: pa.Array, limit: int
) -> tuple[tuple[int, ...], int]:
    """Rows whose list has at least one element flagged in ``element_mask``."""
    parents = pc.list_parent_indices(column).to_numpy()
    rows = np.unique(parents[flags(element_mask)])
    return tuple(int(i) for i in rows[:limit]), int(rows.size)


def _scalar_rules(
    name: str, column: pa.ChunkedArray, spec: dict[str, Any], limit: int
) -> Iterator[RuleViolation]:
    if "enum" in spec:
        allowed = [v for v in spec["enum"] if v is not None]
        outside = pc.invert(pc.is_in(column, value_set=pa.array(allowed, column.type)))
        # is_in says False for null; null is a violation only when the enum lacks it
        mask = outside if None not in spec["enum"] else pc.and_(outside, pc.is_valid(column))
        rows, count = _rows(mask, limit)
        if count:
            yield RuleViolation(name, f"is not one of {spec['enum']}", rows, count)
    if "pattern" in spec:
        mask = pc.invert(pc.match_substring_regex(column, spec["pattern"]))
        rows, count = _rows(mask, limit)
        if count:
            yield RuleViolation(name, f"does not match {spec['pattern']!r}", rows, count)
    if "minLength" in spec:
        rows, count = _rows(pc.less(pc.utf8_length(column), spec["minLength"]), limit)
        if count:
            yield RuleViolation(name, f"is shorter than {spec['minLength']}", rows, count)
    for keyword, (compare, text) in _BOUNDS.items():
        if keyword in spec:
            rows, count = _rows(compare(column, spec[keyword]), limit)
            if count:
                yield RuleViolation(name, f"{text} {spec[keyword]}", rows, count)


def _array_rules(
    name: str, column: pa.ChunkedArray, spec: dict[str, Any], limit: int
) -> Iterator[RuleViolation]:
    lengths = pc.list_value_length(column)
    for keyword, compare, text in (
        ("minItems", pc.less, "has fewer items than"),
        ("maxItems", pc.greater, "has more items than"),
    ):
        if keyword in spec:
            rows, count = _rows(compare(lengths, spec[keyword]), limit)
            if count:
                yield RuleViolation(name, f"{text} {spec[keyword]}", rows, count)
    items = spec.get("items", {})
    if items and not _allows_null(items):
        combined = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
        values = pc.list_flatten(combined)
        if values.null_count:
            rows, count = _element_rows(combined, pc.is_null(values), limit)
            yield RuleViolation(name, "has a null item", rows, count)
    if any(k in items for k in _BOUNDS):
        combined = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
        values = pc.list_flatten(combined)
        for keyword, (compare, text) in _BOUNDS.items():
            if keyword in items:
                rows, count = _element_rows(combined, compare(values, items[keyword]), limit)
                if count:
                    yield RuleViolation(
                        name, f"has an item that {text} {items[keyword]}", rows, count
                    )


def _allows_null(spec: dict[str, Any]) -> bool:
    """Whether a JSON Schema (an array's ``items``) admits null."""
    kinds = spec.get("type")
    if kinds is None:
        return "anyOf" in spec and any(_allows_null(option) for option in spec["anyOf"])
    return kinds == "null" or (isinstance(kinds, list) and "null" in kinds)


def rule_violations(table: pa.Table, name: str, limit: int = 5) -> list[RuleViolation]:
    """Every per-property rule of schema ``name`` that some rows of ``table`` break."""
    violations: list[RuleViolation] = []
    for column_name, spec in load_schema(name)["properties"].items():
        if column_name not in table.column_names:
            continue  # reported by arrow_schema_problems
        column = table.column(column_name)
        if spec.get("x-nullable", True) is False and column.null_count:
            rows, count = _rows(pc.is_null(column), limit)
            violations.append(RuleViolation(column_name, "is null", rows, count))
        data_type = column.type
        if pa.types.is_list(data_type) or pa.types.is_fixed_size_list(data_type):
            violations.extend(_array_rules(column_name, column, spec, limit))
        else:
            violations.extend(_scalar_rules(column_name, column, spec, limit))
    return violations
