"""One MuJoCo model per (hand, object, parameters): the scene every trial runs in.

The hand MJCF is the base spec; the object's ``MjSpec`` (any spec whose body
``object`` is one rigid body with a free joint and collision geoms: a test primitive
or an object folder's ``object.xml``) is attached under the prefix ``object/``
(``graspdata.hands.assembly``, shared with the sampler's collision checks). Every setting that
can change a label (solver, contact softness, friction, protocol timings and
thresholds) lives in ``SimParams`` (``graspdata.trial_params``, MuJoCo-free) and is
written into the model here, so a trial is
fully determined by the hand version, the object, ``SimParams`` and the grasp.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from graspdata.hands.assembly import (
    OBJECT_BODY,
    OBJECT_PREFIX,
    check_object_spec,
    colliding_geoms,
    hand_object_spec,
    subtree_geoms,
)
from graspdata.hands.spec import PALM_NAME, HandSpec
from graspdata.trial_params import CONES, INTEGRATORS, SOLVERS, SimParams

__all__ = ["Scene", "SimParams", "build_scene", "compile_scene"]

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
assert (tuple(_INTEGRATORS), tuple(_CONES), tuple(_SOLVERS)) == (INTEGRATORS, CONES, SOLVERS)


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
        geom_is_object=subtree_geoms(model, object_body.id) & colliding_geoms(model),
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


def _geom_parts(
    model: mujoco.MjModel, hand: HandSpec, contact_parts: tuple[str, ...]
) -> np.ndarray:
    root_id = model.body(hand.root_body).id
    is_hand = subtree_geoms(model, root_id) & colliding_geoms(model)
    parts = np.full(model.ngeom, -1, dtype=np.intp)
    for geom_id in np.flatnonzero(is_hand):
        body_name = model.body(int(model.geom_bodyid[geom_id])).name
        parts[geom_id] = contact_parts.index(hand.finger_of_body(body_name))
    return parts
