"""Import-time benchmark of the entry points a user or a trainer touches.

    python benchmarks/bench_imports.py [--repeats 9] [--root DIR ...]

Each entry point (``import graspdata``, ``import graspdata.stream``, parsing every
shipped pipeline config) is timed in a fresh interpreter, ``--repeats`` times, and the
median is reported with the heavy modules it loaded. ``--root`` times the package of
another checkout (its folder goes first on ``sys.path``), so an older commit and this
one are measured in the same run: ``git worktree add /tmp/old <commit>`` and pass both.
Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HEAVY = ("mujoco", "trimesh", "coacd", "matplotlib", "torch", "pydantic", "jsonschema")
CASES = {
    "import graspdata": "import graspdata",
    "import graspdata.stream": "import graspdata.stream",
    "parse shipped configs": (
        "from graspdata.config import load_config\n"
        "for path in sorted(__import__('pathlib').Path('{root}/pipelines').glob('*.toml')):\n"
        "    load_config(path)"
    ),
}


def time_case(root: Path, code: str) -> tuple[float, list[str]]:
    """Seconds the code took in a fresh interpreter, and the heavy modules it loaded."""
    probe = (
        "import json, sys, time\n"
        "start = time.perf_counter()\n"
        + code.format(root=root)
        + "\nseconds = time.perf_counter() - start\n"
        + f"print(json.dumps([seconds, [n for n in {list(HEAVY)!r} if n in sys.modules]]))"
    )
    env = {**os.environ, "PYTHONPATH": str(root)}
    result = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        check=True,
        env=env,
        cwd=root,
    )
    seconds, heavy = json.loads(result.stdout.splitlines()[-1])
    return seconds, heavy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--root", type=Path, action="append", default=None)
    args = parser.parse_args()
    roots = args.root or [Path(__file__).resolve().parents[1]]
    results = {}
    for case, code in CASES.items():
        for root in roots:
            runs = [time_case(root.resolve(), code) for _ in range(args.repeats)]
            median = statistics.median(seconds for seconds, _ in runs)
            heavy = runs[-1][1]
            results[f"{case} @ {root}"] = {"median_s": round(median, 3), "heavy": heavy}
            print(f"{case:<26} {str(root):<28} {median:6.3f} s  loads {', '.join(heavy) or '-'}")
    print(json.dumps(results, sort_keys=True))


if __name__ == "__main__":
    main()
