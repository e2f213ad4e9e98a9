"""One object on a table under the synthetic Cornell camera: settle it, render RGB-D.

The object's own MJCF (``object.xml``: convex hulls in geom group 3 that collide,
the watertight visual mesh in group 2 that does not) is loaded as an ``MjSpec`` and
given a table, a light and the camera of :mod:`graspdata.cornell.camera`. Physics
decides the resting pose; rendering draws groups 0 (table) and 2 (the visual mesh),
never the hulls, so the picture and the depth show the same mesh the grasps are
computed on.

Settling: the object starts in a seeded uniformly random orientation with its
centre of mass its bounding radius plus ``DROP_CLEARANCE_M`` above the table (so no
orientation starts inside it) and falls (dt 0.002 s, elliptic
cones, condim 6 so rolling friction stops balls and cans). It counts as settled
once every velocity component stays below ``SETTLED_SPEED`` for ``SETTLED_CHECKS``
checks ``CHECK_STEPS`` steps apart, at most ``MAX_SETTLE_S``. Then it is turned by a
seeded yaw about the vertical and its centre of mass moved to a seeded offset of at
most ``MAX_PLACEMENT_OFFSET_M`` from the optical axis: both keep the resting contact
with a flat table exactly, so the pose stays physical while every yaw and position
is equally likely (a drop alone favours a few).
"""

from __future__ import annotations

import colorsys
import zlib
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import trimesh

from graspdata.closing import Closing
from graspdata.cornell.camera import Camera
from graspdata.objects.mjcf import OBJECT_BODY, VISUAL_MESH, load_object_spec
from graspdata.rendering import offscreen_renderer
from graspdata.rotations import pose_matrix, random_quaternion, yaw_quaternion

TABLE_GROUP = 0
VISUAL_GROUP = 2
CAMERA_NAME = "cornell_camera"
VISUAL_GEOM = "object_visual"
TABLE_HALF_SIZE_M = (0.6, 0.45, 0.02)  # covers the whole view at 0.65 m (0.67 x 0.51 m)
TABLE_FRICTION = (0.8, 0.02, 0.002)  # slide, torsion, rolling (m)
TIMESTEP_S = 0.002
DROP_CLEARANCE_M = 0.005
SETTLED_SPEED = 0.01  # m/s and rad/s
SETTLED_CHECKS = 3
CHECK_STEPS = 25
MAX_SETTLE_S = 4.0
MAX_PLACEMENT_OFFSET_M = 0.03
NEAR_CLIP_M = 0.05
FAR_CLIP_M = 5.0  # depth at the far clip means "no surface": an invalid pixel
SHADOW_MAP_PX = 4096

# Plausible table tops: white laminate, light wood, pale grey (linear RGB 0..1).
TABLE_COLOURS = ((0.82, 0.82, 0.80), (0.78, 0.66, 0.50), (0.70, 0.73, 0.76))
# The YCB archetypes' dominant colours; other families get a hue from their name.
FAMILY_COLOURS = {
    "cracker_box": (0.78, 0.16, 0.12),
    "tomato_soup_can": (0.74, 0.12, 0.10),
    "mug": (0.68, 0.10, 0.10),
    "tennis_ball": (0.80, 0.90, 0.22),
    "mustard_bottle": (0.95, 0.78, 0.10),
    "bowl": (0.76, 0.14, 0.12),
    "banana": (0.95, 0.84, 0.30),
    "hammer": (0.50, 0.38, 0.25),
    "wood_block": (0.80, 0.64, 0.40),
    "cup": (0.28, 0.52, 0.85),
    "phillips_screwdriver": (0.85, 0.22, 0.15),
    "apple": (0.72, 0.10, 0.10),
    "master_chef_can": (0.15, 0.30, 0.60),
    "sugar_box": (0.95, 0.88, 0.45),
    "golf_ball": (0.95, 0.95, 0.93),
    "bleach_cleanser": (0.93, 0.93, 0.90),
    "large_marker": (0.12, 0.12, 0.14),
    "potted_meat_can": (0.25, 0.35, 0.70),
    "foam_brick": (0.85, 0.25, 0.20),
    "mini_soccer_ball": (0.93, 0.93, 0.93),
}
COLOUR_JITTER = 0.04
HEADLIGHT_DIFFUSE = 0.25


@dataclass(frozen=True)
class Appearance:
    """Colours and lighting of one capture session (one object's images)."""

    table_rgb: tuple[float, float, float]
    object_rgb: tuple[float, float, float]
    light_position_m: tuple[float, float, float]
    light_diffuse: float
    ambient: float


@dataclass(frozen=True)
class RestingPose:
    """Where the object lies: centre of mass (world, m) and orientation (w, x, y, z)."""

    position_m: tuple[float, float, float]
    quaternion_wxyz: tuple[float, float, float, float]
    settle_time_s: float
    settled: bool

    def transform(self) -> np.ndarray:
        """4x4 homogeneous transform object frame -> world."""
        matrix = np.eye(4)
        matrix[:3, :3] = pose_matrix(self.quaternion_wxyz)
        matrix[:3, 3] = self.position_m
        return matrix


def family_colour(family: str) -> tuple[float, float, float]:
    """The family's colour: the YCB-like table above, else a hue from its name's crc32."""
    if family in FAMILY_COLOURS:
        return FAMILY_COLOURS[family]
    hue = (zlib.crc32(family.encode()) % 360) / 360.0
    return colorsys.hsv_to_rgb(hue, 0.55, 0.80)


def session_appearance(family: str, rng: np.random.Generator) -> Appearance:
    """A seeded table colour, object colour (its family's, jittered) and light."""
    table = np.array(TABLE_COLOURS[int(rng.integers(len(TABLE_COLOURS)))])
    table = np.clip(table + rng.uniform(-COLOUR_JITTER, COLOUR_JITTER, 3), 0.0, 1.0)
    colour = np.array(family_colour(family))
    colour = np.clip(colour + rng.uniform(-COLOUR_JITTER, COLOUR_JITTER, 3), 0.0, 1.0)
    light = (float(rng.uniform(-0.4, 0.4)), float(rng.uniform(-0.4, 0.4)), 1.5)
    return Appearance(
        table_rgb=tuple(float(c) for c in table),
        object_rgb=tuple(float(c) for c in colour),
        light_position_m=light,
        light_diffuse=float(rng.uniform(0.45, 0.65)),
        ambient=float(rng.uniform(0.2, 0.3)),
    )


def load_visual_mesh(object_dir: Path) -> trimesh.Trimesh:
    """The object's watertight visual mesh in its own frame (the MJCF body frame)."""
    return trimesh.load(Path(object_dir) / VISUAL_MESH, force="mesh")


def table_scene_spec(object_dir: Path, camera: Camera, appearance: Appearance) -> mujoco.MjSpec:
    """The object's MJCF plus table (top at z = 0), light and the camera."""
    spec = load_object_spec(object_dir)
    spec.option.timestep = TIMESTEP_S
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.visual.global_.offwidth = camera.width_px
    spec.visual.global_.offheight = camera.height_px
    spec.visual.quality.shadowsize = SHADOW_MAP_PX
    spec.stat.extent = 1.0  # clip planes below are then in metres
    spec.visual.map.znear = NEAR_CLIP_M
    spec.visual.map.zfar = FAR_CLIP_M
    spec.visual.headlight.ambient = [appearance.ambient] * 3
    spec.visual.headlight.diffuse = [HEADLIGHT_DIFFUSE] * 3  # lifts shadows off black
    spec.visual.headlight.specular = [0.0] * 3
    _add_table(spec, appearance)
    _add_light(spec, appearance)
    spec.worldbody.add_camera(
        name=CAMERA_NAME, pos=camera.position_world.tolist(), fovy=camera.fovy_deg
    )
    object_material = spec.add_material(
        name="object_paint", rgba=[*appearance.object_rgb, 1.0], specular=0.3, shininess=0.4
    )
    spec.geom(VISUAL_GEOM).material = object_material.name
    return spec


def _add_table(spec: mujoco.MjSpec, appearance: Appearance) -> None:
    base = np.array(appearance.table_rgb)
    spec.add_texture(
        name="table_grain",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT,
        mark=mujoco.mjtMark.mjMARK_RANDOM,
        random=0.25,
        rgb1=base.tolist(),
        rgb2=base.tolist(),
        markrgb=(base * 0.93).tolist(),
        width=512,
        height=512,
    )
    material = spec.add_material(name="table_top", specular=0.15, shininess=0.2)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "table_grain"
    material.texrepeat = [2.0, 2.0]
    half = TABLE_HALF_SIZE_M
    spec.worldbody.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(half),
        pos=[0.0, 0.0, -half[2]],
        group=TABLE_GROUP,
        condim=6,
        friction=list(TABLE_FRICTION),
        material=material.name,
    )


def _add_light(spec: mujoco.MjSpec, appearance: Appearance) -> None:
    position = np.array(appearance.light_position_m)
    spec.worldbody.add_light(
        name="session_light",
        type=mujoco.mjtLightType.mjLIGHT_SPOT,
        pos=position.tolist(),
        dir=(-position / np.linalg.norm(position)).tolist(),
        diffuse=[appearance.light_diffuse] * 3,
        specular=[0.25] * 3,
        cutoff=60.0,
        exponent=2.0,
        castshadow=True,
    )


class TableScene(Closing):
    """A compiled table scene for one object with its renderer; reuse it for all poses."""

    def __init__(self, object_dir: Path, camera: Camera, appearance: Appearance) -> None:
        self.camera = camera
        self.mesh = load_visual_mesh(object_dir)
        self.model = table_scene_spec(object_dir, camera, appearance).compile()
        self.data = mujoco.MjData(self.model)
        self._free_joint = self.model.body(OBJECT_BODY).jntadr[0]
        self._qpos = self.model.jnt_qposadr[self._free_joint]
        self._bounding_radius_m = float(np.linalg.norm(self.mesh.vertices, axis=1).max())
        self.renderer = offscreen_renderer(self.model, camera.height_px, camera.width_px)

    def close(self) -> None:
        """Release the renderer's GL context."""
        self.renderer.close()

    # --- physics ---------------------------------------------------------------------

    def rest(self, rng: np.random.Generator) -> RestingPose:
        """Drop the object in a seeded orientation, let it settle, then yaw and place it."""
        pose = self._drop(random_quaternion(rng))
        yaw_rad = float(rng.uniform(0.0, 2 * np.pi))
        qw, qx, qy, qz = yaw_quaternion(yaw_rad, pose.quaternion_wxyz)
        offset = rng.uniform(-MAX_PLACEMENT_OFFSET_M, MAX_PLACEMENT_OFFSET_M, 2)
        placed = RestingPose(
            position_m=(float(offset[0]), float(offset[1]), pose.position_m[2]),
            quaternion_wxyz=(float(qw), float(qx), float(qy), float(qz)),
            settle_time_s=pose.settle_time_s,
            settled=pose.settled,
        )
        self.set_pose(placed)
        return placed

    def _drop(self, orientation_wxyz: np.ndarray) -> RestingPose:
        mujoco.mj_resetData(self.model, self.data)
        w, x, y, z = orientation_wxyz
        start = self._qpos
        self.data.qpos[start : start + 3] = [0.0, 0.0, self._bounding_radius_m + DROP_CLEARANCE_M]
        self.data.qpos[start + 3 : start + 7] = [w, x, y, z]
        calm, settled = 0, False
        max_steps = int(round(MAX_SETTLE_S / TIMESTEP_S))
        steps = 0
        while steps < max_steps:
            mujoco.mj_step(self.model, self.data, nstep=CHECK_STEPS)
            steps += CHECK_STEPS
            calm = calm + 1 if np.abs(self.data.qvel).max() < SETTLED_SPEED else 0
            if calm >= SETTLED_CHECKS:
                settled = True
                break
        qpos = self.data.qpos[start : start + 7]
        return RestingPose(
            position_m=tuple(float(v) for v in qpos[:3]),
            quaternion_wxyz=tuple(float(v) for v in qpos[3:7] / np.linalg.norm(qpos[3:7])),
            settle_time_s=steps * TIMESTEP_S,
            settled=settled,
        )

    def set_pose(self, pose: RestingPose) -> None:
        """Put the object at ``pose`` at rest and update positions for rendering."""
        start = self._qpos
        self.data.qpos[start : start + 3] = pose.position_m
        self.data.qpos[start + 3 : start + 7] = pose.quaternion_wxyz
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def mesh_in_world(self, pose: RestingPose) -> trimesh.Trimesh:
        """The visual mesh moved to ``pose``: the geometry the grasps are found on."""
        mesh = self.mesh.copy()
        mesh.apply_transform(pose.transform())
        return mesh

    # --- rendering -------------------------------------------------------------------

    def _options(self, with_object: bool) -> mujoco.MjvOption:
        option = mujoco.MjvOption()
        option.geomgroup[:] = 0
        option.geomgroup[TABLE_GROUP] = 1
        option.geomgroup[VISUAL_GROUP] = int(with_object)
        return option

    def render_rgb(self, with_object: bool = True) -> np.ndarray:
        """``(rows, cols, 3)`` uint8 colour image of the current state."""
        self.renderer.update_scene(self.data, CAMERA_NAME, self._options(with_object))
        return self.renderer.render().copy()

    def render_depth(self) -> np.ndarray:
        """``(rows, cols)`` float64 z-depth in metres; NaN where no surface is in view."""
        self.renderer.enable_depth_rendering()
        try:
            self.renderer.update_scene(self.data, CAMERA_NAME, self._options(True))
            depth = self.renderer.render().astype(np.float64)
        finally:
            self.renderer.disable_depth_rendering()
        depth[(depth <= 0.0) | (depth >= FAR_CLIP_M * (1 - 1e-6))] = np.nan
        return depth
