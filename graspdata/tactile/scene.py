"""The visual-tactile scene: the sensorised hand, an object with its fill, a table, two cameras.

Built on the project's hand + object assembly (``graspdata.hands.assembly``) and the
simulation settings of the grasp-validation trial (``graspdata.sim.scene``: solver,
contact softness, friction, all in ``SimParams``), so both protocols simulate the same
physics. Added here, on a copy of the hand spec: the taxel pads
(``graspdata.tactile.taxels``), a table whose top is the plane z = 0, and the two
cameras of seed 002's platform.

World frame (seed 002's platform): the robot stands at the back of the table (−x), the
front camera faces it from the opposite side (+x) and the lateral camera looks from the
left (+y); z is up.

Fill (the seed's granules or water): a uniform slab at the bottom of the object's
bounding box, as deep as the fill fraction, whose mass is added to the empty object's.
The body keeps one rigid body (the trial machinery needs that), with the combined mass,
the lowered centre of mass and the combined inertia (parallel-axis theorem).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from graspdata.hands.assembly import OBJECT_BODY, colliding_geoms, hand_object_spec
from graspdata.hands.spec import HandSpec
from graspdata.rotations import frame_quat
from graspdata.sim.scene import Scene, SimParams, compile_scene
from graspdata.tactile.layout import VIEWS
from graspdata.tactile.taxels import TaxelLayout, add_taxels, taxel_sensor_name

TABLE_GEOM = "table"
TABLE_HALF_SIZE_M = (0.3, 0.3, 0.01)  # seed 002: a 600 mm × 600 mm table
# Camera placement (choices, like the seed's RealSense SR300s on either side of the table):
# 0.55 m from the table centre horizontally, 0.30 m above the table (0.63 m in a straight
# line), aimed 0.08 m above the table centre, a 45° vertical field of view.
CAMERA_POSITIONS_M = {"front": (0.55, 0.0, 0.30), "lateral": (0.0, 0.55, 0.30)}
CAMERA_TARGET_M = (0.0, 0.0, 0.08)
CAMERA_FOVY_DEG = 45.0
OBJECT_RGBA = (0.93, 0.55, 0.18, 1.0)
TABLE_RGBA = (0.62, 0.58, 0.52, 1.0)
SHOWN_GEOM_GROUPS = (0, 1, 2)  # visual models and the table; not collision hulls (3)


@dataclass(frozen=True)
class ObjectBody:
    """The empty object's inertial properties and bounding box, in the object frame.

    ``bbox_min_m``/``bbox_max_m`` bound the collision geoms; the object rests with its
    frame's z up (the object stage keeps the source's up axis).
    """

    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray
    bbox_min_m: np.ndarray
    bbox_max_m: np.ndarray

    @property
    def extents_m(self) -> np.ndarray:
        return self.bbox_max_m - self.bbox_min_m

    def with_mass(self, mass_kg: float) -> ObjectBody:
        """The same shape at another mass (uniform density: inertia scales with mass)."""
        if mass_kg <= 0.0:
            raise ValueError(f"an object needs a positive mass, got {mass_kg} kg")
        scale = mass_kg / self.mass_kg
        return ObjectBody(
            mass_kg, self.com_m, self.inertia_kg_m2 * scale, self.bbox_min_m, self.bbox_max_m
        )


@dataclass(frozen=True)
class Fill:
    """What a weight level adds: ``fraction`` of the bounding box's height filled."""

    fraction: float
    mass_kg: float

    def __post_init__(self) -> None:
        if not 0.0 <= self.fraction <= 1.0 or self.mass_kg < 0.0:
            raise ValueError(f"fill needs 0 <= fraction <= 1 and mass >= 0, got {self}")


@dataclass(frozen=True)
class FilledObject:
    """Mass, centre of mass and inertia of the object with its fill (object frame)."""

    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray

    def com_shift_m(self, empty: ObjectBody) -> float:
        """How far the fill moved the centre of mass along z (negative: lower)."""
        return float(self.com_m[2] - empty.com_m[2])


def _geom_points(model: mujoco.MjModel, data: mujoco.MjData, geom_id: int) -> np.ndarray:
    """World points bounding one geom: mesh vertices, else its AABB's corners."""
    rotation = data.geom_xmat[geom_id].reshape(3, 3)
    if model.geom_type[geom_id] == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom_id])
        start, count = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        local = model.mesh_vert[start : start + count].astype(float)
    else:
        centre, half = model.geom_aabb[geom_id, :3], model.geom_aabb[geom_id, 3:]
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        local = centre + signs * half
    return data.geom_xpos[geom_id] + local @ rotation.T


def collision_points(
    model: mujoco.MjModel, data: mujoco.MjData, geom_ids: np.ndarray
) -> np.ndarray:
    """Points whose bounding box is the bounding box of ``geom_ids`` (world frame)."""
    return np.concatenate([_geom_points(model, data, int(g)) for g in geom_ids])


def object_body(object_spec: mujoco.MjSpec) -> ObjectBody:
    """The empty object's inertia and bounding box, from a compiled copy of its spec."""
    model = object_spec.copy().compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)  # the free joint at qpos0: object frame = world
    body_id = model.body(OBJECT_BODY).id
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.body_iquat[body_id])
    rotation = rotation.reshape(3, 3)
    inertia = rotation @ np.diag(model.body_inertia[body_id]) @ rotation.T
    colliding = np.flatnonzero((model.geom_bodyid == body_id) & colliding_geoms(model))
    points = collision_points(model, data, colliding)
    return ObjectBody(
        mass_kg=float(model.body_mass[body_id]),
        com_m=model.body_ipos[body_id].copy(),
        inertia_kg_m2=inertia,
        bbox_min_m=points.min(axis=0),
        bbox_max_m=points.max(axis=0),
    )


def _shifted_inertia(inertia: np.ndarray, mass_kg: float, offset_m: np.ndarray) -> np.ndarray:
    """Inertia about a point ``offset_m`` away from the centre of mass (parallel axes)."""
    return inertia + mass_kg * (
        np.dot(offset_m, offset_m) * np.eye(3) - np.outer(offset_m, offset_m)
    )


def filled_object(empty: ObjectBody, fill: Fill) -> FilledObject:
    """The empty object plus a uniform slab filling ``fill.fraction`` of its box's height."""
    if fill.mass_kg == 0.0 or fill.fraction == 0.0:
        return FilledObject(empty.mass_kg, empty.com_m.copy(), empty.inertia_kg_m2.copy())
    ex, ey, ez = empty.extents_m
    depth = fill.fraction * ez
    fill_com = np.array(
        [
            0.5 * (empty.bbox_min_m[0] + empty.bbox_max_m[0]),
            0.5 * (empty.bbox_min_m[1] + empty.bbox_max_m[1]),
            empty.bbox_min_m[2] + 0.5 * depth,
        ]
    )
    fill_inertia = (fill.mass_kg / 12.0) * np.diag(
        [ey**2 + depth**2, ex**2 + depth**2, ex**2 + ey**2]
    )
    mass = empty.mass_kg + fill.mass_kg
    com = (empty.mass_kg * empty.com_m + fill.mass_kg * fill_com) / mass
    inertia = _shifted_inertia(empty.inertia_kg_m2, empty.mass_kg, empty.com_m - com)
    inertia += _shifted_inertia(fill_inertia, fill.mass_kg, fill_com - com)
    return FilledObject(mass, com, inertia)


def _with_inertia(object_spec: mujoco.MjSpec, filled: FilledObject) -> mujoco.MjSpec:
    spec = object_spec.copy()
    body = spec.body(OBJECT_BODY)
    body.explicitinertial = True
    body.mass = filled.mass_kg
    body.ipos = filled.com_m.tolist()
    i = filled.inertia_kg_m2
    body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    return spec


def look_at_quat(position_m: np.ndarray, target_m: np.ndarray) -> np.ndarray:
    """w-x-y-z quaternion of a MuJoCo camera at ``position_m`` looking at ``target_m``, z up."""
    forward = np.asarray(target_m, float) - np.asarray(position_m, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return frame_quat(right, up, -forward)  # cameras look along -z, y up


@dataclass(frozen=True, eq=False)
class TactileScene:
    """A compiled visual-tactile scene and the indices a trial reads.

    ``touch_adr`` are the ``sensordata`` addresses of the taxels in layout order;
    ``camera_ids`` follow ``VIEWS``.
    """

    scene: Scene
    layout: TaxelLayout
    touch_adr: np.ndarray
    camera_ids: tuple[int, ...]
    table_geom_id: int
    empty: ObjectBody
    filled: FilledObject
    image_size_px: tuple[int, int]

    @property
    def model(self) -> mujoco.MjModel:
        return self.scene.model


def _add_table_and_cameras(spec: mujoco.MjSpec, image_size_px: tuple[int, int]) -> None:
    hx, hy, hz = TABLE_HALF_SIZE_M
    spec.worldbody.add_geom(
        name=TABLE_GEOM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[hx, hy, hz],
        pos=[0.0, 0.0, -hz],
        rgba=list(TABLE_RGBA),
        group=0,
    )
    spec.worldbody.add_light(
        name="overhead", pos=[0.2, 0.3, 1.2], dir=[-0.15, -0.25, -1.0], diffuse=[0.7, 0.7, 0.7]
    )
    for view in VIEWS:
        position = np.asarray(CAMERA_POSITIONS_M[view])
        spec.worldbody.add_camera(
            name=view,
            pos=position.tolist(),
            quat=look_at_quat(position, np.asarray(CAMERA_TARGET_M)).tolist(),
            fovy=CAMERA_FOVY_DEG,
        )
    width_px, height_px = image_size_px
    spec.visual.global_.offwidth = max(int(width_px), 64)
    spec.visual.global_.offheight = max(int(height_px), 64)
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    spec.visual.headlight.diffuse = [0.4, 0.4, 0.4]
    spec.visual.map.znear = 0.01
    spec.visual.map.zfar = 4.0


def build_tactile_scene(
    hand: HandSpec,
    object_spec: mujoco.MjSpec,
    fill: Fill,
    params: SimParams,
    image_size_px: tuple[int, int],
    empty_mass_kg: float | None = None,
) -> TactileScene:
    """Compile the hand with taxels, the object with ``fill``, the table and the cameras.

    ``empty_mass_kg`` replaces the object's own mass (its inertia scaled alike).
    """
    if object_spec.body(OBJECT_BODY) is not None and object_spec.body(OBJECT_BODY).bodies:
        raise ValueError(f"body {OBJECT_BODY!r} must be one rigid body: the fill is its inertia")
    empty = object_body(object_spec)
    if empty_mass_kg is not None:
        empty = empty.with_mass(empty_mass_kg)
    filled = filled_object(empty, fill)
    spec = hand_object_spec(hand, _with_inertia(object_spec, filled))
    layout = add_taxels(spec, hand)
    _add_table_and_cameras(spec, image_size_px)
    scene = compile_scene(hand, spec, params)
    model = scene.model
    object_geoms = scene.object_geom_ids
    model.geom_rgba[object_geoms] = OBJECT_RGBA
    visual = (model.geom_bodyid == scene.object_body_id) & (model.geom_group == 2)
    model.geom_rgba[visual] = OBJECT_RGBA
    touch_adr = np.array(
        [model.sensor_adr[model.sensor(taxel_sensor_name(n)).id] for n in layout.names],
        dtype=np.intp,
    )
    return TactileScene(
        scene=scene,
        layout=layout,
        touch_adr=touch_adr,
        camera_ids=tuple(model.camera(v).id for v in VIEWS),
        table_geom_id=model.geom(TABLE_GEOM).id,
        empty=empty,
        filled=filled,
        image_size_px=(int(image_size_px[0]), int(image_size_px[1])),
    )
