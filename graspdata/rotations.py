"""Rotations, one module for all: quaternions w-x-y-z (MuJoCo's order) and matrices.

Two families, each with one implementation:

- batched numpy (``quaternion_multiply``, ``quaternion_matrices``), for arrays of
  grasps: what the stream's augmentation and the HDF5 export use; no MuJoCo;
- single rotations through MuJoCo's own ``mju_*`` routines (``rotate``,
  ``multiply``, ``inverse``, ``matrix_to_quat``, ``quat_to_matrix``,
  ``axis_angle_quat``, ``axis_angle_matrix``, ``frame_quat``), for the sampler, the
  trial and the scenes, so that what they compute is bit for bit what the simulator
  computes. MuJoCo is imported on first use, so importing this module stays light.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def quaternion_multiply(left_wxyz: ArrayLike, right_wxyz: ArrayLike) -> np.ndarray:
    """Hamilton product ``left ⊗ right`` row by row (the rotation ``right`` then ``left``)."""
    w1, x1, y1, z1 = np.moveaxis(np.asarray(left_wxyz, dtype=np.float64), -1, 0)
    w2, x2, y2, z2 = np.moveaxis(np.asarray(right_wxyz, dtype=np.float64), -1, 0)
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def quaternion_matrices(quaternions_wxyz: ArrayLike) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    w, x, y, z = np.moveaxis(np.asarray(quaternions_wxyz, dtype=np.float64), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def rotate(quat_wxyz: ArrayLike, vector: ArrayLike) -> np.ndarray:
    """``vector`` rotated by the unit quaternion (``mju_rotVecQuat``)."""
    import mujoco

    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vector, dtype=float), np.asarray(quat_wxyz, dtype=float))
    return out


def multiply(left_wxyz: ArrayLike, right_wxyz: ArrayLike, normalize: bool = False) -> np.ndarray:
    """``left ⊗ right`` (``mju_mulQuat``); ``normalize`` renormalises the product."""
    import mujoco

    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(left_wxyz, dtype=float), np.asarray(right_wxyz, dtype=float))
    if normalize:
        mujoco.mju_normalize4(out)
    return out


def inverse(quat_wxyz: ArrayLike) -> np.ndarray:
    """The conjugate of a unit quaternion: its inverse rotation (``mju_negQuat``)."""
    import mujoco

    out = np.zeros(4)
    mujoco.mju_negQuat(out, np.asarray(quat_wxyz, dtype=float))
    return out


def quat_to_matrix(quat_wxyz: ArrayLike) -> np.ndarray:
    """The 3x3 rotation matrix of a unit quaternion (``mju_quat2Mat``)."""
    import mujoco

    matrix = np.zeros(9)
    mujoco.mju_quat2Mat(matrix, np.asarray(quat_wxyz, dtype=float))
    return matrix.reshape(3, 3)


def matrix_to_quat(matrix: ArrayLike, positive_w: bool = False) -> np.ndarray:
    """The unit quaternion of a rotation matrix (``mju_mat2Quat``).

    ``positive_w`` picks, of the two equal quaternions ``q`` and ``-q``, the one with
    ``w >= 0`` (a canonical form for stored grasps).
    """
    import mujoco

    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(matrix, dtype=float).reshape(9))
    return -quat if positive_w and quat[0] < 0 else quat


def axis_angle_quat(axis: ArrayLike, angle_rad: float) -> np.ndarray:
    """The quaternion of a rotation by ``angle_rad`` about the unit ``axis``."""
    import mujoco

    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.asarray(axis, dtype=np.float64), angle_rad)
    return quat


def axis_angle_matrix(axis: ArrayLike, angle_rad: float) -> np.ndarray:
    """The rotation matrix of a rotation by ``angle_rad`` about the unit ``axis``."""
    return quat_to_matrix(axis_angle_quat(axis, angle_rad))


def frame_quat(x_axis: ArrayLike, y_axis: ArrayLike, z_axis: ArrayLike) -> np.ndarray:
    """The quaternion of the frame whose columns are the given orthonormal axes."""
    return matrix_to_quat(np.column_stack([x_axis, y_axis, z_axis]))


# --- scipy's arithmetic ----------------------------------------------------------------
# The Cornell scenes and the tactile slip measure were built with scipy's rotation
# arithmetic, and their published bytes depend on its rounding and on its random draw;
# they compute here, through these functions, so that no other module handles rotations.


def random_quaternion(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation (w-x-y-z), drawn from ``rng`` as scipy draws it."""
    from scipy.spatial.transform import Rotation

    return Rotation.random(random_state=rng).as_quat(scalar_first=True)


def yaw_quaternion(yaw_rad: float, quat_wxyz: ArrayLike) -> np.ndarray:
    """The rotation ``quat_wxyz`` followed by a turn of ``yaw_rad`` about world z."""
    from scipy.spatial.transform import Rotation

    turned = Rotation.from_euler("z", yaw_rad) * Rotation.from_quat(quat_wxyz, scalar_first=True)
    return turned.as_quat(scalar_first=True)


def pose_matrix(quat_wxyz: ArrayLike) -> np.ndarray:
    """The 3x3 rotation matrix of a unit quaternion, with scipy's arithmetic."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(quat_wxyz, scalar_first=True).as_matrix()


def motion_in_frame(
    frame_wxyz: np.ndarray, body_wxyz: np.ndarray, offset_m: np.ndarray, reference: int
) -> tuple[np.ndarray, np.ndarray]:
    """Per sample: how far (m) and by what angle (rad) a body moved in a moving frame.

    ``offset_m`` is the body's position minus the frame's, in the world; the pose of the
    body in the frame at each sample is compared with the one at sample ``reference``.
    """
    from scipy.spatial.transform import Rotation

    frame = Rotation.from_quat(frame_wxyz, scalar_first=True)
    body = Rotation.from_quat(body_wxyz, scalar_first=True)
    position = frame.inv().apply(offset_m)
    rotation = frame.inv() * body
    distance = np.linalg.norm(position - position[reference], axis=1)
    return distance, (rotation[reference].inv() * rotation).magnitude()
