"""One MuJoCo model per (hand, object, parameters): the scene every trial runs in.

The hand MJCF is the base spec; the object's ``MjSpec`` (any spec whose body
``object`` is one rigid body with a free joint and collision geoms: a test primitive
or an object folder's ``object.xml``) is attached under the prefix ``object/``
(``graspdata.hands.assembly``, shared with the sampler's collision checks). Every setting that
can change a label (solver, contact softness, friction, protocol timings and
thresholds) lives in ``SimParams`` and is written into the model here, so a trial is
fully determined by the hand version, the object, ``SimParams`` and the grasp.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from graspdata.hands.assembly import (
    OBJECT_BODY,
    OBJECT_PREFIX,
    check_object_spec,
    hand_object_spec,
)
from graspdata.hands.collision import PREGRASP_TOLERANCE_M
from graspdata.hands.spec import PALM_NAME, HandSpec

_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
_CONES = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}
_SOLVERS = {
    "newton": mujoco.mjtSolver.mjSOL_NEWTON,
    "cg": mujoco.mjtSolver.mjSOL_CG,
    "pgs": mujoco.mjtSolver.mjSOL_PGS,
}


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
    - gravity: on for ``gravity_min_s`` at least, ``gravity_max_s`` at most, ending once still.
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
    noslip_iterations: int = 0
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
    gravity_max_s: float = 0.3
    # --- step 3: shake ----------------------------------------------------------------
    shake_frequencies_hz: tuple[float, float, float] = (3.0, 4.0, 5.0)
    shake_peak_acceleration_mps2: float = 7.0
    shake_ramp_s: float = 0.1
    shake_hold_s: float = 0.4
    # --- failure and stability tests ----------------------------------------------
    drop_translation_m: float = 0.02
    drop_rotation_rad: float = 0.2618
    stable_speed_mps: float = 0.01
    stable_angular_speed_radps: float = 0.2
    stable_joint_speed_radps: float = 0.2
    no_contact_drift_m: float = 1e-4
    no_contact_drift_rad: float = 1e-3
    check_every_steps: int = 10

    def __post_init__(self) -> None:
        for name, table in (
            ("integrator", _INTEGRATORS),
            ("cone", _CONES),
            ("solver", _SOLVERS),
        ):
            if getattr(self, name) not in table:
                raise ValueError(f"SimParams.{name} must be one of {sorted(table)}")
        if self.timestep_s <= 0.0 or self.check_every_steps < 1:
            raise ValueError("SimParams needs timestep_s > 0 and check_every_steps >= 1")

    def to_json(self) -> str:
        """Canonical JSON (sorted keys, no whitespace): what ``params_hash`` digests."""
        return json.dumps(asdict(self), sort_keys=True, separators=(",", ":"))

    def params_hash(self) -> str:
        """sha256 hex digest of ``to_json()``, stable across processes and runs."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    def steps(self, duration_s: float) -> int:
        """Number of physics steps covering ``duration_s`` (at least one)."""
        return max(1, round(duration_s / self.timestep_s))


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled hand + object model and the index maps a trial needs.

    ``geom_part`` maps each geom to an index into ``contact_parts`` (the hand's
    fingers, then the palm) or -1 for geoms that are not the hand's.
    ``coupling_qpos_adr`` holds (follower, leader) qpos addresses of the hand's
    couplings, ``follower = ratio * leader``.
    """

    hand: HandSpec
    params: SimParams
    model: mujoco.MjModel
    root_body_id: int
    root_qpos_adr: int
    root_dof_adr: int
    joint_qpos_adr: np.ndarray
    joint_dof_adr: np.ndarray
    actuator_ids: np.ndarray
    mocap_id: int
    object_body_id: int
    object_qpos_adr: int
    object_dof_adr: int
    object_mass_kg: float
    geom_is_object: np.ndarray
    geom_part: np.ndarray
    contact_parts: tuple[str, ...]
    coupling_qpos_adr: np.ndarray
    coupling_ratios: np.ndarray

    @property
    def hand_geom_ids(self) -> np.ndarray:
        """Collision geoms of the hand."""
        return np.flatnonzero(self.geom_part >= 0)

    @property
    def object_geom_ids(self) -> np.ndarray:
        """Collision geoms of the object."""
        return np.flatnonzero(self.geom_is_object)


def build_scene(hand: HandSpec, object_spec: mujoco.MjSpec, params: SimParams) -> Scene:
    """Compile hand + object + ``params`` into one model.

    ``object_spec`` is copied, never modified, so one spec can serve many scenes.
    """
    check_object_spec(object_spec)
    if object_spec.body(OBJECT_BODY).bodies:
        # The trial cancels the object's weight on this one body during closing.
        raise ValueError(f"body {OBJECT_BODY!r} must be one rigid body (it has child bodies)")
    return compile_scene(hand, hand_object_spec(hand, object_spec), params)


def compile_scene(hand: HandSpec, spec: mujoco.MjSpec, params: SimParams) -> Scene:
    """Write ``params`` into an assembled hand + object spec and compile it into a ``Scene``.

    For protocols that add to the assembly of ``hand_object_spec`` (a table, cameras,
    sensors) before compiling; the spec is modified in place. Colliding geoms added by
    the caller get the same friction and softness as the hand's and the object's.
    """
    _apply_options(spec, params)
    _apply_contact_params(spec, params)
    return _index_scene(hand, params, spec.compile())


def _apply_options(spec: mujoco.MjSpec, params: SimParams) -> None:
    option = spec.option
    option.timestep = params.timestep_s
    option.integrator = _INTEGRATORS[params.integrator]
    option.cone = _CONES[params.cone]
    option.solver = _SOLVERS[params.solver]
    option.iterations = params.solver_iterations
    option.tolerance = params.solver_tolerance
    option.ls_iterations = params.ls_iterations
    option.impratio = params.impratio
    option.noslip_iterations = params.noslip_iterations
    option.ccd_tolerance = params.ccd_tolerance
    option.ccd_iterations = params.ccd_iterations
    option.gravity = [0.0, 0.0, -params.gravity_mps2]


def _apply_contact_params(spec: mujoco.MjSpec, params: SimParams) -> None:
    """Same friction and softness on every colliding geom, so MuJoCo's mixing is moot."""
    for geom in spec.geoms:
        if geom.contype or geom.conaffinity:
            geom.friction = list(params.friction)
            geom.condim = params.condim
            geom.solref = list(params.contact_solref)
            geom.solimp = list(params.contact_solimp)


def _index_scene(hand: HandSpec, params: SimParams, model: mujoco.MjModel) -> Scene:
    root_joint = model.joint(hand.root_joint)
    object_body = model.body(OBJECT_PREFIX + OBJECT_BODY)
    object_joint_id = int(model.body_jntadr[object_body.id])
    mocap_id = int(model.body_mocapid[model.body(hand.wrist_mocap_body).id])
    contact_parts = (*hand.finger_names, PALM_NAME)
    return Scene(
        hand=hand,
        params=params,
        model=model,
        root_body_id=model.body(hand.root_body).id,
        root_qpos_adr=int(root_joint.qposadr[0]),
        root_dof_adr=int(root_joint.dofadr[0]),
        joint_qpos_adr=np.array([model.joint(n).qposadr[0] for n in hand.joint_names]),
        joint_dof_adr=np.array([model.joint(n).dofadr[0] for n in hand.joint_names]),
        actuator_ids=np.array([model.actuator(n).id for n in hand.actuator_names]),
        mocap_id=mocap_id,
        object_body_id=object_body.id,
        object_qpos_adr=int(model.jnt_qposadr[object_joint_id]),
        object_dof_adr=int(model.jnt_dofadr[object_joint_id]),
        object_mass_kg=float(model.body_subtreemass[object_body.id]),
        geom_is_object=_geom_in_subtree(model, object_body.id) & _geom_collides(model),
        geom_part=_geom_parts(model, hand, contact_parts),
        contact_parts=contact_parts,
        coupling_qpos_adr=np.array(
            [
                (model.joint(c.follower).qposadr[0], model.joint(c.leader).qposadr[0])
                for c in hand.couplings
            ],
            dtype=np.intp,
        ).reshape(-1, 2),
        coupling_ratios=np.array([c.ratio for c in hand.couplings]),
    )


def _geom_collides(model: mujoco.MjModel) -> np.ndarray:
    return (model.geom_contype != 0) | (model.geom_conaffinity != 0)


def _geom_in_subtree(model: mujoco.MjModel, root_id: int) -> np.ndarray:
    body_in_subtree = np.zeros(model.nbody, dtype=bool)
    body_in_subtree[root_id] = True
    for body_id in range(root_id + 1, model.nbody):  # MuJoCo orders parents first
        body_in_subtree[body_id] = body_in_subtree[int(model.body_parentid[body_id])]
    return body_in_subtree[model.geom_bodyid]


def _geom_parts(
    model: mujoco.MjModel, hand: HandSpec, contact_parts: tuple[str, ...]
) -> np.ndarray:
    root_id = model.body(hand.root_body).id
    is_hand = _geom_in_subtree(model, root_id) & _geom_collides(model)
    parts = np.full(model.ngeom, -1, dtype=np.intp)
    for geom_id in np.flatnonzero(is_hand):
        body_name = model.body(int(model.geom_bodyid[geom_id])).name
        parts[geom_id] = contact_parts.index(hand.finger_of_body(body_name))
    return parts
