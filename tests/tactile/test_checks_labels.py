"""The visual-tactile label checks on hand-made sequences (no simulation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from graspdata.checks.report import CheckReport
from graspdata.tactile.checks import _check_trial

PROTOCOL = {"drop_threshold_m": 0.02, "slip_threshold_m": 0.005, "lifted_min_m": 0.005}


def _trial(drop_index: int, reason: str, n: int = 400):
    time_s = 0.002 * 5 * np.arange(1, n + 1)  # as the trial builds it: not exact decimals
    slip = np.zeros(n, np.float32)
    slip[drop_index - 3 :] = 0.01
    slip[drop_index:] = 0.03
    rise = np.full(n, 0.03, np.float32)
    arrays = {
        "time_s": time_s,
        "tactile": np.zeros((1, n, 2), np.float32),
        "joints": np.zeros((1, n, 2), np.float32),
        "actuator_force": np.zeros((1, n, 2), np.float32),
        "slip_m": slip[None],
        "object_rise_m": rise[None],
    }
    row = {
        "trial_id": "t",
        "object_id": "o",
        "row": 0,
        "success": False,
        "failure_reason": reason,
        "drop_s": float(time_s[drop_index]),
        "slip_onset_s": float(time_s[drop_index - 3]),
        "max_slip_m": float(slip[199:].max()),
        "final_rise_m": float(rise[-1]),
    }
    return row, arrays


def test_a_drop_at_the_last_lift_sample_is_a_drop_during_the_lift():
    lift_end = 3.3  # 0.01 * 330 is 3.3000000000000003 in the trial's time axis
    row, arrays = _trial(329, "dropped_during_lift")
    assert row["drop_s"] > lift_end
    report = CheckReport(Path("release"), ())
    _check_trial(row, arrays, PROTOCOL, (2.0, lift_end, 4.0), report)
    assert not report.problems_of("labels"), [str(p) for p in report.problems_of("labels")]
    row, arrays = _trial(329, "dropped_during_hold")  # the wrong reason is still caught
    report = CheckReport(Path("release"), ())
    _check_trial(row, arrays, PROTOCOL, (2.0, lift_end, 4.0), report)
    assert any("say dropped_during_lift" in str(p) for p in report.problems_of("labels"))
