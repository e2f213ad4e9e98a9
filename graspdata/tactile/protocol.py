"""Seed 002's grasp trial as numbers: every duration, speed, threshold and level mapping.

``TactileProtocol`` holds what decides a label besides the physics settings
(``graspdata.trial_params.SimParams``); both are stored with every release and hashed
into its ``params_sha256``. Each default and its source:

- table, object put on its centre, settled ``settle_s`` (0.3 s; the seed's step 1);
- approach at half height (seed step 2): the palm starts ``approach_distance_m``
  (13 cm: the open thumb sticks out 12 cm in front of the palm) from the object's
  bounding box and moves along its normal, in ``approach_s`` (0.5 s, cosine-eased),
  to ``approach_clearance_m`` (2 mm) short of first contact, found by a kinematic
  sweep (``sweep_step_m``, bisected to ``sweep_resolution_m``: the grasp-validation
  trial's values); then the seed's ±5 mm error (``position_error_m``, uniform per
  world axis) shifts the whole approach;
- the object's centre sits ``aim_offset_m`` (9 cm, the sampler's default) from the
  palm centre along the fingers, further out for wide objects so that the open thumb
  (its reach along the fingers, measured on the model) stays ``thumb_clearance_m``
  clear of them;
- close with position control (seed step 3): the servo targets ramp in ``close_s``
  (0.5 s) from the ``grasp_type`` family's open to its closing preshape; the targets
  lie beyond contact, so the fingers press with their force limits;
- wait ``wait_s`` (1 s, the seed), then lift at ``lift_speed_mps`` (20 mm/s, the seed)
  by ``lift_height_m`` (5 cm: the seed's "certain position" is not given; 5 cm is more
  than twice the drop threshold), then hold ``hold_s`` (1 s);
- sensors: sampled at ``sample_rate_hz`` (100 Hz, the issue's floor); tactile and
  actuator force are the mean over each sample's window (no aliasing of contact
  chatter at the 500 Hz physics rate), joint angles the value at its end;
- slip onset: the first sample after the lift starts at which the object has moved
  relative to the hand by more than ``slip_threshold_m`` (5 mm) or turned by more than
  ``slip_rotation_rad`` (5°) from its pose at lift start. Held grasps sag as the weight
  moves from the table to the fingers (the abduction servos give way): measured on
  180 calibration trials, the successful ones moved 9 mm at the median and 5 mm at
  the lower quartile, so 5 mm flags the upper three quarters of that sag as slip;
- drop: more than ``drop_threshold_m`` (2 cm, the grasp-validation trial's drop
  translation) from that pose, the seed's "hand bending too much"; a trial succeeds
  when the object never drops; ``lifted_min_m`` tells a grasp that never lifted the
  object (rise < 5 mm) from one that lost it;
- force levels: motor current ∝ torque (a DC motor's torque constant), with
  ``rated_current_ma`` (150 mA, the seed's top level) at the hand's published torque
  limits (10 N fingertip force); 50 and 100 mA give 1/3 and 2/3 of every limit.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from typing import Any

from graspdata.atomic import sha256_json
from graspdata.sampling.grasp_types import GRASP_TYPES
from graspdata.trial_params import SHA256_SCHEMA, SimParams, from_overrides, sim_params_schema

# What this protocol changes in the grasp-validation trial's physics (``SimParams``), and
# why: a lift and hold load the contacts for 3.5 s, and MuJoCo's soft friction lets a
# loaded grasp creep (measured 2 mm/s on a held can); the no-slip solver removes that
# creep (the drift in the hold went to 0.0 mm/s), so a label is decided by real slip.
SIM_PARAM_DEFAULTS: dict[str, Any] = {"noslip_iterations": 10}

# The hand's rated fingertip force (reference: "Maximum fingertip force: 10 N"), from which
# its joint torque limits are derived; a force level's grip force scales from it.
RATED_FINGERTIP_FORCE_N = 10.0


@dataclass(frozen=True)
class TactileProtocol:
    """Durations (s), distances (m), speeds (m/s), thresholds and the level mappings."""

    settle_s: float = 0.3
    approach_distance_m: float = 0.13
    approach_s: float = 0.5
    approach_clearance_m: float = 0.002
    sweep_step_m: float = 0.004
    sweep_resolution_m: float = 0.0005
    aim_offset_m: float = 0.09
    thumb_clearance_m: float = 0.005
    table_clearance_m: float = 0.005
    position_error_m: float = 0.005
    grasp_type: str = "large_wrap"
    close_s: float = 0.5
    wait_s: float = 1.0
    lift_speed_mps: float = 0.02
    lift_height_m: float = 0.05
    hold_s: float = 1.0
    sample_rate_hz: float = 100.0
    slip_threshold_m: float = 0.005
    slip_rotation_rad: float = 0.0873
    drop_threshold_m: float = 0.02
    lifted_min_m: float = 0.005
    rated_current_ma: float = 150.0
    image_width_px: int = 256
    image_height_px: int = 192

    def __post_init__(self) -> None:
        if self.grasp_type not in GRASP_TYPES:
            raise ValueError(f"grasp_type must be one of {sorted(GRASP_TYPES)}")
        positive = ("approach_s", "close_s", "lift_speed_mps", "lift_height_m", "sample_rate_hz")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be positive")
        if not 0.0 < self.slip_threshold_m < self.drop_threshold_m:
            raise ValueError("need 0 < slip_threshold_m < drop_threshold_m")
        if self.rated_current_ma <= 0.0 or min(self.image_width_px, self.image_height_px) < 8:
            raise ValueError("need rated_current_ma > 0 and images of at least 8 x 8 pixels")

    @property
    def lift_s(self) -> float:
        return self.lift_height_m / self.lift_speed_mps

    @property
    def image_size_px(self) -> tuple[int, int]:
        """(width, height) of every rendered image."""
        return self.image_width_px, self.image_height_px

    def phase_durations_s(self) -> dict[str, float]:
        """The recorded phases in order, as configured (settling is not recorded)."""
        return {
            "approach": self.approach_s,
            "close": self.close_s,
            "wait": self.wait_s,
            "lift": self.lift_s,
            "hold": self.hold_s,
        }

    def phase_samples(self) -> dict[str, int]:
        """Samples per recorded phase: each phase lasts a whole number of sample periods."""
        return {
            name: max(1, round(duration * self.sample_rate_hz))
            for name, duration in self.phase_durations_s().items()
        }

    def phase_bounds_s(self) -> list[dict[str, Any]]:
        """``[{name, start_s, end_s}]`` of the recorded phases as simulated, in order."""
        bounds, start = [], 0
        for name, samples in self.phase_samples().items():
            bounds.append(
                {
                    "name": name,
                    "start_s": start / self.sample_rate_hz,
                    "end_s": (start + samples) / self.sample_rate_hz,
                }
            )
            start += samples
        return bounds

    def force_fraction(self, current_ma: float) -> float:
        """Share of the hand's torque limits a motor current gives (torque ∝ current)."""
        if current_ma <= 0.0:
            raise ValueError(f"force level must be a positive current, got {current_ma} mA")
        return current_ma / self.rated_current_ma

    def grip_force_n(self, current_ma: float) -> float:
        """Fingertip force (N) at the force level's torque limits."""
        return RATED_FINGERTIP_FORCE_N * self.force_fraction(current_ma)

    def to_json(self) -> str:
        """Canonical JSON (sorted keys, no whitespace): what ``params_hash`` digests."""
        return json.dumps(asdict(self), sort_keys=True, separators=(",", ":"))

    def params_hash(self) -> str:
        return hashlib.sha256(self.to_json().encode()).hexdigest()


def tactile_params_file_schema() -> dict[str, Any]:
    """The JSON Schema of a release's ``tactile_params.json`` (``schemas/``)."""
    from graspdata.schemas import settings_schema  # on use only: generating schemas is rare

    protocol = settings_schema(
        TactileProtocol,
        "graspdata.tactile.protocol.TactileProtocol as canonical JSON: durations (s), "
        "distances (m), speeds (m/s), thresholds and level mappings.",
        choices={"grasp_type": sorted(GRASP_TYPES)},
        positive=("approach_s", "close_s", "lift_speed_mps", "lift_height_m", "sample_rate_hz"),
    )
    return {
        "title": "graspdata visual-tactile trial settings (RELEASE/tactile_params.json)",
        "description": "The trial protocol and the physics settings of a visual-tactile "
        "release. Each *_sha256 is the sha256 of the canonical JSON (sorted keys, no "
        "whitespace) of its object; the manifest's protocol section names both.",
        "type": "object",
        "required": ["protocol", "protocol_sha256", "params", "params_sha256"],
        "additionalProperties": False,
        "properties": {
            "protocol": protocol,
            "protocol_sha256": SHA256_SCHEMA,
            "params": sim_params_schema(),
            "params_sha256": SHA256_SCHEMA,
        },
    }


def tactile_params_problems(payload: Any) -> list[str]:
    """Why a ``tactile_params.json`` payload is unusable: its schema, then its own hashes."""
    import jsonschema  # on use only: readers that never validate stay light

    from graspdata.schemas import load_schema

    validator = jsonschema.Draft202012Validator(load_schema("tactile-params"))
    problems = [error.message for error in validator.iter_errors(payload)]
    if not problems:
        for key in ("protocol", "params"):
            if sha256_json(payload[key]) != payload[f"{key}_sha256"]:
                problems.append(f"the {key} object does not match {key}_sha256")
    return problems


def protocol_from_overrides(overrides: dict[str, Any]) -> TactileProtocol:
    """``TactileProtocol`` defaults with ``overrides``; ValueError names an unknown key."""
    return from_overrides(TactileProtocol, overrides, "protocol")


def sim_params_from_overrides(overrides: dict[str, Any]) -> SimParams:
    """``SimParams`` with ``SIM_PARAM_DEFAULTS`` and then ``overrides`` applied."""
    return from_overrides(SimParams, {**SIM_PARAM_DEFAULTS, **overrides}, "params")
