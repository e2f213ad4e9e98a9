"""Hand registry: every hand graspdata can simulate, looked up by name.

A hand is a folder with an MJCF model, a ``hand.json`` naming its joints, actuators and
frames, and (to be sampled) a ``grasp_roles.json`` (see ``graspdata.hands.spec``). Which
folders there are (the shipped ones and those ``GRASPDATA_HAND_PATH`` lists) is
``graspdata.hand_folders``; this package builds their ``HandSpec``. Importing it loads no
MuJoCo.
"""

from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING

from graspdata.hand_folders import (
    DEFAULT_HAND,
    HAND_METADATA_FILE,
    HAND_PATH_VARIABLE,
    HandFolderError,
    available_hands,
    hand_folders,
    missing_in_worker_message,
    unknown_hand_message,
)

if TYPE_CHECKING:
    from graspdata.hands.spec import HandSpec, JointCoupling


@cache
def get_hand(name: str = DEFAULT_HAND) -> HandSpec:
    """The ``HandSpec`` of hand ``name`` (parsed once per process)."""
    from graspdata.hands.spec import load_hand_spec

    folders = hand_folders()
    if name not in folders:
        raise KeyError(unknown_hand_message(name))
    hand = load_hand_spec(folders[name])
    if hand.name != name:
        raise HandFolderError(
            f"{folders[name] / HAND_METADATA_FILE}: name: {hand.name!r}, but the hand is "
            f"registered as {name!r}; records name a hand by its hand.json name, so the two "
            "must agree"
        )
    return hand


def get_hand_of_run(name: str, model_sha256: str | None) -> HandSpec:
    """Hand ``name`` in a worker, refused unless it is the model the run's driver loaded.

    A worker resolves a hand by name from its own environment: on a Ray node whose
    ``GRASPDATA_HAND_PATH`` lists another folder of that name, it would simulate another
    model under the driver's hash. None: no hash to compare (a job made by hand). A
    worker that does not know the hand at all (``GRASPDATA_HAND_PATH`` unset on its node)
    says so and how to fix it, where ``get_hand``'s KeyError read as a lookup bug.
    """
    try:
        hand = get_hand(name)
    except KeyError:
        raise HandFolderError(missing_in_worker_message(name)) from None
    if model_sha256 is not None and hand.model_sha256 != model_sha256:
        raise HandFolderError(
            f"hand {name!r} in this worker ({hand.folder}) has model sha256 "
            f"{hand.model_sha256[:12]}…, the run's has {model_sha256[:12]}…: list the same "
            f"hand folder in {HAND_PATH_VARIABLE} on every node"
        )
    return hand


def require_hand(name: str, section: str, sampling: bool = False) -> HandSpec:
    """Hand ``name`` for the config section ``[section]``, or one ``StageInputError``.

    With ``sampling`` it must have its ``grasp_roles.json``.
    """
    from graspdata.stage import StageInputError

    try:
        hand = get_hand(name)
        if sampling:
            hand.require_grasp_roles()
    except KeyError as error:
        raise StageInputError(f"[{section}] hand: {error.args[0]}") from None
    except ValueError as error:
        raise StageInputError(f"[{section}] hand {name!r}: {error}") from None
    return hand


def __getattr__(name: str) -> object:
    """``HandSpec`` and ``JointCoupling`` on first use, so the package imports no MuJoCo."""
    if name in ("HandSpec", "JointCoupling"):
        from graspdata.hands import spec

        return getattr(spec, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DEFAULT_HAND",
    "HAND_PATH_VARIABLE",
    "HandSpec",
    "JointCoupling",
    "available_hands",
    "get_hand",
    "get_hand_of_run",
    "hand_folders",
    "require_hand",
]
