"""The Ray executor on a local Ray instance: the same results as the local executors,
retries of tasks whose worker died, and a release identical to the local one."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from graspdata.config import parse_config
from graspdata.executors import make_executor
from graspdata.pipeline import run_pipeline
from tests.executors.test_local import crash_on_five, square_or_fail
from tests.pipeline.tiny import tiny_config, write_meshes

pytest.importorskip("ray", reason="ray is not installed: pip install -e '.[dev,ray]'")


def die_once(marker: str) -> str:
    """Kill the worker the first time (no marker yet), succeed on the retry."""
    path = Path(marker)
    if not path.exists():
        path.write_text("died once")
        os._exit(9)
    return path.read_text()


def test_results_and_errors_match_the_local_executor(ray_instance):
    with make_executor("ray", max_retries=0) as executor:
        results = sorted(
            executor.map_unordered(square_or_fail, list(range(6))), key=lambda r: r.index
        )
    assert [r.index for r in results] == list(range(6))
    assert [r.value for r in results if r.ok] == [0, 1, 4, 16, 25]
    (failed,) = [r for r in results if not r.ok]
    assert failed.index == 3 and failed.error == "ValueError: three is not allowed"
    assert ray_instance.is_initialized()  # an instance it did not start stays up


def test_a_task_whose_worker_died_is_retried(ray_instance, tmp_path):
    with make_executor("ray", max_retries=1) as executor:
        (result,) = executor.map_unordered(die_once, [str(tmp_path / "marker")])
    assert result.ok and result.value == "died once"


def test_a_task_that_keeps_killing_its_worker_fails_alone(ray_instance):
    with make_executor("ray", max_retries=1) as executor:
        results = {r.index: r for r in executor.map_unordered(crash_on_five, list(range(8)))}
    assert sorted(results) == list(range(8))
    assert not results[5].ok and "worker died after 1 retries" in results[5].error
    assert all(results[i].ok and results[i].value == i for i in range(8) if i != 5)


def test_the_tiny_pipeline_on_ray_equals_the_local_run(ray_instance, tmp_path):
    config = parse_config(tiny_config(write_meshes(tmp_path / "meshes")))
    local = run_pipeline(
        config,
        tmp_path / "local",
        workers=1,
        show_progress=False,
        releases_dir=tmp_path / "local-releases",
        data_cards_dir=None,
    )
    on_ray = run_pipeline(
        config,
        tmp_path / "ray",
        executor_kind="ray",
        show_progress=False,
        releases_dir=tmp_path / "ray-releases",
        data_cards_dir=None,
        chunk_size=5,
    )
    assert on_ray.release.content_sha256 == local.release.content_sha256
    for name in ("mesh_box", "mesh_can", "mesh_thin_can"):
        ray_file = tmp_path / "ray" / "trials" / f"{name}.parquet"
        assert (
            ray_file.read_bytes()
            == (tmp_path / "local" / "trials" / f"{name}.parquet").read_bytes()
        )


def test_an_evaluation_on_ray_equals_the_local_one(ray_instance, tmp_path):
    """``graspdata.evaluate(..., executor="ray")``: the same outcomes, byte for byte."""
    import pyarrow as pa

    import graspdata
    from graspdata.release.reader import open_release

    config = parse_config(tiny_config(write_meshes(tmp_path / "meshes")))
    summary = run_pipeline(
        config,
        tmp_path / "work",
        workers=1,
        show_progress=False,
        releases_dir=tmp_path / "releases",
        data_cards_dir=None,
    )
    release = open_release(summary.release.path)
    columns = ["object_id", "wrist_translation", "wrist_quaternion_wxyz", "joint_angles"]
    grasps = pa.concat_tables([e.read_grasps(columns) for e in release.experiences()])
    local = graspdata.evaluate(grasps, release.root, tmp_path / "local", workers=1)
    on_ray = graspdata.evaluate(grasps, release.root, tmp_path / "ray", executor="ray")
    assert on_ray.outcomes_path.read_bytes() == local.outcomes_path.read_bytes()
    assert on_ray.summary["methods"] == local.summary["methods"]


@pytest.mark.slow
def test_the_cli_starts_and_stops_its_own_local_instance(tmp_path):
    """``graspdata run --executor ray`` without ``--address`` starts Ray itself (slow: a
    second Ray instance); its release equals the local executor's."""
    import shutil
    import subprocess
    import sys
    import tempfile

    from tests.pipeline.tiny import tiny_toml

    config = tmp_path / "tiny.toml"
    config.write_text(tiny_toml(write_meshes(tmp_path / "meshes")))
    session = tempfile.mkdtemp(prefix="gd-ray-", dir="/tmp")
    env = {**os.environ, "RAY_AUTH_MODE": "disabled", "RAY_TMPDIR": session}
    try:
        shas = []
        for executor in ("local", "ray"):
            work = tmp_path / executor
            result = subprocess.run(
                [sys.executable, "-m", "graspdata.cli.main", "--quiet", "run", str(config)]
                + ["-w", str(work), "-j", "2", "--executor", executor],
                cwd=work.parent,
                env=env,
                capture_output=True,
                text=True,
            )
            assert result.returncode == 0, result.stdout + result.stderr
            manifest = tmp_path / "releases" / "tiny" / "1.0.0" / "manifest.json"
            shas.append(manifest.read_bytes())
            shutil.move(tmp_path / "releases", tmp_path / f"releases-{executor}")
        assert shas[0] == shas[1]
    finally:
        shutil.rmtree(session, ignore_errors=True)


def sleep_for(seconds: float) -> float:
    import time

    time.sleep(seconds)
    return seconds


def test_abort_cancels_the_tasks_in_flight(ray_instance):
    """A stopped run (Ctrl-C, SIGTERM) cancels its Ray tasks instead of waiting for them."""
    exceptions = ray_instance.exceptions
    executor = make_executor("ray", workers=2, max_retries=0)
    results = executor.map_unordered(sleep_for, [0.0, 600.0, 600.0])
    first = next(results)
    assert first.ok and first.value == 0.0
    in_flight = list(executor._running)
    assert len(in_flight) == 2
    executor.abort()
    for ref in in_flight:  # ended by the cancel: a task left running would time out here
        with pytest.raises((exceptions.TaskCancelledError, exceptions.WorkerCrashedError)):
            ray_instance.get(ref, timeout=120)
