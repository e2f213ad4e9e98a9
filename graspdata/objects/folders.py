"""Sources that read meshes a user already has: YCB, EGAD and plain mesh folders.

Enumeration never parses meshes (that is the workers' job); it only decides
which file stands for which object, so a missing or unreadable file becomes a
rejected object with a reason instead of an error that stops the set.
"""

from __future__ import annotations

import json
import logging
import os
import re
from pathlib import Path

from graspdata.objects.sources import ObjectSource, safe_object_id
from graspdata.objects.table import TABLE_NAME
from graspdata.workdir import OBJECTS_DIR, RESOLVED_CONFIG

log = logging.getLogger(__name__)

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb", ".gltf", ".off")

# Preference order inside a YCB object folder (google_16k scans are the cleanest).
YCB_MESH_CANDIDATES = (
    "google_16k/textured.obj",
    "google_16k/nontextured.ply",
    "google_16k/nontextured.stl",
    "tsdf/textured.obj",
    "tsdf/nontextured.ply",
    "tsdf/nontextured.stl",
)
_YCB_FOLDER = re.compile(r"^(\d{3})(-[a-z]+)?_(.+)$")
_EGAD_EVAL = re.compile(r"^[A-G][0-6]$")
_EGAD_TRAIN = re.compile(r"^([A-Y]\d{2})_\d+$")


def _require_dir(path: Path, source: str) -> Path:
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"{source}: {path} is not a folder")
    return path


def ycb_family(folder_name: str) -> str:
    """Category of a YCB folder: ``025_mug`` -> ``mug``, ``065-a_cups`` -> ``cups``."""
    match = _YCB_FOLDER.match(folder_name)
    return match.group(3) if match else folder_name


def enumerate_ycb_dir(root: Path) -> list[ObjectSource]:
    """One object per ``<id>_<name>/`` folder of a YCB download, best mesh first."""
    root = _require_dir(root, "ycb-dir")
    sources = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir() and _YCB_FOLDER.match(p.name)):
        mesh = next((folder / c for c in YCB_MESH_CANDIDATES if (folder / c).is_file()), folder)
        sources.append(
            ObjectSource(
                object_id=safe_object_id(f"ycb_{folder.name}"),
                name=folder.name,
                source="ycb-dir",
                family=ycb_family(folder.name),
                source_path=str(mesh),
            )
        )
    if not sources:
        raise FileNotFoundError(f"ycb-dir: no <id>_<name>/ object folders in {root}")
    return sources


def egad_family(stem: str) -> str:
    """EGAD grid cell of a file stem: eval ``C3`` -> ``C3``, train ``K13_2`` -> ``K13``."""
    if _EGAD_EVAL.match(stem):
        return stem
    match = _EGAD_TRAIN.match(stem)
    return match.group(1) if match else "egad"


def enumerate_egad_dir(root: Path) -> list[ObjectSource]:
    """One object per ``.obj`` file of an EGAD eval (``A0.obj``) or train set."""
    root = _require_dir(root, "egad-dir")
    files = sorted(root.glob("*.obj")) or sorted(root.glob("*/*.obj"))
    if not files:
        raise FileNotFoundError(f"egad-dir: no .obj files in {root}")
    return [
        ObjectSource(
            object_id=safe_object_id(f"egad_{path.stem}"),
            name=path.stem,
            source="egad-dir",
            family=egad_family(path.stem),
            source_path=str(path),
        )
        for path in files
    ]


def _is_graspdata_output(folder: Path) -> bool:
    """A workdir or a published release: its meshes are outputs, not objects to build."""
    if (folder / OBJECTS_DIR / TABLE_NAME).is_file() or (folder / RESOLVED_CONFIG).is_file():
        return True
    manifest = folder / "manifest.json"
    if not manifest.is_file():
        return False
    try:
        keys = json.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(keys, dict) and {"kind", "format_version", "files"} <= set(keys)


def mesh_files(root: Path) -> list[Path]:
    """The mesh files below ``root``, sorted; what is passed over is logged once.

    Hidden files and folders (``.git``, macOS ``._x.stl``), graspdata workdirs and
    releases (a ``graspdata objects build mesh-dir .`` run inside the folder would
    otherwise build its own outputs on the next run) and linked folders (which can
    loop) are left out. Linked files are read where they point.
    """
    files: list[Path] = []
    skipped: list[str] = []
    for folder, subfolders, names in os.walk(root):
        here = Path(folder)
        kept = []
        for name in sorted(subfolders):
            path = here / name
            if name.startswith(".") or path.is_symlink() or _is_graspdata_output(path):
                skipped.append(f"{path.relative_to(root).as_posix()}/")
            else:
                kept.append(name)
        subfolders[:] = kept
        for name in names:
            path = here / name
            if path.suffix.lower() not in MESH_SUFFIXES:
                continue
            if name.startswith(".") or not path.is_file():  # hidden, or a broken link
                skipped.append(path.relative_to(root).as_posix())
            else:
                files.append(path)
    if skipped:
        shown = ", ".join(sorted(skipped)[:5]) + (" …" if len(skipped) > 5 else "")
        log.warning(
            "mesh-dir %s: left out %d hidden, linked or graspdata output entries: %s",
            root,
            len(skipped),
            shown,
        )
    return sorted(files)


def enumerate_mesh_dir(root: Path) -> list[ObjectSource]:
    """Every mesh file under a folder (recursively); the id keeps the relative path and
    the family is the top folder (``mugs/a.obj``: ``mugs``; ShapeNet's synset)."""
    root = _require_dir(root, "mesh-dir")
    files = mesh_files(root)
    if not files:
        raise FileNotFoundError(f"mesh-dir: no {'/'.join(MESH_SUFFIXES)} files in {root}")
    # part.obj and part.stl: both kept; the first format of MESH_SUFFIXES keeps the plain
    # id, so adding a file of another format does not rename an object already built
    first_format: dict[Path, Path] = {}
    for path in sorted(files, key=lambda p: MESH_SUFFIXES.index(p.suffix.lower())):
        first_format.setdefault(path.relative_to(root).with_suffix(""), path)
    sources = []
    for path in files:
        relative = path.relative_to(root).with_suffix("")
        # the top folder: a category folder, or ShapeNet's synset in <synset>/<id>/models/
        family = relative.parts[0] if len(relative.parts) > 1 else "mesh"
        key = relative.as_posix().replace("/", "_")
        if first_format[relative] != path:
            key += "_" + path.suffix.lstrip(".").lower()
        sources.append(
            ObjectSource(
                object_id=safe_object_id(f"mesh_{key}"),
                name=relative.as_posix(),
                source="mesh-dir",
                family=family,
                source_path=str(path),
                file_type=path.suffix.lstrip(".").lower(),
            )
        )
    return sources


def read_scales(path: Path) -> dict[str, float]:
    """Per-file scales from a CSV (``name,scale`` header) or a JSON object ``{name: scale}``.

    Each scale multiplies a file's coordinates into metres (ShapeNet and ACRONYM give one
    per object). Raises ``ValueError`` naming the file and the bad entry.
    """
    import csv
    import json

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a spreadsheet's CSV starts with a BOM
    except OSError as error:
        raise ValueError(f"scales file {path}: {error.strerror or error}") from None
    if path.suffix.lower() == ".json":
        try:
            entries = json.loads(text)
        except json.JSONDecodeError as error:
            raise ValueError(f"scales file {path}: not valid JSON ({error})") from None
        if not isinstance(entries, dict):
            raise ValueError(f"scales file {path}: expected an object {{name: scale}}")
        pairs = list(entries.items())
    else:
        reader = csv.DictReader(text.splitlines(), skipinitialspace=True)
        columns = {(c or "").strip() for c in reader.fieldnames or ()}
        if not {"name", "scale"} <= columns:
            raise ValueError(f"scales file {path}: needs the columns name,scale")
        rows = [{(k or "").strip(): v for k, v in row.items()} for row in reader]
        pairs = [(row["name"], row["scale"]) for row in rows]
    scales: dict[str, float] = {}
    for name, value in pairs:
        try:
            scale = float("nan") if isinstance(value, bool) else float(value)
        except (TypeError, ValueError):
            scale = float("nan")
        if not scale > 0 or scale == float("inf"):
            raise ValueError(f"scales file {path}: {name!r} has no positive scale ({value!r})")
        scales[str(name).strip()] = scale
    return scales


def apply_scales(
    sources: list[ObjectSource], root: Path, scales: dict[str, float], origin: str
) -> list[ObjectSource]:
    """``sources`` with the scale of each one the table names.

    A source is named by its ``name``, its file's path relative to ``root`` (with or
    without the suffix) or its ``object_id``. A name that matches no source is an
    error: a typo would otherwise leave an object at the wrong size.
    """
    from dataclasses import replace

    used: set[str] = set()
    scaled = []
    for source in sources:
        keys = [source.name, source.object_id]
        file = Path(source.source_path)
        if file.is_relative_to(root):
            relative = file.relative_to(root)
            keys += [relative.as_posix(), relative.with_suffix("").as_posix()]
        matches = sorted({k for k in keys if k in scales})
        if len({scales[k] for k in matches}) > 1:
            given = ", ".join(f"{k!r}: {scales[k]:g}" for k in matches)
            raise ValueError(
                f"scales file {origin}: {source.source_path} is named with different "
                f"scales ({given})"
            )
        if matches:
            used.update(matches)
            source = replace(source, scale=scales[matches[0]])
        scaled.append(source)
    unknown = sorted(set(scales) - used)
    if unknown:
        shown = ", ".join(unknown[:5]) + (" …" if len(unknown) > 5 else "")
        raise ValueError(f"scales file {origin}: {len(unknown)} name(s) match no mesh: {shown}")
    return scaled
