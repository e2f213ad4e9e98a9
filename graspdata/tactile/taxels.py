"""Tactile pads: a grid of taxels on every phalanx and on the palm, as MuJoCo touch sensors.

Each taxel is a thin box site straddling the collision surface with its own ``touch``
sensor, which reports the sum of the normal forces (N) of the contacts of that body
whose normal ray crosses the box (MuJoCo ``<touch>``; reference: dataset-formats.md
§6). Boxes rather than the ``touch_grid`` plugin, because the plugin bins contacts by
spherical angle around one site and so has no notion of the capsule's curved pad;
boxes place each taxel on the surface it senses.

Layout, per finger (every phalanx is a capsule of radius 10.5 mm along the body's x;
the palmar side is +z, ``graspdata/hands/dlr_hit_2/README.md``):

- rows along the phalanx, evenly over its straight part: proximal 4 (4-51 mm from the
  joint), medial 2 (2-23 mm), distal 2 (0-16.5 mm) plus 2 over the fingertip's cap
  (polar angles 0-30° and 30-60° from the palmar side towards the tip), where
  measured side-grasp contacts land (17-23 mm past the distal joint);
- columns around it: 3 at −45°, 0° and +45° from the palmar direction, so each row
  covers the palmar quarter-circle; the dorsal side has none.

Palm: 4 × 4 taxels over the palm box's face towards the object (+x of the root body).
With five fingers that is 5 · (12 + 6 + 12) + 16 = 166 taxels, named
``<finger>_<phalanx>_r<row>c<col>`` and ``palm_r<row>c<col>``; the order of the names is
the order of the tactile arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from graspdata.hands.spec import PALM_NAME, HandSpec
from graspdata.rotations import frame_quat

# The hands whose phalanx capsules and palm face this layout was measured on. Another hand
# has no touch sensors until it gets a layout of its own.
TAXEL_LAYOUT_HANDS = ("dlr_hit_2",)
TAXEL_GROUP = 5  # site group: not drawn with the hand's own sites (group 4)
# Half-thickness of a taxel box across the surface: contacts sit within 1 mm of the
# surface (penetration ~0.3 mm with the project's contact softness), so 3 mm holds them.
_HALF_THICKNESS_M = 0.003


def require_taxel_layout(hand: HandSpec) -> None:
    """Raise a clear error for a hand without touch sensors, before any trial runs."""
    if hand.name not in TAXEL_LAYOUT_HANDS:
        raise ValueError(
            f"hand {hand.name!r} has no touch sensors: graspdata's taxel layout exists only "
            f"for {', '.join(TAXEL_LAYOUT_HANDS)}, so the visual-tactile stage cannot run "
            f"with it (set [tactile] hand, or leave the tactile stage out)"
        )


@dataclass(frozen=True)
class PadGrid:
    """Taxels of one phalanx: rows along its straight part ``[start_m, end_m]`` of the body's
    x, then ``cap_rows`` rows over the hemispherical tip that starts at ``end_m``."""

    body_suffix: str
    rows: int
    start_m: float
    end_m: float
    cap_rows: int = 0


CAPSULE_RADIUS_M = 0.0105
COLUMN_ANGLES_RAD = (-np.pi / 4, 0.0, np.pi / 4)  # around the phalanx, from the palmar side
CAP_POLAR_RANGE_RAD = (0.0, np.pi / 3)  # over the tip: from the palmar side towards the tip
FINGER_PADS: tuple[PadGrid, ...] = (
    PadGrid("proximal", 4, 0.004, 0.051),
    PadGrid("medial", 2, 0.002, 0.023),
    PadGrid("distal", 2, 0.000, 0.0165, cap_rows=2),
)
# Palm face: x = +0.015 m on the root body, y in [-0.036, 0.036], z in [0.02, 0.09].
PALM_ROWS, PALM_COLUMNS = 4, 4
PALM_FACE_X_M = 0.015
PALM_Y_RANGE_M = (-0.036, 0.036)
PALM_Z_RANGE_M = (0.02, 0.09)


@dataclass(frozen=True)
class TaxelLayout:
    """Names and placement of every taxel, in the order of the tactile arrays.

    ``part`` is the finger name or ``palm``; ``segment`` the phalanx (``palm`` for the
    palm); ``row``/``col`` index the pad's grid; ``pos_m`` is the taxel centre in its
    body's frame.
    """

    names: tuple[str, ...]
    part: tuple[str, ...]
    segment: tuple[str, ...]
    row: tuple[int, ...]
    col: tuple[int, ...]
    body: tuple[str, ...]
    pos_m: tuple[tuple[float, float, float], ...]

    @property
    def n_taxels(self) -> int:
        return len(self.names)

    def indices_of(self, part: str) -> np.ndarray:
        """Positions of the taxels on ``part`` (a finger or ``palm``)."""
        return np.flatnonzero(np.asarray(self.part) == part)

    def to_json(self) -> dict[str, list]:
        """The layout as JSON-able lists (stored in the release manifest)."""
        return {
            "names": list(self.names),
            "part": list(self.part),
            "segment": list(self.segment),
            "row": list(self.row),
            "col": list(self.col),
            "body": list(self.body),
            "pos_m": [list(p) for p in self.pos_m],
        }


@dataclass(frozen=True)
class _Taxel:
    name: str
    part: str
    segment: str
    row: int
    col: int
    body: str
    pos: np.ndarray
    quat: np.ndarray
    half_size: np.ndarray


def _frame_quat(normal: np.ndarray, along: np.ndarray) -> np.ndarray:
    """Quaternion of a frame whose z axis is ``normal`` and x axis is ``along`` made
    tangent (on the cap that is the direction towards the tip)."""
    z = normal / np.linalg.norm(normal)
    x = along - np.dot(along, z) * z
    x /= np.linalg.norm(x)
    return frame_quat(x, np.cross(z, x), z)


def _pad_taxels(finger: str, pad: PadGrid) -> list[_Taxel]:
    """Rows along the straight part, then over the cap; three columns around each."""
    radius = CAPSULE_RADIUS_M
    column_step = COLUMN_ANGLES_RAD[1] - COLUMN_ANGLES_RAD[0]
    row_length = (pad.end_m - pad.start_m) / pad.rows
    polar_step = (CAP_POLAR_RANGE_RAD[1] - CAP_POLAR_RANGE_RAD[0]) / max(pad.cap_rows, 1)
    rows: list[tuple[float, float, float]] = []  # (x of the axis point, polar angle, row length)
    for row in range(pad.rows):
        rows.append((pad.start_m + (row + 0.5) * row_length, 0.0, row_length))
    for row in range(pad.cap_rows):
        polar = CAP_POLAR_RANGE_RAD[0] + (row + 0.5) * polar_step
        rows.append((pad.end_m, polar, radius * polar_step))
    taxels = []
    for row, (x, polar, length) in enumerate(rows):
        for col, angle in enumerate(COLUMN_ANGLES_RAD):
            # Outward normal at ``angle`` around the axis (x) from the palmar side (+z),
            # tilted by ``polar`` towards the tip on the cap.
            normal = np.array(
                [np.sin(polar), np.cos(polar) * np.sin(angle), np.cos(polar) * np.cos(angle)]
            )
            tangential = radius * np.cos(polar) * column_step / 2
            taxels.append(
                _Taxel(
                    name=f"{finger}_{pad.body_suffix}_r{row}c{col}",
                    part=finger,
                    segment=pad.body_suffix,
                    row=row,
                    col=col,
                    body=f"{finger}_{pad.body_suffix}",
                    pos=np.array([x, 0.0, 0.0]) + radius * normal,
                    quat=_frame_quat(normal, np.array([1.0, 0.0, 0.0])),
                    half_size=np.array([length / 2, tangential, _HALF_THICKNESS_M]),
                )
            )
    return taxels


def _finger_taxels(finger: str) -> list[_Taxel]:
    return [taxel for pad in FINGER_PADS for taxel in _pad_taxels(finger, pad)]


def _palm_taxels(root_body: str) -> list[_Taxel]:
    ys = np.linspace(*PALM_Y_RANGE_M, PALM_COLUMNS + 1)
    zs = np.linspace(*PALM_Z_RANGE_M, PALM_ROWS + 1)
    # The box's z axis along the palm normal (+x of the root body), its x along the fingers.
    quat = _frame_quat(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]))
    taxels = []
    for row in range(PALM_ROWS):
        for col in range(PALM_COLUMNS):
            pos = np.array(
                [PALM_FACE_X_M, (ys[col] + ys[col + 1]) / 2, (zs[row] + zs[row + 1]) / 2]
            )
            half = np.array([(zs[1] - zs[0]) / 2, (ys[1] - ys[0]) / 2, _HALF_THICKNESS_M])
            taxels.append(
                _Taxel(
                    f"palm_r{row}c{col}", PALM_NAME, PALM_NAME, row, col, root_body, pos, quat, half
                )
            )
    return taxels


def _taxels(hand: HandSpec) -> list[_Taxel]:
    taxels = []
    for finger in hand.finger_names:
        taxels.extend(_finger_taxels(finger))
    return taxels + _palm_taxels(hand.root_body)


def taxel_layout(hand: HandSpec) -> TaxelLayout:
    """The taxel layout ``add_taxels`` puts on ``hand``."""
    taxels = _taxels(hand)
    return TaxelLayout(
        names=tuple(t.name for t in taxels),
        part=tuple(t.part for t in taxels),
        segment=tuple(t.segment for t in taxels),
        row=tuple(t.row for t in taxels),
        col=tuple(t.col for t in taxels),
        body=tuple(t.body for t in taxels),
        pos_m=tuple(tuple(round(float(v), 6) for v in t.pos) for t in taxels),  # type: ignore[misc]
    )


def taxel_sensor_name(taxel_name: str) -> str:
    """Name of the touch sensor of a taxel (its site has the taxel's own name)."""
    return f"touch_{taxel_name}"


def add_taxels(spec: mujoco.MjSpec, hand: HandSpec) -> TaxelLayout:
    """Add every taxel site and its touch sensor to ``spec`` (a hand spec or an assembly).

    ``spec`` must contain the hand's bodies under their own names (``hand.load_mjspec()``
    or ``graspdata.hands.assembly.hand_object_spec``); it is modified in place.
    """
    for taxel in _taxels(hand):
        body = spec.body(taxel.body)
        if body is None:
            raise ValueError(f"{hand.name}: the taxel layout needs body {taxel.body!r}")
        body.add_site(
            name=taxel.name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=taxel.pos.tolist(),
            quat=taxel.quat.tolist(),
            size=taxel.half_size.tolist(),
            group=TAXEL_GROUP,
            rgba=[0.9, 0.3, 0.2, 0.6],
        )
        spec.add_sensor(
            name=taxel_sensor_name(taxel.name),
            type=mujoco.mjtSensor.mjSENS_TOUCH,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=taxel.name,
        )
    return taxel_layout(hand)
