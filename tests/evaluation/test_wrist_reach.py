"""A prediction whose wrist is too far from the object for the hand to touch it is refused."""

from __future__ import annotations

import math

import pytest

from graspdata.evaluation.predictions import WristReach, check_row
from graspdata.evaluation.source import bounding_radius_m
from graspdata.hands import get_hand


def test_the_bounding_radius_is_the_extents_diagonal():
    assert bounding_radius_m([0.03, 0.04, 0.12]) == pytest.approx(0.13)
    assert bounding_radius_m(None) == math.inf
    assert bounding_radius_m([0.1, 0.1]) == math.inf


def test_a_wrist_beyond_the_reach_is_refused_and_one_within_is_not():
    hand = get_hand("dlr_hit_2")
    lower, upper = hand.joint_limits_rad
    reach = {"o": WristReach(0.1, 0.2, 0.04), "unbounded": WristReach(math.inf, 0.2, 0.04)}
    row = {
        "object_id": "o",
        "wrist_quaternion_wxyz": [1.0, 0.0, 0.0, 0.0],
        "joint_angles": list(0.5 * (lower + upper)),
    }

    def reason(translation, object_id="o"):
        values = {**row, "object_id": object_id, "wrist_translation": translation}
        return check_row(values, set(reach), lower, upper, reach)[1]

    assert reason([0.0, 0.0, 0.339]) is None
    assert reason([0.0, 0.341, 0.0]).startswith(
        "wrist_translation: 0.341 m from the object's origin, farther than the 0.34 m"
    )
    assert "1e+30 m" in reason([1e30, 0.0, 0.0])
    assert reason([50.0, 0.0, 0.0], "unbounded") is None  # no extents: no bound
    assert check_row({**row, "wrist_translation": [50.0, 0, 0]}, {"o"}, lower, upper)[1] is None
