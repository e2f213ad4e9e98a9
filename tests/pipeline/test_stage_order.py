"""A pipeline lists its stages after the ones they read; a wrong order is one line naming it."""

from __future__ import annotations

from typing import get_args

import pytest

from graspdata.config import ConfigError, StageName, parse_config
from graspdata.resources import pipelines_dir
from graspdata.stages import STAGE_READS, stage_order_problem


def _config(stages):
    data = {"pipeline": {"name": "t", "stages": stages}}
    for stage in stages:
        data[stage] = {"sets": [{"source": "ycb-like", "count": 1}]} if stage == "objects" else {}
    return data


@pytest.mark.parametrize(
    ("stages", "message"),
    [
        (["sample", "objects"], "'sample' reads the output of 'objects', which is listed after it"),
        (
            ["objects", "sample", "release", "simulate"],
            "'release' reads the output of 'simulate', which is listed after it",
        ),
        (["objects", "cornell", "objects"], "'objects' is listed twice"),
    ],
)
def test_a_stage_before_its_inputs_is_refused(stages, message):
    with pytest.raises(ConfigError) as info:
        parse_config(_config(stages), origin="order.toml")
    assert str(info.value) == f"order.toml: pipeline.stages: {message}"


def test_valid_orders_pass():
    assert (
        stage_order_problem(["objects", "sample", "simulate", "filter", "split", "release"]) is None
    )
    assert stage_order_problem(["filter", "split", "release"]) is None  # inputs from the workdir
    assert stage_order_problem(["objects", "cornell", "sample"]) is None
    parse_config(_config(["objects", "cornell"]))


def test_every_shipped_pipeline_is_in_a_valid_order():
    import tomllib

    for path in sorted(pipelines_dir().glob("*.toml")):
        stages = tomllib.loads(path.read_text())["pipeline"]["stages"]
        assert stage_order_problem(stages) is None, path.name


def test_every_stage_declares_what_it_reads():
    stages = set(get_args(StageName))
    assert set(STAGE_READS) == stages  # a new stage must say which outputs it reads
    for stage, reads in STAGE_READS.items():
        assert set(reads) <= stages, stage
