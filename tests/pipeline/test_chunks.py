"""Simulation in chunks: the same trial files for every chunk size, and resumable chunks."""

from __future__ import annotations

import shutil

import pyarrow.parquet as pq
import pytest

from graspdata.config import SimulateStageConfig
from graspdata.executors import InlineExecutor, LocalProcessExecutor
from graspdata.sim import chunks, object_trials
from graspdata.sim import stage as sim_stage
from graspdata.sim.stage import build_trials
from graspdata.workdir import trials_dir

PARAMS = SimulateStageConfig().sim_params()


def _trial_files(work):
    return {p.name: p.read_bytes() for p in sorted(trials_dir(work).glob("*.parquet"))}


def test_chunk_ranges_cover_every_candidate_once():
    assert chunks.chunk_ranges(12, 5) == [(0, 5), (5, 10), (10, 12)]
    assert chunks.chunk_ranges(10, 5) == [(0, 5), (5, 10)]
    assert chunks.chunk_ranges(0, 5) == []
    with pytest.raises(ValueError, match="chunk_size"):
        chunks.chunk_ranges(3, 0)


def test_chunk_size_and_workers_do_not_change_the_trial_files(sampled_copy, tmp_path):
    other = shutil.copytree(sampled_copy, tmp_path / "other")
    whole = build_trials(sampled_copy, PARAMS, "dlr_hit_2", InlineExecutor(), chunk_size=1000)
    with LocalProcessExecutor(2) as pool:
        split = build_trials(other, PARAMS, "dlr_hit_2", pool, chunk_size=5)
    assert whole.n_trials == split.n_trials == 36 and not split.failures
    assert _trial_files(sampled_copy) == _trial_files(other)
    assert not (trials_dir(other) / chunks.CHUNKS_DIR).exists()  # merged and cleaned up


def test_finished_chunks_of_an_interrupted_object_are_reused(sampled_copy, monkeypatch):
    reference = build_trials(sampled_copy, PARAMS, "dlr_hit_2", chunk_size=5)
    merged = _trial_files(sampled_copy)
    # Rebuild the state of a run killed inside mesh_can: its file gone, chunk 0-5 on disk.
    (trials_dir(sampled_copy) / "mesh_can.parquet").unlink()
    job = _job(sampled_copy, "mesh_can")
    key = sim_stage.simulate_cache_key(job, sim_stage.get_hand("dlr_hit_2"))
    done = chunks.simulate_chunk(chunks.SimulateChunk(job, key, 0, 5))
    assert not done.cache_hit and done.n_trials == 5
    stale = chunks.chunk_path(job.out_dir, "mesh_can", 5, 10)
    shutil.copyfile(chunks.chunk_path(job.out_dir, "mesh_can", 0, 5), stale)  # wrong key
    calls = []
    original = object_trials.ObjectTrials.run
    monkeypatch.setattr(
        object_trials.ObjectTrials, "run", lambda self, c: calls.append(1) or original(self, c)
    )
    resumed = build_trials(sampled_copy, PARAMS, "dlr_hit_2", chunk_size=5)
    assert len(calls) == 12 - 5  # chunk 0-5 reused; 5-10 (stale) and 10-12 simulated
    assert _trial_files(sampled_copy) == merged
    assert [o.n_success for o in resumed.outcomes] == [o.n_success for o in reference.outcomes]
    assert [o.cache_hit for o in resumed.outcomes] == [True, False, True]


def _job(work, object_id):
    return object_trials.SimulateJob(
        object_id,
        work / "objects" / object_id,
        work / "candidates" / f"{object_id}.parquet",
        "dlr_hit_2",
        PARAMS,
        True,
        trials_dir(work),
    )


def test_a_failing_chunk_fails_its_object_only(sampled_copy, monkeypatch):
    original = chunks.simulate_chunk

    def fail_thin_can(chunk):
        if chunk.object_id == "mesh_thin_can" and chunk.start == 5:
            raise OSError("disk full")
        return original(chunk)

    monkeypatch.setattr(chunks, "simulate_chunk", fail_thin_can)
    summary = build_trials(sampled_copy, PARAMS, "dlr_hit_2", chunk_size=5)
    assert summary.failures == {"mesh_thin_can": "OSError: disk full"}
    assert sorted(_trial_files(sampled_copy)) == ["mesh_box.parquet", "mesh_can.parquet"]
    left = sorted(
        p.name for p in chunks.chunks_dir(trials_dir(sampled_copy), "mesh_thin_can").iterdir()
    )
    assert left == ["000000-000005.parquet", "000010-000012.parquet"]  # kept for a resume
    assert pq.read_table(trials_dir(sampled_copy) / "mesh_can.parquet").num_rows == 12
