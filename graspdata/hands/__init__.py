"""Hand registry: every hand graspdata can simulate, looked up by name.

A hand is a folder with an MJCF model and a ``hand.json`` naming its joints,
actuators and frames (see ``graspdata.hands.spec``). Adding a hand means adding a
folder and one entry to ``_HAND_FOLDERS``; no other code changes.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from graspdata.hands.spec import HandSpec, JointCoupling, load_hand_spec

_HANDS_DIR = Path(__file__).resolve().parent
_HAND_FOLDERS: dict[str, Path] = {
    "dlr_hit_2": _HANDS_DIR / "dlr_hit_2",
    "shadow": _HANDS_DIR / "shadow",
}

DEFAULT_HAND = "dlr_hit_2"


def available_hands() -> tuple[str, ...]:
    """Names accepted by ``get_hand``, sorted."""
    return tuple(sorted(_HAND_FOLDERS))


@cache
def get_hand(name: str = DEFAULT_HAND) -> HandSpec:
    """The ``HandSpec`` of hand ``name`` (parsed once per process)."""
    try:
        folder = _HAND_FOLDERS[name]
    except KeyError:
        raise KeyError(
            f"unknown hand {name!r}; available: {', '.join(available_hands())}"
        ) from None
    return load_hand_spec(folder)


__all__ = ["DEFAULT_HAND", "HandSpec", "JointCoupling", "available_hands", "get_hand"]
