"""The grasp release manifest as a typed model that ``schemas/manifest.schema.json`` comes from.

One model is both the contract others read (the JSON Schema) and the object this package
reads (``Release.manifest``), so the two cannot drift. Fields are frozen: a manifest read
from a published release is never edited in memory.

Format history (``format_version``; the reader upgrades older manifests on read):

- 3.1.0 adds ``hull_gap_m`` to ``objects.parquet`` and the hold audit to
  ``simulation.label_audit`` (columns a format added carry
  ``x-since-format`` in their schema; earlier releases are checked without them).
- 3.0.0 names its release kind: ``"kind": "grasps"``. Nothing else changed.
- 2.0.0 had no ``kind`` field; it is read as ``kind = "grasps"``.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from graspdata.release.layout import KIND

SEMVER = (
    r"^(0|[1-9]\d*)\.(0|[1-9]\d*)\.(0|[1-9]\d*)"
    r"(?:-((?:0|[1-9]\d*|\d*[a-zA-Z-][0-9a-zA-Z-]*)(?:\.(?:0|[1-9]\d*|\d*[a-zA-Z-][0-9a-zA-Z-]*))*))?"
    r"(?:\+([0-9a-zA-Z-]+(?:\.[0-9a-zA-Z-]+)*))?$"
)
RELATIVE_PATH = r"^(?![/\\])(?!.*\\)(?!(.*/)?\.\.?(/|$)).+$"
PATH_RULE = "POSIX path relative to the release folder, no '.', '..' or backslash segments."
SHA256 = r"^[0-9a-f]{64}$"
NAME = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
RULES = {
    RELATIVE_PATH: PATH_RULE,
    SEMVER: "a semantic version MAJOR.MINOR.PATCH",
    SHA256: "64 lowercase hexadecimal digits",
    NAME: "letters, digits, '_', '.' and '-', starting with a letter or digit",
}
READABLE_MAJORS = (2, 3)

Sha256 = Annotated[str, Field(pattern=SHA256)]
NonEmpty = Annotated[str, Field(min_length=1)]
Count = Annotated[int, Field(ge=0)]
# an object id or a benchmark name: one path segment, so a folder named by it stays inside
Name = Annotated[str, Field(pattern=NAME)]
Fraction = Annotated[float, Field(ge=0, le=1)]
ReleasePath = Annotated[
    str,
    Field(
        min_length=1,
        pattern=RELATIVE_PATH,
        description=PATH_RULE,
    ),
]


class _Model(BaseModel):
    # strict: what the JSON Schema rejects ("yes" for a boolean, "10" for a count) the
    # model rejects too; only an integer is still accepted where a number is asked
    model_config = ConfigDict(extra="forbid", frozen=True, regex_engine="python-re", strict=True)


class Software(_Model):
    """Versions of the packages that wrote the release."""

    graspdata: NonEmpty
    mujoco: NonEmpty
    numpy: NonEmpty
    pyarrow: NonEmpty
    zarr: NonEmpty


class HoldAudit(_Model):
    """Successes re-simulated from rest with the hand fixed, palm down and palm up."""

    duration_s: Annotated[float, Field(gt=0)]
    n_grasps: Count
    n_held_palm_down: Count
    n_held_palm_up: Count
    held_fraction_palm_down: Fraction
    held_fraction_palm_up: Fraction


class LabelAudit(_Model):
    """Trials re-run at half the timestep, and successes held with the hand fixed
    (``graspdata simulate --audit N``)."""

    n_trials: Count
    n_success_agree: Count | None = None
    n_label_agree: Count | None = None
    agreement_fraction: Fraction | None = None
    success_agreement_fraction: Fraction | None = None
    nominal_timestep_s: Annotated[float, Field(gt=0)] | None = None
    audit_timestep_s: Annotated[float, Field(gt=0)] | None = None
    seed: Count | None = None
    hold: HoldAudit | None = None


class Simulation(_Model):
    mujoco_versions: Annotated[
        list[NonEmpty], Field(min_length=1, description="Distinct mujoco_version of the trials.")
    ]
    params_sha256: Annotated[
        Sha256, Field(description="sha256 of the canonical JSON of trial_params.json.")
    ]
    trial_params: Annotated[ReleasePath, Field(description="The trial settings file.")]
    label_audit: LabelAudit | None = None


class Coupling(_Model):
    """``follower = ratio * leader`` (rad)."""

    follower: str
    leader: str
    ratio: float


class Hand(_Model):
    name: NonEmpty
    version: NonEmpty
    model_sha256: Annotated[
        Sha256,
        Field(
            description="sha256 of the hand folder's hand.json bytes followed by its MJCF bytes "
            "(HandSpec.model_sha256): names the hand model, beside the per-file hashes."
        ),
    ]
    joint_names: Annotated[
        list[NonEmpty], Field(min_length=1, description="θ order of every joint-angle column.")
    ]
    joint_lower_rad: list[float]
    joint_upper_rad: list[float]
    couplings: list[Coupling]
    finger_names: Annotated[
        list[NonEmpty], Field(min_length=1, description="Order of contacts_per_finger.")
    ]
    mjcf: Annotated[ReleasePath, Field(description="The hand model's MJCF inside the release.")]
    root_body: Annotated[NonEmpty, Field(description="The body the wrist columns give.")]


class Filter(_Model):
    min_successes: Annotated[int, Field(ge=1)]
    min_yield: Fraction


class Ratios(_Model):
    train: Annotated[float, Field(ge=0)]
    val: Annotated[float, Field(ge=0)]
    test: Annotated[float, Field(ge=0)]


class Split(_Model):
    ratios: Ratios
    seed: Count
    rounding: Literal["largest-remainder"]
    stratified_by_success: bool
    include_failures: bool


class Order(_Model):
    """The effective experience-order rule."""

    mode: Literal["listed", "shuffle", "sorted"]
    column: str | None
    descending: bool
    seed: Count | None


class SplitCounts(_Model):
    train: Count
    val: Count
    test: Count


class Counts(_Model):
    objects_total: Count
    objects_kept: Count
    objects_dropped: Count
    drop_reasons: dict[str, Count]
    grasps_total: Count
    grasps: SplitCounts
    grasps_success: Count
    grasps_failure: Count
    points_per_cloud: Count


class Layout(_Model):
    """Where each part of the release is."""

    objects: ReleasePath
    grasps: Annotated[list[ReleasePath], Field(min_length=1)]
    clouds: ReleasePath
    meshes: ReleasePath
    hand: ReleasePath
    data_card: ReleasePath


class FileEntry(_Model):
    sha256: Sha256
    bytes: Count


ModelT = TypeVar("ModelT", bound=BaseModel)


class ReleaseIdentity(_Model):
    """The identity and provenance every release kind's manifest holds; each kind adds its
    ``kind`` literal, its ``format_version`` and its content on top."""

    name: Annotated[str, Field(pattern=NAME)]
    version: Annotated[
        str, Field(pattern=SEMVER, description="Semantic version of the content; immutable.")
    ]
    software: Software
    pipeline_config: Annotated[
        dict[str, Any],
        Field(
            description="The resolved pipeline config with effective settings, as far as this "
            "release depends on it: the pipeline identity and the sections of the stages it is "
            "made from (PipelineConfig.resolved_for)."
        ),
    ]
    pipeline_config_sha256: Annotated[
        Sha256, Field(description="sha256 of the canonical JSON of pipeline_config.")
    ]


class GraspManifest(ReleaseIdentity):
    """``RELEASE/manifest.json`` of a grasp release: identity, provenance, layout, hashes.

    It holds no timestamps: the same inputs give the same bytes, so the sha256 of
    manifest.json is the content hash of the whole release.
    """

    model_config = ConfigDict(title="graspdata grasp release manifest (RELEASE/manifest.json)")

    kind: Literal["grasps"]
    format_version: Annotated[
        str, Field(pattern=SEMVER, description="Version of this release layout.")
    ]
    simulation: Simulation
    hand: Hand
    filter: Filter
    split: Split
    order: Order
    counts: Counts
    experience_order: Annotated[
        list[Name], Field(description="object_ids of the kept objects, e_1 ... e_n.")
    ]
    layout: Layout
    files: Annotated[
        dict[ReleasePath, FileEntry],
        Field(description="Every file except manifest.json: relative path -> sha256, size."),
    ]

    @model_validator(mode="before")
    @classmethod
    def _upgrade(cls, data: Any) -> Any:
        """Read a 2.x manifest (no ``kind``) as a grasp release."""
        if isinstance(data, dict) and "kind" not in data:
            if str(data.get("format_version", "")).split(".")[0] == "2":
                return {"kind": KIND, **data}
        return data

    @model_validator(mode="after")
    def _unique_order(self) -> GraspManifest:
        if len(set(self.experience_order)) != len(self.experience_order):
            raise ValueError("experience_order lists an object twice")
        return self


def validation_problems(error: ValidationError) -> list[str]:
    """One line per problem, ``where: what`` (as the checks print them)."""
    problems = []
    for item in error.errors(include_url=False):
        loc = [str(p) for p in item["loc"]]
        if loc and loc[-1] == "[key]":  # a bad key of a mapping: name the mapping
            loc = loc[:-2]
        message = item["msg"]
        rule = RULES.get(str(item.get("ctx", {}).get("pattern")))
        if item["type"] == "string_pattern_mismatch" and rule:
            message = f"{item['input']!r} breaks the rule: {rule}"
        problems.append(f"{'/'.join(loc) or '<top level>'}: {message}")
    return problems


def parse_grasp_manifest(data: Any) -> tuple[GraspManifest | None, list[str]]:
    """The typed manifest, or None with every way ``data`` breaks the model.

    A format this package cannot read is named as such before the model is tried.
    """
    version = data.get("format_version") if isinstance(data, dict) else None
    major = str(version).split(".")[0]
    if isinstance(version, str) and major.isdigit() and int(major) not in READABLE_MAJORS:
        readable = ", ".join(f"{m}.x" for m in READABLE_MAJORS)
        return None, [
            f"format_version {version} cannot be read by this graspdata (reads {readable})"
        ]
    return parse_model(GraspManifest, data)


def parse_model(model: type[ModelT], data: Any) -> tuple[ModelT | None, list[str]]:
    """``data`` as ``model``, or None with every way it breaks the model."""
    try:
        return model.model_validate(data), []
    except ValidationError as error:
        return None, validation_problems(error)
