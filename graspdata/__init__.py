"""graspdata: grasp datasets for continual learning of anthropomorphic grasping.

Stages flow one way: objects -> hands -> grasp candidates -> simulation trials ->
dataset assembly -> release -> stream. Each stage lives in its own subpackage.
"""

import os
from importlib.metadata import PackageNotFoundError, version

# Rendering here is always offscreen; MuJoCo reads MUJOCO_GL once, when it is first
# imported, so it must be set before any module imports mujoco. An explicit user
# setting (e.g. glfw on a desktop, osmesa) wins.
os.environ.setdefault("MUJOCO_GL", "egl")

try:
    __version__ = version("graspdata")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+src"

__all__ = ["__version__", "evaluate", "open_release"]


def __getattr__(name: str) -> object:
    """``graspdata.open_release`` and ``graspdata.evaluate`` on first use: importing
    graspdata stays free of torch and MuJoCo."""
    if name == "open_release":
        from graspdata.stream import open_release

        return open_release
    if name == "evaluate":
        from graspdata.runs.evaluate import evaluate

        return evaluate
    raise AttributeError(f"module 'graspdata' has no attribute {name!r}")
