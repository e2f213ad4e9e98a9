"""The trial parameters (``SimParams``) and their file, without MuJoCo.

Every setting that can change a validation trial's label lives in ``SimParams``;
``graspdata.sim.scene`` writes them into the MuJoCo model. They are kept here, apart
from MuJoCo, so that parsing a pipeline config (which validates a ``[simulate]`` or
``[tactile]`` section's parameters) imports no MuJoCo. ``trial_params.json`` beside
the trials of a workdir (and in every release) stores them with their hash.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, TypeVar

TRIAL_PARAMS_FILE = "trial_params.json"
# The sampler's collision tolerance, so a pre-grasp it accepts is never rejected here.
PREGRASP_TOLERANCE_M = 0.0005
# Names of MuJoCo's options; ``graspdata.sim.scene`` maps each to its enum.
INTEGRATORS = ("euler", "implicit", "implicitfast", "rk4")
CONES = ("elliptic", "pyramidal")
SOLVERS = ("newton", "cg", "pgs")
SHA256_SCHEMA = {"type": "string", "pattern": "^[0-9a-f]{64}$"}
# Fields added after parameter files were first written; absent from a file means None.
_Settings = TypeVar("_Settings")
ADDED_FIELDS = frozenset({"gravity_stable_speed_mps"})


@dataclass(frozen=True)
class SimParams:
    """Numerical settings and protocol of a validation trial (SI units, rad).

    ``params_hash`` identifies a parameter set in every record and release manifest.
    Why each default (measurements on this project's 2-core machine, MuJoCo 4.0.1):

    - ``timestep_s`` 2 ms: labels of 200 varied can grasps agreed 99-100 % with 1 ms
      and with 4 ms; 2 ms keeps the contact time constant 0.005 s above MuJoCo's 2·dt
      floor and the J3-J2 coupling error under 0.2 mrad (0.5 mrad at 4 ms).
    - ``implicitfast``, elliptic cone, ``impratio`` 10: exact friction cones; impratio 10
      stiffens friction against creep (the prototype's success on a can 0.48 -> 0.82),
      as DexGraspBench does. Newton with MuJoCo's default iteration caps: it converges in
      1-9 iterations here, but capping the line search at 10 changed 11 of 30 outcomes.
    - contacts solref 0.005 / solimp 0.95 0.99 0.001: MuJoCo's defaults let a loaded
      phalanx sink ~6.5 mm (prototype); these give 0.3-0.4 mm in a wrap grasp. Friction
      0.8 is the published pad friction of this hand; torsional 0.005 and rolling 1e-4
      are MuJoCo's defaults; condim 4 adds torsional friction so a pinch resists spin.
    - pre-grasp: rejected when the hand penetrates the object deeper than
      ``pregrasp_tolerance_m`` (0.5 mm, the sampler's collision tolerance, so a
      candidate the sampler accepts is never rejected here).
    - approach: up to ``approach_distance_m`` along the palm normal, stopping
      ``approach_clearance_m`` short of first contact (a kinematic sweep in
      ``sweep_step_m`` steps, bisected to ``sweep_resolution_m``), so closing starts
      contact-free; a sampler puts the pre-grasp that far behind its intended palm pose.
    - close: a cosine ramp of the position targets over ``close_duration_s``; damping caps
      the fingers near the published 3.14 rad/s, so they arrive during the settle, which
      ends once object and fingers are still (``stable_*``), within ``settle_*``.
    - no-slip solver (``noslip_iterations`` 2, as DexGraspBench): MuJoCo's soft friction
      lets a loaded contact creep inside its friction cone, so without it held objects
      crept out 1-3 s after settling; with it a 3 s hold keeps 392 of the quickstart's
      2400 candidates instead of 300. It costs about 20 % per step.
    - gravity: on for ``gravity_min_s`` at least; it ends once the object moves slower
      than ``gravity_stable_speed_mps`` (2 mm/s), or after ``gravity_max_s`` (1.5 s). A
      grasp that still creeps is held the whole 1.5 s before the shake, which catches the
      slow slips an independent hold test found 0.85-1.0 s after settling. Against a 3 s
      hold, 11 % of successes still drop (20 % with the earlier 0.3 s, 1 cm/s phase), for
      1.14x the steps per trial (``benchmarks/slip_hold.py``, ``docs/benchmarks.md``).
    - shake: the wrist moves along the hand's approach, reference and third axis at once,
      at ``shake_frequencies_hz`` with one peak acceleration (7 m/s², the prototype's
      ±2 cm at 3 Hz; amplitudes 19.7, 11.1, 7.1 mm). Distinct frequencies make the
      acceleration sweep through all directions (equal ones with phase offsets trace a
      single plane); each axis' phase comes from the candidate's seed. Cosine ramps of
      ``shake_ramp_s`` around ``shake_hold_s`` at full amplitude.
    - drop: the object's pose in the hand may drift at most ``drop_translation_m`` (2 cm)
      and ``drop_rotation_rad`` (15°) from the settled grasp (DexGraspBench: 5 cm, 15°;
      the stricter translation keeps success labels conservative). Checked every
      ``check_every_steps`` steps, where a failed trial stops early.
    - no contact: the closed hand touches nothing *and* the object moved less than
      ``no_contact_drift_m`` / ``no_contact_drift_rad`` while the fingers closed (held
      weightless and damped, only a touch moves it: untouched objects moved exactly 0,
      touched ones 1.2-94 mm on the bench objects). A hand that shoved the object out of
      reach is dropped, not contact-free: judged at the last instant alone, the dt/2
      audit swapped the two reasons in 5-7 of 50-150 trials.
    """

    # --- numerics -------------------------------------------------------------
    timestep_s: float = 0.002
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    solver: str = "newton"
    solver_iterations: int = 100
    solver_tolerance: float = 1e-8
    ls_iterations: int = 50
    impratio: float = 10.0
    noslip_iterations: int = 2
    ccd_tolerance: float = 1e-6
    ccd_iterations: int = 50
    contact_solref: tuple[float, float] = (0.005, 1.0)
    contact_solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
    friction: tuple[float, float, float] = (0.8, 0.005, 0.0001)
    condim: int = 4
    gravity_mps2: float = 9.81
    # --- step 1: approach and close ---------------------------------------------
    pregrasp_tolerance_m: float = PREGRASP_TOLERANCE_M
    hold_damping_n_s_per_m: float = 30.0
    hold_damping_n_m_s_per_rad: float = 0.3
    approach_distance_m: float = 0.04
    approach_clearance_m: float = 0.002
    sweep_step_m: float = 0.004
    sweep_resolution_m: float = 0.0005
    close_duration_s: float = 0.3
    settle_min_s: float = 0.04
    settle_max_s: float = 0.15
    # --- step 2: gravity ----------------------------------------------------------
    gravity_min_s: float = 0.1
    gravity_max_s: float = 1.5
    # --- step 3: shake ----------------------------------------------------------------
    shake_frequencies_hz: tuple[float, float, float] = (3.0, 4.0, 5.0)
    shake_peak_acceleration_mps2: float = 7.0
    shake_ramp_s: float = 0.1
    shake_hold_s: float = 0.4
    # --- failure and stability tests ----------------------------------------------
    drop_translation_m: float = 0.02
    drop_rotation_rad: float = 0.2618
    stable_speed_mps: float = 0.01
    # Added with the slow-slip protocol. None: the gravity phase ends at
    # ``stable_speed_mps``, as it did before; a None is left out of the canonical JSON,
    # so the parameter files of earlier trials keep their hash and replay as they ran.
    gravity_stable_speed_mps: float | None = 0.002
    stable_angular_speed_radps: float = 0.2
    stable_joint_speed_radps: float = 0.2
    no_contact_drift_m: float = 1e-4
    no_contact_drift_rad: float = 1e-3
    check_every_steps: int = 10

    def __post_init__(self) -> None:
        for field in fields(self):
            _check_value(field.name, str(field.type), getattr(self, field.name))
        for name, choices in (
            ("integrator", INTEGRATORS),
            ("cone", CONES),
            ("solver", SOLVERS),
        ):
            if getattr(self, name) not in choices:
                raise ValueError(f"SimParams.{name} must be one of {sorted(choices)}")
        if self.timestep_s <= 0.0 or self.check_every_steps < 1:
            raise ValueError("SimParams needs timestep_s > 0 and check_every_steps >= 1")

    def to_json(self) -> str:
        """Canonical JSON (sorted keys, no whitespace): what ``params_hash`` digests.

        Fields added later (``ADDED_FIELDS``) are left out while None, their earlier
        behaviour.
        """
        values = {k: v for k, v in asdict(self).items() if not (k in ADDED_FIELDS and v is None)}
        return json.dumps(values, sort_keys=True, separators=(",", ":"))

    @property
    def gravity_still_speed_mps(self) -> float:
        """The object speed (m/s) under which the gravity phase may end."""
        if self.gravity_stable_speed_mps is None:
            return self.stable_speed_mps
        return self.gravity_stable_speed_mps

    def params_hash(self) -> str:
        """sha256 hex digest of ``to_json()``, stable across processes and runs."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    def steps(self, duration_s: float) -> int:
        """Number of physics steps covering ``duration_s`` (at least one)."""
        return max(1, round(duration_s / self.timestep_s))


def from_overrides(cls: type[_Settings], overrides: dict[str, Any], section: str) -> _Settings:
    """``cls``'s defaults with ``overrides`` (a config section's table; lists become tuples);
    the ValueError names the section and the first unknown key or the bad value."""
    unknown = sorted(set(overrides) - {f.name for f in fields(cls)})  # type: ignore[arg-type]
    if unknown:
        raise ValueError(f"{section}.{unknown[0]}: unknown {cls.__name__} field")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    try:
        return cls(**values)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{section}: {error}") from None


def sim_params_from_json(text: str) -> SimParams:
    """``SimParams`` from the JSON that ``SimParams.to_json`` wrote (tuples restored).

    A field added later (``ADDED_FIELDS``) that the JSON lacks is None: what an earlier
    version did, so earlier trials replay as they ran.
    """
    values = json.loads(text)
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return SimParams(**{**dict.fromkeys(ADDED_FIELDS - set(values)), **values})


def trial_params_payload(params: SimParams) -> dict:
    """What ``trial_params.json`` holds: the parameters and their sha256."""
    return {"params": json.loads(params.to_json()), "params_sha256": params.params_hash()}


def read_sim_params(folder: Path) -> SimParams:
    """The ``SimParams`` stored in a folder's ``trial_params.json`` (checked against its hash)."""
    path = Path(folder) / TRIAL_PARAMS_FILE
    payload = json.loads(path.read_text())
    params = sim_params_from_json(json.dumps(payload["params"]))
    if params.params_hash() != payload["params_sha256"]:
        raise ValueError(f"{path}: params do not match their hash")
    return params


def sim_params_schema() -> dict[str, Any]:
    """The JSON Schema of ``SimParams.to_json()``: every field typed, none unknown."""
    from graspdata.schemas import settings_schema  # on use only: generating schemas is rare

    return settings_schema(
        SimParams,
        "graspdata.trial_params.SimParams as canonical JSON; its docstring says why each default.",
        choices={"integrator": INTEGRATORS, "cone": CONES, "solver": SOLVERS},
        positive=("timestep_s", "check_every_steps"),
        optional=ADDED_FIELDS,
    )


def trial_params_file_schema() -> dict[str, Any]:
    """The JSON Schema of ``trial_params.json`` (``schemas/trial-params.schema.json``)."""
    return {
        "title": "graspdata trial parameters (WORKDIR/trials/trial_params.json, "
        "RELEASE/trial_params.json)",
        "description": "The numerical and protocol settings of the simulation stage. "
        "params_sha256 is the sha256 of the canonical JSON (sorted keys, no whitespace) "
        "of params; every trial row carries it.",
        "type": "object",
        "required": ["params", "params_sha256"],
        "additionalProperties": False,
        "properties": {"params": sim_params_schema(), "params_sha256": SHA256_SCHEMA},
    }


def _check_value(name: str, kind: str, value: object) -> None:
    """A field's value is of its declared kind: numbers finite, never a bool or a string.

    A ``--set timestep_s=nan`` or a hand-edited ``trial_params.json`` then fails here with
    the field's name, not deep inside a comparison.
    """
    if value is None and kind.endswith("| None"):
        return
    base = kind.removesuffix(" | None")
    if base.startswith("tuple["):
        items = value if isinstance(value, tuple) else None
        if items is None or not all(_is_number(v, "float") for v in items):
            raise ValueError(f"SimParams.{name} must be a tuple of finite numbers, got {value!r}")
        return
    if base in ("float", "int") and not _is_number(value, base):
        wanted = "an integer" if base == "int" else "a finite number"
        raise ValueError(f"SimParams.{name} must be {wanted}, got {value!r}")
    if base == "str" and not isinstance(value, str):
        raise ValueError(f"SimParams.{name} must be a string, got {value!r}")


def _is_number(value: object, kind: str) -> bool:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    if kind == "int" and not isinstance(value, int):
        return False
    return math.isfinite(value)


def settings_differences(
    expected: Any, found: Any, overrides: dict[str, Any], added: frozenset[str] = ADDED_FIELDS
) -> list[str]:
    """How a stored settings object ``found`` (the parsed ``params`` of a parameters file)
    differs from ``expected`` (``SimParams`` or ``TactileProtocol``, a config section's
    ``overrides`` applied to the defaults), one ``key stored, config gives`` per key. A
    field added later (``added``) that ``found`` lacks and ``overrides`` does not set is
    not a difference: the file was written before the field, which then meant its earlier
    behaviour."""
    if not isinstance(found, dict):
        return ["not an object"]
    wanted = json.loads(expected.to_json())
    problems = []
    for key in sorted(set(wanted) | set(found)):
        if key in added and key not in found and key not in overrides:
            continue
        stored, given = found.get(key, "absent"), wanted.get(key, "absent")
        if stored != given:
            where = "overridden" if key in overrides else "default"
            problems.append(f"{key} {stored!r}, the config gives {given!r} ({where})")
    return problems
