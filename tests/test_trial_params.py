"""Trial parameter files: the hash, and files written before a field was added."""

from __future__ import annotations

import dataclasses
import hashlib
import json

import pytest

from graspdata.trial_params import (
    ADDED_FIELDS,
    TRIAL_PARAMS_FILE,
    SimParams,
    read_sim_params,
    trial_params_payload,
)


def test_a_parameter_file_reads_back_with_its_hash(tmp_path):
    params = dataclasses.replace(SimParams(), timestep_s=0.001)
    (tmp_path / TRIAL_PARAMS_FILE).write_text(json.dumps(trial_params_payload(params)))
    assert read_sim_params(tmp_path) == params


def test_a_file_from_before_the_slow_slip_protocol_reads_and_keeps_its_hash(tmp_path):
    """Written before ``gravity_stable_speed_mps`` existed: the gravity phase used 1 cm/s."""
    old = {k: v for k, v in json.loads(SimParams().to_json()).items() if k not in ADDED_FIELDS}
    old.update(noslip_iterations=0, gravity_max_s=0.3)
    canonical = json.dumps(old, sort_keys=True, separators=(",", ":"))
    sha = hashlib.sha256(canonical.encode()).hexdigest()
    (tmp_path / TRIAL_PARAMS_FILE).write_text(json.dumps({"params": old, "params_sha256": sha}))
    params = read_sim_params(tmp_path)
    assert params.params_hash() == sha  # replay and evaluation compare against this
    assert params.gravity_stable_speed_mps is None
    assert params.gravity_still_speed_mps == params.stable_speed_mps == 0.01


def test_a_tampered_file_is_refused(tmp_path):
    payload = trial_params_payload(SimParams())
    payload["params"]["friction"] = [0.5, 0.005, 0.0001]
    (tmp_path / TRIAL_PARAMS_FILE).write_text(json.dumps(payload))
    with pytest.raises(ValueError, match="do not match their hash"):
        read_sim_params(tmp_path)
