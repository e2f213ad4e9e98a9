"""The two JSON files of a hand folder, as typed models: ``hand.json`` and ``grasp_roles.json``.

A release ships its hand folder (``hand/``), so these files are published contracts
like the tables: ``schemas/hand.schema.json`` and ``schemas/grasp-roles.schema.json``
are generated from these models, and a hand folder that does not match them is refused
with the file and the field named, instead of a ``KeyError`` deep in the loader. Names
only: every number (limits, couplings, frames) comes from the compiled MJCF.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from graspdata.hand_folders import HandFolderError

Name = Annotated[str, Field(min_length=1)]
Names = Annotated[list[Name], Field(min_length=1)]
FileModel = TypeVar("FileModel", bound="_HandFile")


class _HandFile(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    schema_url: str | None = Field(
        None, alias="$schema", description="optional: the JSON Schema the file follows"
    )


class HandMetadata(_HandFile):
    """``hand.json``: the names and order of a hand's joints, actuators, digits and frames."""

    name: Name = Field(description="the hand's name (the registry's, for a shipped hand)")
    version: Name = Field(description="version of the hand folder")
    mjcf: str = Field(
        pattern=r"\.xml$", description="the MJCF file, relative to the folder and inside it"
    )
    fingers: Names = Field(description="the digits, thumb included, in θ order")
    joint_names: Names = Field(description="every hinge of the hand: the order of θ")
    actuator_names: Names = Field(
        description="one position actuator per actuated joint, in command order"
    )
    root_body: Name = Field(description="the wrist body (a free joint's body)")
    root_joint: Name = Field(description="the wrist's free joint")
    wrist_mocap_body: Name = Field(description="the mocap body that drives the wrist")
    wrist_weld: Name = Field(description="the weld equality between mocap body and wrist")
    palm_site: Name = Field(
        description="site of the palm frame: z the palm normal, x towards the fingers"
    )
    finger_bodies: dict[Name, Names] = Field(description="each digit's bodies, base to tip")
    fingertip_sites: Names = Field(description="one site per digit, in the order of fingers")

    @model_validator(mode="after")
    def _consistent(self) -> HandMetadata:
        parts = self.mjcf.replace("\\", "/").split("/")
        if self.mjcf.startswith("/") or ".." in parts:
            raise ValueError(f"mjcf {self.mjcf!r} must name a file inside the hand folder")
        if sorted(self.finger_bodies) != sorted(self.fingers):
            raise ValueError(
                f"finger_bodies names {sorted(self.finger_bodies)}, fingers {self.fingers}"
            )
        if len(self.fingertip_sites) != len(self.fingers):
            raise ValueError("fingertip_sites needs one site per finger")
        for field in ("fingers", "joint_names", "actuator_names", "fingertip_sites"):
            values = getattr(self, field)
            if len(set(values)) != len(values):
                raise ValueError(f"{field} repeats a name")
        return self


RoleJointEntry = tuple[Name, float, float]


class GraspRolesFile(_HandFile):
    """``grasp_roles.json``: how the hand-independent preshape families drive this hand.

    Each role entry is ``[joint, start, end]``: a role fraction f puts the joint at
    ``start + f * (end - start)`` of its range (0 open … 1 closed).
    """

    thumb: Name = Field(description="the opposing digit")
    fingers: Names = Field(
        description="the other digits in the order the families recruit them (the first "
        "pinches with the thumb)"
    )
    joints: dict[Name, dict[Name, list[RoleJointEntry]]] = Field(
        description="digit -> role (spread, proximal, medial) -> [joint, start, end] entries"
    )
    rest_fractions: dict[Name, float] = Field(
        default_factory=dict,
        description="every other actuated joint, held at this fraction of its range",
    )


def read_hand_file(path: Path, model: type[FileModel]) -> tuple[FileModel, bytes]:
    """``path`` validated as ``model``, and its bytes; a mismatch is one ``ValueError``."""
    raw = Path(path).read_bytes()
    try:
        return model.model_validate_json(raw.removeprefix(b"\xef\xbb\xbf")), raw
    except ValidationError as error:
        raise HandFolderError(f"{path}: not a valid {path.name}: {_problems(error)}") from None


def _problems(error: ValidationError) -> str:
    """The validation errors on one line: ``field.path: message; ...``."""
    parts = []
    for item in error.errors():
        where = ".".join(str(part) for part in item["loc"]) or "(the file)"
        parts.append(f"{where}: {item['msg']}")
    return "; ".join(parts)
