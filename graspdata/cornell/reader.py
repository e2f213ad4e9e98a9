"""Read the Cornell grasp dataset exactly as it is distributed.

Layout (``data01.tar.gz`` ... ``data10.tar.gz``): folders ``01`` ... ``10``, or one
flattened folder, with per image id ``XXXX``

- ``pcdXXXXr.png``: the RGB image (640x480);
- ``pcdXXXXcpos.txt`` / ``pcdXXXXcneg.txt``: positive / negative rectangles, four
  ``x y`` lines (x = column, y = row) per rectangle; rectangles with ``NaN`` corners
  exist in the real data and are skipped *and counted*;
- ``pcdXXXX.txt``: PCD v0.7 ASCII point cloud, ``x y z rgb index`` in mm relative to
  the robot base; ``index = row * 640 + col``; missing pixels are absent;

plus the optional ``z.txt`` (from ``processedData.zip``: image id, object id,
category, ...; several lines per image) and ``backgroundMapping.txt``.

Every malformed input raises :class:`CornellFormatError` whose message names the file
(and line), because a silently skipped file would change a benchmark without notice.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image
from scipy import ndimage

from graspdata.cornell.rectangles import GraspRectangle
from graspdata.stage import StageInputError

CORNELL_SHAPE = (480, 640)  # rows, columns of every Cornell image
_CPOS = re.compile(r"^pcd(\d{4})cpos\.txt$")
_IMAGE_NAME = re.compile(r"pcd(\d{4})")
LABEL_FILE_LOCATIONS = ("z.txt", "processedData/z.txt")
BACKGROUND_FILE_LOCATIONS = ("backgroundMapping.txt", "processedData/backgroundMapping.txt")


class CornellFormatError(StageInputError):
    """Input that is not valid Cornell data; the message names the file."""


class MissingLabelsError(CornellFormatError):
    """A benchmark needs ``z.txt`` (image -> object id, category) and there is none."""


@dataclass(frozen=True)
class RectangleFile:
    """The usable rectangles of one ``cpos``/``cneg`` file and how many had NaN corners."""

    rectangles: tuple[GraspRectangle, ...]
    skipped_nan: int


@dataclass(frozen=True)
class PointCloud:
    """The points of one PCD file: ``(n, 3)`` mm and the flat pixel index of each."""

    points_mm: np.ndarray
    pixel_index: np.ndarray

    def grid(self, shape: tuple[int, int] = CORNELL_SHAPE) -> np.ndarray:
        """``(rows, cols, 3)`` mm per pixel, NaN where the cloud has no point."""
        rows, cols = shape
        if self.pixel_index.size and int(self.pixel_index.max()) >= rows * cols:
            raise ValueError(f"pixel index {int(self.pixel_index.max())} outside {shape}")
        flat = np.full((rows * cols, 3), np.nan)
        flat[self.pixel_index] = self.points_mm
        return flat.reshape(rows, cols, 3)


@dataclass(frozen=True)
class ObjectLabel:
    """What ``z.txt`` says about one image."""

    object_id: int
    category: str


@dataclass(frozen=True)
class CornellImageFiles:
    """The files of one image id; optional files are ``None`` when absent."""

    image_id: int
    rgb: Path
    positives: Path
    negatives: Path | None
    point_cloud: Path | None


def image_stem(image_id: int) -> str:
    """``pcd0100`` for image id 100: the prefix of every file of that image."""
    if not 0 <= image_id <= 9999:
        raise ValueError(f"Cornell image ids have four digits, got {image_id}")
    return f"pcd{image_id:04d}"


def parse_image_id(text: str) -> int:
    """Accept ``100``, ``0100`` or ``pcd0100r.png``-like names; return the integer id."""
    match = _IMAGE_NAME.search(text)
    digits = match.group(1) if match else text.strip()
    if not digits.isdigit():
        raise ValueError(f"not a Cornell image id: {text!r}")
    return int(digits)


# --- rectangles -------------------------------------------------------------------------


def read_rectangles(path: Path, round_to_pixels: bool = True) -> RectangleFile:
    """Parse a ``cpos``/``cneg`` file into rectangles of ``(row, col)`` corners.

    ``round_to_pixels`` rounds every coordinate to a whole pixel as GG-CNN's loader
    does (``int(round(v))``), so widths and angles match the literature; pass ``False``
    to keep the file's exact values. Blank lines are ignored.
    """
    path = Path(path)
    coordinates = _read_coordinate_lines(path)
    if len(coordinates) % 4:
        raise CornellFormatError(
            f"{path}: {len(coordinates)} coordinate lines, not a multiple of 4 "
            "(each rectangle has 4 corners)"
        )
    rectangles: list[GraspRectangle] = []
    skipped = 0
    for start in range(0, len(coordinates), 4):
        corners = np.array(coordinates[start : start + 4])
        if np.isnan(corners).any():
            skipped += 1
            continue
        points = corners[:, ::-1]  # file is (x=col, y=row); we keep (row, col)
        rectangle = GraspRectangle(points)
        rectangles.append(rectangle.rounded() if round_to_pixels else rectangle)
    return RectangleFile(tuple(rectangles), skipped)


def _read_coordinate_lines(path: Path) -> list[tuple[float, float]]:
    """Every non-blank line as ``(x, y)``; anything but two numbers is an error."""
    coordinates: list[tuple[float, float]] = []
    for number, line in enumerate(_read_text(path).splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        try:
            if len(fields) != 2:
                raise ValueError
            x, y = float(fields[0]), float(fields[1])
        except ValueError:
            raise CornellFormatError(
                f"{path}:{number}: expected two numbers 'x y', got {line.strip()!r}"
            ) from None
        if math.isinf(x) or math.isinf(y):
            raise CornellFormatError(f"{path}:{number}: infinite coordinate {line.strip()!r}")
        coordinates.append((x, y))
    return coordinates


def _read_text(path: Path) -> str:
    try:
        return Path(path).read_text(encoding="ascii")
    except UnicodeDecodeError as error:
        raise CornellFormatError(f"{path}: not an ASCII text file ({error.reason})") from None


# --- point clouds -----------------------------------------------------------------------


_PCD_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT")


def read_pcd(path: Path) -> PointCloud:
    """Parse a Cornell PCD v0.7 ASCII file; points with non-finite xyz are dropped.

    Only what Cornell uses is supported: ASCII data, one value per field, fields
    including ``x y z`` and ``index``. Anything else is reported, not guessed.
    """
    path = Path(path)
    header, data_text = _split_pcd(path)
    fields = header.get("FIELDS", [])
    missing = [name for name in ("x", "y", "z", "index") if name not in fields]
    if missing:
        raise CornellFormatError(f"{path}: PCD FIELDS {fields} lack {missing}")
    counts = header.get("COUNT", ["1"] * len(fields))
    if any(count != "1" for count in counts):
        raise CornellFormatError(f"{path}: PCD COUNT {counts} not supported (only 1s)")
    values = _parse_pcd_values(path, data_text, len(fields), header)
    xyz = values[:, [fields.index("x"), fields.index("y"), fields.index("z")]]
    index = values[:, fields.index("index")]
    if np.any(index < 0) or np.any(index != np.floor(index)):
        raise CornellFormatError(f"{path}: PCD index values must be non-negative integers")
    keep = np.all(np.isfinite(xyz), axis=1)
    return PointCloud(xyz[keep], index[keep].astype(np.int64))


def _split_pcd(path: Path) -> tuple[dict[str, list[str]], str]:
    """Header fields (upper-case keys) and the text after the ``DATA ascii`` line."""
    text = _read_text(path)  # universal newlines: "\r\n" and "\r" arrive as "\n"
    header: dict[str, list[str]] = {}
    position = 0
    while position < len(text):  # line by line up to DATA: the points are not split here
        end = text.find("\n", position)
        end = len(text) if end < 0 else end + 1
        line, position = text[position:end], end
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        key, *values = stripped.split()
        key = key.upper()
        if key == "DATA":
            if values != ["ascii"]:
                raise CornellFormatError(f"{path}: PCD DATA {values} not supported (only ascii)")
            return header, text[position:]
        if key not in (*_PCD_KEYS, "POINTS"):
            raise CornellFormatError(f"{path}: unknown PCD header line {stripped!r}")
        header[key] = values
    raise CornellFormatError(f"{path}: no 'DATA ascii' line; not a PCD file")


def _parse_pcd_values(
    path: Path, data_text: str, n_fields: int, header: dict[str, list[str]]
) -> np.ndarray:
    try:
        values = np.array(data_text.split(), dtype=np.float64)
    except ValueError:
        raise CornellFormatError(f"{path}: PCD data contains a non-number") from None
    if values.size % n_fields:
        raise CornellFormatError(
            f"{path}: {values.size} PCD values do not form rows of {n_fields} fields"
        )
    rows = values.reshape(-1, n_fields)
    declared = header.get("POINTS")
    if declared is not None and (len(declared) != 1 or not declared[0].isdigit()):
        raise CornellFormatError(f"{path}: PCD POINTS {declared} is not a count")
    if declared is not None and int(declared[0]) != len(rows):
        raise CornellFormatError(
            f"{path}: PCD header says POINTS {declared[0]} but the data has {len(rows)} rows"
        )
    return rows


def depth_from_points(
    cloud: PointCloud, shape: tuple[int, int] = CORNELL_SHAPE, fill_missing: bool = False
) -> np.ndarray:
    """Depth image in metres as GG-CNN makes it: Euclidean distance from the origin / 1000.

    The origin is the robot base, not the camera: that is what the Cornell PCD files
    give and what every GG-CNN-derived loader trains on. Missing pixels are 0, or, with
    ``fill_missing``, the value of the nearest valid pixel. (GG-CNN inpaints with
    OpenCV's Navier-Stokes method instead; nearest-neighbour filling is a documented
    substitute that needs no OpenCV.)
    """
    grid = cloud.grid(shape)
    depth = np.linalg.norm(grid, axis=2) / 1000.0
    missing = ~np.isfinite(depth)
    if fill_missing and missing.any() and not missing.all():
        nearest = ndimage.distance_transform_edt(
            missing, return_distances=False, return_indices=True
        )
        depth = depth[tuple(nearest)]
    depth[~np.isfinite(depth)] = 0.0
    return depth.astype(np.float32)


# --- z.txt and backgroundMapping.txt --------------------------------------------------


def read_labels(path: Path) -> dict[int, ObjectLabel]:
    """Parse ``z.txt``: ``<image id> <object id> <category> ...``, several lines per image.

    Repeated lines for an image must agree on object id and category; a disagreement is
    an error, not a silent choice.
    """
    path = Path(path)
    labels: dict[int, ObjectLabel] = {}
    for number, line in enumerate(_read_text(path).splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) < 3 or not fields[0].isdigit() or not _is_int(fields[1]):
            raise CornellFormatError(
                f"{path}:{number}: expected '<image id> <object id> <category> ...', "
                f"got {line.strip()!r}"
            )
        image_id = int(fields[0])
        label = ObjectLabel(int(fields[1]), fields[2])
        known = labels.setdefault(image_id, label)
        if known != label:
            raise CornellFormatError(
                f"{path}:{number}: image {image_id} is labelled {label} here but {known} before"
            )
    return labels


def read_background_mapping(path: Path) -> dict[int, str]:
    """Parse ``backgroundMapping.txt``: image name and background name per line."""
    path = Path(path)
    mapping: dict[int, str] = {}
    for number, line in enumerate(_read_text(path).splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        match = _IMAGE_NAME.search(fields[0]) if len(fields) == 2 else None
        if match is None:
            raise CornellFormatError(
                f"{path}:{number}: expected '<image name> <background name>', got {line.strip()!r}"
            )
        mapping[int(match.group(1))] = fields[1]
    return mapping


def _is_int(text: str) -> bool:
    return text.lstrip("-").isdigit()


# --- the whole dataset ----------------------------------------------------------------


@dataclass
class CornellSource:
    """A Cornell folder on disk: the files per image and the optional label files.

    Rectangles are parsed once and cached, since every benchmark needs them.
    """

    root: Path
    images: dict[int, CornellImageFiles]
    labels: dict[int, ObjectLabel] | None = None
    label_file: Path | None = None
    backgrounds: dict[int, str] | None = None
    round_to_pixels: bool = True
    _rectangle_cache: dict[tuple[int, bool], RectangleFile] = field(
        default_factory=dict, repr=False
    )

    @property
    def image_ids(self) -> list[int]:
        """All image ids, ascending."""
        return sorted(self.images)

    def files(self, image_id: int) -> CornellImageFiles:
        """The files of one image; a clear error for an unknown id."""
        try:
            return self.images[image_id]
        except KeyError:
            raise KeyError(f"no image {image_id:04d} in {self.root}") from None

    def rectangles(self, image_id: int, negatives: bool = False) -> RectangleFile:
        """Positive (or negative) rectangles of one image; no ``cneg`` file means none."""
        key = (image_id, negatives)
        if key not in self._rectangle_cache:
            files = self.files(image_id)
            path = files.negatives if negatives else files.positives
            self._rectangle_cache[key] = (
                RectangleFile((), 0)
                if path is None
                else read_rectangles(path, round_to_pixels=self.round_to_pixels)
            )
        return self._rectangle_cache[key]

    def rgb(self, image_id: int) -> np.ndarray:
        """The RGB image as ``(rows, cols, 3)`` uint8."""
        path = self.files(image_id).rgb
        try:
            with Image.open(path) as image:
                return np.asarray(image.convert("RGB"))
        except OSError as error:
            raise CornellFormatError(f"{path}: cannot read image ({error})") from None

    def image_shape(self, image_id: int) -> tuple[int, int]:
        """``(rows, cols)`` of the RGB image, read from its header only."""
        path = self.files(image_id).rgb
        try:
            with Image.open(path) as image:
                return image.height, image.width
        except OSError as error:
            raise CornellFormatError(f"{path}: cannot read image ({error})") from None

    def point_cloud(self, image_id: int) -> PointCloud:
        """The parsed PCD file of one image."""
        path = self.files(image_id).point_cloud
        if path is None:
            raise CornellFormatError(
                f"{self.root}: image {image_id:04d} has no point cloud {image_stem(image_id)}.txt"
            )
        return read_pcd(path)

    def depth(self, image_id: int, fill_missing: bool = False) -> np.ndarray:
        """GG-CNN-style depth image in metres (see :func:`depth_from_points`)."""
        cloud = self.point_cloud(image_id)
        try:
            return depth_from_points(cloud, self.image_shape(image_id), fill_missing)
        except ValueError as error:
            raise CornellFormatError(f"{self.files(image_id).point_cloud}: {error}") from None

    def file_problem(self, image_id: int) -> tuple[str, str] | None:
        """Why an image's files cannot be read, as ``(reason, detail)``; None when they can.

        Cheap enough to run on every image when a benchmark is built (the PNG's chunk
        checksums, the point cloud's header and line count, no pixel or float parsing),
        so a missing or truncated file leaves its image out then, not mid-training.
        """
        files = self.files(image_id)
        try:
            with Image.open(files.rgb) as image:
                image.verify()
        except (OSError, SyntaxError) as error:
            return "unreadable RGB image", f"{files.rgb.name}: {error}"
        if files.point_cloud is None:
            return "no point cloud", f"{image_stem(image_id)}.txt missing"
        try:
            header, data_text = _split_pcd(files.point_cloud)
        except CornellFormatError as error:
            return "unreadable point cloud", str(error)
        declared = header.get("POINTS")
        if declared is None:
            return None  # the reader takes a cloud without a POINTS line as it is
        if len(declared) != 1 or not declared[0].isdigit():
            return "unreadable point cloud", f"{files.point_cloud.name}: POINTS {declared}"
        points = int(declared[0])
        lines = data_text.count("\n") + (0 if data_text.endswith("\n") or not data_text else 1)
        if lines < points:  # rare: count the values, as a line may hold several points
            values = len(data_text.split())
            fields = len(header.get("FIELDS", [])) or 1
            if values < points * fields:
                return "truncated point cloud", (
                    f"{files.point_cloud.name}: POINTS {points}, {values} values of {fields} fields"
                )
        return None

    def label(self, image_id: int) -> ObjectLabel | None:
        """The ``z.txt`` entry of an image, ``None`` without one."""
        return None if self.labels is None else self.labels.get(image_id)

    def require_labels(self, purpose: str) -> dict[int, ObjectLabel]:
        """The labels, or a :class:`MissingLabelsError` that says who needs them."""
        if self.labels is None:
            places = " or ".join(str(self.root / name) for name in LABEL_FILE_LOCATIONS)
            raise MissingLabelsError(
                f"{purpose} needs z.txt (image -> object id and category, from Cornell's "
                f"processedData.zip); none found at {places}; pass its path explicitly"
            )
        return self.labels


def open_cornell(
    root: Path, label_file: Path | None = None, round_to_pixels: bool = True
) -> CornellSource:
    """Index a Cornell folder (nested ``01``...``10`` or flattened) and its label files."""
    root = Path(root)
    if not root.is_dir():
        raise CornellFormatError(f"{root}: not a folder")
    images = discover_images(root)
    if label_file is None:
        label_file = _first_existing(root, LABEL_FILE_LOCATIONS)
    elif not Path(label_file).is_file():
        raise CornellFormatError(f"{label_file}: label file (z.txt) not found")
    background_file = _first_existing(root, BACKGROUND_FILE_LOCATIONS)
    return CornellSource(
        root=root,
        images=images,
        labels=read_labels(label_file) if label_file else None,
        label_file=Path(label_file) if label_file else None,
        backgrounds=read_background_mapping(background_file) if background_file else None,
        round_to_pixels=round_to_pixels,
    )


def discover_images(root: Path) -> dict[int, CornellImageFiles]:
    """Find every ``pcdXXXXcpos.txt`` in ``root`` or one folder below, with its siblings.

    A ``cpos`` file without its RGB image, or one image id present twice, is an error.
    """
    candidates = sorted([*root.glob("pcd*cpos.txt"), *root.glob("*/pcd*cpos.txt")])
    images: dict[int, CornellImageFiles] = {}
    for positives in candidates:
        match = _CPOS.match(positives.name)
        if match is None:
            continue
        image_id = int(match.group(1))
        if image_id in images:
            raise CornellFormatError(
                f"{positives}: image {image_id:04d} also at {images[image_id].positives}"
            )
        images[image_id] = _image_files(positives, image_id)
    if not images:
        raise CornellFormatError(
            f"{root}: no Cornell images (pcdXXXXcpos.txt) here or in its sub-folders"
        )
    return dict(sorted(images.items()))


def _image_files(positives: Path, image_id: int) -> CornellImageFiles:
    folder, stem = positives.parent, image_stem(image_id)
    rgb = folder / f"{stem}r.png"
    if not rgb.is_file():
        raise CornellFormatError(f"{rgb}: missing RGB image for {positives.name}")
    negatives = folder / f"{stem}cneg.txt"
    cloud = folder / f"{stem}.txt"
    return CornellImageFiles(
        image_id=image_id,
        rgb=rgb,
        positives=positives,
        negatives=negatives if negatives.is_file() else None,
        point_cloud=cloud if cloud.is_file() else None,
    )


def _first_existing(root: Path, names: tuple[str, ...]) -> Path | None:
    return next((root / name for name in names if (root / name).is_file()), None)
