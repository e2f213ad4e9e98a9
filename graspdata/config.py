"""Pipeline configuration: TOML files validated against typed models.

Every key is known: a misspelt or unknown key, a wrong type or an out-of-range
value is a ``ConfigError`` whose one-line message names the file and the key
(``quickstart.toml: objects.processing.coacd.treshold: unknown key``). The
resolved config (all defaults filled in) is what stages hash for caching and
what releases store in their manifest.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from graspdata.stages import STAGE_NAMES, stage_order_problem, upstream_stages


def _known_hand(name: str) -> str:
    """A hand the registry knows (shipped, or listed in GRASPDATA_HAND_PATH): found when
    the config is read, not after the object stage."""
    from graspdata.hand_folders import available_hands, unknown_hand_message

    if name not in available_hands():
        raise ValueError(unknown_hand_message(name))
    return name


HandName = Annotated[str, AfterValidator(_known_hand)]

ObjectSourceName = Literal["ycb-like", "egad-like", "ycb-dir", "egad-dir", "mesh-dir"]
PROCEDURAL_SOURCES = ("ycb-like", "egad-like")
FOLDER_SOURCES = ("ycb-dir", "egad-dir", "mesh-dir")


class ConfigError(ValueError):
    """A pipeline config that cannot be used; the message is one line."""


class StrictModel(BaseModel):
    """Base for config sections: unknown keys are errors, values are immutable.

    Numbers and switches must be written as such: pydantic would read ``count = true``
    as 1, ``count = "3"`` as 3 and ``penetration = 0`` as false.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _no_coerced_scalars(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        for name, field in cls.model_fields.items():
            if name not in data:
                continue
            value, kinds = data[name], _scalar_kinds(field.annotation)
            switch = "bool" in kinds and not kinds & {"int", "float", "str"}
            if switch and not isinstance(value, bool) and isinstance(value, int | str):
                raise ValueError(f"{name}: expected true or false, got {value!r}")
            wrong = (bool,) if "bool" in kinds else (bool, str)
            if kinds & {"int", "float"} and "str" not in kinds and isinstance(value, wrong):
                raise ValueError(f"{name}: expected a number, got {value!r}")
        return data


def _scalar_kinds(annotation: Any) -> set[str]:
    """Which of bool, int, float, str an annotation (or its union members) is."""
    import types
    import typing

    members = (
        typing.get_args(annotation)
        if typing.get_origin(annotation) in (typing.Union, types.UnionType)
        else (annotation,)
    )
    return {kind.__name__ for kind in members if kind in (bool, int, float, str)}


class CoacdConfig(StrictModel):
    """coacd settings; the hull cap and the reduced hulls bound the MuJoCo step cost.

    Each hull keeps only the vertices that ``hull_tolerance_m`` needs, so the collision
    model covers the mesh within about that (``hull_gap_m``); ``max_ch_vertex`` is a
    backstop. Step rates and gaps are in ``docs/benchmarks.md`` (Objects).
    """

    threshold: float = Field(0.08, gt=0.0, le=1.0, description="concavity threshold")
    max_convex_hull: int = Field(16, ge=1, le=256)
    max_ch_vertex: int = Field(
        256, ge=8, le=1024, description="most vertices a reduced hull may keep"
    )
    hull_tolerance_m: float = Field(
        0.0005,
        ge=0.0,
        le=0.01,
        description="a hull keeps adding its vertices until none is farther outside (m)",
    )
    preprocess_resolution: int = Field(40, ge=10, le=200)
    resolution: int = Field(2000, ge=100, le=100000)
    mcts_iterations: int = Field(100, ge=10, le=1000)
    convex_volume_ratio: float = Field(
        0.995,
        gt=0.5,
        le=1.0,
        description="a mesh whose volume / hull volume exceeds this is its own single hull",
    )


class ProcessingConfig(StrictModel):
    """How every object mesh is validated, repaired and prepared for simulation."""

    units: Literal["auto", "m", "cm", "mm"] = "auto"
    density_kg_m3: float = Field(500.0, gt=1.0, le=25000.0)
    point_count: int = Field(2048, ge=16, le=1_000_000)
    point_sampling: Literal["uniform", "farthest"] = "farthest"
    min_extent_m: float = Field(0.01, gt=0.0, description="smallest plausible largest extent")
    max_extent_m: float = Field(0.6, gt=0.0, description="largest plausible largest extent")
    fragment_volume_fraction: float = Field(
        0.02, ge=0.0, lt=0.5, description="bodies smaller than this share are dropped as debris"
    )
    min_hull_volume_fraction: float = Field(
        0.02,
        ge=0.0,
        lt=1.0,
        description="a built object must fill at least this share of its source's convex "
        "hull (catches slivers and shells left by a failed repair)",
    )
    remesh_resolution: int = Field(
        96, ge=16, le=512, description="voxels along the largest extent for a robust remesh"
    )
    coacd: CoacdConfig = CoacdConfig()


class ObjectSetConfig(StrictModel):
    """One set of objects: a procedural family or a folder of meshes on disk."""

    source: ObjectSourceName
    path: Path | None = None
    count: int | None = Field(None, ge=1, le=100_000)
    seed: int | None = Field(None, ge=0, description="defaults to the pipeline seed")
    cells: list[str] | None = Field(None, description="egad-like: grid cells such as A0, G6")
    mass_kg: float | None = Field(None, gt=0.0, description="same mass for every object")
    scale: float | None = Field(
        None,
        gt=0.0,
        description="multiply the file's coordinates by this to get metres (overrides "
        "processing.units), e.g. a ShapeNet/ACRONYM object's scale",
    )
    scales: Path | None = Field(
        None,
        description="a CSV (name,scale) or JSON ({name: scale}) file of per-file scales; "
        "a name is an object's name, its file's path relative to the folder, or its id",
    )

    @model_validator(mode="after")
    def _check_source_arguments(self) -> ObjectSetConfig:
        if self.source in FOLDER_SOURCES and self.path is None:
            raise ValueError(f"source {self.source!r} needs a path")
        if self.source in PROCEDURAL_SOURCES and self.path is not None:
            raise ValueError(f"source {self.source!r} is procedural and takes no path")
        if self.source in PROCEDURAL_SOURCES and (self.scale or self.scales):
            raise ValueError(f"source {self.source!r} is procedural: it is built in metres")
        if self.cells is not None and self.source != "egad-like":
            raise ValueError("cells applies to the egad-like source only")
        for cell in self.cells or ():
            if not re.fullmatch(r"[A-G][0-6]", cell):
                raise ValueError(f"cells: {cell!r} is not an egad-like evaluation cell (A0 … G6)")
        if self.cells is not None and len(set(self.cells)) < len(self.cells):
            raise ValueError("cells: a cell is listed twice")
        return self


class ObjectsStageConfig(StrictModel):
    """The object stage: which sets to build and how to process them."""

    sets: list[ObjectSetConfig] = Field(min_length=1)
    processing: ProcessingConfig = ProcessingConfig()


GraspTypeName = Literal[
    "large_wrap", "precision_sphere", "palmar_pinch", "parallel_extension", "pen_pinch"
]


class SampleStageConfig(StrictModel):
    """Grasp candidates per object: the palm approaches surface points along their normals.

    The scheme and the jitter follow the published DLR/HIT Hand II dataset (FFHNet:
    ±0.01 m distance noise, roll ±0.7 rad, pitch/yaw ±0.3 rad). Its palm distances
    (0.045-0.115 m) are measured from a different palm frame and without an approach
    phase; here the palm centre sits ``aim_offset_m`` beside the point (so the point
    faces the fingers) and ``palm_distance_m`` above it, and the trial's approach
    sweep then closes in. The defaults were chosen by measured yield on the YCB-like
    set (docs/benchmarks.md).
    """

    hand: HandName = "dlr_hit_2"
    candidates_per_object: int = Field(300, ge=1, le=1_000_000)
    palm_distance_m: tuple[float, float] = (0.005, 0.03)
    distance_noise_m: float = Field(0.01, ge=0.0, le=0.1)
    aim_offset_m: float = Field(
        0.09,
        ge=-0.2,
        le=0.3,
        description="the sampled surface point sits this far from the palm centre along the "
        "palm's finger axis: in front of the finger bases, where the closing fingers reach",
    )
    approach_offset_m: float = Field(
        0.04,
        ge=0.0,
        le=0.2,
        description="the pre-grasp sits this far behind the sampled palm pose along the palm "
        "normal; the trial's approach sweep closes the gap until first contact",
    )
    roll_jitter_rad: float = Field(0.7, ge=0.0, le=3.1416)
    tilt_jitter_rad: float = Field(0.3, ge=0.0, le=1.5708)
    aligned_roll_fraction: float = Field(
        0.7,
        ge=0.0,
        le=1.0,
        description="share of candidates whose fingers start across the object's long axis",
    )
    grasp_types: dict[GraspTypeName, float] = Field(
        default_factory=lambda: {
            "large_wrap": 3.0,
            "precision_sphere": 1.0,
            "palmar_pinch": 1.0,
            "parallel_extension": 1.0,
            "pen_pinch": 1.0,
        },
        description="relative sampling weight of each preshape type",
    )
    max_attempts_per_candidate: int = Field(
        20, ge=1, le=1000, description="collision-free pre-grasp tries before giving up"
    )

    @model_validator(mode="after")
    def _check_ranges(self) -> SampleStageConfig:
        low, high = self.palm_distance_m
        if not 0.0 < low <= high <= 0.5:
            raise ValueError("palm_distance_m must satisfy 0 < low <= high <= 0.5")
        if not self.grasp_types or min(self.grasp_types.values()) < 0:
            raise ValueError("grasp_types needs non-negative weights, at least one positive")
        if sum(self.grasp_types.values()) <= 0:
            raise ValueError("grasp_types needs at least one positive weight")
        return self


SEMVER_PATTERN = (
    r"^(0|[1-9]\d*)\.(0|[1-9]\d*)\.(0|[1-9]\d*)"
    r"(?:-((?:0|[1-9]\d*|\d*[a-zA-Z-][0-9a-zA-Z-]*)(?:\.(?:0|[1-9]\d*|\d*[a-zA-Z-][0-9a-zA-Z-]*))*))?"
    r"(?:\+([0-9a-zA-Z-]+(?:\.[0-9a-zA-Z-]+)*))?$"
)


class FilterStageConfig(StrictModel):
    """Which objects enter a release (seed 000 drops objects with few effective grasps).

    An object is kept when the object stage accepted it, it has trials, at least
    ``min_successes`` of them succeeded and its yield (successes / candidates) is at
    least ``min_yield``.
    """

    min_successes: int = Field(1, ge=1, description="successful grasps an object needs")
    min_yield: float = Field(0.0, ge=0.0, le=1.0, description="successes / candidates needed")


class SplitRatios(StrictModel):
    """Relative sizes of the train/val/test splits (weights; normalised by their sum)."""

    train: float = Field(6.0, ge=0.0)
    val: float = Field(2.0, ge=0.0)
    test: float = Field(2.0, ge=0.0)

    @model_validator(mode="after")
    def _check_positive_total(self) -> SplitRatios:
        if self.train + self.val + self.test <= 0.0:
            raise ValueError("split ratios need a positive sum")
        return self


class SplitStageConfig(StrictModel):
    """Per-object train/val/test split of the released grasps (6:2:2 as in seed 000)."""

    ratios: SplitRatios = SplitRatios()
    seed: int | None = Field(None, ge=0, description="defaults to the pipeline seed")
    include_failures: bool = Field(
        False,
        description="release failed trials too (split stratified by success); "
        "default: successful grasps only, as in seed 000",
    )


class ExperienceOrderConfig(StrictModel):
    """The order e_1 ... e_n of the kept objects in the continual-learning stream."""

    mode: Literal["listed", "shuffle", "sorted"] = "listed"
    object_ids: list[str] | None = Field(
        None, description="listed: the order itself (default: the object table's order)"
    )
    column: str | None = Field(
        None, description="sorted: a column of the release objects table (yield, family, ...)"
    )
    descending: bool = False
    seed: int | None = Field(None, ge=0, description="shuffle: defaults to the pipeline seed")

    @model_validator(mode="after")
    def _check_mode_arguments(self) -> ExperienceOrderConfig:
        if self.mode == "sorted" and self.column is None:
            raise ValueError("mode 'sorted' needs a column")
        if self.mode != "sorted" and self.column is not None:
            raise ValueError("column applies to mode 'sorted' only")
        if self.mode != "listed" and self.object_ids is not None:
            raise ValueError("object_ids applies to mode 'listed' only")
        if self.mode != "shuffle" and self.seed is not None:
            raise ValueError("seed applies to mode 'shuffle' only")
        return self


class ReleaseStageConfig(StrictModel):
    """A published, versioned dataset: ``RELEASES/<name>/<version>/``."""

    name: str | None = Field(
        None,
        pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
        description="release name; defaults to the pipeline name",
    )
    version: str = Field(
        "1.0.0",
        description="semantic version MAJOR.MINOR.PATCH",
        json_schema_extra={"pattern": SEMVER_PATTERN},
    )
    license: str = Field("cc-by-4.0", min_length=1, description="SPDX-style id for the card")
    order: ExperienceOrderConfig = ExperienceOrderConfig()
    max_rows_per_file: int = Field(
        500_000, ge=1, description="grasp rows per part file (objects are never split)"
    )
    dir: Path | None = Field(
        None,
        exclude=True,  # where a release goes is no part of its content or cache keys
        description="the RELEASES folder to publish into (relative: to the config file's "
        "folder); default ./releases of the current folder; --releases wins",
    )

    @field_validator("version")
    @classmethod
    def _check_semver(cls, value: str) -> str:
        if not re.match(SEMVER_PATTERN, value):
            raise ValueError(f"{value!r} is not a semantic version (MAJOR.MINOR.PATCH)")
        return value


class PublishedStageSection(StrictModel):
    """A stage that publishes its own release ``RELEASES/<name>/<version>``."""

    name: str | None = Field(
        None,
        pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
        description="release name; defaults to '<pipeline name>-<stage>'",
    )
    version: str = Field("1.0.0", json_schema_extra={"pattern": SEMVER_PATTERN})
    license: str = Field("cc-by-4.0", min_length=1)


CornellBenchmarkName = Literal["shape", "width5", "width10", "object"]
_WIDTH_TASKS = {"width5": 5, "width10": 10}


class CornellStageConfig(PublishedStageSection):
    """Cornell-format synthesis of the object stage's objects, then the four CL benchmarks.

    Images go to ``WORKDIR/cornell/data`` (the real Cornell layout), the benchmarks to
    ``WORKDIR/cornell/benchmarks/<name>`` and, published, to the release
    ``RELEASES/<name>/<version>`` (``graspdata.cornell.stage``).
    """

    images: int = Field(36, ge=1, le=9900, description="images to synthesize (ids 0100 on)")
    seed: int | None = Field(None, ge=0, description="defaults to the pipeline seed")
    benchmarks: list[CornellBenchmarkName] = Field(
        default_factory=lambda: ["shape", "width5", "width10", "object"], min_length=1
    )
    train_fraction: float = Field(0.75, gt=0.0, le=1.0, description="train share of each task")

    @model_validator(mode="after")
    def _check_benchmarks(self) -> CornellStageConfig:
        if len(set(self.benchmarks)) != len(self.benchmarks):
            raise ValueError("benchmarks lists a benchmark twice")
        for name, tasks in _WIDTH_TASKS.items():
            if name in self.benchmarks and self.images < tasks:
                raise ValueError(f"{name} needs at least {tasks} images, got {self.images}")
        return self


class SimulateStageConfig(StrictModel):
    """The validation trial of every candidate (seed 000's MuJoCo protocol).

    ``params`` overrides fields of ``graspdata.trial_params.SimParams`` (numerics such as
    ``timestep_s``, ``impratio``, ``contact_solref``, and protocol durations and
    thresholds); every field, overridden or not, is stored with the trials and hashed
    into each record's ``params_sha256``.
    """

    params: dict[str, Any] = Field(default_factory=dict)
    penetration: bool = Field(True, description="measure penetration depth and volume")
    audit_trials: int = Field(
        0, ge=0, le=100_000, description="re-run this many random trials at half the timestep"
    )

    @model_validator(mode="after")
    def _check_params(self) -> SimulateStageConfig:
        self.sim_params()
        return self

    def sim_params(self) -> Any:
        """The resolved ``SimParams`` (defaults + overrides); ValueError names a bad key."""
        from graspdata.trial_params import SimParams, from_overrides

        return from_overrides(SimParams, self.params, "params")


TactileDirection = Literal["top", "right", "back"]


class TactileStageConfig(PublishedStageSection):
    """Seed 002's visual-tactile grasp trials and their release (``graspdata.tactile``).

    Objects come from the object stage: ``object_ids`` in that order, else the accepted
    objects of ``families`` (all families when unset), at most ``max_objects``.
    ``protocol`` overrides fields of ``graspdata.tactile.protocol.TactileProtocol``
    (durations, thresholds, ``image_width_px``...) and ``params`` fields of
    ``graspdata.trial_params.SimParams``; both are stored with the release and hashed.
    """

    hand: HandName = "dlr_hit_2"
    object_ids: list[str] | None = Field(None, min_length=1)
    families: list[str] | None = Field(None, min_length=1)
    max_objects: int | None = Field(None, ge=1, le=100_000)
    weight_levels: dict[str, float] = Field(
        default_factory=lambda: {"empty": 0.0, "half": 0.5, "full": 1.0},
        description="level name -> filled share of the container's fill volume (seed 002: "
        "empty, half, full)",
    )
    empty_mass_kg: float | None = Field(
        None, gt=0.0, description="mass of every empty container; default: the object table's"
    )
    fill_density_kg_m3: float = Field(1000.0, gt=0.0, description="water, as in seed 002")
    fill_volume_fraction: float = Field(
        0.8, gt=0.0, le=1.0, description="share of the object's volume a full fill takes"
    )
    force_levels_ma: list[int] = Field(
        default_factory=lambda: [50, 100, 150], min_length=1, description="motor currents (mA)"
    )
    directions: list[TactileDirection] = Field(
        default_factory=lambda: ["top", "right", "back"], min_length=1
    )
    trials_per_condition: int = Field(10, ge=1, le=10_000)
    seed: int | None = Field(None, ge=0, description="defaults to the pipeline seed")
    test_fraction: float = Field(0.2, ge=0.0, lt=1.0, description="seed 002: 80:20")
    protocol: dict[str, Any] = Field(default_factory=dict)
    params: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _check_levels(self) -> TactileStageConfig:
        if not self.weight_levels:
            raise ValueError("weight_levels needs at least one level")
        for level, fraction in self.weight_levels.items():
            if not re.match(r"^[A-Za-z0-9-]+$", level) or not 0.0 <= fraction <= 1.0:
                raise ValueError(f"weight_levels.{level}: needs a plain name and 0 <= fill <= 1")
        for values, what in (
            (self.force_levels_ma, "force_levels_ma"),
            (self.directions, "directions"),
        ):
            if len(set(values)) != len(values):
                raise ValueError(f"{what} lists a value twice")
        if min(self.force_levels_ma) <= 0:
            raise ValueError("force_levels_ma must be positive currents")
        if not re.match(SEMVER_PATTERN, self.version):
            raise ValueError(f"version {self.version!r} is not a semantic version")
        self.tactile_protocol()
        self.sim_params()
        return self

    def tactile_protocol(self) -> Any:
        """The resolved ``TactileProtocol``; ValueError names a bad key."""
        from graspdata.tactile.protocol import protocol_from_overrides

        return protocol_from_overrides(self.protocol)

    def sim_params(self) -> Any:
        """The resolved ``SimParams`` (the protocol's physics defaults, then ``params``)."""
        from graspdata.tactile.protocol import sim_params_from_overrides

        return sim_params_from_overrides(self.params)


StageName = Literal[STAGE_NAMES]  # type: ignore[valid-type]  # from the registry


class PipelineSection(StrictModel):
    """The ``[pipeline]`` table: identity, seed and the stages to run in order."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
    seed: int = Field(0, ge=0)
    stages: list[StageName] = Field(min_length=1)

    @field_validator("stages")
    @classmethod
    def _check_order(cls, stages: list[str]) -> list[str]:
        problem = stage_order_problem(stages)
        if problem:
            raise ValueError(problem)
        return stages


class EvaluateStageConfig(StrictModel):
    """Closed-loop evaluation of generated grasps (``graspdata evaluate``).

    ``predictions`` are tables of generated grasps (``schemas/predictions.schema.json``),
    ``objects`` a release or workdir with the meshes, hand and trial parameters; the
    pre-grasp is derived from each grasp (``graspdata.evaluation.pregrasp``).
    """

    predictions: list[Path] = Field(min_length=1)
    objects: Path
    methods: list[Annotated[str, Field(min_length=1)]] | None = Field(
        None,
        min_length=1,
        description="a name per predictions file (default: its method column or file name)",
    )
    backoff_m: float | None = Field(
        None,
        gt=0.0,
        le=0.2,
        description="pre-grasp back-off along the palm normal; default: the source's trial "
        "approach distance, so the sweep ends at the generated pose",
    )
    open_fraction: float = Field(
        0.06, ge=0.0, le=0.5, description="flexion joints opened to this share of their range"
    )
    squeeze_margin_rad: float = Field(
        0.2, ge=0.0, le=1.0, description="closing target beyond the generated θ"
    )
    penetration: bool = Field(True, description="measure penetration depth and volume")

    @field_validator("predictions", mode="before")
    @classmethod
    def _one_or_more(cls, value: Any) -> Any:
        return [value] if isinstance(value, str | Path) else value

    @model_validator(mode="after")
    def _check_methods(self) -> EvaluateStageConfig:
        if self.methods is not None and len(self.methods) != len(self.predictions):
            raise ValueError("methods needs one name per predictions file")
        return self


class PipelineConfig(StrictModel):
    """A whole pipeline config file."""

    pipeline: PipelineSection
    objects: ObjectsStageConfig | None = None
    sample: SampleStageConfig | None = None
    filter: FilterStageConfig | None = None
    split: SplitStageConfig | None = None
    release: ReleaseStageConfig | None = None
    cornell: CornellStageConfig | None = None
    simulate: SimulateStageConfig | None = None
    tactile: TactileStageConfig | None = None
    evaluate: EvaluateStageConfig | None = None

    @model_validator(mode="after")
    def _check_stage_sections(self) -> PipelineConfig:
        for stage in self.pipeline.stages:
            # a stage that takes settings has a section model here; one that takes none
            # (the README's smallest stage) needs no section
            if stage in type(self).model_fields and getattr(self, stage) is None:
                raise ValueError(f"stage {stage!r} is listed but has no [{stage}] section")
        return self

    def resolved(self) -> dict[str, Any]:
        """The config with every default filled in, as plain JSON-able data."""
        return self.model_dump(mode="json")

    def resolved_for(self, stage: str) -> dict[str, Any]:
        """The resolved config as far as ``stage``'s output depends on it: the pipeline's
        name and seed, the listed stages among ``stage`` and those it reads, and their
        sections. A release records this, so changing another stage's section (a Cornell
        benchmark list, an evaluation's predictions) leaves the release as it was.
        """
        needed = upstream_stages(stage)
        data = self.resolved()
        pipeline = {**data["pipeline"]}
        pipeline["stages"] = [s for s in pipeline["stages"] if s in needed]
        return {"pipeline": pipeline, **{name: data[name] for name in needed if name in data}}


def _format_location(location: tuple[Any, ...]) -> str:
    parts: list[str] = []
    for item in location:
        if isinstance(item, int):
            parts.append(f"[{item}]")
        else:
            parts.append(("." if parts else "") + str(item))
    return "".join(parts) or "<top level>"


def _first_error(error: ValidationError) -> str:
    details = error.errors()[0]
    location = _format_location(tuple(details.get("loc", ())))
    if details["type"] == "extra_forbidden":
        return f"{location}: unknown key"
    if details["type"] == "missing":
        return f"{location}: required key is missing"
    message = details["msg"].removeprefix("Value error, ")
    return f"{location}: {message}"


def parse_config(
    data: dict[str, Any], origin: str = "<config>", base_dir: Path | None = None
) -> PipelineConfig:
    """Validate config data; relative set paths are taken relative to ``base_dir``."""
    try:
        config = PipelineConfig.model_validate(data)
    except ValidationError as error:
        raise ConfigError(f"{origin}: {_first_error(error)}") from None
    if base_dir is None:
        return config
    if config.objects is not None:
        sets = [_rebased(s, base_dir, ("path", "scales")) for s in config.objects.sets]
        config = config.model_copy(
            update={"objects": config.objects.model_copy(update={"sets": sets})}
        )
    if config.evaluate is not None:
        evaluate = _rebased(config.evaluate, base_dir, ("predictions", "objects"))
        config = config.model_copy(update={"evaluate": evaluate})
    if config.release is not None:
        config = config.model_copy(update={"release": _rebased(config.release, base_dir, ("dir",))})
    return config


_Section = TypeVar("_Section", bound=BaseModel)


def _rebased(model: _Section, base_dir: Path, keys: tuple[str, ...]) -> _Section:
    """``model`` with its relative paths (a path or a list of them) under ``keys`` taken
    relative to ``base_dir``, the config file's folder."""

    def rebase(path: Path) -> Path:
        return path if path.is_absolute() else (base_dir / path).resolve()

    update: dict[str, Any] = {}
    for key in keys:
        value = getattr(model, key)
        if isinstance(value, list):
            update[key] = [rebase(path) for path in value]
        elif value is not None:
            update[key] = rebase(value)
    return model.model_copy(update=update) if update else model


def load_config(path: Path) -> PipelineConfig:
    """Read and validate a pipeline TOML file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: a folder, not a pipeline config file") from None
    except UnicodeDecodeError as error:
        raise ConfigError(
            f"{path}: not UTF-8 text ({error.reason} at byte {error.start})"
        ) from None
    except OSError as error:
        raise ConfigError(f"{path}: cannot read ({error.strerror or error})") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error})") from None
    return parse_config(data, origin=path.name, base_dir=path.parent)
