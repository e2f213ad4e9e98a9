"""The import graph of the package: no cycles, and no import from a lower floor to a higher one.

Read from the source with ``ast`` (nothing is imported), so every import counts: module
level, inside functions (lazy) and under ``TYPE_CHECKING``. The floors follow the data
flow (docs/architecture.md): objects -> hands -> sampling -> sim -> release (checks beside
it) -> stream, with the Cornell and tactile stages on the stream's floor and the runner and
CLI on top. A registry that names a module by string (stages, release kinds) is not an
import: that is how a lower floor finds a higher one's plug-in.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import graspdata

PACKAGE = Path(graspdata.__file__).parent
SHARED = (
    "atomic config console hand_folders metrics progress rendering resources rotations schemas "
    "closing stage "
    "stages tasks transforms trial_params workdir executors"
).split()
FLOORS = {
    **{name: 0 for name in SHARED},
    "objects": 1,
    "hands": 2,
    "sampling": 3,
    "sim": 4,
    "release": 5,
    "checks": 5,
    "stream": 6,
    "cornell": 6,
    "tactile": 6,
    "evaluation": 6,
    "pipeline": 7,
    "runs": 7,
    "cli": 7,
    "__init__": 7,
}
# Parameter modules: plain data with no package imports above floor 0, which the config
# validates at parse time (a bad tactile protocol override fails when the config is read).
PARAMETER_MODULES = {"graspdata.tactile.protocol", "graspdata.sampling.grasp_types"}
# The package root holds ``__version__`` and the lazy facade (``graspdata.open_release``,
# ``graspdata.evaluate``); every module implicitly imports it, so an import of the root is
# no edge of the graph (its own lazy imports are: it sits on top).
ROOT = "graspdata"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (all of them, lazy and type-only too)."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                targets = [f"{node.module}.{a.name}" for a in node.names] + [node.module]
            else:
                continue
            for target in targets:
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target not in (name, ROOT):  # the root: see ROOT
                    graph[name].add(target)
    return graph


def floor(module: str) -> int:
    if module in PARAMETER_MODULES:
        return 0
    parts = module.split(".")
    return FLOORS[parts[1] if len(parts) > 1 else "__init__"]


def _cycle_from(graph: dict[str, set[str]], start: str) -> list[str] | None:
    """A path start -> ... -> start, or None."""
    stack, seen = [(start, [start])], set()
    while stack:
        node, path = stack.pop()
        for nxt in sorted(graph[node]):
            if nxt == start:
                return [*path, start]
            if nxt not in seen:
                seen.add(nxt)
                stack.append((nxt, [*path, nxt]))
    return None


def test_every_module_has_a_floor():
    packages = {m.split(".")[1] if "." in m else "__init__" for m in import_graph()}
    assert sorted(packages - set(FLOORS)) == []


def test_there_is_no_import_cycle():
    graph = import_graph()
    cycles = [c for m in sorted(graph) if (c := _cycle_from(graph, m))]
    assert cycles == [], " ; ".join(" -> ".join(c) for c in cycles[:3])


def test_no_floor_imports_a_higher_one():
    graph = import_graph()
    upward = sorted(
        f"{m} (floor {floor(m)}) imports {t} (floor {floor(t)})"
        for m, targets in graph.items()
        for t in targets
        if floor(t) > floor(m)
    )
    assert upward == []


def test_the_graph_sees_lazy_and_type_only_imports():
    graph = import_graph()
    assert "graspdata.stream" in graph["graspdata"]  # lazy, inside a function
    assert "graspdata.config" in graph["graspdata.stage"]  # under TYPE_CHECKING


def test_no_code_outside_the_hands_names_a_hands_joints_or_fingers():
    """Joint, actuator and digit names come from the ``HandSpec``, never from literals."""
    joint_literal = re.compile(r"\b(thumb|index|middle|ring|little)_(j|a)\d\b|[\"']thumb[\"']")
    offenders = [
        f"{path.relative_to(PACKAGE.parent)}:{number}"
        for path in sorted(PACKAGE.rglob("*.py"))
        if "hands" not in path.relative_to(PACKAGE).parts[:1]
        for number, line in enumerate(path.read_text().splitlines(), 1)
        if joint_literal.search(line)
    ]
    assert offenders == []
