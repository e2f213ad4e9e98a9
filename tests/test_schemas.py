"""The published schemas are current and the files we write obey them."""

from __future__ import annotations

import json

import jsonschema
import pyarrow as pa
import pytest

from graspdata.config import parse_config
from graspdata.objects.processing import ObjectJob, process_object
from graspdata.objects.sources import ObjectSource
from graspdata.resources import schemas_dir
from graspdata.schemas import (
    GENERATED_SCHEMAS,
    arrow_schema,
    arrow_type,
    generated_schema,
    load_schema,
)
from tests.conftest import box_mesh, write_mesh


@pytest.mark.parametrize("name", sorted(GENERATED_SCHEMAS))
def test_a_generated_schema_file_is_what_its_model_gives(name):
    committed = json.loads((schemas_dir() / f"{name}.schema.json").read_text())
    assert committed == generated_schema(name), (
        f"schemas/{name}.schema.json is stale: run python -c "
        "'from graspdata.schemas import write_generated_schemas; write_generated_schemas()'"
    )


def test_resolved_config_obeys_the_pipeline_schema():
    config = parse_config(
        {
            "pipeline": {"name": "x", "stages": ["objects"]},
            "objects": {"sets": [{"source": "ycb-like"}]},
        }
    )
    jsonschema.validate(config.resolved(), generated_schema("pipeline"))


@pytest.mark.parametrize("path", sorted(schemas_dir().glob("*.schema.json")), ids=lambda p: p.name)
def test_every_schema_is_a_valid_json_schema(path):
    jsonschema.Draft202012Validator.check_schema(json.loads(path.read_text()))


def test_object_meta_obeys_its_schema(tmp_path, fast_processing):
    path = write_mesh(tmp_path / "b.stl", box_mesh())
    source = ObjectSource("b", "b", "mesh-dir", "test", str(path))
    process_object(ObjectJob(source, fast_processing, tmp_path / "objects"))
    meta = json.loads((tmp_path / "objects" / "b" / "meta.json").read_text())
    jsonschema.validate(meta, load_schema("object-meta"))
    jsonschema.validate(meta["record"], load_schema("objects"))


def test_arrow_types_parse():
    assert arrow_type("list<int32>") == pa.list_(pa.int32())
    assert arrow_type("fixed_list<float32,3>") == pa.list_(pa.float32(), 3)
    with pytest.raises(ValueError, match="unknown x-arrow-type"):
        arrow_type("complex128")
    assert arrow_schema("objects").field("object_id").nullable is False


def test_a_column_a_later_format_added_is_not_asked_of_an_earlier_release():
    assert "hull_gap_m" in arrow_schema("release-objects").names
    assert "hull_gap_m" in arrow_schema("release-objects", "3.1.0").names
    assert "hull_gap_m" in arrow_schema("release-objects", "4.0.0").names
    assert "hull_gap_m" not in arrow_schema("release-objects", "3.0.0").names
    assert "hull_gap_m" not in arrow_schema("release-objects", "2.0.0").names
