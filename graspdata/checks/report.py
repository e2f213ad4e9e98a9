"""Problems found by the checks and the report that collects them."""

from __future__ import annotations

import contextlib
from collections import Counter
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

# Per check, at most this many problems are listed; the rest are counted.
MAX_PROBLEMS_PER_CHECK = 50


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a release, naming the file and, where it applies, object/grasp."""

    check: str
    file: str
    message: str
    object_id: str | None = None
    grasp_id: str | None = None

    def __str__(self) -> str:
        where = [self.file]
        if self.object_id is not None:
            where.append(f"object {self.object_id}")
        if self.grasp_id is not None:
            where.append(f"grasp {self.grasp_id}")
        return f"{': '.join(where)}: {self.message}"


@dataclass
class CheckReport:
    """Outcome of every check on one release; ``ok`` only when nothing was found."""

    release: Path
    checks: tuple[tuple[str, str], ...]
    problems: list[Problem] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    _omitted: Counter[str] = field(default_factory=Counter)

    def add(
        self,
        check: str,
        file: str,
        message: str,
        object_id: str | None = None,
        grasp_id: str | None = None,
    ) -> None:
        """Record a problem (beyond the per-check cap, only counted)."""
        listed = sum(1 for p in self.problems if p.check == check)
        if listed >= MAX_PROBLEMS_PER_CHECK:
            self._omitted[check] += 1
            return
        self.problems.append(Problem(check, file, message, object_id, grasp_id))

    @contextlib.contextmanager
    def guard(self, check: str, file: str) -> Iterator[None]:
        """Turn a crash on malformed input into a problem of ``check`` naming ``file``."""
        try:
            yield
        except Exception as error:  # noqa: BLE001 - the checker must survive any corrupt input
            first = str(error).splitlines()[0] if str(error) else ""
            message = f"cannot be checked: {type(error).__name__}: {first}" if first else ""
            self.add(check, file, message or type(error).__name__)

    def skip(self, check: str, reason: str) -> None:
        """Mark a check as not run because something it needs is broken."""
        self.skipped.setdefault(check, reason)

    @property
    def ok(self) -> bool:
        return not self.problems and not self._omitted

    def problems_of(self, check: str) -> list[Problem]:
        return [p for p in self.problems if p.check == check]

    def status(self, check: str) -> str:
        if self.problems_of(check) or self._omitted[check]:
            return "failed"
        return "skipped" if check in self.skipped else "passed"

    def lines(self) -> list[str]:
        """Human-readable report: one line per check, then its problems."""
        out = []
        for name, description in self.checks:
            status = self.status(name)
            suffix = f" ({self.skipped[name]})" if status == "skipped" else ""
            out.append(f"{status.upper():7} {name}: {description}{suffix}")
            out.extend(f"        {p}" for p in self.problems_of(name))
            if self._omitted[name]:
                out.append(f"        … and {self._omitted[name]} more")
        return out

    def to_json(self) -> dict[str, Any]:
        """Machine-readable form printed by ``graspdata check --json``."""
        return {
            "release": str(self.release),
            "ok": self.ok,
            "checks": [
                {
                    "name": name,
                    "description": description,
                    "status": self.status(name),
                    "skipped_because": self.skipped.get(name),
                    "problems": [asdict(p) for p in self.problems_of(name)],
                    "more_problems": self._omitted[name],
                }
                for name, description in self.checks
            ],
        }
