"""Label robustness: do a trial's labels survive halving the timestep, and a plain hold?

A label (success, and the failure reason otherwise) should be a property of the
grasp, not of the integrator's step size. The audit re-runs a seeded random sample
of trials with ``timestep_s`` halved and everything else equal, and counts how many
labels agree; the issue's goal is at least 95 %.

"Everything else equal" means the same protocol in simulated time: every duration
is in seconds already, and ``check_every_steps`` is doubled so the drop and stillness
checks fall at the same instants. Checking twice as often would end some trials at a
transient excursion the nominal run never looks at, a disagreement caused by the
protocol rather than by the numerics.

The hold audit asks the successes a second, independent question: re-simulated from
rest with the hand fixed at the settled grasp (no approach, closing or shake), does
the object stay within the drop thresholds for 1 s with gravity away from the palm
(palm down) and into it (palm up)? The goal is at least 95 % each way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from graspdata.hands.spec import HandSpec
from graspdata.sim.scene import build_scene
from graspdata.sim.trial import FailureReason, TrialInput, TrialResult, hold_test, run_trial
from graspdata.trial_params import SimParams


@dataclass(frozen=True)
class TrialLabel:
    """What a trial says about a grasp: success, or why it failed."""

    success: bool
    failure_reason: FailureReason | None

    def __post_init__(self) -> None:
        if self.success != (self.failure_reason is None):
            raise ValueError("a label has a failure reason exactly when it is not a success")

    @classmethod
    def of(cls, result: TrialResult) -> TrialLabel:
        return cls(result.success, result.failure_reason)

    @classmethod
    def from_record(cls, success: bool, failure_reason: str | None) -> TrialLabel:
        """The label of a stored trial row (``success``, ``failure_reason`` columns)."""
        return cls(bool(success), None if failure_reason is None else FailureReason(failure_reason))

    def __str__(self) -> str:
        return "success" if self.success else str(self.failure_reason)


@dataclass(frozen=True)
class LabelDisagreement:
    """One audited grasp whose label changed with the timestep."""

    grasp_id: str
    nominal: TrialLabel
    audit: TrialLabel


@dataclass(frozen=True)
class LabelAudit:
    """Agreement between nominal labels and labels at half the timestep.

    ``n_success_agree`` counts trials whose success flag agrees; ``n_label_agree``
    those whose whole label (success and failure reason) agrees, the stricter figure
    that ``agreement_fraction`` reports.
    """

    nominal_timestep_s: float
    audit_timestep_s: float
    n_trials: int
    n_success_agree: int
    n_label_agree: int
    disagreements: tuple[LabelDisagreement, ...]

    @property
    def agreement_fraction(self) -> float:
        """Share of audited trials whose full label agrees (NaN when none were audited)."""
        return self.n_label_agree / self.n_trials if self.n_trials else float("nan")

    @property
    def success_agreement_fraction(self) -> float:
        """Share of audited trials whose success flag agrees (NaN when none were audited)."""
        return self.n_success_agree / self.n_trials if self.n_trials else float("nan")

    @property
    def disagreeing_grasp_ids(self) -> tuple[str, ...]:
        return tuple(d.grasp_id for d in self.disagreements)

    @classmethod
    def combine(cls, audits: Iterable[LabelAudit]) -> LabelAudit:
        """One audit from several (e.g. one per object), all at the same timesteps."""
        audits = list(audits)
        if not audits:
            raise ValueError("combine needs at least one audit")
        first = audits[0]
        for audit in audits[1:]:
            if (audit.nominal_timestep_s, audit.audit_timestep_s) != (
                first.nominal_timestep_s,
                first.audit_timestep_s,
            ):
                raise ValueError("audits at different timesteps cannot be combined")
        return cls(
            nominal_timestep_s=first.nominal_timestep_s,
            audit_timestep_s=first.audit_timestep_s,
            n_trials=sum(a.n_trials for a in audits),
            n_success_agree=sum(a.n_success_agree for a in audits),
            n_label_agree=sum(a.n_label_agree for a in audits),
            disagreements=tuple(d for a in audits for d in a.disagreements),
        )

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary, for a run report or a release manifest."""
        return {
            "nominal_timestep_s": self.nominal_timestep_s,
            "audit_timestep_s": self.audit_timestep_s,
            "n_trials": self.n_trials,
            "n_success_agree": self.n_success_agree,
            "n_label_agree": self.n_label_agree,
            "agreement_fraction": self.agreement_fraction,
            "success_agreement_fraction": self.success_agreement_fraction,
            "disagreements": [
                {"grasp_id": d.grasp_id, "nominal": str(d.nominal), "audit": str(d.audit)}
                for d in self.disagreements
            ],
        }


def audit_params(params: SimParams) -> SimParams:
    """``params`` at half the timestep, with the checks at the same simulated instants."""
    return dataclasses.replace(
        params,
        timestep_s=params.timestep_s / 2.0,
        check_every_steps=2 * params.check_every_steps,
    )


def select_for_audit(grasp_ids: Sequence[str], n_trials: int, seed: int) -> list[str]:
    """A seeded random sample of ``n_trials`` ids (all if fewer), in their given order.

    The same ids and seed always pick the same sample, so an audit figure can be
    reproduced; ``n_trials`` may exceed the number of ids.
    """
    if n_trials < 0:
        raise ValueError(f"n_trials must be >= 0, got {n_trials}")
    if len(set(grasp_ids)) != len(grasp_ids):
        raise ValueError("grasp ids must be unique")
    count = min(n_trials, len(grasp_ids))
    chosen = np.random.default_rng(seed).choice(len(grasp_ids), size=count, replace=False)
    return [grasp_ids[i] for i in sorted(chosen)]


def audit_labels(
    hand: HandSpec,
    object_spec: mujoco.MjSpec,
    params: SimParams,
    trials: Sequence[tuple[str, TrialInput]],
    n_trials: int | None = None,
    seed: int = 0,
    nominal_labels: Mapping[str, TrialLabel] | None = None,
) -> LabelAudit:
    """Re-run trials of one object at half the timestep and compare their labels.

    ``trials`` are (grasp id, trial input) pairs; ``n_trials`` of them are picked by
    ``select_for_audit`` with ``seed`` (None: all of them). The nominal labels are
    taken from ``nominal_labels`` when given (the labels already recorded by the
    simulation stage, which spares re-running them), else simulated with ``params``.
    """
    inputs = dict(trials)
    if len(inputs) != len(trials):
        raise ValueError("grasp ids must be unique")
    chosen = (
        list(inputs)
        if n_trials is None
        else select_for_audit(list(inputs), n_trials=n_trials, seed=seed)
    )
    if nominal_labels is None:
        nominal_labels = _simulate_labels(hand, object_spec, params, inputs, chosen)
    missing = [grasp_id for grasp_id in chosen if grasp_id not in nominal_labels]
    if missing:
        raise KeyError(f"no nominal label for {missing[0]!r}")
    halved = audit_params(params)
    audit = _simulate_labels(hand, object_spec, halved, inputs, chosen)
    return _compare(params, halved, chosen, nominal_labels, audit)


def _simulate_labels(
    hand: HandSpec,
    object_spec: mujoco.MjSpec,
    params: SimParams,
    inputs: Mapping[str, TrialInput],
    grasp_ids: Sequence[str],
) -> dict[str, TrialLabel]:
    scene = build_scene(hand, object_spec, params)
    data = mujoco.MjData(scene.model)
    return {g: TrialLabel.of(run_trial(scene, inputs[g], data)) for g in grasp_ids}


def _compare(
    nominal_params: SimParams,
    halved_params: SimParams,
    grasp_ids: Sequence[str],
    nominal: Mapping[str, TrialLabel],
    audit: Mapping[str, TrialLabel],
) -> LabelAudit:
    disagreements = tuple(
        LabelDisagreement(g, nominal[g], audit[g]) for g in grasp_ids if nominal[g] != audit[g]
    )
    return LabelAudit(
        nominal_timestep_s=nominal_params.timestep_s,
        audit_timestep_s=halved_params.timestep_s,
        n_trials=len(grasp_ids),
        n_success_agree=sum(nominal[g].success == audit[g].success for g in grasp_ids),
        n_label_agree=len(grasp_ids) - len(disagreements),
        disagreements=disagreements,
    )


HOLD_SECONDS = 1.0


@dataclass(frozen=True)
class HoldAudit:
    """Successes re-simulated from rest with the hand fixed, palm down and palm up."""

    duration_s: float
    n_grasps: int
    n_held_palm_down: int
    n_held_palm_up: int
    dropped_palm_down: tuple[str, ...]
    dropped_palm_up: tuple[str, ...]

    @property
    def held_fraction_palm_down(self) -> float:
        return self.n_held_palm_down / self.n_grasps if self.n_grasps else float("nan")

    @property
    def held_fraction_palm_up(self) -> float:
        return self.n_held_palm_up / self.n_grasps if self.n_grasps else float("nan")

    @classmethod
    def combine(cls, audits: Iterable[HoldAudit]) -> HoldAudit:
        """One audit from several (e.g. one per object), all of the same duration."""
        audits = list(audits)
        if not audits or len({a.duration_s for a in audits}) != 1:
            raise ValueError("combine needs at least one audit, all of one duration")
        return cls(
            duration_s=audits[0].duration_s,
            n_grasps=sum(a.n_grasps for a in audits),
            n_held_palm_down=sum(a.n_held_palm_down for a in audits),
            n_held_palm_up=sum(a.n_held_palm_up for a in audits),
            dropped_palm_down=tuple(g for a in audits for g in a.dropped_palm_down),
            dropped_palm_up=tuple(g for a in audits for g in a.dropped_palm_up),
        )

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary, for a run report or a release manifest."""
        return {
            "duration_s": self.duration_s,
            "n_grasps": self.n_grasps,
            "n_held_palm_down": self.n_held_palm_down,
            "n_held_palm_up": self.n_held_palm_up,
            "held_fraction_palm_down": self.held_fraction_palm_down,
            "held_fraction_palm_up": self.held_fraction_palm_up,
            "dropped_palm_down": list(self.dropped_palm_down),
            "dropped_palm_up": list(self.dropped_palm_up),
        }


def audit_holds(
    hand: HandSpec,
    object_spec: mujoco.MjSpec,
    params: SimParams,
    grasps: Sequence[tuple[str, TrialInput]],
    duration_s: float = HOLD_SECONDS,
) -> HoldAudit:
    """Hold test (``graspdata.sim.trial.hold_test``) of settled grasps of one object.

    ``grasps`` are (grasp id, settled grasp) pairs: the settled wrist pose and θ, with
    the closing target as ``target_theta_rad`` (``settled_grasp_input`` of a record).
    """
    scene = build_scene(hand, object_spec, params)
    data = mujoco.MjData(scene.model)
    dropped: dict[bool, list[str]] = {False: [], True: []}
    for grasp_id, grasp in grasps:
        for palm_up in (False, True):
            if not hold_test(scene, grasp, palm_up, duration_s, data).held:
                dropped[palm_up].append(grasp_id)
    return HoldAudit(
        duration_s=duration_s,
        n_grasps=len(grasps),
        n_held_palm_down=len(grasps) - len(dropped[False]),
        n_held_palm_up=len(grasps) - len(dropped[True]),
        dropped_palm_down=tuple(dropped[False]),
        dropped_palm_up=tuple(dropped[True]),
    )


def format_hold_audit(report: Mapping[str, object]) -> str:
    """One line about a hold audit of successes."""
    if not report.get("n_grasps"):
        return "hold audit: no successes to audit"
    n = report["n_grasps"]
    return (
        f"hold audit ({report['duration_s']:g} s, hand fixed): {report['n_held_palm_down']}/{n} "
        f"successes held palm down ({100 * float(report['held_fraction_palm_down']):.1f} %), "
        f"{report['n_held_palm_up']}/{n} palm up "
        f"({100 * float(report['held_fraction_palm_up']):.1f} %)"
    )


def format_audit(report: Mapping[str, object]) -> str:
    """One line about a half-timestep label audit."""
    if not report.get("n_trials"):
        return "label audit: no trials to audit"
    return (
        f"label audit at half the timestep: success labels agree on "
        f"{report['n_success_agree']}/{report['n_trials']} "
        f"({100 * float(report['success_agreement_fraction']):.1f} %), full labels "
        f"(with failure reason) on {report['n_label_agree']}/{report['n_trials']} "
        f"({100 * float(report['agreement_fraction']):.1f} %)"
    )
