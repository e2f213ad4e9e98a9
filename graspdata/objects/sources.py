"""What an object source yields: one ``ObjectSource`` per raw object to process.

A source is either procedural (a generator name and JSON-able parameters from
which the mesh is regenerated deterministically inside a worker) or a file on
disk. Sources only *enumerate*; loading and processing happen in
``graspdata.objects.processing`` so every source shares the same validation,
repair, caching and failure handling.
"""

from __future__ import annotations

import hashlib
import io
import re
import unicodedata
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import trimesh

_ID_SAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def safe_object_id(text: str) -> str:
    """A file-system and URL safe identifier derived from free text.

    ASCII text keeps its letters, digits, ``_``, ``.`` and ``-``. Text with other
    characters (``杯.stl``, ``äx``) keeps what NFKD folds to ASCII and gets the first 8 hex
    digits of its sha256, so two names that differ only there (``杯``, ``碗``) stay apart.
    """
    folded = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode("ascii")
    cleaned = _ID_SAFE.sub("_", folded).strip("._")
    if not text.isascii():
        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:8]
        cleaned = f"{cleaned}_{digest}" if cleaned else digest
    if not cleaned:
        raise ValueError(f"cannot derive an object id from {text!r}")
    return cleaned


@dataclass(frozen=True)
class ObjectSource:
    """One raw object, before any processing.

    ``object_id`` is the stable key used by every later stage; ``name`` is the
    human-readable name (for procedural sources the two are equal, e.g.
    ``ycbl_025_mug_03``). ``params`` must be JSON-able: it is hashed for the
    cache and stored with the object so the mesh can be regenerated. ``scale``, when
    given, turns the file's coordinates into metres instead of the units rule.
    """

    object_id: str
    name: str
    source: str
    family: str
    source_path: str
    generator: str | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    mass_kg: float | None = None
    file_type: str | None = None
    scale: float | None = None

    @property
    def is_procedural(self) -> bool:
        return self.generator is not None


@dataclass(frozen=True)
class RawMesh:
    """The bytes an object starts from, and the trimesh file type to parse them as."""

    data: bytes
    file_type: str


MeshGenerator = Callable[[Mapping[str, Any]], trimesh.Trimesh]


PROCEDURAL_MODULES = {
    "ycb-like": "graspdata.objects.ycb_like",
    "egad-like": "graspdata.objects.egad_like",
}


def procedural_generator(name: str) -> MeshGenerator:
    """The ``generate(params)`` function of a procedural source (imported on demand)."""
    import importlib

    try:
        module = PROCEDURAL_MODULES[name]
    except KeyError:
        raise ValueError(f"unknown procedural generator {name!r}") from None
    return importlib.import_module(module).generate


def export_ply_bytes(mesh: trimesh.Trimesh) -> bytes:
    """Binary PLY bytes of a mesh: the canonical raw form of procedural objects."""
    buffer = io.BytesIO()
    mesh.export(buffer, file_type="ply", encoding="binary")
    return buffer.getvalue()


def read_raw_mesh(source: ObjectSource) -> RawMesh:
    """The raw bytes of a source: regenerated for procedural ones, read for files."""
    if source.generator is not None:
        generate = procedural_generator(source.generator)
        return RawMesh(export_ply_bytes(generate(source.params)), "ply")
    path = Path(source.source_path)
    if path.is_dir():
        raise FileNotFoundError(f"{path} holds no mesh file this source can read")
    file_type = source.file_type or path.suffix.lstrip(".").lower()
    return RawMesh(path.read_bytes(), file_type)
