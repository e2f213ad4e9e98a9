"""``HandSpec``: everything the pipeline may know about a hand, in one immutable object.

The rest of graspdata never hard-codes joint indices, limits or frames: it asks the
``HandSpec``. Each fact has one source. Names and their order (θ order, actuator
order, finger membership) come from the hand folder's ``hand.json``. Numbers (joint
limits, couplings, force limits, palm frame) are read from the compiled MJCF, so they
cannot drift apart from what MuJoCo simulates.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from graspdata.hand_folders import HandFolderError
from graspdata.hands.metadata import GraspRolesFile, HandMetadata, read_hand_file
from graspdata.rotations import quat_to_matrix

HAND_METADATA_FILE = "hand.json"
GRASP_ROLES_FILE = "grasp_roles.json"
PALM_NAME = "palm"
PRESHAPE_ROLES = ("spread", "proximal", "medial")


@dataclass(frozen=True)
class RoleJoint:
    """One joint a preshape role drives, as a fraction of the joint's range.

    A role fraction ``f`` (0 open … 1 closed, the convention of the preshape families)
    puts the joint at ``start + f * (end - start)`` of its ``[lower, upper]`` range, so
    a hand whose flexion runs towards the lower limit uses ``start=1, end=0``.
    """

    joint: str
    start: float
    end: float


@dataclass(frozen=True)
class GraspRoles:
    """How hand-independent preshape families map onto this hand's joints.

    ``thumb`` is the opposing digit; ``fingers`` the other digits in the order the
    families recruit them (the first one pinches with the thumb). ``joints`` maps each
    digit and role (``PRESHAPE_ROLES``) to the joints it drives; ``rest_fractions``
    holds every other actuated joint at a fixed fraction of its range.
    """

    thumb: str
    fingers: tuple[str, ...]
    joints: tuple[tuple[str, tuple[tuple[str, tuple[RoleJoint, ...]], ...]], ...]
    rest_fractions: tuple[tuple[str, float], ...]
    sha256: str

    def role_joints(self, finger: str, role: str) -> tuple[RoleJoint, ...]:
        """The joints ``role`` drives on ``finger`` (none if that digit lacks the role)."""
        return dict(dict(self.joints).get(finger, ())).get(role, ())


@dataclass(frozen=True)
class JointCoupling:
    """``follower = ratio * leader`` (rad), enforced in MuJoCo by a joint equality."""

    follower: str
    leader: str
    ratio: float


@dataclass(frozen=True)
class HandSpec:
    """A hand model and the conventions of its joint vector θ.

    Frames: ``palm_pos_m`` / ``palm_quat_wxyz`` place the palm frame in the root
    (wrist) body frame; its z axis is ``approach_axis`` (the palm normal, pointing
    from the palm towards a grasped object) and its x axis is ``reference_axis``
    (in the palm plane, towards the fingers). Angles in rad, torques in N·m.
    """

    name: str
    version: str
    mjcf_path: Path
    model_sha256: str
    finger_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    joint_lower_rad: tuple[float, ...]
    joint_upper_rad: tuple[float, ...]
    couplings: tuple[JointCoupling, ...]
    actuated_joint_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    actuator_force_limits_nm: tuple[float, ...]
    root_body: str
    root_joint: str
    wrist_mocap_body: str
    wrist_weld: str
    palm_pos_m: tuple[float, float, float]
    palm_quat_wxyz: tuple[float, float, float, float]
    approach_axis: tuple[float, float, float]
    reference_axis: tuple[float, float, float]
    finger_bodies: tuple[tuple[str, tuple[str, ...]], ...]
    fingertip_sites: tuple[str, ...]
    grasp_roles: GraspRoles | None = None
    folder: Path | None = None  # the hand folder; a release copies it whole

    def __post_init__(self) -> None:
        followers = {c.follower for c in self.couplings}
        actuated = set(self.actuated_joint_names)
        if followers & actuated:
            raise ValueError(
                f"{self.name}: coupled joints {sorted(followers & actuated)} are actuated"
            )
        if followers | actuated != set(self.joint_names):
            loose = set(self.joint_names) - followers - actuated
            raise ValueError(
                f"{self.name}: joints {sorted(loose)} are neither actuated nor coupled"
            )
        if len(self.actuator_names) != len(self.actuated_joint_names):
            raise ValueError(f"{self.name}: one actuator per actuated joint expected")
        if self.grasp_roles is not None:
            _check_roles(self, self.grasp_roles)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def n_actuated(self) -> int:
        return len(self.actuated_joint_names)

    def joint_index(self, joint_name: str) -> int:
        """Position of ``joint_name`` in θ."""
        try:
            return self.joint_names.index(joint_name)
        except ValueError:
            raise KeyError(f"{self.name} has no joint {joint_name!r}") from None

    @property
    def actuated_indices(self) -> np.ndarray:
        """θ indices of the actuated joints, in actuator order."""
        return np.array([self.joint_index(n) for n in self.actuated_joint_names], dtype=np.intp)

    @property
    def joint_limits_rad(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) over θ."""
        return np.array(self.joint_lower_rad), np.array(self.joint_upper_rad)

    def clip_to_limits(self, theta_rad: np.ndarray) -> np.ndarray:
        """θ clipped into the joint ranges (a copy)."""
        lower, upper = self.joint_limits_rad
        return np.clip(np.asarray(theta_rad, dtype=float), lower, upper)

    def enforce_coupling(self, theta_rad: np.ndarray) -> np.ndarray:
        """θ with every follower set from its leader (a copy).

        Starting a simulation from a θ that violates the couplings would make the
        equality constraints snap the fingers on the first step.
        """
        theta = np.array(theta_rad, dtype=float)
        for coupling in self.couplings:
            theta[self.joint_index(coupling.follower)] = (
                coupling.ratio * theta[self.joint_index(coupling.leader)]
            )
        return theta

    def actuated_to_full(self, q_actuated_rad: np.ndarray) -> np.ndarray:
        """The full θ (``n_joints``) from the actuated joints' values (``n_actuated``)."""
        q_actuated = np.asarray(q_actuated_rad, dtype=float)
        if q_actuated.shape != (self.n_actuated,):
            raise ValueError(f"expected {self.n_actuated} actuated values, got {q_actuated.shape}")
        theta = np.zeros(self.n_joints)
        theta[self.actuated_indices] = q_actuated
        return self.enforce_coupling(theta)

    def full_to_actuated(self, theta_rad: np.ndarray) -> np.ndarray:
        """The actuated joints' values, in actuator order, taken from a full θ."""
        theta = np.asarray(theta_rad, dtype=float)
        if theta.shape != (self.n_joints,):
            raise ValueError(f"expected θ of {self.n_joints} values, got {theta.shape}")
        return theta[self.actuated_indices]

    def require_grasp_roles(self) -> GraspRoles:
        """The hand's preshape roles; a hand folder without ``grasp_roles.json`` cannot be
        sampled (replay and evaluation do not need it)."""
        if self.grasp_roles is None:
            raise ValueError(f"hand {self.name!r} has no {GRASP_ROLES_FILE}: it cannot be sampled")
        return self.grasp_roles

    def rest_theta(self) -> np.ndarray:
        """θ with every joint at its lower limit, except the roles' fixed joints."""
        lower, upper = self.joint_limits_rad
        theta = np.array(lower, dtype=np.float64)
        for joint, fraction in self.require_grasp_roles().rest_fractions:
            index = self.joint_index(joint)
            theta[index] = lower[index] + fraction * (upper[index] - lower[index])
        return theta

    def set_role(self, theta_rad: np.ndarray, finger: str, role: str, fraction: float) -> None:
        """Put the joints ``role`` drives on ``finger`` at role fraction ``fraction`` (in place)."""
        lower, upper = self.joint_limits_rad
        for role_joint in self.require_grasp_roles().role_joints(finger, role):
            index = self.joint_index(role_joint.joint)
            joint_fraction = role_joint.start + fraction * (role_joint.end - role_joint.start)
            theta_rad[index] = lower[index] + joint_fraction * (upper[index] - lower[index])

    def finger_of_body(self, body_name: str) -> str:
        """Which finger a body belongs to; every other hand body counts as the palm."""
        for finger, bodies in self.finger_bodies:
            if body_name in bodies:
                return finger
        return PALM_NAME

    def load_mjspec(self) -> mujoco.MjSpec:
        """A fresh, editable ``MjSpec`` of the hand (each call parses the MJCF anew)."""
        return mujoco.MjSpec.from_file(str(self.mjcf_path))


def load_hand_spec(hand_dir: Path) -> HandSpec:
    """Build the ``HandSpec`` of the hand folder ``hand_dir`` (``hand.json`` + MJCF).

    Every name ``hand.json`` gives is looked up in the compiled MJCF first, so a folder
    that disagrees with itself is refused here, naming the file and the field, before
    any sampling or simulation starts.
    """
    folder = Path(hand_dir)
    metadata_path = folder / HAND_METADATA_FILE
    metadata, _ = read_hand_file(metadata_path, HandMetadata)
    mjcf_path = folder / metadata.mjcf
    try:
        model = mujoco.MjModel.from_xml_path(str(mjcf_path))
    except ValueError as error:  # MuJoCo's parse and compile errors name a line, not the file
        message = " ".join(str(error).split())
        raise HandFolderError(f"{mjcf_path}: MuJoCo cannot load it: {message}") from None
    _check_names(model, metadata, metadata_path)
    _check_assets_inside(mjcf_path, folder)
    joint_names = tuple(metadata.joint_names)
    actuator_names = tuple(metadata.actuator_names)
    palm_pos, palm_quat = _palm_frame(model, metadata.palm_site, metadata.root_body)
    palm_rotation = quat_to_matrix(palm_quat)
    return HandSpec(
        name=metadata.name,
        version=metadata.version,
        mjcf_path=mjcf_path,
        model_sha256=model_files_sha256(folder, metadata_path, mjcf_path),
        finger_names=tuple(metadata.fingers),
        joint_names=joint_names,
        joint_lower_rad=tuple(float(model.joint(n).range[0]) for n in joint_names),
        joint_upper_rad=tuple(float(model.joint(n).range[1]) for n in joint_names),
        couplings=_joint_couplings(model, joint_names),
        actuated_joint_names=tuple(_actuated_joint(model, n) for n in actuator_names),
        actuator_names=actuator_names,
        actuator_force_limits_nm=tuple(_force_limit(model, n) for n in actuator_names),
        root_body=metadata.root_body,
        root_joint=metadata.root_joint,
        wrist_mocap_body=metadata.wrist_mocap_body,
        wrist_weld=metadata.wrist_weld,
        palm_pos_m=palm_pos,
        palm_quat_wxyz=palm_quat,
        approach_axis=tuple(float(v) for v in palm_rotation[:, 2]),
        reference_axis=tuple(float(v) for v in palm_rotation[:, 0]),
        finger_bodies=tuple((f, tuple(b)) for f, b in metadata.finger_bodies.items()),
        fingertip_sites=tuple(metadata.fingertip_sites),
        grasp_roles=_load_grasp_roles(folder / GRASP_ROLES_FILE),
        folder=folder,
    )


def _load_grasp_roles(path: Path) -> GraspRoles | None:
    """``grasp_roles.json`` of a hand folder, or None where the folder has none."""
    if not path.is_file():
        return None
    data, raw = read_hand_file(path, GraspRolesFile)
    joints = tuple(
        (
            finger,
            tuple(
                (role, tuple(RoleJoint(j, s, e) for j, s, e in entries))
                for role, entries in roles.items()
            ),
        )
        for finger, roles in data.joints.items()
    )
    return GraspRoles(
        thumb=data.thumb,
        fingers=tuple(data.fingers),
        joints=joints,
        rest_fractions=tuple(data.rest_fractions.items()),
        sha256=hashlib.sha256(raw).hexdigest(),
    )


def _check_roles(hand: HandSpec, roles: GraspRoles) -> None:
    """Every actuated joint is set by exactly one role or rest fraction, by name."""
    digits = (roles.thumb, *roles.fingers)
    if sorted(digits) != sorted(hand.finger_names):
        raise ValueError(f"{hand.name}: {GRASP_ROLES_FILE} digits {digits} != {hand.finger_names}")
    driven = [
        role_joint.joint
        for _, finger_roles in roles.joints
        for _, role_joints in finger_roles
        for role_joint in role_joints
    ]
    for finger, finger_roles in roles.joints:
        unknown = {role for role, _ in finger_roles} - set(PRESHAPE_ROLES)
        if finger not in digits or unknown:
            raise ValueError(f"{hand.name}: {GRASP_ROLES_FILE} names {finger!r} roles {unknown}")
    idle = [
        digit for digit in digits if not any(roles.role_joints(digit, r) for r in PRESHAPE_ROLES)
    ]
    if idle:
        raise ValueError(
            f"{hand.name}: {GRASP_ROLES_FILE}: joints: digits {idle} drive no joint through a "
            "role, so no preshape family would move them"
        )
    names = driven + [joint for joint, _ in roles.rest_fractions]
    if sorted(names) != sorted(hand.actuated_joint_names):
        raise ValueError(
            f"{hand.name}: {GRASP_ROLES_FILE} must set each actuated joint once; "
            f"it sets {sorted(names)}"
        )


def _palm_frame(
    model: mujoco.MjModel, site_name: str, root_body: str
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    site = model.site(site_name)
    if int(site.bodyid[0]) != model.body(root_body).id:
        raise ValueError(f"palm site {site_name!r} must sit on the root body {root_body!r}")
    pos = tuple(float(v) for v in site.pos)
    quat = tuple(float(v) for v in site.quat)
    return pos, quat  # type: ignore[return-value]


def _joint_couplings(
    model: mujoco.MjModel, joint_names: tuple[str, ...]
) -> tuple[JointCoupling, ...]:
    """Linear joint equalities ``q1 = c1 * q2`` between hand joints."""
    couplings = []
    for eq_id in range(model.neq):
        if model.eq_type[eq_id] != mujoco.mjtEq.mjEQ_JOINT:
            continue
        follower = model.joint(int(model.eq_obj1id[eq_id])).name
        leader = model.joint(int(model.eq_obj2id[eq_id])).name
        offset, ratio, *higher = model.eq_data[eq_id, :5]
        if follower not in joint_names or leader not in joint_names:
            continue
        if offset != 0.0 or any(c != 0.0 for c in higher):
            raise ValueError(f"coupling {follower} <- {leader} is not linear through zero")
        couplings.append(JointCoupling(follower=follower, leader=leader, ratio=float(ratio)))
    return tuple(couplings)


def _actuated_joint(model: mujoco.MjModel, actuator_name: str) -> str:
    actuator = model.actuator(actuator_name)
    if actuator.trntype[0] != mujoco.mjtTrn.mjTRN_JOINT:
        raise ValueError(f"actuator {actuator_name!r} does not drive a joint directly")
    return model.joint(int(actuator.trnid[0])).name


def _force_limit(model: mujoco.MjModel, actuator_name: str) -> float:
    low, high = model.actuator(actuator_name).forcerange
    if low != -high or high <= 0.0:
        raise ValueError(f"actuator {actuator_name!r} needs a symmetric force range")
    return float(high)


# What ``hand.json`` names, by field: the MuJoCo object type each name must be.
_NAMED_OBJECTS = {
    "joint_names": mujoco.mjtObj.mjOBJ_JOINT,
    "actuator_names": mujoco.mjtObj.mjOBJ_ACTUATOR,
    "root_body": mujoco.mjtObj.mjOBJ_BODY,
    "root_joint": mujoco.mjtObj.mjOBJ_JOINT,
    "wrist_mocap_body": mujoco.mjtObj.mjOBJ_BODY,
    "wrist_weld": mujoco.mjtObj.mjOBJ_EQUALITY,
    "palm_site": mujoco.mjtObj.mjOBJ_SITE,
    "fingertip_sites": mujoco.mjtObj.mjOBJ_SITE,
}


_HINGE_OR_SLIDE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def _check_names(model: mujoco.MjModel, metadata: HandMetadata, path: Path) -> None:
    """Each name of ``hand.json`` exists in the model; θ holds every hinge; fingers collide."""
    mjcf = metadata.mjcf

    def refuse(field: str, problem: str) -> HandFolderError:
        return HandFolderError(f"{path}: {field}: {problem}")

    for field, kind in _NAMED_OBJECTS.items():
        value = getattr(metadata, field)
        for name in [value] if isinstance(value, str) else value:
            if mujoco.mj_name2id(model, kind, name) < 0:
                what = kind.name.removeprefix("mjOBJ_").lower()
                article = "an" if what[0] in "aeiou" else "a"
                raise refuse(field, f"{name!r} is not {article} {what} of {mjcf}")
    for finger, bodies in metadata.finger_bodies.items():
        for body in bodies:
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body) < 0:
                raise refuse(f"finger_bodies.{finger}", f"{body!r} is not a body of {mjcf}")
        if not any(_collides(model, model.body(body).id) for body in bodies):
            raise refuse(
                f"finger_bodies.{finger}",
                f"no geom of these bodies collides (contype/conaffinity 0 in {mjcf}): "
                "the finger could never touch an object",
            )
    root = model.body(metadata.root_body).id
    hinges = [
        model.joint(j).name
        for j in range(model.njnt)
        if int(model.jnt_type[j]) in _HINGE_OR_SLIDE
        and _descends_from(model, int(model.jnt_bodyid[j]), root)
    ]
    missing = [name for name in hinges if name not in metadata.joint_names]
    if missing:
        raise refuse(
            "joint_names",
            f"{mjcf} has joints {missing} that θ lacks: a grasp must set every joint of the "
            "hand to be re-simulated",
        )


def _collides(model: mujoco.MjModel, body_id: int) -> bool:
    start, count = int(model.body_geomadr[body_id]), int(model.body_geomnum[body_id])
    return any(
        model.geom_contype[g] or model.geom_conaffinity[g] for g in range(start, start + count)
    )


def _descends_from(model: mujoco.MjModel, body_id: int, ancestor_id: int) -> bool:
    while body_id > 0:
        if body_id == ancestor_id:
            return True
        body_id = int(model.body_parentid[body_id])
    return False


def model_input_files(mjcf_path: Path) -> list[Path]:
    """The files besides the MJCF that MuJoCo compiles the hand from, sorted.

    Files ``<include>`` names (recursively, relative to the main MJCF, as MuJoCo resolves
    them) and the meshes, textures (cube faces too), height fields and skins the model
    loads. Paths are normalised but links not followed, so a link inside the folder
    counts as inside. A model attached from another file (``<model file=...>``) is
    refused: its assets resolve against that file, which this does not follow.
    """
    import xml.etree.ElementTree as ElementTree

    base = mjcf_path.parent
    files: set[Path] = set()
    pending = [mjcf_path]
    while pending:
        root = ElementTree.parse(pending.pop()).getroot()
        for element in root.iter("model"):
            if element.get("file"):
                raise HandFolderError(
                    f"{mjcf_path}: <model file={element.get('file')!r}> attaches another "
                    "model file; a hand folder's MJCF must be one model (use <include>)"
                )
        for element in root.iter("include"):
            included = _normal(base / element.get("file", ""))
            if included not in files:
                files.add(included)
                pending.append(included)
    spec = mujoco.MjSpec.from_file(str(mjcf_path))
    for directory, items in (
        (spec.meshdir, spec.meshes),
        (spec.meshdir, spec.hfields),
        (spec.meshdir, spec.skins),
    ):
        files.update(_normal(base / directory / item.file) for item in items if item.file)
    for texture in spec.textures:
        names = [texture.file, *texture.cubefiles]
        files.update(_normal(base / spec.texturedir / name) for name in names if name)
    return sorted(files)


def _normal(path: Path) -> Path:
    """An absolute path with ``..`` folded but links kept (``os.path.normpath``)."""
    return Path(os.path.normpath(path.absolute()))


def _check_assets_inside(mjcf_path: Path, folder: Path) -> None:
    """Every file the model compiles from lies inside the hand folder.

    A release copies the folder; a file outside it would not travel with the grasps.
    """
    inside = _normal(folder)
    for path in model_input_files(mjcf_path):
        if not path.is_relative_to(inside):
            raise HandFolderError(
                f"{mjcf_path}: it loads {path}, outside the hand folder {folder}; a release "
                "copies only the folder"
            )


def model_files_sha256(folder: Path, metadata_path: Path, mjcf_path: Path) -> str:
    """The hand model's hash: ``hand.json``, the MJCF, then every file the MJCF loads.

    The loaded files (``model_input_files``: included MJCF, meshes, textures) follow in
    path order, each preceded by its path relative to the folder and its size. A model of
    the MJCF alone hashes as before they were counted.
    """
    digest = hashlib.sha256(metadata_path.read_bytes() + mjcf_path.read_bytes())
    inside = _normal(folder)
    for path in model_input_files(mjcf_path):
        content = path.read_bytes()
        digest.update(f"\0{path.relative_to(inside).as_posix()}\0{len(content)}\0".encode())
        digest.update(content)
    return digest.hexdigest()


def folder_files(folder: Path) -> list[Path]:
    """The files of a hand folder, sorted: no hidden files, no Python (a release copies
    those of them that :func:`shipped_hand_file` allows)."""
    files = []
    for path in sorted(Path(folder).rglob("*")):
        relative = path.relative_to(folder)
        hidden = any(part.startswith((".", "__")) for part in relative.parts)
        if path.is_file() and not hidden and path.suffix not in (".py", ".pyc"):
            files.append(path)
    return files


# What a release's hand folder may hold besides the files its MJCF loads: MJCF (XML), the
# JSON files, notes, and the mesh and texture types MuJoCo reads without a plugin (.mtl:
# an OBJ's material file, which travels beside it). Any other type a model loads (a skin,
# a height field, a decoder plugin's mesh) is allowed by being loaded.
HAND_FILE_SUFFIXES = frozenset(
    {".xml", ".mjcf", ".json", ".md", ".txt", ".stl", ".obj", ".msh", ".png", ".mtl"}
)
HAND_NOTICE_NAMES = frozenset({"LICENSE", "LICENCE", "COPYING", "NOTICE", "AUTHORS"})
HAND_FILES_RULE = (
    "a hand folder holds its MJCF, the files it loads, and files of type "
    + ", ".join(sorted(s.lstrip(".") for s in HAND_FILE_SUFFIXES))
    + " or named "
    + ", ".join(sorted(HAND_NOTICE_NAMES))
)


def hand_loaded_files(folder: Path, mjcf_path: Path) -> frozenset[str]:
    """The MJCF and every file it loads (``model_input_files``) inside ``folder``, as paths
    relative to it; an MJCF that does not parse gives itself only."""
    inside = _normal(folder)
    names = {_normal(mjcf_path)}
    try:
        names.update(model_input_files(mjcf_path))
    except Exception:  # noqa: BLE001 - a broken model is the hand checks' to name
        pass
    return frozenset(p.relative_to(inside).as_posix() for p in names if p.is_relative_to(inside))


def shipped_hand_file(relative: str, loaded: frozenset[str] = frozenset()) -> bool:
    """Whether a release's hand folder may hold the file at ``relative`` (a path in the
    folder), not hidden: one ``loaded`` names (``hand_loaded_files``), or one of a type of
    ``HAND_FILE_SUFFIXES`` or named as in ``HAND_NOTICE_NAMES`` (``LICENSE``)."""
    path = Path(relative)
    if any(part.startswith((".", "__")) for part in path.parts):
        return False  # never copied (folder_files)
    if relative in loaded:
        return True
    return path.suffix.lower() in HAND_FILE_SUFFIXES or path.name.upper() in HAND_NOTICE_NAMES
