"""Validate a raw mesh and repair what can be repaired.

Each check either passes, repairs the mesh and records a one-line note, or
raises ``MeshRejected`` with a one-line reason. The order matters: parsing,
emptiness and finiteness first (nothing else is meaningful before), then
units and scale, then topology (degenerate faces, bodies, holes).
"""

from __future__ import annotations

import io
import json
import logging
from dataclasses import dataclass, field

import numpy as np
import trimesh

from graspdata.config import ProcessingConfig
from graspdata.objects.sources import RawMesh

UNIT_SCALES_M = {"m": 1.0, "cm": 0.01, "mm": 0.001}
# A source with at most this share of open edges has small holes: its signed volume is
# a fair estimate of what it encloses, and a remesh far below it lost the interior.
NEARLY_CLOSED_EDGE_SHARE = 0.01
HOLLOW_REMESH_FRACTION = 0.5


class MeshRejected(ValueError):
    """The mesh cannot be made usable; the message is the one-line reason."""


@dataclass
class RepairedMesh:
    """A mesh that passed validation, with the scale applied and what was changed."""

    mesh: trimesh.Trimesh
    scale: float
    notes: list[str] = field(default_factory=list)

    @property
    def repaired(self) -> bool:
        return bool(self.notes)


def parse_mesh(raw: RawMesh) -> trimesh.Trimesh:
    """Parse raw bytes into one triangle mesh (scenes are concatenated)."""
    if not raw.data.strip():
        raise MeshRejected("empty file")
    if raw.file_type == "gltf":
        _require_embedded_buffers(raw.data)
    logging.getLogger("trimesh").setLevel(logging.ERROR)
    try:
        loaded = trimesh.load(
            io.BytesIO(raw.data), file_type=raw.file_type, force="mesh", process=False
        )
    except Exception as exc:  # noqa: BLE001 - any parser failure is a bad file
        raise MeshRejected(f"cannot parse as {raw.file_type}: {_parser_message(exc)}") from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshRejected(f"cannot parse as {raw.file_type}: no triangle geometry")
    # Geometry only: texture coordinates and normals are what split a textured OBJ at
    # its UV seams (one position, several vertices), and nothing downstream uses them.
    return trimesh.Trimesh(vertices=loaded.vertices, faces=loaded.faces, process=False)


def _require_embedded_buffers(data: bytes) -> None:
    """A ``.gltf`` is read from its bytes alone, and only those bytes are hashed for the
    cache: one whose buffers are separate files (trimesh's default export) is refused."""
    try:
        document = json.loads(data)
    except ValueError:
        return  # the parser says what is wrong
    buffers = document.get("buffers", []) if isinstance(document, dict) else []
    external = [
        str(b.get("uri"))
        for b in buffers
        if isinstance(b, dict) and b.get("uri") and not str(b["uri"]).startswith("data:")
    ]
    if external:
        raise MeshRejected(
            f"a .gltf whose buffers are separate files ({', '.join(external[:3])}) is not "
            "read: export it as .glb, or with embedded buffers"
        )


def _parser_message(error: Exception, limit: int = 160) -> str:
    """The parser's exception as one short line: its type and the first line of its text."""
    text = str(error).strip().splitlines()
    first = f"{type(error).__name__}: {text[0]}" if text else type(error).__name__
    return first if len(first) <= limit else first[: limit - 1] + "…"


def _check_content(mesh: trimesh.Trimesh) -> None:
    if len(mesh.vertices) == 0 or len(mesh.faces) == 0:
        raise MeshRejected("empty mesh (no faces)")
    faces = np.asarray(mesh.faces)
    if faces.min() < 0 or faces.max() >= len(mesh.vertices):
        # a PLY or OFF face naming a vertex the file does not have (a negative one would
        # silently wrap around to the last vertices)
        raise MeshRejected(
            f"face indices outside the {len(mesh.vertices)} vertices "
            f"(smallest {int(faces.min())}, largest {int(faces.max())})"
        )
    bad = ~np.isfinite(np.asarray(mesh.vertices)).all(axis=1)
    if bad.any():
        raise MeshRejected(f"{int(bad.sum())} vertices with non-finite coordinates (NaN/Inf)")


def _choose_scale(
    extent: float, config: ProcessingConfig, given_scale: float | None
) -> tuple[float, str | None]:
    """Scale to metres: a given scale, the configured unit, or 'auto'.

    ``auto`` keeps metres unless the mesh is too large for them; then it takes the one
    of millimetres and centimetres that gives a plausible size. When both do (a largest
    extent of 10 to 60 units at the default bounds: 25 reads as 2.5 cm or as 25 cm),
    the mesh is rejected rather than built at a size that is wrong by 10x. A given
    scale (a set's ``scale`` or a per-file entry of its ``scales`` table, as ShapeNet
    and ACRONYM carry one per object) wins over the units rule.
    """
    if given_scale is not None:
        return given_scale, (None if given_scale == 1.0 else f"scale: x{given_scale:g} (given)")
    if config.units != "auto":
        scale = UNIT_SCALES_M[config.units]
        return scale, (None if scale == 1.0 else f"units: {config.units} -> m")
    if extent <= config.max_extent_m:
        return 1.0, None
    plausible = [
        unit
        for unit in ("mm", "cm")
        if config.min_extent_m <= extent * UNIT_SCALES_M[unit] <= config.max_extent_m
    ]
    if len(plausible) > 1:
        readings = " or ".join(
            f"{100 * extent * UNIT_SCALES_M[unit]:.3g} cm in {unit}" for unit in plausible
        )
        raise MeshRejected(
            f"ambiguous units: the largest extent {extent:.4g} reads as {readings} (set the "
            "units, --units or processing.units, or a scale)"
        )
    if plausible:
        unit = plausible[0]
        return UNIT_SCALES_M[unit], f"units: {unit} -> m (largest extent {extent:.4g} {unit})"
    return 1.0, None


def _apply_units(
    mesh: trimesh.Trimesh, config: ProcessingConfig, given_scale: float | None
) -> tuple[float, str | None]:
    extent = float(np.max(mesh.extents))
    scale, note = _choose_scale(extent, config, given_scale)
    if scale != 1.0:
        mesh.apply_scale(scale)
    extent_m = extent * scale
    if not config.min_extent_m <= extent_m <= config.max_extent_m:
        applied = f" after x{scale:g}" if scale != 1.0 else ""
        raise MeshRejected(
            f"absurd scale: largest extent {extent_m:.4g} m{applied} outside "
            f"[{config.min_extent_m}, {config.max_extent_m}] m (set the units or a scale)"
        )
    return scale, note


def _clean_topology(mesh: trimesh.Trimesh) -> str | None:
    """Merge vertices by position, drop duplicate and collapsed faces.

    A zero-area face whose corners are distinct (a sliver at a T-junction) is dropped
    only when the surface is open anyway: in a closed STL such a face is what closes
    the seam, and dropping it would open the mesh and send it to the voxel remesh.
    """
    faces_before = len(mesh.faces)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.update_faces(mesh.unique_faces())
    faces = np.asarray(mesh.faces)
    collapsed = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2])
    collapsed |= faces[:, 0] == faces[:, 2]
    mesh.update_faces(~collapsed)
    if not mesh.is_watertight:
        mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    removed = faces_before - len(mesh.faces)
    if len(mesh.faces) < 4:
        raise MeshRejected("degenerate mesh (fewer than 4 valid faces)")
    return f"removed {removed} degenerate/duplicate faces" if removed else None


def _body_share(bodies: list[trimesh.Trimesh]) -> np.ndarray:
    """Each body's share of the whole: the larger of its volume and surface-area shares.

    Volume alone misjudges open pieces (a flat face of a box split off at a seam has no
    hull volume but a sixth of the area); a body is debris only when it is small by both.
    """
    volumes = np.array([_body_volume(b) for b in bodies])
    areas = np.array([float(b.area) for b in bodies])
    volume_share = volumes / max(float(volumes.sum()), 1e-30)
    area_share = areas / max(float(areas.sum()), 1e-30)
    return np.maximum(volume_share, area_share)


def _body_volume(body: trimesh.Trimesh) -> float:
    """Volume when closed, else hull volume (0 for flat debris)."""
    if body.is_watertight and body.volume > 0:
        return float(body.volume)
    try:
        with np.errstate(invalid="ignore", divide="ignore"):  # a flat piece's hull
            return float(body.convex_hull.volume)
    except Exception:  # noqa: BLE001 - flat debris has no hull volume
        return 0.0


def _boxes_meet(bodies: list[trimesh.Trimesh]) -> bool:
    """Whether the bounding boxes of some two bodies touch or overlap (parts of one model,
    as CAD and ShapeNet models are made, rather than separate objects)."""
    bounds = np.array([body.bounds for body in bodies])  # (n, 2, 3)
    slack = 1e-6 * float(np.ptp(bounds.reshape(-1, 3), axis=0).max())
    for first in range(len(bodies)):
        for second in range(first + 1, len(bodies)):
            low = np.maximum(bounds[first, 0], bounds[second, 0])
            high = np.minimum(bounds[first, 1], bounds[second, 1])
            if np.all(low <= high + slack):
                return True
    return False


def _single_body(
    mesh: trimesh.Trimesh, config: ProcessingConfig
) -> tuple[trimesh.Trimesh, str | None]:
    """Keep the one body; drop small debris; reject several substantial bodies."""
    bodies = mesh.split(only_watertight=False)
    if len(bodies) <= 1:
        return mesh, None
    shares = _body_share(bodies)
    substantial = np.flatnonzero(shares >= config.fragment_volume_fraction)
    if len(substantial) > 1:
        listed = ", ".join(f"{100 * s:.0f}%" for s in sorted(shares[substantial], reverse=True))
        if _boxes_meet([bodies[i] for i in substantial]):
            raise MeshRejected(
                f"{len(substantial)} separate surfaces that touch or overlap (shares {listed}): "
                "parts are not merged into one solid; join them into one closed surface"
            )
        raise MeshRejected(f"{len(substantial)} disjoint bodies (shares {listed})")
    kept = bodies[int(np.argmax(shares))]
    return kept, f"dropped {len(bodies) - 1} small disjoint fragment(s)"


def _remesh(
    mesh: trimesh.Trimesh, config: ProcessingConfig, enclosed_m3: float | None = None
) -> tuple[trimesh.Trimesh, str]:
    """Robust remesh: voxelise, fill the interior, marching cubes, light smoothing.

    The interior is first the voxels the surface shell encloses. When the source is
    nearly closed (``enclosed_m3``, its signed volume) and that fill kept less than half
    of it, a hole let the fill leak out; the interior is then decided by ray parity
    along the grid lines of all three axes instead (see ``_parity_inside``).
    """
    pitch = _remesh_pitch(mesh, config)
    surface = mesh.voxelized(pitch)
    remeshed = _surface_of(surface.copy().fill())
    how = "filled"
    if enclosed_m3 is not None and remeshed.volume < HOLLOW_REMESH_FRACTION * enclosed_m3:
        inside = surface.matrix | _parity_inside(mesh, surface)
        remeshed = _surface_of(trimesh.voxel.VoxelGrid(inside, surface.transform))
        how = "filled by ray parity"
        if remeshed.volume < HOLLOW_REMESH_FRACTION * enclosed_m3:
            raise MeshRejected(
                f"the voxel remesh lost the interior: {_cm3(remeshed.volume)} of the "
                f"{_cm3(enclosed_m3)} the nearly closed source encloses (a hollow shell)"
            )
    return remeshed, how


def _surface_of(grid: trimesh.voxel.VoxelGrid) -> trimesh.Trimesh:
    """The largest closed surface of a filled voxel grid, lightly smoothed."""
    remeshed = grid.marching_cubes
    remeshed.apply_transform(grid.transform)
    trimesh.smoothing.filter_taubin(remeshed, iterations=5)
    bodies = remeshed.split(only_watertight=True)
    if not bodies:
        raise MeshRejected("not watertight and the voxel remesh produced no closed surface")
    return max(bodies, key=lambda b: b.volume)


def _parity_inside(mesh: trimesh.Trimesh, grid: trimesh.voxel.VoxelGrid) -> np.ndarray:
    """Voxel centres of ``grid`` inside ``mesh`` by ray parity, robust to small holes.

    Along each axis one ray per grid line counts the surface crossings before each
    voxel centre: an odd count is inside. A line with an odd total passed through a
    hole and casts no vote; a voxel is inside when most of the lines through it that
    vote say so (Nooruddin and Turk's parity count over several directions).
    """
    shape = np.array(grid.matrix.shape)
    pitch = float(grid.transform[0, 0])
    origin = np.asarray(grid.transform[:3, 3], dtype=np.float64)
    votes = np.zeros(shape, dtype=np.int8)
    votes_inside = np.zeros(shape, dtype=np.int8)
    for axis in range(3):
        across = [a for a in range(3) if a != axis]
        first, second = np.meshgrid(
            np.arange(shape[across[0]]), np.arange(shape[across[1]]), indexing="ij"
        )
        origins = np.empty((first.size, 3))
        for column, index in zip(across, (first, second), strict=True):
            # off the grid's exact lines, so a ray never runs along a CAD edge
            origins[:, column] = origin[column] + pitch * (index.ravel() + 0.0137)
        origins[:, axis] = origin[axis] - 2.0 * pitch
        directions = np.zeros_like(origins)
        directions[:, axis] = 1.0
        hits, rays, _ = mesh.ray.intersects_location(origins, directions, multiple_hits=True)
        steps = np.ceil((hits[:, axis] - origin[axis]) / pitch).astype(np.int64)
        counts = np.zeros((len(origins), shape[axis] + 1), dtype=np.int32)
        np.add.at(counts, (rays, np.clip(steps, 0, shape[axis])), 1)
        crossings = np.cumsum(counts, axis=1)[:, : shape[axis]]
        voting = (counts.sum(axis=1) % 2 == 0)[:, None]
        line_shape = (shape[across[0]], shape[across[1]], shape[axis])
        order = np.argsort([*across, axis])
        votes += np.transpose(np.broadcast_to(voting, crossings.shape).reshape(line_shape), order)
        inside = (crossings % 2 == 1) & voting
        votes_inside += np.transpose(inside.reshape(line_shape), order)
    return (votes > 0) & (2 * votes_inside > votes)


def _remesh_pitch(mesh: trimesh.Trimesh, config: ProcessingConfig) -> float:
    """Voxel size (m) of the remesh: the largest extent over ``remesh_resolution``."""
    return float(np.max(mesh.extents)) / config.remesh_resolution


def _open_edge_count(mesh: trimesh.Trimesh) -> int:
    return len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))


def _make_watertight(
    mesh: trimesh.Trimesh, config: ProcessingConfig
) -> tuple[trimesh.Trimesh, str | None, float | None]:
    """The closed mesh, a note, and the voxel pitch (m) when it had to be remeshed."""
    if mesh.is_watertight:
        return mesh, None, None
    open_edges = _open_edge_count(mesh)
    nearly_closed = open_edges <= NEARLY_CLOSED_EDGE_SHARE * len(mesh.edges_unique)
    enclosed_m3 = abs(float(mesh.volume))  # meaningful only when the holes are small
    trimesh.repair.fill_holes(mesh)
    if mesh.is_watertight:
        return mesh, f"filled holes ({open_edges} open edges)", None
    left = _open_edge_count(mesh)
    pitch = _remesh_pitch(mesh, config)
    remeshed, how = _remesh(mesh, config, enclosed_m3 if nearly_closed else None)
    return (
        remeshed,
        f"remeshed through a {1000 * pitch:.2g} mm voxel grid, {how} "
        f"(hole filling left {left} of {open_edges} open edges)",
        pitch,
    )


def _orient_outward(mesh: trimesh.Trimesh) -> str | None:
    trimesh.repair.fix_normals(mesh)
    if mesh.volume < 0:
        mesh.invert()
    if not mesh.volume > 0:
        raise MeshRejected("mesh encloses no volume")
    return None


def _cm(values: np.ndarray) -> str:
    return " x ".join(f"{100 * v:.3g}" for v in values) + " cm"


def _cm3(volume_m3: float) -> str:
    return f"{1e6 * volume_m3:.3g} cm3"


def check_against_source(
    built: trimesh.Trimesh,
    source: trimesh.Trimesh,
    remesh_pitch_m: float | None,
    config: ProcessingConfig,
) -> None:
    """Reject a built mesh that is not the object its source describes.

    ``source`` is the source body in metres, before any hole filling or remesh. The
    built mesh must have the source's extents (exactly, or within two voxels and 1 %
    after a remesh), be one closed body, and fill a plausible share of the source's
    convex hull: a sliver or a shell that survived repair is caught here, with a
    reason, before it reaches MuJoCo.
    """
    bodies = len(built.split(only_watertight=False))
    if bodies != 1:
        raise MeshRejected(f"{bodies} bodies left after repair")
    source_extents = np.asarray(source.extents)
    built_extents = np.asarray(built.extents)
    largest = float(source_extents.max())
    if remesh_pitch_m is None:
        tolerance = 1e-6 * largest
    else:
        tolerance = 2.0 * remesh_pitch_m + 0.01 * largest
    if np.any(np.abs(built_extents - source_extents) > tolerance):
        raise MeshRejected(
            f"built extents {_cm(built_extents)} differ from the source's {_cm(source_extents)}"
        )
    try:
        hull_m3 = float(source.convex_hull.volume)
    except Exception:  # noqa: BLE001 - a flat source has no hull
        hull_m3 = 0.0
    fraction = float(built.volume) / hull_m3 if hull_m3 > 0 else 0.0
    if fraction < config.min_hull_volume_fraction:
        raise MeshRejected(
            f"built volume {_cm3(built.volume)} is {100 * fraction:.2g} % of the source's "
            f"convex hull ({_cm3(hull_m3)}); below {100 * config.min_hull_volume_fraction:g} %"
        )


def validate_and_repair(
    raw: RawMesh, config: ProcessingConfig, scale: float | None = None
) -> RepairedMesh:
    """Turn raw bytes into a watertight single-body mesh in metres, or reject it.

    ``scale`` (source units to metres) overrides ``config.units`` when given.
    """
    mesh = parse_mesh(raw)
    _check_content(mesh)
    applied_scale, units_note = _apply_units(mesh, config, scale)
    notes = [units_note, _clean_topology(mesh)]
    mesh, body_note = _single_body(mesh, config)
    source = mesh.copy()
    mesh, hole_note, pitch = _make_watertight(mesh, config)
    notes += [body_note, hole_note, _orient_outward(mesh)]
    if not mesh.is_watertight:
        raise MeshRejected("could not be made watertight")
    check_against_source(mesh, source, pitch, config)
    return RepairedMesh(mesh=mesh, scale=applied_scale, notes=[n for n in notes if n])
