"""A changed config reruns only the work it affects; an unchanged rerun does no work."""

from __future__ import annotations

import os
import shutil

import pyarrow.parquet as pq
import pytest

from graspdata.config import parse_config
from graspdata.pipeline import run_pipeline
from graspdata.release.inputs import table_key
from graspdata.release.stage import SPLITS_TABLE
from graspdata.runs.lock import WorkdirBusyError, lock_holder, workdir_lock
from graspdata.sim import object_trials
from graspdata.workdir import dataset_dir
from tests.pipeline.tiny import tiny_config

STAGES = ["objects", "sample", "simulate", "filter", "split"]


def _rerun(work, data):
    data["pipeline"]["stages"] = STAGES
    return run_pipeline(parse_config(data), work, workers=1, show_progress=False)


@pytest.fixture
def work(finished_run, tmp_path):
    return shutil.copytree(finished_run[0], tmp_path / "work")


def test_unchanged_config_does_no_work(work, tiny_meshes, monkeypatch):
    monkeypatch.setattr(object_trials, "run_trial", lambda *a: pytest.fail("simulated again"))
    split_before = (dataset_dir(work) / SPLITS_TABLE).stat().st_mtime_ns
    summary = _rerun(work, tiny_config(tiny_meshes))
    assert summary.objects.cache_hits == 3
    assert all(o.cache_hit for o in summary.sample.outcomes + summary.simulate.outcomes)
    assert (dataset_dir(work) / SPLITS_TABLE).stat().st_mtime_ns == split_before


def test_a_new_timestep_reruns_the_trials_only(work, tiny_meshes):
    before = pq.read_table(work / "trials" / "mesh_can.parquet")
    split_key = table_key(dataset_dir(work) / SPLITS_TABLE)
    data = tiny_config(tiny_meshes)
    data["simulate"]["params"] = {"timestep_s": 0.0025}
    summary = _rerun(work, data)
    assert summary.objects.cache_hits == 3
    assert all(o.cache_hit for o in summary.sample.outcomes)
    assert not any(o.cache_hit for o in summary.simulate.outcomes)
    after = pq.read_table(work / "trials" / "mesh_can.parquet")
    assert after.column("params_sha256")[0] != before.column("params_sha256")[0]
    assert table_key(dataset_dir(work) / SPLITS_TABLE) not in (None, split_key)  # redone


def test_fewer_candidates_keep_the_objects(work, tiny_meshes):
    summary = _rerun(work, tiny_config(tiny_meshes, candidates=8))
    assert summary.objects.cache_hits == 3
    assert not any(o.cache_hit for o in summary.sample.outcomes)
    assert not any(o.cache_hit for o in summary.simulate.outcomes)
    assert summary.simulate.n_trials == 3 * 8


def test_a_second_run_on_a_busy_workdir_is_refused(work, tiny_meshes):
    with workdir_lock(work), pytest.raises(WorkdirBusyError, match="in use by a running"):
        _rerun(work, tiny_config(tiny_meshes))


def test_status_names_the_run_that_holds_the_lock(work):
    assert lock_holder(work) is None
    with workdir_lock(work):
        assert lock_holder(work) == f"pid {os.getpid()}"
    assert lock_holder(work) is None


def test_a_run_starting_during_a_status_probe_still_gets_the_lock(work):
    import fcntl
    import threading

    nowhere = work / "nowhere"
    assert lock_holder(nowhere) is None and not nowhere.exists()  # nothing to read: no holder
    with open(work / ".graspdata.lock", "a+") as probe:  # what lock_holder holds an instant
        fcntl.flock(probe, fcntl.LOCK_SH | fcntl.LOCK_NB)
        threading.Timer(0.02, fcntl.flock, (probe, fcntl.LOCK_UN)).start()
        with workdir_lock(work):
            assert lock_holder(work) == f"pid {os.getpid()}"
