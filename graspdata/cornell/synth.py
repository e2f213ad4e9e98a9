"""Cornell-format synthesis: top-down RGB-D images of our objects with antipodal grasps.

``graspdata cornell synth --objects WORKDIR --out DIR`` reads the object stage's
table (objects with status ``rejected`` are skipped), puts each object on a table,
lets MuJoCo settle it, renders it from above and writes images, point clouds,
positive and negative rectangles, ``z.txt`` and backgrounds in the real Cornell
layout, so :func:`graspdata.cornell.reader.open_cornell`, the benchmarks and any
GG-CNN-style loader read it. Every choice, with its value:

**Images and ids.** Image ids start at 0100 (Cornell's first id) and run on without
Cornell's 0950-0999 gap, so folders are ``01``, ``02``, ... (at most 9900 images).
Objects are taken in table order; each gets a contiguous block of ids, the blocks
differing by at most one image, larger first (Cornell's ids are grouped by object
too). An object without a graspable pose after ``3 * quota + 5`` seeded drops
(e.g. a ball wider than the gripper) is reported as ``no graspable pose`` and its
share goes to the objects after it. An image is only kept with at least one
positive rectangle (GG-CNN crops around the rectangles and fails without any).

**z.txt.** One line per image: ``XXXX <object id> <category>``, where the object id
is the object's 1-based position among the usable objects of the table (Cornell's
ids are integers; ``synth.json`` maps them back to our ``object_id``) and the
category is the object's ``family`` (``mug``, ``tomato_soup_can``, ``C2`` ...;
whitespace becomes ``_``). The Shape benchmark maps families with the shipped shape
map, which has the 20 YCB-like families; EGAD-like cells and mesh-folder families
other than Cornell names stay unmapped and are reported, never guessed.

**Scene** (:mod:`graspdata.cornell.scene`): table top at world ``z = 0``; one object
dropped in a seeded random orientation and settled by physics, then turned by a
seeded yaw and moved up to 3 cm off the optical axis; one capture *session* per
object: seeded table colour (white laminate, light wood or pale grey, jittered), the
object's family colour (jittered), one shadow-casting spot light at a seeded
position 1.5 m up, seeded ambient light. The session's empty table is the object's
background ``pcdb_<object id>.png`` (``backgroundMapping.txt``).

**Camera and frames** (:mod:`graspdata.cornell.camera`): 640x480 pinhole looking
straight down from 0.65 m, ``fovy`` 42.5 degrees (fx = fy = 617.2 px, cx = 319.5,
cy = 239.5, like a RealSense D435 colour stream); MuJoCo renders RGB and z-depth
offscreen (geom groups 0 and 2: table and the object's visual mesh; hulls hidden).
The PCD files hold every pixel with a surface in view (``index = row * 640 + col``),
in mm in a virtual *robot base* frame at the camera centre (x forward = image up,
y left, z up), so GG-CNN's depth, the Euclidean distance from the base / 1000, is the
camera's range image in metres.

**Grasps** (:mod:`graspdata.cornell.antipodal`): horizontal contact pairs from ray
casts through the visual mesh, antipodal within friction cones of mu = 0.5 (26.6
degrees), for a Robotiq 2F-85-like gripper: opening <= 0.085 m including 5 mm jaw
clearance per side (more where a finger needs room to come down), 2 cm wide pads,
1 cm thick fingers reaching 5 cm below the palm, fingertips 5 mm below the contacts
and at least 2 mm above the table. Up to 8 positives (``cpos``) and 4 negatives
(``cneg``: executable but outside a friction cone by more than 10 degrees) per
image, in sampled order, none a near-copy (centres < 20 px apart and axes < 20
degrees apart) of another. Rectangle: opening = the projected distance between the
open jaws (contact distance + clearances), jaw size = the 2 cm pad projected at
the grasp's depth (about 20 px), corners to 0.01 px.

**Determinism.** Everything random comes from ``numpy.random.default_rng`` seeded
by ``(seed, crc32(object_id), stream, attempt)``; MuJoCo and embree are
deterministic on one machine, so one seed gives byte-identical files there.
``synth.json`` records the settings, the object map, every pose and every grasp's
contacts; its ``synthesis_key`` hashes the inputs so a pipeline rerun can reuse it.
"""

from __future__ import annotations

import json
import math
import time
import zlib
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from graspdata import __version__
from graspdata.atomic import sha256_json
from graspdata.closing import Closing
from graspdata.cornell.antipodal import (
    ContactPairs,
    GraspSampling,
    Gripper,
    ImageGrasps,
    find_image_grasps,
)
from graspdata.cornell.antipodal import describe as describe_grasping
from graspdata.cornell.camera import BASE_FRAME_TEXT, Camera
from graspdata.cornell.scene import RestingPose, TableScene, session_appearance
from graspdata.cornell.writer import CornellRecord, CornellWriter
from graspdata.objects.table import read_records
from graspdata.progress import progress_bar
from graspdata.stage import StageInputError
from graspdata.workdir import objects_dir

SYNTH_FORMAT = "graspdata.cornell.synth/1"
SYNTH_VERSION = 1  # bump when the same inputs would give different files
MANIFEST_NAME = "synth.json"
FIRST_IMAGE_ID = 100
MAX_IMAGES = 9999 - FIRST_IMAGE_ID + 1
POSE_ATTEMPTS_PER_IMAGE = 3
EXTRA_POSE_ATTEMPTS = 5
USABLE_STATUSES = ("ok", "repaired")
_SESSION_STREAM = 0
_POSE_STREAM = 1
_DECIMALS = 6  # manifest numbers: micrometres and micro-radians are plenty


class SynthesisError(StageInputError):
    """Synthesis cannot run on this input (no usable objects, nothing graspable ...)."""


@dataclass(frozen=True)
class SynthObject:
    """A usable object of the object table, with the integer id z.txt gives it."""

    object_id: str
    family: str
    directory: Path
    cornell_id: int
    cache_key: str | None

    @property
    def category(self) -> str:
        """The family as one z.txt word."""
        return "_".join(self.family.split()) or "object"


@dataclass(frozen=True)
class SynthSettings:
    """Camera, gripper and sampling of a synthesis run (all documented defaults)."""

    camera: Camera = field(default_factory=Camera)
    gripper: Gripper = field(default_factory=Gripper)
    sampling: GraspSampling = field(default_factory=GraspSampling)

    def describe(self) -> dict[str, Any]:
        """The settings as JSON-able data for the manifest and the cache key."""
        return {
            "camera": self.camera.describe(),
            "base_frame": BASE_FRAME_TEXT,
            **describe_grasping(self.gripper, self.sampling),
        }


@dataclass(frozen=True)
class SynthImage:
    """One synthesized image: what the writer needs and what the manifest records."""

    record: CornellRecord
    pose: RestingPose
    pose_attempt: int
    grasps: ImageGrasps

    def manifest_entry(self, obj: SynthObject) -> dict[str, Any]:
        """Pose, counts and the contacts behind every rectangle of this image."""
        return {
            "image_id": self.record.image_id,
            "object_id": obj.object_id,
            "cornell_object_id": obj.cornell_id,
            "category": obj.category,
            "pose_attempt": self.pose_attempt,
            "pose": _rounded(asdict(self.pose)),
            "positives": len(self.record.positives),
            "negatives": len(self.record.negatives),
            "candidate_pairs": self.grasps.candidates,
            "executable_pairs": self.grasps.executable,
            "valid_pixels": int(np.all(np.isfinite(self.record.points_mm), axis=2).sum()),
            "positive_contacts": _contacts(self.grasps.positive_pairs),
            "negative_contacts": _contacts(self.grasps.negative_pairs),
        }


@dataclass
class SynthesisSummary:
    """What a synthesis run wrote (or found already written, ``reused``)."""

    out_dir: Path
    manifest: dict[str, Any]
    seconds: float
    reused: bool = False

    @property
    def images_written(self) -> int:
        """Images in the dataset (fewer than requested if objects had no graspable pose)."""
        return len(self.manifest["images"])

    @property
    def images_requested(self) -> int:
        """The ``images`` the run was asked for."""
        return int(self.manifest["images_requested"])

    @property
    def ungraspable(self) -> list[str]:
        """Object ids that had no graspable pose."""
        return [
            o["object_id"] for o in self.manifest["objects"] if o["status"] == "no graspable pose"
        ]

    @property
    def images_per_second(self) -> float:
        """Synthesis speed of this run, writing included."""
        return self.images_written / self.seconds if self.seconds > 0 else math.inf


# --- inputs ---------------------------------------------------------------------------


def synthesis_objects(workdir: Path) -> list[SynthObject]:
    """The object table's usable objects in table order, numbered 1, 2, ... for z.txt."""
    rows = read_records(workdir)
    if not rows:
        raise SynthesisError(
            f"{workdir}: no object table (objects/objects.parquet); run "
            "'graspdata objects build ...' or a pipeline with the objects stage first"
        )
    usable = [row for row in rows if row["status"] in USABLE_STATUSES]
    if not usable:
        raise SynthesisError(f"{workdir}: all {len(rows)} objects are rejected")
    root = objects_dir(workdir)
    return [
        SynthObject(
            object_id=row["object_id"],
            family=row["family"],
            directory=root / row["object_id"],
            cornell_id=index,
            cache_key=row.get("cache_key"),
        )
        for index, row in enumerate(usable, start=1)
    ]


def synthesis_key(
    objects: list[SynthObject], images: int, seed: int, settings: SynthSettings
) -> str:
    """Hash of everything that determines the synthesized files."""
    return sha256_json(
        {
            "version": SYNTH_VERSION,
            "images": images,
            "seed": seed,
            "settings": settings.describe(),
            "objects": [[o.object_id, o.family, o.cache_key] for o in objects],
        }
    )


def read_manifest(out_dir: Path) -> dict[str, Any] | None:
    """``synth.json`` of a synthesized folder, ``None`` if there is none (or unreadable)."""
    path = Path(out_dir) / MANIFEST_NAME
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


# --- one object's capture session -----------------------------------------------------


def _rng(seed: int, obj: SynthObject, *stream: int) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(obj.object_id.encode()), *stream])


def max_pose_attempts(quota: int) -> int:
    """Drops tried for ``quota`` images before the object's share is given up."""
    return POSE_ATTEMPTS_PER_IMAGE * quota + EXTRA_POSE_ATTEMPTS


class ObjectSession(Closing):
    """One object on the table under one seeded appearance: its background and images."""

    def __init__(self, obj: SynthObject, seed: int, settings: SynthSettings) -> None:
        self.obj = obj
        self.seed = seed
        self.settings = settings
        self.appearance = session_appearance(obj.family, _rng(seed, obj, _SESSION_STREAM))
        self.scene = TableScene(obj.directory, settings.camera, self.appearance)
        self.poses_tried = 0

    def close(self) -> None:
        """Release the scene's renderer."""
        self.scene.close()

    def background(self) -> np.ndarray:
        """The empty table under this session's light (Cornell's ``pcdb_XXXX.png``)."""
        return self.scene.render_rgb(with_object=False)

    def images(self, quota: int, first_image_id: int) -> Iterator[SynthImage]:
        """Up to ``quota`` images with ids from ``first_image_id``, one per graspable drop."""
        made = 0
        for attempt in range(max_pose_attempts(quota)):
            if made == quota:
                break
            self.poses_tried = attempt + 1
            image = self._try_pose(attempt, first_image_id + made)
            if image is not None:
                made += 1
                yield image

    def _try_pose(self, attempt: int, image_id: int) -> SynthImage | None:
        rng = _rng(self.seed, self.obj, _POSE_STREAM, attempt)
        settings = self.settings
        pose = self.scene.rest(rng)
        grasps = find_image_grasps(
            self.scene.mesh_in_world(pose),
            settings.camera,
            settings.gripper,
            settings.sampling,
            rng,
        )
        if not grasps.positives:
            return None
        depth = self.scene.render_depth()
        record = CornellRecord(
            image_id=image_id,
            rgb=self.scene.render_rgb(),
            points_mm=settings.camera.base_points_mm(depth),
            positives=grasps.positives,
            negatives=grasps.negatives,
            object_id=self.obj.cornell_id,
            category=self.obj.category,
            background_id=self.obj.cornell_id,
        )
        return SynthImage(record, pose, attempt, grasps)


# --- the whole run --------------------------------------------------------------------


def synthesize(
    workdir: Path,
    out_dir: Path,
    images: int = 36,
    seed: int = 0,
    settings: SynthSettings | None = None,
    overwrite: bool = False,
    reuse: bool = False,
    show_progress: bool = False,
) -> SynthesisSummary:
    """Synthesize ``images`` Cornell images of the objects in ``workdir`` into ``out_dir``.

    ``reuse`` is for a folder the caller owns (the pipeline's ``WORKDIR/cornell/data``):
    an ``out_dir`` whose manifest has the same synthesis key is kept as it is, any other
    is replaced. Without it a non-empty ``out_dir`` is only replaced with ``overwrite``.
    The folder appears complete or not at all.
    """
    if not 1 <= images <= MAX_IMAGES:
        raise SynthesisError(f"images must be in 1..{MAX_IMAGES}, got {images}")
    settings = settings or SynthSettings()
    objects = synthesis_objects(workdir)
    key = synthesis_key(objects, images, seed, settings)
    existing = read_manifest(out_dir) if reuse else None
    if existing is not None and existing.get("synthesis_key") == key:
        return SynthesisSummary(Path(out_dir), existing, 0.0, reused=True)
    start = time.perf_counter()
    writer = CornellWriter(out_dir, overwrite=overwrite or reuse)
    with writer, progress_bar("cornell synth", images, enabled=show_progress) as advance:
        run = _SynthesisRun(seed, settings, writer, advance)
        run.write_images(objects, images)
        if not run.images:
            raise SynthesisError(
                f"no object in {workdir} had a pose with a grasp this gripper can execute"
            )
        manifest = _manifest(key, images, seed, settings, run.objects, run.images)
        writer.add_text(MANIFEST_NAME, json.dumps(manifest, indent=1) + "\n")
    return SynthesisSummary(Path(out_dir), manifest, time.perf_counter() - start)


class _SynthesisRun:
    """Writes objects' images in order and collects their manifest entries."""

    def __init__(
        self,
        seed: int,
        settings: SynthSettings,
        writer: CornellWriter,
        advance: Callable[[], None],
    ) -> None:
        self.seed = seed
        self.settings = settings
        self.writer = writer
        self.advance = advance
        self.images: list[dict[str, Any]] = []
        self.objects: list[dict[str, Any]] = []

    def write_images(self, objects: list[SynthObject], total: int) -> None:
        """Give each object an equal share of what is left, larger shares first."""
        for position, obj in enumerate(objects):
            quota = math.ceil((total - len(self.images)) / (len(objects) - position))
            self.objects.append(self._write_object(obj, quota))

    def _write_object(self, obj: SynthObject, quota: int) -> dict[str, Any]:
        """Write one object's images (and background); return its manifest entry."""
        entry: dict[str, Any] = {
            "cornell_object_id": obj.cornell_id,
            "object_id": obj.object_id,
            "family": obj.family,
            "category": obj.category,
        }
        if quota == 0:
            return {**entry, "status": "not needed", "image_ids": [], "poses_tried": 0}
        first_image_id = FIRST_IMAGE_ID + len(self.images)
        with ObjectSession(obj, self.seed, self.settings) as session:
            image_ids = []
            for image in session.images(quota, first_image_id):
                self.writer.add(image.record)
                self.images.append(image.manifest_entry(obj))
                image_ids.append(image.record.image_id)
                self.advance()
            if image_ids:
                self.writer.add_background(obj.cornell_id, session.background())
            return {
                **entry,
                "status": "used" if image_ids else "no graspable pose",
                "image_ids": image_ids,
                "poses_tried": session.poses_tried,
                "background_id": obj.cornell_id if image_ids else None,
                "appearance": _rounded(asdict(session.appearance)),
            }


def _manifest(
    key: str,
    images: int,
    seed: int,
    settings: SynthSettings,
    objects: list[dict[str, Any]],
    image_entries: list[dict[str, Any]],
) -> dict[str, Any]:
    from graspdata.cornell.benchmarks import load_shape_map

    shape_map = load_shape_map()
    categories = sorted({entry["category"] for entry in image_entries})
    return {
        "format": SYNTH_FORMAT,
        "synthesis_key": key,
        "seed": seed,
        "images_requested": images,
        "images_written": len(image_entries),
        "first_image_id": FIRST_IMAGE_ID,
        "settings": settings.describe(),
        "categories_without_shape": [c for c in categories if shape_map.shape_of(c) is None],
        "objects": objects,
        "images": image_entries,
        "graspdata_version": __version__,
    }


def _contacts(pairs: ContactPairs) -> list[dict[str, Any]]:
    return [
        {
            "contacts_m": _rounded([pairs.first[i].tolist(), pairs.second[i].tolist()]),
            "cone_angles_deg": _rounded(
                [math.degrees(pairs.first_cone_angle[i]), math.degrees(pairs.second_cone_angle[i])]
            ),
            "clearances_m": _rounded(
                [float(pairs.first_clearance_m[i]), float(pairs.second_clearance_m[i])]
            ),
        }
        for i in range(len(pairs))
    ]


def _rounded(value: Any) -> Any:
    """Floats rounded to ``_DECIMALS`` inside nested lists, tuples and dicts."""
    if isinstance(value, float):
        return round(value, _DECIMALS)
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_rounded(v) for v in value]
    return value
