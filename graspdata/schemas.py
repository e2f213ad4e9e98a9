"""The published table contracts in ``schemas/`` and checks against them.

Each table schema is a JSON Schema of one row whose properties carry an
``x-arrow-type`` (and ``x-nullable``). One file thus gives both the Arrow schema
that writers use (so a written table cannot drift from its contract) and the
row-level rules (ranges, patterns, enums) that checks apply.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import pyarrow as pa

from graspdata.resources import schemas_dir

_SCALARS: dict[str, pa.DataType] = {
    "string": pa.string(),
    "bool": pa.bool_(),
    "int16": pa.int16(),
    "int32": pa.int32(),
    "int64": pa.int64(),
    "float32": pa.float32(),
    "float64": pa.float64(),
}


def arrow_type(spec: str) -> pa.DataType:
    """Arrow type from a spec such as ``float32``, ``list<int32>``, ``fixed_list<float32,3>``."""
    if spec in _SCALARS:
        return _SCALARS[spec]
    if spec.startswith("list<") and spec.endswith(">"):
        return pa.list_(arrow_type(spec[5:-1]))
    if spec.startswith("fixed_list<") and spec.endswith(">"):
        inner, size = spec[11:-1].rsplit(",", 1)
        return pa.list_(arrow_type(inner.strip()), int(size))
    raise ValueError(f"unknown x-arrow-type {spec!r}")


@functools.cache
def load_schema(name: str) -> dict[str, Any]:
    """A schema from ``schemas/<name>.schema.json``."""
    return json.loads((schemas_dir() / f"{name}.schema.json").read_text())


def arrow_schema(name: str, format_version: str | None = None) -> pa.Schema:
    """The Arrow schema of a table, in the property order of its JSON Schema.

    With ``format_version`` (a release's), columns that a later format added
    (``x-since-format``) are left out: the schema that release was written with.
    """
    fields = []
    for column, spec in load_schema(name)["properties"].items():
        if not _in_format(spec, format_version):
            continue
        fields.append(
            pa.field(
                column, arrow_type(spec["x-arrow-type"]), nullable=spec.get("x-nullable", True)
            )
        )
    return pa.schema(fields)


def _in_format(spec: dict[str, Any], format_version: str | None) -> bool:
    since = spec.get("x-since-format")
    if since is None or format_version is None:
        return True
    return format_at_least(format_version, since)


def format_at_least(format_version: str, since: str) -> bool:
    """Whether a release of ``format_version`` is written by format ``since`` or a later one."""
    return _version_key(format_version) >= _version_key(since)


def _version_key(version: str) -> tuple[int, ...]:
    """Semantic-version order: a pre-release (``3.1.0-rc1``) comes before its release."""
    core, _, pre = version.split("+")[0].partition("-")
    return (*(int(part) for part in core.split(".")), 0 if pre else 1)


def table_problems(
    table: pa.Table, name: str, max_rows: int | None = None, format_version: str | None = None
) -> list[str]:
    """Every way ``table`` breaks schema ``name``: column types, then row rules.

    ``format_version``: as in ``arrow_schema``, for a release written by an earlier format.
    """
    problems = []
    expected = arrow_schema(name, format_version)
    if table.schema.names != expected.names:
        problems.append(f"columns {table.schema.names} != schema {expected.names}")
    for field in expected:
        if field.name in table.schema.names:
            actual = table.schema.field(field.name).type
            if actual != field.type:
                problems.append(f"column {field.name!r}: type {actual} != {field.type}")
            if not field.nullable and table.column(field.name).null_count:
                problems.append(f"column {field.name!r}: has nulls but is not nullable")
    import jsonschema  # on use only: readers that never validate stay light

    validator = jsonschema.Draft202012Validator(load_schema(name))
    rows = table.to_pylist() if max_rows is None else table.slice(0, max_rows).to_pylist()
    for index, row in enumerate(rows):
        for error in validator.iter_errors(row):
            where = "/".join(str(p) for p in error.absolute_path) or "<row>"
            problems.append(f"row {index} ({row.get('object_id', '?')}): {where}: {error.message}")
    return problems


# Schemas generated from typed models: name -> "module:Model" (a pydantic model) or
# "module:function" (one that returns the schema). The committed files must equal what
# the models give (tests/test_schemas.py); regenerate them with
# ``python -c 'from graspdata.schemas import write_generated_schemas; write_generated_schemas()'``.
GENERATED_SCHEMAS = {
    "pipeline": "graspdata.config:PipelineConfig",
    "manifest": "graspdata.release.manifest_model:GraspManifest",
    "cornell-manifest": "graspdata.cornell.release:CornellManifest",
    "cornell-benchmark": "graspdata.cornell.benchmark_manifest:BenchmarkManifest",
    "tactile-manifest": "graspdata.tactile.manifest_model:TactileManifest",
    "hand": "graspdata.hands.metadata:HandMetadata",
    "grasp-roles": "graspdata.hands.metadata:GraspRolesFile",
    "trial-params": "graspdata.trial_params:trial_params_file_schema",
    "tactile-params": "graspdata.tactile.protocol:tactile_params_file_schema",
}


def generated_schema(name: str) -> dict[str, Any]:
    """The JSON Schema of ``schemas/<name>.schema.json`` as its model gives it."""
    import importlib

    module, _, attribute = GENERATED_SCHEMAS[name].partition(":")
    source = getattr(importlib.import_module(module), attribute)
    schema = source.model_json_schema() if hasattr(source, "model_json_schema") else source()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = f"https://graspdata.dev/schemas/{name}.schema.json"
    return schema


def write_generated_schemas() -> list[str]:
    """Rewrite every generated schema file from its model; the names of those that changed."""
    changed = []
    for name in GENERATED_SCHEMAS:
        path = schemas_dir() / f"{name}.schema.json"
        text = json.dumps(generated_schema(name), indent=2, sort_keys=True) + "\n"
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
            changed.append(name)
    return changed


def settings_schema(
    settings: type,
    description: str,
    choices: Mapping[str, Sequence[str]] | None = None,
    positive: Collection[str] = (),
    optional: Collection[str] = (),
) -> dict[str, Any]:
    """JSON Schema of a frozen settings dataclass as its canonical JSON stores it.

    pydantic derives each field's type from the dataclass, so the schema follows the
    code; every field is required but ``optional`` ones (fields added later, left out
    while None), no other key is allowed, ``choices`` become enums and ``positive``
    fields must be above zero. ``description`` replaces the class docstring.
    """
    from pydantic import TypeAdapter  # on use only: generating schemas is rare

    schema = TypeAdapter(settings).json_schema()
    schema["description"] = description
    properties = schema["properties"]
    for spec in properties.values():
        spec.pop("title", None)  # pydantic's "Timestep S": the key says it better
    for name, values in (choices or {}).items():
        properties[name]["enum"] = list(values)
    for name in positive:
        properties[name]["exclusiveMinimum"] = 0
    schema["required"] = [name for name in properties if name not in optional]
    schema["additionalProperties"] = False
    return schema
