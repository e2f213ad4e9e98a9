"""Generated grasps to evaluate: read any method's table, check every row, say why one is bad.

A predictions table (``schemas/predictions.schema.json``) holds one row per generated
grasp in the release grasp schema's names, frames and units: ``object_id``,
``wrist_translation`` (m, object frame), ``wrist_quaternion_wxyz``, ``joint_angles``
(rad, in the hand's ``joint_names`` order), optionally ``method`` and ``grasp_index``,
and any other columns, which are kept. It is a Parquet file, a folder of them, an
``.npz`` or an ``.h5`` file (one array or dataset per column; strings as bytes or str).

A row that cannot be simulated as given becomes ``invalid_grasp`` with its reason and the
run goes on: an unknown object, a θ of the wrong length, NaN or Inf (also a value beyond
float32's range, which the trial's float32 input would make Inf), a quaternion whose
norm is off by more than 1e-3 (within that it is normalised), an angle more than
0.01 rad outside the hand's limits (within that it is clipped), a wrist too far from the
object for the hand to touch it on the trial's path (``WristReach``: such a row is a
translation in mm, another frame or a diverged model, not a grasp).

A reason names what is wrong and the row's values (a distance, a norm, an excess), so no
two rows' reasons read alike; ``invalid_kind`` is the reason's kind without the values
(``INVALID_KINDS``), by which the report counts the invalid rows.
"""

from __future__ import annotations

import re
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from graspdata.stage import StageInputError
from graspdata.workdir import RESOLVED_CONFIG

REQUIRED_COLUMNS = ("object_id", "wrist_translation", "wrist_quaternion_wxyz", "joint_angles")
QUATERNION_NORM_TOLERANCE = 1e-3
JOINT_LIMIT_TOLERANCE_RAD = 0.01
INVALID = "invalid_grasp"


class PredictionsError(StageInputError):
    """A predictions file that cannot be read at all; the message names it."""


@dataclass(frozen=True)
class WristReach:
    """How far from an object's frame origin a grasp's wrist may be and still touch it (m).

    The object lies within ``object_radius_m`` of its origin, every point of the hand
    within ``hand_reach_m`` of the wrist at any θ (``graspdata.hands.reach``), and the
    trial moves the wrist at most ``approach_m`` from the generated pose (the back-off,
    then the sweep along the palm normal). A wrist farther than their sum brings no point
    of the hand into the object's bounding sphere anywhere on the trial's path: that row is
    not a grasp of the object, and it is refused rather than simulated.
    """

    object_radius_m: float
    hand_reach_m: float
    approach_m: float

    @property
    def max_distance_m(self) -> float:
        return self.object_radius_m + self.hand_reach_m + self.approach_m

    def refusal(self, translation_m: np.ndarray) -> str | None:
        """Why a wrist at ``translation_m`` cannot touch the object, or None if it may."""
        distance_m = float(np.linalg.norm(translation_m))
        if distance_m <= self.max_distance_m:
            return None
        return (
            f"wrist_translation: {distance_m:.3g} m from the object's origin, farther than the "
            f"{self.max_distance_m:.3g} m within which the hand can touch it (object radius "
            f"{self.object_radius_m:.3g} m + hand reach {self.hand_reach_m:.3g} m + approach "
            f"{self.approach_m:.3g} m); the column is in metres, in the object frame"
        )


@dataclass(frozen=True)
class GraspRequest:
    """One valid generated grasp, ready to simulate (quaternion unit, θ inside limits)."""

    row: int
    method: str
    object_id: str
    grasp_index: int
    wrist_translation_m: tuple[float, float, float]
    wrist_quaternion_wxyz: tuple[float, float, float, float]
    joint_angles_rad: tuple[float, ...]


def read_predictions(path: Path) -> pa.Table:
    """The predictions at ``path`` as one Arrow table (file order, then row order)."""
    path = Path(path)
    try:
        table = _read(path)
    except (pa.ArrowException, OSError, ValueError, TypeError) as error:
        if isinstance(error, PredictionsError):
            raise
        raise PredictionsError(
            f"{path}: cannot be read ({type(error).__name__}: {error})"
        ) from None
    return checked_table(table, path)


def checked_table(table: pa.Table, where: Path) -> pa.Table:
    """``table`` with the required columns as string and float64 lists, or one error."""
    missing = [c for c in REQUIRED_COLUMNS if c not in table.column_names]
    if missing:
        raise PredictionsError(
            f"{where}: missing required columns {missing} (has {table.column_names}); see "
            "schemas/predictions.schema.json"
        )
    return _normalized(table, where)


def _read(path: Path) -> pa.Table:
    if path.is_dir():
        parts = folder_parts(path)
        if not parts:
            raise PredictionsError(f"{path}: a folder without .parquet files")
        for part in parts:
            missing = [c for c in REQUIRED_COLUMNS if c not in pq.read_schema(part).names]
            if missing:  # as for a single file: its rows would all be "missing" otherwise
                raise PredictionsError(
                    f"{part}: missing required columns {missing} (a part of the predictions "
                    f"folder {path}); see schemas/predictions.schema.json"
                )
        indexed = ["grasp_index" in pq.read_schema(p).names for p in parts]
        if any(indexed) and not all(indexed):  # positions and given indices would collide
            without = parts[indexed.index(False)].relative_to(path)
            raise PredictionsError(
                f"{path}: {without} has no grasp_index column but other parts do; give every "
                "part one, or none (then a row's index is its position)"
            )
        return concat([_normalized(pq.read_table(p), p) for p in parts], path)
    if not path.is_file():
        raise PredictionsError(f"{path}: no such file or folder")
    if path.suffix == ".parquet":
        return pq.read_table(path)
    if path.suffix == ".npz":
        return _npz_table(path)
    if path.suffix in (".h5", ".hdf5"):
        return _h5_table(path)
    raise PredictionsError(f"{path}: expected .parquet, a folder of them, .npz or .h5")


def folder_parts(folder: Path) -> list[Path]:
    """The ``.parquet`` files of a predictions folder, in path order, leaving out every
    subfolder that is a graspdata workdir or evaluation folder (it holds
    ``pipeline.resolved.json``): an evaluation's own ``outcomes.parquet`` and shards are
    not predictions."""
    return [p for p in sorted(folder.rglob("*.parquet")) if not _in_a_workdir(p, folder)]


def _in_a_workdir(part: Path, folder: Path) -> bool:
    above = part.parent
    while above != folder:
        if (above / RESOLVED_CONFIG).is_file():
            return True
        above = above.parent
    return False


def refuse_output_inside(predictions: Sequence[Path], out_dir: Path) -> None:
    """An output folder at or inside a predictions folder would be read back as predictions
    by the next run (its outcomes and shards are Parquet files): refused."""
    out = Path(out_dir).resolve()
    for path in predictions:
        folder = Path(path).resolve()
        if folder.is_dir() and out.is_relative_to(folder):
            raise PredictionsError(
                f"{out_dir}: the output folder is inside the predictions folder {path}, whose "
                "Parquet files are all read as predictions; choose an --out outside it"
            )


def concat(tables: Sequence[pa.Table], where: Path | str) -> pa.Table:
    """Tables of one schema or of compatible ones (extra columns filled with null)."""
    try:
        return pa.concat_tables(tables, promote_options="permissive")
    except (pa.ArrowInvalid, pa.ArrowTypeError, pa.ArrowNotImplementedError) as error:
        raise PredictionsError(
            f"{where}: columns of different types cannot be merged: {error}"
        ) from None


_TYPES = {
    "object_id": pa.string(),
    "wrist_translation": pa.list_(pa.float64()),
    "wrist_quaternion_wxyz": pa.list_(pa.float64()),
    "joint_angles": pa.list_(pa.float64()),
}


def _normalized(table: pa.Table, path: Path) -> pa.Table:
    """The required columns as string and float64 lists, whatever width the file used."""
    for name, wanted in _TYPES.items():
        index = table.column_names.index(name)
        try:
            column = table.column(name).cast(wanted)
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError) as error:
            raise PredictionsError(
                f"{path}: column {name} ({table.schema.field(name).type}) is not {wanted}: {error}"
            ) from None
        table = table.set_column(index, pa.field(name, wanted), column)
    return table


def _column(values: np.ndarray) -> pa.Array:
    if values.dtype.kind in "SO":
        return pa.array([v.decode() if isinstance(v, bytes) else v for v in values.tolist()])
    if values.dtype.kind == "U":
        return pa.array(values.tolist())
    if values.ndim == 2:
        return pa.array(list(values))
    return pa.array(values)


def _array_table(arrays: dict[str, np.ndarray], path: Path) -> pa.Table:
    """One column per array, each with one item per row (its first axis)."""
    for name, values in arrays.items():
        if values.ndim == 0:  # a string would become a list of its characters
            raise PredictionsError(
                f"{path}: {name} is a single value (shape ()), not one per row; give an array "
                "with one item per grasp"
            )
        if values.ndim > 2:
            raise PredictionsError(
                f"{path}: {name} has shape {values.shape}; give one value (1-d) or one vector "
                "(2-d) per grasp"
            )
    lengths = {name: len(values) for name, values in arrays.items()}
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{name} {n}" for name, n in lengths.items())
        raise PredictionsError(f"{path}: arrays of different lengths (rows): {listed}")
    return pa.table({name: _column(values) for name, values in arrays.items()})


def _npz_table(path: Path) -> pa.Table:
    if not zipfile.is_zipfile(path):  # np.load would try it as a pickle, and say so
        raise PredictionsError(f"{path}: not a .npz file (a zip archive of .npy arrays)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as error:
        raise PredictionsError(f"{path}: not a readable .npz ({error})") from None
    return _array_table(arrays, path)


def _h5_table(path: Path) -> pa.Table:
    import h5py

    try:
        with h5py.File(path, "r") as file:
            names = [n for n in file if isinstance(file[n], h5py.Dataset)]
            arrays = {name: np.asarray(file[name][()]) for name in names}
    except OSError as error:
        raise PredictionsError(f"{path}: not a readable HDF5 file ({error})") from None
    return _array_table(arrays, path)


def method_column(table: pa.Table, default: str, given: bool = False) -> list[str]:
    """Each row's method: ``default`` when it was ``given`` (``--method``), else the
    ``method`` column, else ``default`` (the file's name)."""
    if given or "method" not in table.column_names:
        return [default] * table.num_rows
    return [default if m is None else str(m) for m in table.column("method").to_pylist()]


def refuse_empty_methods(table: pa.Table, where: Path) -> None:
    """A ``method`` column's empty name would name a row of the report with nothing."""
    if "method" not in table.column_names:
        return
    names = table.column("method").to_pylist()
    empty = next((i for i, m in enumerate(names) if m is not None and str(m) == ""), None)
    if empty is not None:
        raise PredictionsError(
            f"{where}: row {empty} has an empty method name; name it, or leave it null (then "
            "the file's name)"
        )


def grasp_indices(
    table: pa.Table, methods: Sequence[str], objects: Sequence[str], counters: dict
) -> list[int | str]:
    """Each row's ``grasp_index``, or why it has none.

    Without the column a row's index is its position among the rows of its method and
    object, counted over every file (``counters`` carries the count from file to file).
    With it, a row whose index is missing, negative or not an integer gets a reason; a
    float that is a whole number is that integer.
    """
    if "grasp_index" not in table.column_names:
        indices: list[int | str] = []
        for key in zip(methods, objects, strict=True):
            indices.append(counters.get(key, 0))
            counters[key] = int(indices[-1]) + 1
        return indices
    given = []
    for value in table.column("grasp_index").to_pylist():
        if isinstance(value, float) and value.is_integer() and 0 <= value <= 2**53:
            value = int(value)  # a float column of whole numbers (pandas, with a NaN)
        ok = isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 2**63
        given.append(int(value) if ok else f"grasp_index {value!r} is not a non-negative integer")
    return given


def refuse_other_hand(table: pa.Table, where: Path, hand: str, joint_names: Sequence[str]) -> None:
    """Predictions none of whose rows has the hand's joint count are for another hand: one
    error naming the hand, not every row invalid."""
    lengths = set(pc.list_value_length(table.column("joint_angles")).drop_null().to_pylist())
    if lengths and len(joint_names) not in lengths:
        counts = " or ".join(str(n) for n in sorted(lengths))
        raise PredictionsError(
            f"{where}: every row's joint_angles has {counts} values, but the hand {hand} has "
            f"{len(joint_names)} joints ({', '.join(joint_names)}): predictions for another "
            "hand?"
        )


def _floats(value: object, length: int | None) -> np.ndarray | str:
    """The value as float64 of ``length`` items, or why it is not one."""
    if value is None:
        return "missing"
    try:
        array = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        return "not numbers"
    if length is not None and array.shape != (length,):
        return f"{array.size} values, expected {length}"
    return array


def check_row(
    values: dict[str, object],
    known_objects: set[str],
    joint_lower_rad: np.ndarray,
    joint_upper_rad: np.ndarray,
    reach: Mapping[str, WristReach] | None = None,
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray] | None, str | None]:
    """(translation, unit quaternion, θ inside limits), or None and the reason.

    ``reach``: per object, how far its grasps' wrists may be (none: no distance check).
    """
    object_id = values["object_id"]
    if object_id not in known_objects:
        return None, f"unknown object {object_id!r}"
    parts = []
    for name, length in (
        ("wrist_translation", 3),
        ("wrist_quaternion_wxyz", 4),
        ("joint_angles", len(joint_lower_rad)),
    ):
        array = _floats(values[name], length)
        if isinstance(array, str):
            return None, f"{name}: {array}"
        if not np.isfinite(array).all():
            return None, f"{name}: NaN or Inf"
        with np.errstate(over="ignore"):  # the trial runs in float32: 1e39 is Inf there
            as_run = array.astype(np.float32)
        if not np.isfinite(as_run).all():
            return None, f"{name}: beyond float32's range (|value| > 3.4e38), Inf as simulated"
        parts.append(array)
    translation, quaternion, theta = parts
    limit = None if reach is None else reach.get(object_id)
    too_far = None if limit is None else limit.refusal(translation)
    if too_far is not None:
        return None, too_far
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        return None, f"wrist_quaternion_wxyz: norm {norm:.6g}, not within 1e-3 of 1"
    low, high = joint_lower_rad - theta, theta - joint_upper_rad
    worst = int(np.argmax(np.maximum(low, high)))
    excess = float(max(low[worst], high[worst]))
    if excess > JOINT_LIMIT_TOLERANCE_RAD:
        return None, f"joint_angles[{worst}]: {excess:.4g} rad outside the hand's limits"
    return (translation, quaternion / norm, np.clip(theta, joint_lower_rad, joint_upper_rad)), None


def duplicate_reason(grasp_index: int, first_row: int) -> str:
    """Why a row whose (method, object, grasp_index) an earlier row has is invalid."""
    return f"duplicate grasp_index {grasp_index} (first at row {first_row})"


# Each reason built above (check_row, _floats, grasp_indices, duplicate_reason) as a
# pattern of its whole text, and its kind: the reason less the row's own values. The
# kinds are stable names (the report's, summary.json's ``invalid_kinds``); a new reason
# needs its line here, or it is a kind of its own (tests/evaluation/test_invalid_kinds.py).
_FIELD = r"(?P<field>wrist_translation|wrist_quaternion_wxyz|joint_angles)"
INVALID_KINDS: tuple[tuple[re.Pattern[str], str], ...] = tuple(
    (re.compile(pattern, re.DOTALL), kind)
    for pattern, kind in (
        (r"unknown object .*", "unknown object"),
        (_FIELD + r": missing", "{field}: missing"),
        (_FIELD + r": not numbers", "{field}: not numbers"),
        (_FIELD + r": \d+ values, expected \d+", "{field}: wrong number of values"),
        (_FIELD + r": NaN or Inf", "{field}: NaN or Inf"),
        (_FIELD + r": beyond float32's range .*", "{field}: beyond float32's range"),
        (
            r"wrist_translation: \S+ m from the object's origin, farther than .*",
            "wrist_translation: too far from the object",
        ),
        (
            r"wrist_quaternion_wxyz: norm \S+, not within 1e-3 of 1",
            "wrist_quaternion_wxyz: norm not within 1e-3 of 1",
        ),
        (
            r"joint_angles\[\d+\]: \S+ rad outside the hand's limits",
            "joint_angles: outside the hand's limits",
        ),
        (
            r"grasp_index .* is not a non-negative integer",
            "grasp_index: not a non-negative integer",
        ),
        (r"duplicate grasp_index \d+ \(first at row \d+\)", "duplicate grasp_index"),
    )
)


def invalid_kind(reason: str) -> str:
    """The kind of an invalid row's ``reason`` (``INVALID_KINDS``); a reason of no known
    form is its own kind, so the report still shows it."""
    for pattern, kind in INVALID_KINDS:
        match = pattern.fullmatch(reason)
        if match is not None:
            return kind.format(**match.groupdict())
    return reason


def row_values(table: pa.Table, row: int) -> dict[str, object]:
    """The required columns of one row as Python values."""
    return {name: table.column(name)[row].as_py() for name in REQUIRED_COLUMNS}


def object_ids(table: pa.Table) -> list[str]:
    """The ``object_id`` column as strings (a null id becomes ``""``)."""
    column = pc.cast(table.column("object_id"), pa.string())
    return [v or "" for v in column.to_pylist()]
