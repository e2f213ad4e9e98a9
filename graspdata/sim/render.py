"""Pictures of a grasp for a person to look at: the hand's visual model posed on the object.

A label is only as trustworthy as the grasp behind it, and a number (drift,
contacts, penetration) does not show a thumb through a mug's wall or a pinch on a
corner. This renders the hand (its visual geoms) at a wrist pose and joint
configuration given in the object frame, around the object's visual mesh, offscreen.

The views are set in the hand's frame, not the object's, so every picture reads the
same way whatever the object mesh's orientation: the palm is at the top (gravity in
the trial pulls the object away from the palm, i.e. down the picture), and the views
look across the palm (finger curl in profile), from the fingertips towards the wrist
(the wrap around the object's cross-section), and obliquely.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from graspdata.hands.assembly import OBJECT_BODY, OBJECT_PREFIX, hand_object_spec, subtree_geoms
from graspdata.hands.spec import HandSpec
from graspdata.objects.mjcf import load_object_spec
from graspdata.rendering import offscreen_renderer

# Geom groups shown: 0-2 (visual models, and test primitives that only have group 0).
# Group 3 holds collision geoms (hand capsules, object hulls), hidden.
SHOWN_GEOM_GROUPS = (0, 1, 2)
OBJECT_RGBA = (0.93, 0.55, 0.18, 1.0)
DEFAULT_SIZE_PX = (960, 320)
_FOVY_DEG = 40.0
_MARGIN = 1.08  # the scene's bounding sphere fills 1/_MARGIN of the narrower field of view


@dataclass(frozen=True, eq=False)
class GraspViews:
    """A rendered grasp: the RGB picture and, per pixel, which geom it shows.

    All arrays are (height, width[, 3]) of the whole picture, the views side by side;
    ``geom_ids`` is -1 on the background and indexes ``geom_names`` elsewhere.
    """

    rgb: np.ndarray
    geom_ids: np.ndarray
    hand_mask: np.ndarray
    object_mask: np.ndarray
    geom_names: tuple[str, ...]
    n_views: int


def render_grasp_png(
    hand: HandSpec,
    obj: Path | mujoco.MjSpec,
    wrist_translation_m: tuple[float, ...] | np.ndarray,
    wrist_quaternion_wxyz: tuple[float, ...] | np.ndarray,
    joint_angles_rad: tuple[float, ...] | np.ndarray,
    png_path: Path,
    size_px: tuple[int, int] = DEFAULT_SIZE_PX,
) -> Path:
    """Write a PNG of ``size_px`` (width, height): three views of the grasp side by side.

    ``obj`` is an object folder (its ``object.xml``) or an object ``MjSpec``; the wrist
    pose is in the object frame and ``joint_angles_rad`` is the full θ in the hand's order.
    """
    views = render_grasp_views(
        hand, obj, wrist_translation_m, wrist_quaternion_wxyz, joint_angles_rad, size_px
    )
    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(views.rgb).save(png_path)
    return png_path


def render_grasp_views(
    hand: HandSpec,
    obj: Path | mujoco.MjSpec,
    wrist_translation_m: tuple[float, ...] | np.ndarray,
    wrist_quaternion_wxyz: tuple[float, ...] | np.ndarray,
    joint_angles_rad: tuple[float, ...] | np.ndarray,
    size_px: tuple[int, int] = DEFAULT_SIZE_PX,
    n_views: int = 3,
) -> GraspViews:
    """Render the grasp's views (RGB) and segment them into hand and object pixels."""
    width_px, height_px = size_px
    if not 1 <= n_views <= 3 or width_px < n_views or height_px < 1:
        raise ValueError(f"need 1-3 views and at least one pixel per view, got {size_px}")
    view_widths = _split(width_px, n_views)
    model, data = _posed_scene(
        hand, obj, wrist_translation_m, wrist_quaternion_wxyz, joint_angles_rad, size_px
    )
    hand_geoms, object_geoms = _shown_geoms(model, hand)
    centre_m, radius_m = _bounding_sphere(data, model, np.concatenate([hand_geoms, object_geoms]))
    wrist_rot = data.xmat[model.body(hand.root_body).id].reshape(3, 3)
    rgb_views, id_views = [], []
    for index, view_width_px in enumerate(view_widths):
        camera_id = model.camera(_camera_name(index)).id
        model.cam_pos[camera_id], model.cam_quat[camera_id] = _camera_pose(
            hand, wrist_rot, index, centre_m, radius_m, view_width_px / height_px
        )
        mujoco.mj_camlight(model, data)
        rgb, segment = _render(model, data, camera_id, view_width_px, height_px)
        is_geom = segment[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
        rgb_views.append(rgb)
        id_views.append(np.where(is_geom, segment[..., 0], -1))
    geom_ids = np.concatenate(id_views, axis=1)
    return GraspViews(
        rgb=np.concatenate(rgb_views, axis=1),
        geom_ids=geom_ids,
        hand_mask=np.isin(geom_ids, hand_geoms),
        object_mask=np.isin(geom_ids, object_geoms),
        geom_names=tuple(model.geom(i).name for i in range(model.ngeom)),
        n_views=n_views,
    )


def _split(total_px: int, parts: int) -> list[int]:
    """``parts`` widths summing to ``total_px`` (the first ones one pixel wider if needed)."""
    base, extra = divmod(total_px, parts)
    return [base + (1 if i < extra else 0) for i in range(parts)]


def _posed_scene(
    hand: HandSpec,
    obj: Path | mujoco.MjSpec,
    wrist_translation_m: tuple[float, ...] | np.ndarray,
    wrist_quaternion_wxyz: tuple[float, ...] | np.ndarray,
    joint_angles_rad: tuple[float, ...] | np.ndarray,
    size_px: tuple[int, int],
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Hand + object (object frame = world) with the hand at the grasp; kinematics only."""
    object_spec = obj if isinstance(obj, mujoco.MjSpec) else load_object_spec(Path(obj))
    spec = hand_object_spec(hand, object_spec)
    spec.visual.global_.offwidth = max(int(size_px[0]), 64)
    spec.visual.global_.offheight = max(int(size_px[1]), 64)
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]
    spec.visual.headlight.specular = [0.1, 0.1, 0.1]
    spec.add_texture(
        name="graspdata_sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.92, 0.93, 0.95],
        rgb2=[0.92, 0.93, 0.95],
        width=64,
        height=64,
    )
    for index in range(3):
        spec.worldbody.add_camera(name=_camera_name(index), fovy=_FOVY_DEG)
    model = spec.compile()
    theta = np.asarray(joint_angles_rad, dtype=float)
    if theta.shape != (hand.n_joints,):
        raise ValueError(f"θ must have {hand.n_joints} entries, got {theta.shape}")
    data = mujoco.MjData(model)
    root = model.joint(hand.root_joint)
    adr = int(root.qposadr[0])
    data.qpos[adr : adr + 3] = np.asarray(wrist_translation_m, dtype=float)
    quat = np.asarray(wrist_quaternion_wxyz, dtype=float)
    data.qpos[adr + 3 : adr + 7] = quat / np.linalg.norm(quat)
    data.qpos[[int(model.joint(n).qposadr[0]) for n in hand.joint_names]] = theta
    object_joint = int(model.body_jntadr[model.body(OBJECT_PREFIX + OBJECT_BODY).id])
    object_adr = int(model.jnt_qposadr[object_joint])
    data.qpos[object_adr : object_adr + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    mujoco.mj_kinematics(model, data)
    _colour_object(model)
    return model, data


def _camera_name(index: int) -> str:
    return f"graspdata_view_{index}"


def _object_geom_mask(model: mujoco.MjModel) -> np.ndarray:
    object_body = model.body(OBJECT_PREFIX + OBJECT_BODY).id
    return subtree_geoms(model, object_body)


def _colour_object(model: mujoco.MjModel) -> None:
    """One warm colour for the object, so it stands apart from the grey hand."""
    model.geom_rgba[_object_geom_mask(model)] = OBJECT_RGBA
    model.geom_matid[_object_geom_mask(model)] = -1


def _shown_geoms(model: mujoco.MjModel, hand: HandSpec) -> tuple[np.ndarray, np.ndarray]:
    """Ids of the hand's and the object's geoms in the shown groups."""
    shown = np.isin(model.geom_group, SHOWN_GEOM_GROUPS)
    hand_body = model.body(hand.root_body).id
    is_hand = subtree_geoms(model, hand_body)
    return np.flatnonzero(shown & is_hand), np.flatnonzero(shown & _object_geom_mask(model))


def _bounding_sphere(
    data: mujoco.MjData, model: mujoco.MjModel, geom_ids: np.ndarray
) -> tuple[np.ndarray, float]:
    """Centre and radius (m) of a sphere holding every geom's bounding sphere."""
    centres = data.geom_xpos[geom_ids]
    radii = model.geom_rbound[geom_ids]
    low, high = (centres - radii[:, None]).min(axis=0), (centres + radii[:, None]).max(axis=0)
    centre = 0.5 * (low + high)
    radius = float(np.max(np.linalg.norm(centres - centre, axis=1) + radii))
    return centre, radius


def _view_direction(hand: HandSpec, wrist_rot: np.ndarray, index: int) -> np.ndarray:
    """World direction the camera of view ``index`` looks along.

    0: across the palm (along approach × reference), 1: from beyond the fingertips
    towards the wrist (−reference), 2: oblique, a little from the palm's side.
    """
    approach = wrist_rot @ np.asarray(hand.approach_axis)
    reference = wrist_rot @ np.asarray(hand.reference_axis)
    across = np.cross(approach, reference)
    direction = (across, -reference, across - reference + 0.6 * approach)[index]
    return direction / np.linalg.norm(direction)


def _camera_pose(
    hand: HandSpec,
    wrist_rot: np.ndarray,
    index: int,
    centre_m: np.ndarray,
    radius_m: float,
    aspect: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(position m, w-x-y-z quaternion) of view ``index``; the palm normal points down the image.

    The distance fits the scene's bounding sphere into the narrower of the two fields of view.
    """
    look = _view_direction(hand, wrist_rot, index)
    approach = wrist_rot @ np.asarray(hand.approach_axis)
    up = -approach - np.dot(-approach, look) * look
    up /= np.linalg.norm(up)
    half_vertical = np.deg2rad(_FOVY_DEG) / 2.0
    half_narrowest = min(half_vertical, np.arctan(np.tan(half_vertical) * aspect))
    distance_m = _MARGIN * radius_m / np.sin(half_narrowest)
    # MuJoCo cameras look along their -z axis with +y up.
    frame = np.column_stack([np.cross(up, -look), up, -look])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(frame).reshape(9))
    return centre_m - distance_m * look, quat


def _render(
    model: mujoco.MjModel, data: mujoco.MjData, camera_id: int, width_px: int, height_px: int
) -> tuple[np.ndarray, np.ndarray]:
    """RGB (uint8) and segmentation (geom id, object type) of one view."""
    option = mujoco.MjvOption()
    option.geomgroup[:] = 0
    option.geomgroup[list(SHOWN_GEOM_GROUPS)] = 1
    option.sitegroup[:] = 0
    with offscreen_renderer(model, height_px, width_px) as renderer:
        renderer.update_scene(data, camera=camera_id, scene_option=option)
        rgb = renderer.render().copy()
        renderer.enable_segmentation_rendering()
        segment = renderer.render().copy()
    return rgb, segment
