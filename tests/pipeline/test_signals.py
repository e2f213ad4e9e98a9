"""Stopping ``graspdata run`` with real signals against its real process pool.

SIGTERM (what job schedulers send) and SIGINT (Ctrl-C, which a terminal sends to the
whole process group) stop the workers within 5 s, the run exits with a message and
128 + the signal, and rerunning resumes to the release an uninterrupted run publishes.
After a SIGKILL of the run alone, its workers notice within seconds and exit, leaving
no temporary file behind.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from graspdata.atomic import sha256_bytes
from graspdata.runs.log import read_events, run_logs
from tests.pipeline.tiny import tiny_toml, write_meshes

pytestmark = pytest.mark.slow  # several real runs of the tiny pipeline
GRASPDATA = [sys.executable, "-m", "graspdata.cli.main", "--quiet"]
CANDIDATES = 80  # enough that the simulation stage is still running when signalled


@pytest.fixture(scope="module")
def config_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("signals")
    path = root / "tiny.toml"
    path.write_text(tiny_toml(write_meshes(root / "meshes"), candidates=CANDIDATES))
    return path


@pytest.fixture(scope="module")
def uninterrupted_sha(config_file: Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    root = tmp_path_factory.mktemp("plain")
    _run_to_the_end(config_file, root)
    return _published_sha(root)


def _run_to_the_end(config: Path, root: Path) -> None:
    done = subprocess.run(
        [*GRASPDATA, "run", str(config), "-w", str(root / "w"), "-j", "2"],
        cwd=root,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr


def _resume_to(expected_sha: str, config: Path, root: Path) -> None:
    """Rerun the stopped run to its end; it must publish the uninterrupted release."""
    _run_to_the_end(config, root)
    assert _published_sha(root) == expected_sha


def _published_sha(root: Path) -> str:
    return sha256_bytes((root / "releases" / "tiny" / "1.0.0" / "manifest.json").read_bytes())


def _start(config: Path, root: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [*GRASPDATA, "run", str(config), "-w", str(root / "w"), "-j", "2"],
        cwd=root,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own group: a group signal reaches the run and its pool
    )


def _children(pid: int) -> list[int]:
    """Live processes whose parent is ``pid`` (its pool workers)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for_simulation(process: subprocess.Popen, root: Path) -> list[int]:
    """Block until trial chunks have come back and the pool is busy; its worker pids."""
    deadline = time.monotonic() + 120
    while True:
        assert process.poll() is None, f"the run ended first:\n{process.stderr.read()}"
        assert time.monotonic() < deadline, "the simulation stage never started"
        logs = run_logs(root / "w")
        events = read_events(logs[-1]) if logs else []
        chunks = [e for e in events if e["event"] == "task" and e["stage"] == "simulate"]
        workers = _children(process.pid)
        if len(chunks) >= 2 and len(workers) >= 2:
            return workers
        time.sleep(0.05)


def _gone_within(pids: list[int], seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if not any(_alive(pid) for pid in pids):
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_the_workers_and_the_run_resumes(
    signum, config_file, uninterrupted_sha, tmp_path
):
    process = _start(config_file, tmp_path)
    workers = _wait_for_simulation(process, tmp_path)
    if signum == signal.SIGINT:
        os.killpg(process.pid, signum)  # Ctrl-C: the terminal signals the whole group
    else:
        os.kill(process.pid, signum)  # a scheduler signals the job's process
    started = time.monotonic()
    process.wait(timeout=10)
    assert time.monotonic() - started < 5.0
    assert _gone_within(workers, 5.0 - (time.monotonic() - started))
    assert process.returncode == 128 + signum
    name = signal.Signals(signum).name
    stderr = process.stderr.read()
    assert f"interrupted by {name} during stage 'simulate'" in stderr, stderr
    assert "rerun the same command to resume" in stderr
    assert "Traceback" not in stderr
    events = read_events(run_logs(tmp_path / "w")[-1])
    assert events[-1]["event"] == "interrupted" and events[-1]["signal"] == name
    assert not list((tmp_path / "w").rglob("*.tmp"))
    _resume_to(uninterrupted_sha, config_file, tmp_path)


def test_workers_of_a_killed_run_exit_by_themselves(config_file, uninterrupted_sha, tmp_path):
    process = _start(config_file, tmp_path)
    workers = _wait_for_simulation(process, tmp_path)
    os.kill(process.pid, signal.SIGKILL)  # the run alone: nothing tells its workers
    process.wait(timeout=10)
    assert _gone_within(workers, 3.0), "pool workers outlived their run"
    assert not list((tmp_path / "w").rglob("*.tmp"))
    _resume_to(uninterrupted_sha, config_file, tmp_path)
