"""Which objects enter a release, with a recorded reason for every dropped object.

Seed 000 removes objects with few effective grasps (300 -> 278) before building its
stream. Here the rule is explicit and configurable (``FilterStageConfig``): the first
reason that applies, in this order, is recorded:

1. ``object_rejected``: the object stage rejected the mesh;
2. ``no_trials``: no trial file (the object was never sampled), or an empty one; an object
   with candidates but no trial file stops the release plan instead (its simulation
   failed or has not run);
3. ``too_few_successes``: fewer than ``min_successes`` successful trials;
4. ``low_yield``: successes / candidates below ``min_yield``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from graspdata.config import FilterStageConfig
from graspdata.release.trials import TrialCounts

DROP_REASONS = ("object_rejected", "no_trials", "too_few_successes", "low_yield")


@dataclass(frozen=True)
class ObjectDecision:
    """The filter's verdict on one object and the numbers it was based on."""

    object_id: str
    kept: bool
    drop_reason: str | None
    n_candidates: int
    n_success: int

    @property
    def yield_fraction(self) -> float | None:
        """Successes / candidates; None without candidates."""
        return self.n_success / self.n_candidates if self.n_candidates else None


@dataclass(frozen=True)
class FilterResult:
    """Decisions in object-table order, plus the thresholds that produced them."""

    decisions: tuple[ObjectDecision, ...]
    config: FilterStageConfig

    @property
    def kept_ids(self) -> list[str]:
        return [d.object_id for d in self.decisions if d.kept]

    @property
    def reason_counts(self) -> dict[str, int]:
        """Dropped objects per reason, every reason listed (0 when none)."""
        counts = Counter(d.drop_reason for d in self.decisions if not d.kept)
        return {reason: counts.get(reason, 0) for reason in DROP_REASONS}

    def report_lines(self) -> list[str]:
        """A human summary: how many were kept, and why the others were not."""
        total = len(self.decisions)
        lines = [f"kept {len(self.kept_ids)} of {total} objects"]
        details = {
            "object_rejected": "rejected by the object stage",
            "no_trials": "no simulated trials",
            "too_few_successes": f"fewer than {self.config.min_successes} successful grasps",
            "low_yield": f"yield below {self.config.min_yield:g}",
        }
        for reason, count in self.reason_counts.items():
            if count:
                ids = [d.object_id for d in self.decisions if d.drop_reason == reason]
                shown = ", ".join(ids[:8]) + (f", … ({len(ids) - 8} more)" if len(ids) > 8 else "")
                lines.append(f"dropped {count} ({reason}: {details[reason]}): {shown}")
        return lines


def decide(
    record: Mapping[str, Any], counts: TrialCounts | None, config: FilterStageConfig
) -> ObjectDecision:
    """The decision for one object-table row and its trial counts (None: no trial file)."""
    n_candidates = counts.n_candidates if counts else 0
    n_success = counts.n_success if counts else 0
    if record["status"] == "rejected":
        reason: str | None = "object_rejected"
    elif n_candidates == 0:
        reason = "no_trials"
    elif n_success < config.min_successes:
        reason = "too_few_successes"
    elif n_success / n_candidates < config.min_yield:
        reason = "low_yield"
    else:
        reason = None
    return ObjectDecision(record["object_id"], reason is None, reason, n_candidates, n_success)


def filter_objects(
    records: Sequence[Mapping[str, Any]],
    counts: Mapping[str, TrialCounts],
    config: FilterStageConfig,
) -> FilterResult:
    """Decide every object of the object table; ``counts`` lacks objects without trials."""
    decisions = tuple(decide(r, counts.get(r["object_id"]), config) for r in records)
    return FilterResult(decisions, config)
