"""The egad-like sources come back from the workdir cache as the search gives them."""

from __future__ import annotations

import json
import logging

import pytest

from graspdata.objects import egad_like
from graspdata.objects.source_cache import egad_like_sources, sources_key


def _no_search(*args, **kwargs):
    raise AssertionError("the egad-like sources were searched again")


@pytest.mark.parametrize(("count", "cells"), [(3, None), (None, ["D4", "A0"])])
def test_a_second_enumeration_reads_the_search_from_the_cache(tmp_path, monkeypatch, count, cells):
    fresh = egad_like.enumerate_sources(count, 0, cells)
    assert egad_like_sources(count, 0, cells, tmp_path) == fresh
    (entry,) = tmp_path.glob("egad-like-*.json")
    monkeypatch.setattr(egad_like, "enumerate_sources", _no_search)
    cached = egad_like_sources(count, 0, cells, tmp_path)
    assert cached == fresh
    assert [json.dumps(s.params) for s in cached] == [json.dumps(s.params) for s in fresh]
    assert list(tmp_path.glob("egad-like-*.json")) == [entry]


def test_other_arguments_are_another_entry():
    keys = {sources_key(3, 0, None), sources_key(4, 0, None), sources_key(3, 1, None)}
    keys |= {sources_key(None, 0, ["A0"]), sources_key(None, 0, ["A0", "B1"])}
    assert len(keys) == 5


@pytest.mark.parametrize(
    "damage",
    [
        b"{not json",
        b'{"sources": {}}',
        b'{"sources": [{"object_id": "x"}]}',
        b"",
    ],
)
def test_an_unreadable_entry_is_searched_again_and_rewritten(tmp_path, caplog, damage):
    fresh = egad_like_sources(2, 5, None, tmp_path)
    (entry,) = tmp_path.glob("egad-like-*.json")
    entry.write_bytes(damage)
    with caplog.at_level(logging.WARNING, logger="graspdata.objects.source_cache"):
        again = egad_like_sources(2, 5, None, tmp_path)
    assert again == fresh
    assert "unreadable cached sources" in caplog.text and entry.name in caplog.text
    assert json.loads(entry.read_text())["sources"][0]["object_id"] == fresh[0].object_id


def test_invalid_arguments_are_refused_as_without_a_cache(tmp_path):
    with pytest.raises(ValueError, match="seed must be >= 0"):
        egad_like_sources(2, -1, None, tmp_path)
    assert not list(tmp_path.iterdir())
