"""What each entry point imports: a trainer's ``graspdata.stream`` and config parsing stay light.

Each case runs in a fresh interpreter, so modules imported by other tests do not count.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from graspdata.resources import pipelines_dir

HEAVY = ("mujoco", "trimesh", "coacd", "matplotlib", "ray", "torch", "graspdata.checks")
PARSE_CONFIGS = (
    "from graspdata.config import load_config\n"
    "from graspdata.resources import pipelines_dir\n"
    "for path in sorted(pipelines_dir().glob('*.toml')):\n"
    "    load_config(path)\n"
)

CASES = {
    "import graspdata": ("import graspdata", HEAVY),
    "import graspdata.stream": (
        "import graspdata.stream",
        ("mujoco", "trimesh", "coacd", "matplotlib", "ray", "graspdata.checks", "graspdata.config"),
    ),
    "parse every shipped config": (PARSE_CONFIGS, HEAVY),
}


def _loaded(code: str, names: tuple[str, ...]) -> list[str]:
    report = f"print(json.dumps([n for n in {list(names)!r} if n in sys.modules]))"
    probe = f"{code}\nimport json, sys\n{report}"
    result = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    )
    return json.loads(result.stdout.splitlines()[-1])


@pytest.mark.parametrize("case", sorted(CASES))
def test_an_entry_point_imports_no_heavy_module(case):
    code, forbidden = CASES[case]
    assert _loaded(code, forbidden) == []


def test_the_probe_sees_a_heavy_import():
    """The probe itself works: the simulation stage does import MuJoCo."""
    assert _loaded("import graspdata.sim.stage", ("mujoco",)) == ["mujoco"]


def test_every_shipped_config_is_parsed():
    assert len(list(pipelines_dir().glob("*.toml"))) >= 5
