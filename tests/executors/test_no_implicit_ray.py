"""Nothing starts Ray unless ``--executor ray`` asks for it."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

PROBE = """
import sys
import graspdata.cli.main, graspdata.pipeline
from graspdata.executors import make_executor
with make_executor("local", 2):
    pass
assert "ray" not in sys.modules, "ray imported without --executor ray"
if {have_ray}:
    import ray
    executor = make_executor("ray")
    assert not ray.is_initialized(), "building the executor connected to Ray"
    executor.close()
print("ok")
"""


def test_local_runs_never_import_ray_and_the_ray_executor_connects_lazily():
    have_ray = importlib.util.find_spec("ray") is not None
    result = subprocess.run(
        [sys.executable, "-c", PROBE.format(have_ray=have_ray)], capture_output=True, text=True
    )
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr


def test_starting_ray_keeps_the_runs_signal_handlers():
    """ray.init installs its own SIGTERM handler; the runner's must stay in place."""
    import signal

    from graspdata.executors.ray import init_keeping_signal_handlers

    class FakeRay:
        def init(self, **options):
            self.options = options
            signal.signal(signal.SIGTERM, lambda *a: None)  # as Ray's worker setup does

    def ours(*args):
        raise KeyboardInterrupt

    before = signal.signal(signal.SIGTERM, ours)
    try:
        fake = FakeRay()
        init_keeping_signal_handlers(fake, num_cpus=2)
        assert fake.options == {"num_cpus": 2}
        assert signal.getsignal(signal.SIGTERM) is ours
    finally:
        signal.signal(signal.SIGTERM, before)
