"""The visual-tactile release manifest as a typed model; ``schemas/tactile-manifest.schema.json``
is generated from it, so the published contract and the checks cannot drift.

Shares its field types (paths, hashes, versions, software, file entries) with the grasp
manifest (:mod:`graspdata.release.manifest_model`). Format history:

- 1.0.0: the first visual-tactile format (the schema was written by hand until this
  model replaced it; the manifests it accepts are the ones this model accepts, except that
  object ids must now be safe path segments, as their mesh folders already had to be).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from graspdata.release.manifest_model import (
    SEMVER,
    Count,
    FileEntry,
    Name,
    NonEmpty,
    ReleaseIdentity,
    ReleasePath,
    Sha256,
    _Model,
    parse_model,
)

PhaseName = Literal["approach", "close", "wait", "lift", "hold"]
Direction = Literal["top", "right", "back"]
Positive = Annotated[float, Field(gt=0)]


class TactileHand(_Model):
    """The hand the trials used, as shipped and as simulated with its touch sensors."""

    name: NonEmpty
    version: NonEmpty
    model_sha256: Annotated[
        Sha256,
        Field(
            description="sha256 of the hand folder's hand.json bytes followed by its MJCF bytes "
            "(HandSpec.model_sha256): names the hand model, beside the per-file hashes."
        ),
    ]
    mjcf: Annotated[ReleasePath, Field(description="The hand model as shipped (hand/...).")]
    tactile_mjcf: Annotated[
        ReleasePath,
        Field(description="The hand with its taxel sites and touch sensors, as simulated."),
    ]
    root_body: NonEmpty


class PhaseBounds(_Model):
    """One recorded phase: whole sample periods, seconds from the start of the record."""

    name: PhaseName
    start_s: Annotated[float, Field(ge=0)]
    end_s: Annotated[float, Field(gt=0)]


class TactileProtocol(_Model):
    file: ReleasePath
    protocol_sha256: Sha256
    params_sha256: Sha256
    phases: Annotated[
        list[PhaseBounds],
        Field(
            min_length=5,
            description="The recorded phases in order (approach, close, wait, lift, hold) "
            "as simulated.",
        ),
    ]


class TaxelLayout(_Model):
    """Taxel layout in tactile-array order: part (finger or palm), phalanx, grid row and
    column, body and position in that body's frame (m)."""

    names: list[NonEmpty]
    part: list[NonEmpty]
    segment: list[NonEmpty]
    row: list[Count]
    col: list[Count]
    body: list[NonEmpty]
    pos_m: list[Annotated[list[float], Field(min_length=3, max_length=3)]]


class Sensors(_Model):
    sample_rate_hz: Annotated[float, Field(ge=100)]
    tactile_unit: str
    taxels: TaxelLayout
    joint_names: list[NonEmpty]
    actuator_names: list[NonEmpty]
    views: list[NonEmpty]
    phases: list[NonEmpty]
    image_size_px: Annotated[
        list[Annotated[int, Field(ge=8)]],
        Field(min_length=2, max_length=2, description="(width, height)."),
    ]
    depth_unit: str


class Fill(_Model):
    density_kg_m3: Positive
    volume_fraction: Annotated[float, Field(gt=0, le=1)]
    empty_mass_kg: Positive | None


class Conditions(_Model):
    weight_levels: Annotated[
        dict[str, Annotated[float, Field(ge=0, le=1)]],
        Field(description="Level name -> filled share of the object's height."),
    ]
    force_levels_ma: Annotated[list[Annotated[int, Field(gt=0)]], Field(min_length=1)]
    grip_force_n: dict[str, Positive]
    directions: Annotated[list[Direction], Field(min_length=1)]
    trials_per_condition: Annotated[int, Field(ge=1)]
    fill: Fill


class TactileSplit(_Model):
    test_fraction: Annotated[float, Field(ge=0, lt=1)]
    seed: Count
    per_object: Literal[True]
    stratified_by_success: Literal[True]
    rounding: Literal["largest-remainder"]


class TrialsPerSplit(_Model):
    train: Count
    test: Count


class TactileCounts(_Model):
    objects: Annotated[int, Field(ge=1)]
    trials: Annotated[int, Field(ge=1)]
    trials_per_split: TrialsPerSplit
    success: Count
    failure: Count
    unstable_dropped: Count


class TactileLayout(_Model):
    trials: ReleasePath
    arrays: ReleasePath
    meshes: ReleasePath
    hand: ReleasePath
    params: ReleasePath
    data_card: ReleasePath


class TactileManifest(ReleaseIdentity):
    """``RELEASE/manifest.json`` of a visual-tactile release (kind ``visual-tactile``).

    Identity, provenance, sensors, conditions, layout and content hashes. No timestamps:
    the sha256 of manifest.json is the content hash of the release.
    """

    kind: Annotated[
        Literal["visual-tactile"],
        Field(description="Release kind; graspdata check dispatches on it."),
    ]
    format_version: Annotated[
        str, Field(pattern=SEMVER, description="graspdata.tactile.layout.FORMAT_VERSION.")
    ]
    hand: TactileHand
    protocol: TactileProtocol
    sensors: Sensors
    conditions: Conditions
    split: TactileSplit
    counts: TactileCounts
    objects: Annotated[list[Name], Field(min_length=1, description="Object ids in table order.")]
    layout: TactileLayout
    files: dict[ReleasePath, FileEntry]

    def phase_bounds_s(self) -> dict[str, tuple[float, float]]:
        """``{phase: (start s, end s)}`` of the recorded phases, in order."""
        return {phase.name: (phase.start_s, phase.end_s) for phase in self.protocol.phases}


def parse_tactile_manifest(data: Any) -> tuple[TactileManifest | None, list[str]]:
    """The typed manifest, or None with every way ``data`` breaks the model."""
    return parse_model(TactileManifest, data)
