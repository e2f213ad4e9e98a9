"""Simulation benchmark: validated grasps per second per core, against the bare step rate.

    python benchmarks/bench_sim.py [--quick] [--objects 6] [--candidates 120] [--repeats 3]
                                   [--palm-distance 0.045 0.115]

Workload: YCB-like objects built by the real object stage into a temporary workdir,
candidates from the real sampler (``sample_candidates`` with the stage's pre-grasp
collision test; ``--palm-distance`` overrides the sampling config's range), the full
trial protocol with default ``SimParams``, then the penetration metrics of every
settled grasp, as the simulation stage computes them. One process, one thread: every
rate is per core.

Per object, ``--repeats`` times, two timings alternate (so machine load affects both):

- *trials*: every candidate through ``run_trial``, then ``grasp_penetration`` of every
  settled grasp (the simulate stage's order), one reused ``MjData``; MuJoCo steps
  summed from the results. Outcomes must be identical
  in every repeat (the benchmark stops otherwise).
- *bound*: the bare ``mj_step`` rate of the same compiled model doing the same
  physics: every trial of the object replayed with no harness at all. An untimed
  recording pass captures each trial's full physics state and warm start at its first
  step and, per step, the inputs the trial set (actuator targets, wrist mocap pose,
  the closing phase's weight relief, the object's hold damping); the timed replay
  restores the state and steps those inputs with ``mujoco.rollout`` (``mj_step`` in a
  C loop, one call per stretch of constant damping). Every replay must end in the
  trial's final state bit for bit (the benchmark stops otherwise), so the bound did
  exactly the trials' physics, step for step. Bound = replayed steps / replay time.
- *held bound* (kept for comparison with the first measurements): the bare
  ``mj_step`` rate on held, settled grasps of that object: the states at the end of up
  to ``--held-grasps`` successful trials (object held, gravity on, wrist still,
  fingers squeezing), restored before each timed ``mj_step(model, data, nstep)``
  call. After each loop the grasp must still hold, else that grasp is left out. A held
  grasp warm-starts Newton in 1-2 iterations where closing fingers need 4-8, so it is
  a cheaper state than the trials' own and no bound of their work.

A last, untimed *diagnostic* pass counts the CPU time spent inside ``mj_step``
(``timing_mj_step``): ``phys sps`` is the trials' own step rate in MuJoCo and
``phys %`` the share of the pass spent there, the rest being the harness (approach
sweep, checks, controls, penetration).

Times are this process's CPU time (``time.process_time``): on a machine shared with
other jobs, wall time also counts the time the process waits for a core, which a
per-core figure should not; wall-clock trials/s is reported beside it. Figures are
medians over repeats; trials and replay alternate in each repeat (so machine load
affects both). ``steps/s`` (achieved) = trial steps / trial time, everything included
(sweep, checks, controls, penetration); ``ratio`` = achieved / bound = replay time /
trial time; ``sim ratio`` leaves the penetration metrics out of the trial time.
Overall figures pool the objects (all steps over all time). Per-object setup
(compiling the scene, preparing the penetration mesh) is reported apart: it is paid
once per object, not per trial. Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import mujoco
import mujoco.rollout
import numpy as np
import trimesh

from graspdata.config import ObjectSetConfig, ObjectsStageConfig, SampleStageConfig
from graspdata.hands import DEFAULT_HAND, HandSpec, available_hands, get_hand
from graspdata.objects.mjcf import VISUAL_MESH, load_object_spec
from graspdata.objects.processing import CLOUD_NAME
from graspdata.objects.stage import build_objects
from graspdata.objects.table import read_records
from graspdata.sampling.sampler import GraspCandidate, sample_candidates
from graspdata.sampling.stage import pregrasp_collision_test
from graspdata.sim import Scene, SimParams, TrialInput, TrialResult, build_scene, run_trial
from graspdata.sim import trial as trial_module
from graspdata.sim.penetration import PenetrationTarget, grasp_penetration
from graspdata.workdir import objects_dir

QUICK = {"objects": 3, "candidates": 40, "repeats": 3, "bound_steps": 1000, "held_grasps": 3}
FULL = {"objects": 6, "candidates": 120, "repeats": 3, "bound_steps": 2000, "held_grasps": 5}


@dataclass(frozen=True)
class Workload:
    """One object's candidates, ready to simulate."""

    object_id: str
    object_dir: Path
    inputs: list[TrialInput]


@dataclass(frozen=True)
class ObjectRun:
    """One timed pass over an object's candidates."""

    seconds: float
    wall_seconds: float
    penetration_seconds: float
    results: list[TrialResult]

    @property
    def steps(self) -> int:
        return sum(r.steps for r in self.results)


@dataclass(frozen=True)
class ObjectFigures:
    """Median figures of one object over the repeats."""

    object_id: str
    n_trials: int
    setup_s: float
    trial_s: float
    wall_trial_s: float
    penetration_s: float
    physics_s: float
    diagnostic_s: float
    steps: int
    replay_s: float
    held_bound_steps_per_s: float | None
    n_held_grasps: int
    success_rate: float
    failures: dict[str, int]

    @property
    def trials_per_s(self) -> float:
        return self.n_trials / self.trial_s

    @property
    def wall_trials_per_s(self) -> float:
        return self.n_trials / self.wall_trial_s

    @property
    def achieved_steps_per_s(self) -> float:
        return self.steps / self.trial_s

    @property
    def physics_steps_per_s(self) -> float:
        """The trials' own steps per CPU second inside ``mj_step`` (diagnostic pass)."""
        return self.steps / self.physics_s if self.physics_s > 0 else float("nan")

    @property
    def physics_share(self) -> float:
        """Share of the diagnostic pass's time spent inside ``mj_step``."""
        return self.physics_s / self.diagnostic_s

    @property
    def bound_steps_per_s(self) -> float:
        """Bare ``mj_step`` rate of the trials' own physics (the replay)."""
        return self.steps / self.replay_s

    @property
    def bound_ratio(self) -> float:
        return self.achieved_steps_per_s / self.bound_steps_per_s

    @property
    def simulation_bound_ratio(self) -> float:
        """``bound_ratio`` without the penetration metrics in the trial time."""
        return self.replay_s / (self.trial_s - self.penetration_s)

    @property
    def held_bound_ratio(self) -> float | None:
        if self.held_bound_steps_per_s is None:
            return None
        return self.achieved_steps_per_s / self.held_bound_steps_per_s


def trial_input(candidate: GraspCandidate) -> TrialInput:
    """The trial input of a candidate (float32-rounded values, as the stage stores them)."""
    return TrialInput(
        wrist_pos_m=tuple(float(v) for v in candidate.pregrasp_wrist_translation),
        wrist_quat_wxyz=tuple(float(v) for v in candidate.pregrasp_wrist_quaternion_wxyz),
        pregrasp_theta_rad=tuple(float(v) for v in candidate.pregrasp_joint_angles),
        target_theta_rad=tuple(float(v) for v in candidate.target_joint_angles),
        seed=int(candidate.seed),
    )


def build_workloads(
    workdir: Path, hand: HandSpec, n_objects: int, sample_config: SampleStageConfig
) -> list[Workload]:
    """Objects through the real object stage, then candidates from the real sampler."""
    objects_config = ObjectsStageConfig(sets=[ObjectSetConfig(source="ycb-like", count=n_objects)])
    build_objects(workdir, objects_config, seed=0)
    workloads = []
    for record in read_records(workdir):
        if record["status"] == "rejected":
            continue
        object_dir = objects_dir(workdir) / record["object_id"]
        with np.load(object_dir / CLOUD_NAME) as cloud:
            points, normals = cloud["points"], cloud["normals"]
        collides = pregrasp_collision_test(hand, object_dir)
        candidates = sample_candidates(
            record["object_id"], points, normals, hand, sample_config, seed=0, collides=collides
        )
        workloads.append(
            Workload(record["object_id"], object_dir, [trial_input(c) for c in candidates])
        )
    return workloads


def run_object(
    scene: Scene, target: PenetrationTarget, inputs: list[TrialInput], data: mujoco.MjData
) -> ObjectRun:
    """Every trial of one object, then the penetration of each settled grasp, timed.

    The order is the simulate stage's (``graspdata.sim.chunks``): a chunk's trials, then
    its penetrations.
    """
    scratch = mujoco.MjData(scene.model)
    start, wall_start = time.process_time(), time.perf_counter()
    results = [run_trial(scene, candidate, data) for candidate in inputs]
    penetration_start = time.process_time()
    for result in results:
        if result.settled_wrist_pos_m is not None:
            grasp_penetration(
                scene,
                target,
                result.settled_wrist_pos_m,
                result.settled_wrist_quat_wxyz,
                result.settled_theta_rad,
                scratch,
            )
    end = time.process_time()
    wall_s = time.perf_counter() - wall_start
    return ObjectRun(end - start, wall_s, end - penetration_start, results)


def hand_object_contacts(scene: Scene, data: mujoco.MjData) -> int:
    """Number of hand-object contacts in ``data``."""
    if data.ncon == 0:
        return 0
    geoms = data.contact.geom
    parts, is_object = scene.geom_part[geoms], scene.geom_is_object[geoms]
    return int(
        np.sum(((parts[:, 0] >= 0) & is_object[:, 1]) | ((parts[:, 1] >= 0) & is_object[:, 0]))
    )


def object_in_hand(scene: Scene, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """Object position (m, hand frame) and world quaternions of hand and object."""
    hand_pos, object_pos = data.xpos[scene.root_body_id], data.xpos[scene.object_body_id]
    hand_rot = data.xmat[scene.root_body_id].reshape(3, 3)
    relative = np.zeros(4)
    inverse = np.zeros(4)
    mujoco.mju_negQuat(inverse, data.xquat[scene.root_body_id])
    mujoco.mju_mulQuat(relative, inverse, data.xquat[scene.object_body_id])
    return hand_rot.T @ (object_pos - hand_pos), relative


def held_states(
    scene: Scene, workload: Workload, results: list[TrialResult], max_grasps: int
) -> list[np.ndarray]:
    """Physics states at the end of up to ``max_grasps`` successful trials (spread evenly).

    A successful trial ends with the object held, gravity on, the wrist back at rest and
    the fingers squeezing: a settled grasp of this object, as the trials produce them.
    """
    successes = [c for c, r in zip(workload.inputs, results, strict=True) if r.success]
    if not successes:
        return []
    picks = np.unique(np.linspace(0, len(successes) - 1, min(max_grasps, len(successes))))
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    states = []
    for index in picks.astype(int):
        data = mujoco.MjData(scene.model)
        run_trial(scene, successes[index], data)
        state = np.empty(mujoco.mj_stateSize(scene.model, spec))
        mujoco.mj_getState(scene.model, data, state, spec)
        states.append(state)
    return states


def bare_step_seconds(scene: Scene, state: np.ndarray, n_steps: int) -> float | None:
    """CPU time of one ``mj_step(model, data, n_steps)`` call from ``state``.

    None when the grasp did not hold through the loop (no hand-object contact left, or
    the object beyond the trial's drop thresholds of its pose in the hand): the loop
    would then have timed a cheaper scene than a held grasp.
    """
    model, data = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(model, data)
    before_pos, before_quat = object_in_hand(scene, data)
    start = time.process_time()
    mujoco.mj_step(model, data, nstep=n_steps)
    seconds = time.process_time() - start
    after_pos, after_quat = object_in_hand(scene, data)
    params = scene.params
    rotation_rad = 2.0 * np.arccos(min(1.0, abs(float(np.dot(before_quat, after_quat)))))
    held = (
        hand_object_contacts(scene, data) > 0
        and np.linalg.norm(after_pos - before_pos) <= params.drop_translation_m
        and rotation_rad <= params.drop_rotation_rad
    )
    return seconds if held else None


class _TimedMujoco:
    """Stands in for ``mujoco`` inside ``graspdata.sim.trial``: times every physics step.

    Both ``mj_step`` and the trial's open-loop ``mujoco.rollout.rollout`` calls count.
    """

    def __init__(self) -> None:
        self.seconds = 0.0
        self.rollout = SimpleNamespace(rollout=self._rollout)  # mujoco.rollout.rollout

    def __getattr__(self, name: str) -> object:
        return getattr(mujoco, name)

    def mj_step(self, model: mujoco.MjModel, data: mujoco.MjData, nstep: int = 1) -> None:
        start = time.process_time()
        mujoco.mj_step(model, data, nstep)
        self.seconds += time.process_time() - start

    def _rollout(self, *args, **options):  # type: ignore[no-untyped-def]
        start = time.process_time()
        result = mujoco.rollout.rollout(*args, **options)
        self.seconds += time.process_time() - start
        return result


@contextmanager
def timing_mj_step() -> Iterator[_TimedMujoco]:
    """Count the CPU time spent inside ``mj_step`` by the trials run in this block.

    Only for the diagnostic pass (never the timed ones): it measures how much of a
    trial is physics and how much is the harness around it (sweeps, checks, metrics).
    """
    timed = _TimedMujoco()
    original = trial_module.mujoco
    trial_module.mujoco = timed
    try:
        yield timed
    finally:
        trial_module.mujoco = original


# The per-step inputs a trial sets besides the state (the same spec its open-loop calls use).
REPLAY_CONTROL = trial_module.OPEN_LOOP_CONTROL
FULL_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass
class TrialRecording:
    """What replays one trial's physics: start state, warm start, per-step inputs, end state.

    ``segments`` are (object dof damping, (n, control) inputs) stretches of constant
    damping: the trial changes the model's damping when it releases the object's hold.
    """

    initial_state: np.ndarray | None = None
    initial_warmstart: np.ndarray | None = None
    segments: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    final_state: np.ndarray | None = None

    @property
    def steps(self) -> int:
        return sum(len(controls) for _, controls in self.segments)


def _state(model: mujoco.MjModel, data: mujoco.MjData, spec: int) -> np.ndarray:
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


class _RecordingMujoco:
    """Stands in for ``mujoco`` inside ``graspdata.sim.trial``: records every physics step."""

    def __init__(self) -> None:
        self.recording = TrialRecording()
        self._parts: list[tuple[np.ndarray, list[np.ndarray]]] = []
        self.rollout = SimpleNamespace(rollout=self._rollout)  # mujoco.rollout.rollout

    def __getattr__(self, name: str) -> object:
        return getattr(mujoco, name)

    def _add(self, model: mujoco.MjModel, data: mujoco.MjData, controls: np.ndarray) -> None:
        recording = self.recording
        if recording.initial_state is None:
            recording.initial_state = _state(model, data, FULL_STATE)
            recording.initial_warmstart = data.qacc_warmstart.copy()
        damping = model.dof_damping.copy()
        if not self._parts or not np.array_equal(self._parts[-1][0], damping):
            self._parts.append((damping, []))
        self._parts[-1][1].append(controls)

    def finish(self, model: mujoco.MjModel, data: mujoco.MjData) -> TrialRecording:
        """The recording of the trial that just ended (stretches joined once, here)."""
        recording = self.recording
        recording.segments = [(d, np.concatenate(parts)) for d, parts in self._parts]
        recording.final_state = _state(model, data, FULL_STATE)
        self.recording, self._parts = TrialRecording(), []
        return recording

    def mj_step(self, model: mujoco.MjModel, data: mujoco.MjData, nstep: int = 1) -> None:
        inputs = _state(model, data, REPLAY_CONTROL)
        self._add(model, data, np.repeat(inputs[None], nstep, axis=0))
        mujoco.mj_step(model, data, nstep)

    def _rollout(self, model, data, initial_state, control, **options):  # type: ignore[no-untyped-def]
        if options.get("control_spec") != REPLAY_CONTROL:
            raise RuntimeError("the trial's open-loop call uses another control spec")
        self._add(model, data, np.array(control[0]))
        return mujoco.rollout.rollout(model, data, initial_state, control, **options)


def record_trials(scene: Scene, inputs: list[TrialInput]) -> list[TrialRecording]:
    """Run every trial once, untimed, recording what its physics did."""
    recorder = _RecordingMujoco()
    data = mujoco.MjData(scene.model)
    original = trial_module.mujoco
    trial_module.mujoco = recorder
    recordings = []
    try:
        for candidate in inputs:
            run_trial(scene, candidate, data)
            recordings.append(recorder.finish(scene.model, data))
    finally:
        trial_module.mujoco = original
    return recordings


def replay_seconds(scene: Scene, recordings: list[TrialRecording], object_id: str) -> float:
    """CPU time of replaying every recorded trial with bare ``mj_step`` in ``rollout``.

    Each replay must end bit for bit in its trial's final state.
    """
    model, data = scene.model, mujoco.MjData(scene.model)
    damping = model.dof_damping.copy()
    seconds = 0.0
    try:
        for index, recording in enumerate(recordings):
            if recording.initial_state is None:
                continue  # rejected before any physics
            state, warmstart = recording.initial_state, recording.initial_warmstart
            for segment_damping, controls in recording.segments:
                model.dof_damping[:] = segment_damping
                start = time.process_time()
                states, _ = mujoco.rollout.rollout(
                    model,
                    data,
                    state[None],
                    controls[None],
                    control_spec=REPLAY_CONTROL,
                    initial_warmstart=warmstart[None],
                )
                seconds += time.process_time() - start
                state, warmstart = states[0, -1], data.qacc_warmstart.copy()
            if not np.array_equal(state, recording.final_state):
                raise RuntimeError(f"{object_id}: trial {index} replays to another state")
    finally:
        model.dof_damping[:] = damping
    return seconds


def measure_object(
    hand: HandSpec, workload: Workload, params: SimParams, sizes: dict[str, int]
) -> ObjectFigures:
    """Median trial and bound timings of one object over alternating repeats."""
    setup_start = time.perf_counter()
    scene = build_scene(hand, load_object_spec(workload.object_dir), params)
    target = PenetrationTarget.from_mesh(
        trimesh.load(workload.object_dir / VISUAL_MESH, force="mesh")
    )
    data = mujoco.MjData(scene.model)
    setup_s = time.perf_counter() - setup_start
    recordings = record_trials(scene, workload.inputs)
    if sum(r.steps for r in recordings) == 0:
        raise RuntimeError(f"{workload.object_id}: no trial reached the physics")
    runs, replays, held_rates, n_held = [], [], [], 0
    states: list[np.ndarray] = []
    for repeat in range(sizes["repeats"]):
        run = run_object(scene, target, workload.inputs, data)
        if runs and run.results != runs[0].results:
            raise RuntimeError(f"{workload.object_id}: outcomes differ between repeats")
        runs.append(run)
        replays.append(replay_seconds(scene, recordings, workload.object_id))
        if repeat == 0:
            if run.steps != sum(r.steps for r in recordings):
                raise RuntimeError(f"{workload.object_id}: recorded steps differ from the trials'")
            states = held_states(scene, workload, run.results, sizes["held_grasps"])
        timings = [bare_step_seconds(scene, s, sizes["bound_steps"]) for s in states]
        held = [t for t in timings if t is not None]
        n_held = len(held)
        if held:
            held_rates.append(len(held) * sizes["bound_steps"] / sum(held))
    with timing_mj_step() as timed:
        diagnostic = run_object(scene, target, workload.inputs, data)
    results = runs[0].results
    return ObjectFigures(
        object_id=workload.object_id,
        n_trials=len(results),
        setup_s=setup_s,
        trial_s=statistics.median(r.seconds for r in runs),
        wall_trial_s=statistics.median(r.wall_seconds for r in runs),
        penetration_s=statistics.median(r.penetration_seconds for r in runs),
        physics_s=timed.seconds,
        diagnostic_s=diagnostic.seconds,
        steps=runs[0].steps,
        replay_s=statistics.median(replays),
        held_bound_steps_per_s=statistics.median(held_rates) if held_rates else None,
        n_held_grasps=n_held,
        success_rate=float(np.mean([r.success for r in results])),
        failures=dict(Counter(str(r.failure_reason or "success") for r in results)),
    )


def overall(figures: list[ObjectFigures]) -> dict[str, float | None]:
    """Pooled figures: all trials and steps over all time; the held bound where measured."""
    n_trials = sum(f.n_trials for f in figures)
    seconds = sum(f.trial_s for f in figures)
    steps = sum(f.steps for f in figures)
    replay_s = sum(f.replay_s for f in figures)
    penetration_s = sum(f.penetration_s for f in figures)
    held = [f for f in figures if f.held_bound_steps_per_s is not None]
    held_seconds = sum(f.steps / f.held_bound_steps_per_s for f in held)  # type: ignore[operator]
    physics_s = sum(f.physics_s for f in figures)
    return {
        "trials_per_s_per_core": n_trials / seconds,
        "steps_per_trial": steps / n_trials,
        "achieved_steps_per_s": steps / seconds,
        "bound_steps_per_s": steps / replay_s,
        "bound_ratio": replay_s / seconds,
        "simulation_bound_ratio": replay_s / (seconds - penetration_s),
        "success_rate": sum(f.success_rate * f.n_trials for f in figures) / n_trials,
        "held_bound_steps_per_s": sum(f.steps for f in held) / held_seconds if held else None,
        "held_bound_ratio": held_seconds / sum(f.trial_s for f in held) if held else None,
        "physics_steps_per_s": steps / physics_s if physics_s > 0 else None,
        "physics_share": physics_s / sum(f.diagnostic_s for f in figures),
        "penetration_ms_per_trial": 1e3 * penetration_s / n_trials,
        "wall_trials_per_s": n_trials / sum(f.wall_trial_s for f in figures),
        "setup_s_per_object": statistics.median(f.setup_s for f in figures),
    }


def _number(value: float | None, width: int, digits: int) -> str:
    return f"{'-':>{width}}" if value is None else f"{value:{width}.{digits}f}"


COLUMNS = (
    "trials", "trials/s", "wall tr/s", "steps/tr", "steps/s", "phys sps", "bound", "ratio",
    "sim ratio", "held", "held rat", "phys %", "pen ms", "success",
)  # fmt: skip


def _row(name: str, values: list[float | None], digits: list[int]) -> str:
    cells = " ".join(_number(v, 9, d) for v, d in zip(values, digits, strict=True))
    return f"{name:30} {cells}"


def print_table(figures: list[ObjectFigures], summary: dict[str, float | None]) -> None:
    digits = [0, 1, 1, 0, 0, 0, 0, 2, 2, 0, 2, 0, 2, 2]
    print(f"{'object':30} " + " ".join(f"{c:>9}" for c in COLUMNS))
    for f in figures:
        values = [
            f.n_trials, f.trials_per_s, f.wall_trials_per_s, f.steps / f.n_trials,
            f.achieved_steps_per_s, f.physics_steps_per_s, f.bound_steps_per_s, f.bound_ratio,
            f.simulation_bound_ratio, f.held_bound_steps_per_s, f.held_bound_ratio,
            100 * f.physics_share, 1e3 * f.penetration_s / f.n_trials, f.success_rate,
        ]  # fmt: skip
        print(_row(f.object_id, values, digits))
    s = summary
    values = [
        sum(f.n_trials for f in figures), s["trials_per_s_per_core"], s["wall_trials_per_s"],
        s["steps_per_trial"], s["achieved_steps_per_s"], s["physics_steps_per_s"],
        s["bound_steps_per_s"], s["bound_ratio"], s["simulation_bound_ratio"],
        s["held_bound_steps_per_s"], s["held_bound_ratio"], 100 * s["physics_share"],
        s["penetration_ms_per_trial"], s["success_rate"],
    ]  # fmt: skip
    print(_row("overall", values, digits))
    for f in figures:
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(f.failures.items()))
        print(
            f"  {f.object_id}: {outcomes}; held bound on {f.n_held_grasps} grasps;"
            f" setup {f.setup_s:.2f} s"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 objects, 40 candidates each")
    parser.add_argument("--objects", type=int, help="YCB-like objects")
    parser.add_argument("--candidates", type=int, help="candidates per object")
    parser.add_argument("--repeats", type=int, help="timed passes per object (median)")
    parser.add_argument("--bound-steps", type=int, help="steps per timed bound loop")
    parser.add_argument("--held-grasps", type=int, help="held grasps timed for the bound")
    parser.add_argument(
        "--palm-distance",
        type=float,
        nargs=2,
        metavar=("LOW_M", "HIGH_M"),
        help="sampler palm distance range (default: the sampling stage's default)",
    )
    parser.add_argument("--hand", default=DEFAULT_HAND, choices=available_hands())
    parser.add_argument(
        "--aim-offset", type=float, help="sampler aim offset (m; default: the stage's default)"
    )
    args = parser.parse_args()
    sizes = dict(QUICK if args.quick else FULL)
    for key in sizes:
        if getattr(args, key) is not None:
            sizes[key] = getattr(args, key)
    if min(sizes.values()) < 1:
        parser.error("sizes must be at least 1")
    overrides: dict[str, object] = {"hand": args.hand}
    if args.palm_distance is not None:
        overrides["palm_distance_m"] = args.palm_distance
    if args.aim_offset is not None:
        overrides["aim_offset_m"] = args.aim_offset
    sample_config = SampleStageConfig(candidates_per_object=sizes["candidates"], **overrides)
    hand, params = get_hand(args.hand), SimParams()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        workloads = build_workloads(Path(tmp), hand, sizes["objects"], sample_config)
        prepare_s = time.perf_counter() - start
        figures = [measure_object(hand, w, params, sizes) for w in workloads]
    summary = overall(figures)
    print_table(figures, summary)
    summary.update(
        objects=len(figures),
        candidates_per_object=sizes["candidates"],
        repeats=sizes["repeats"],
        palm_distance_m=list(sample_config.palm_distance_m),
        aim_offset_m=sample_config.aim_offset_m,
        hand=hand.name,
        prepare_s=prepare_s,
        total_s=time.perf_counter() - start,
        mujoco_version=mujoco.__version__,
    )
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
