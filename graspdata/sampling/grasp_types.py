"""Preshape families for an anthropomorphic hand, as fractions of each joint's range.

The DLR/HIT Hand II grasp taxonomy uses five types (Large_Wrap, Precision_Sphere,
Palmar_Pinch, Parallel_Extension, Pen_Pinch), each with an initial and a final
joint range; the published numbers are not available, so the ranges here are a
reconstruction. They name no joint of any hand: they give, per digit (the thumb, the
fingers it recruits, the idle ones), a fraction range for each preshape role
(``spread``, ``proximal`` flexion, ``medial`` flexion; 0 = open, 1 = closed for the
flexions). Each hand's ``grasp_roles.json`` maps those roles onto its joints
(``graspdata.hands.spec.GraspRoles``); coupled distal joints follow their leaders.

Each type gives a *pre-grasp* range (fingers open enough to approach) and a
*target* range (where the position actuators drive during closing; the force
limits stop the fingers on contact, so targets beyond contact set the grip).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

FractionRange = tuple[float, float]
JointRanges = Mapping[str, FractionRange]  # preshape role ("spread", ...) -> range


@dataclass(frozen=True)
class FingerPreshape:
    """Pre-grasp and target fraction ranges of one finger's joints."""

    pre: JointRanges
    target: JointRanges


@dataclass(frozen=True)
class GraspType:
    """A preshape family: the thumb, the active fingers and the idle fingers.

    ``active_fingers`` is how many of the hand's fingers (``GraspRoles.fingers``, in
    recruitment order) take part; None means all of them.
    """

    name: str
    thumb: FingerPreshape
    active: FingerPreshape
    idle: FingerPreshape
    active_fingers: int | None

    def finger_preshape(self, finger: str, thumb: str, fingers: Sequence[str]) -> FingerPreshape:
        """The preshape of ``finger``: the thumb's, an active finger's or an idle one's.

        ``thumb`` and ``fingers`` are the hand's ``GraspRoles.thumb`` / ``.fingers`` (plain
        names, so this parameter module imports no hand code).
        """
        if finger == thumb:
            return self.thumb
        active = tuple(fingers)[: self.active_fingers]
        return self.active if finger in active else self.idle


_OPEN = {"spread": (0.4, 0.6), "proximal": (0.0, 0.12), "medial": (0.0, 0.12)}
_TUCKED = {"spread": (0.45, 0.55), "proximal": (0.7, 0.85), "medial": (0.7, 0.85)}  # out of the way
_THUMB_OPEN = {"spread": (0.8, 1.0), "proximal": (0.0, 0.12), "medial": (0.0, 0.12)}
_ALL_FINGERS = None

GRASP_TYPES: dict[str, GraspType] = {
    "large_wrap": GraspType(
        name="large_wrap",
        thumb=FingerPreshape(
            _THUMB_OPEN, {"spread": (0.0, 0.25), "proximal": (0.55, 0.75), "medial": (0.7, 0.9)}
        ),
        active=FingerPreshape(
            _OPEN, {"spread": (0.4, 0.6), "proximal": (0.8, 0.95), "medial": (0.8, 0.95)}
        ),
        idle=FingerPreshape(
            _OPEN, {"spread": (0.4, 0.6), "proximal": (0.8, 0.95), "medial": (0.8, 0.95)}
        ),
        active_fingers=_ALL_FINGERS,
    ),
    "precision_sphere": GraspType(
        name="precision_sphere",
        thumb=FingerPreshape(
            _THUMB_OPEN, {"spread": (0.1, 0.3), "proximal": (0.5, 0.7), "medial": (0.5, 0.7)}
        ),
        active=FingerPreshape(
            {"spread": (0.2, 0.8), "proximal": (0.05, 0.2), "medial": (0.0, 0.1)},
            {"spread": (0.2, 0.8), "proximal": (0.55, 0.75), "medial": (0.5, 0.7)},
        ),
        idle=FingerPreshape(_OPEN, _OPEN),
        active_fingers=_ALL_FINGERS,
    ),
    "palmar_pinch": GraspType(
        name="palmar_pinch",
        thumb=FingerPreshape(
            _THUMB_OPEN, {"spread": (0.1, 0.3), "proximal": (0.55, 0.75), "medial": (0.5, 0.7)}
        ),
        active=FingerPreshape(
            _OPEN, {"spread": (0.4, 0.6), "proximal": (0.55, 0.75), "medial": (0.55, 0.75)}
        ),
        idle=FingerPreshape(_TUCKED, _TUCKED),
        active_fingers=2,
    ),
    "parallel_extension": GraspType(
        name="parallel_extension",
        thumb=FingerPreshape(
            _THUMB_OPEN, {"spread": (0.1, 0.3), "proximal": (0.5, 0.7), "medial": (0.1, 0.3)}
        ),
        active=FingerPreshape(
            _OPEN, {"spread": (0.4, 0.6), "proximal": (0.55, 0.8), "medial": (0.0, 0.15)}
        ),
        idle=FingerPreshape(_OPEN, _OPEN),
        active_fingers=_ALL_FINGERS,
    ),
    "pen_pinch": GraspType(
        name="pen_pinch",
        thumb=FingerPreshape(
            _THUMB_OPEN, {"spread": (0.1, 0.3), "proximal": (0.55, 0.75), "medial": (0.55, 0.75)}
        ),
        active=FingerPreshape(
            _OPEN, {"spread": (0.4, 0.6), "proximal": (0.5, 0.7), "medial": (0.5, 0.7)}
        ),
        idle=FingerPreshape(_TUCKED, _TUCKED),
        active_fingers=1,
    ),
}
