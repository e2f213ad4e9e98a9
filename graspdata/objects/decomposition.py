"""Convex decomposition with coacd, with hulls reduced to the vertices they need.

MuJoCo collides convex hulls; its step cost grows with vertices per hull, so each
coacd hull is reduced to a subset of its own vertices, at most ``max_ch_vertex``,
and the number of hulls is capped by ``max_convex_hull``. A (nearly) convex mesh
is asked for a single hull, which takes coacd a fraction of a second.

The subset is chosen by the error it leaves, not by spacing: starting from a few
extreme vertices, the vertex farthest outside the current reduced hull is added
until none is more than ``hull_tolerance_m`` outside it. A subset's hull lies
inside the full hull, so fingers that settle on it sit inside the mesh by at most
that much; ``hull_gap_m`` measures the result, the largest distance from the mesh
surface to the union of the hulls (recorded per object). Farthest-point spacing,
used before, left smooth objects 2-5 mm outside a 64-vertex hull
(``docs/benchmarks.md``, Objects).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from graspdata.config import CoacdConfig
from graspdata.objects.pointcloud import farthest_point_indices

# Vertices a reduced hull starts from (spread by farthest-point order), then grows.
SEED_VERTICES = 8
# A point this close outside a hull's face plane counts as on it (float noise, m).
INSIDE_SLACK_M = 1e-9
# Points per block of the points x faces plane distances (bounds memory on dense meshes).
PLANE_CHUNK = 8192


@dataclass(frozen=True)
class Decomposition:
    """Convex hulls of one object, each as a closed trimesh in the object frame."""

    hulls: list[trimesh.Trimesh]
    convex_input: bool

    @property
    def hull_vertex_counts(self) -> list[int]:
        return [len(h.vertices) for h in self.hulls]

    def volume_ratio(self, mesh_volume_m3: float) -> float:
        """Total hull volume over the mesh volume (1.0 = exact cover; overlaps count twice)."""
        return float(sum(h.volume for h in self.hulls) / mesh_volume_m3)


def is_nearly_convex(mesh: trimesh.Trimesh, volume_ratio: float) -> bool:
    """True when the mesh fills at least ``volume_ratio`` of its convex hull."""
    return float(mesh.volume) >= volume_ratio * float(mesh.convex_hull.volume)


def reduce_hull(
    vertices: np.ndarray, max_vertices: int, tolerance_m: float = 0.0
) -> trimesh.Trimesh:
    """Hull of the fewest of ``vertices`` (at most ``max_vertices``) within ``tolerance_m``.

    Greedy: the vertex farthest outside the reduced hull (by its largest face-plane
    distance) joins it while that exceeds ``tolerance_m``. A plane distance is only a
    lower bound of the distance (near a sharp rim, far below it), so the stop is then
    checked on exact distances, and the farthest vertex by those joins until every
    vertex of the full hull is within ``tolerance_m`` of the reduced one, or the cap
    is reached.
    """
    hull = trimesh.convex.convex_hull(np.asarray(vertices, dtype=np.float64))
    points = np.asarray(hull.vertices)
    start = int(np.argmax(np.linalg.norm(points - points.mean(axis=0), axis=1)))
    order = np.roll(np.arange(len(points)), -start)  # spread seeds from the most extreme
    keep = list(order[farthest_point_indices(points[order], min(SEED_VERTICES, max_vertices))])
    reduced = trimesh.convex.convex_hull(points[keep])
    while len(keep) < min(max_vertices, len(points)):
        excess = _plane_excess(reduced, points)
        excess[keep] = -np.inf
        farthest = int(np.argmax(excess))
        if excess[farthest] <= tolerance_m:
            farthest = _farthest_beyond(reduced, points, keep, excess, tolerance_m)
            if farthest is None:
                break
        keep.append(farthest)
        reduced = trimesh.convex.convex_hull(points[keep])
    return reduced


def _farthest_beyond(
    reduced: trimesh.Trimesh,
    points: np.ndarray,
    keep: list[int],
    excess: np.ndarray,
    tolerance_m: float,
) -> int | None:
    """The point farthest (exact distance) from ``reduced`` if beyond ``tolerance_m``, else None.

    Only points outside a face plane whose nearest kept vertex is beyond the tolerance
    can be (the nearest kept vertex bounds the distance from above).
    """
    outside = np.flatnonzero(excess > INSIDE_SLACK_M)
    if not len(outside):
        return None
    upper = cKDTree(points[keep]).query(points[outside])[0]
    ask = outside[upper > tolerance_m]
    if not len(ask):
        return None
    exact = _distances_outside(reduced, points[ask])
    best = int(np.argmax(exact))
    return int(ask[best]) if exact[best] > tolerance_m else None


def _plane_excess(hull: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Each point's largest signed distance to a face plane of ``hull`` (> 0 outside, m)."""
    return _farthest_plane(hull, points, np.asarray(hull.triangles_center))[1]


def _farthest_plane(
    hull: trimesh.Trimesh, points: np.ndarray, on_planes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per point: the face whose plane it is farthest outside of, and that signed distance.

    ``on_planes`` holds a point of each face (its centre, or a corner: the two agree
    to rounding). In chunks of ``PLANE_CHUNK`` points, so a dense mesh (100k vertices
    against a 500-face hull) does not need a points x faces array of its own size.
    """
    normals = np.asarray(hull.face_normals)
    offsets = np.einsum("ij,ij->i", normals, on_planes)
    faces = np.empty(len(points), dtype=np.intp)
    excess = np.empty(len(points))
    for start in range(0, len(points), PLANE_CHUNK):
        rows = slice(start, start + PLANE_CHUNK)
        distances = points[rows] @ normals.T - offsets
        faces[rows] = np.argmax(distances, axis=1)
        excess[rows] = distances[np.arange(len(distances)), faces[rows]]
    return faces, excess


def hull_gap_m(
    mesh: trimesh.Trimesh, hulls: list[trimesh.Trimesh], samples: int = 20_000, seed: int = 0
) -> float:
    """Largest distance (m) from the mesh surface to the union of ``hulls``.

    Over the mesh vertices and ``samples`` seeded surface points; a point inside any
    hull counts 0, one outside all of them its distance to the nearest hull. Exact
    distances are computed only where bounds leave the answer open: a hull's face-plane
    excess is a lower bound of the distance to it, the nearest hull vertex an upper one.
    """
    surface, _ = trimesh.sample.sample_surface(mesh, samples, seed=np.random.default_rng(seed))
    points = np.vstack([np.asarray(mesh.vertices), np.asarray(surface)])
    lower = np.stack([_plane_excess(hull, points) for hull in hulls], axis=1)
    outside = (lower > INSIDE_SLACK_M).all(axis=1)
    if not outside.any():
        return 0.0
    points, lower = points[outside], np.maximum(lower[outside], 0.0)
    upper = np.stack(
        [cKDTree(np.asarray(hull.vertices)).query(points)[0] for hull in hulls], axis=1
    ).min(axis=1)
    known_m = float(lower.min(axis=1).max())  # the gap is at least this
    open_points = upper > known_m
    distance = upper.copy()
    for index, hull in enumerate(hulls):
        ask = np.flatnonzero(open_points & (lower[:, index] < distance))
        if not len(ask):
            continue
        distance[ask] = np.minimum(distance[ask], _distances_outside(hull, points[ask]))
    return max(known_m, float(distance[open_points].max(initial=0.0)))


def _distances_outside(hull: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Exact distance (m) of ``points``, each outside a face plane, to a convex ``hull``.

    When a point's projection onto the plane it is farthest outside of falls within
    that face, the projection is the closest point of the hull and the plane excess
    is the distance; only the rest (beyond an edge or a vertex) need trimesh's
    ``closest_point``.
    """
    corners = np.asarray(hull.triangles)
    face, height = _farthest_plane(hull, points, corners[:, 0])
    triangles = corners[face]
    projected = points - height[:, None] * np.asarray(hull.face_normals)[face]
    barycentric = trimesh.triangles.points_to_barycentric(triangles, projected)
    distance = height.copy()
    hard = ~(barycentric >= -1e-12).all(axis=1)
    if hard.any():
        _, distance[hard], _ = trimesh.proximity.closest_point(hull, points[hard])
    return distance


def decompose(mesh: trimesh.Trimesh, config: CoacdConfig, seed: int = 0) -> Decomposition:
    """Run coacd on a watertight mesh; returns hulls with outward normals."""
    import coacd

    coacd.set_log_level("error")
    convex = is_nearly_convex(mesh, config.convex_volume_ratio)
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces)),
        threshold=config.threshold,
        max_convex_hull=1 if convex else config.max_convex_hull,
        preprocess_resolution=config.preprocess_resolution,
        resolution=config.resolution,
        mcts_iterations=config.mcts_iterations,
        seed=seed,
    )
    hulls = []
    for vertices, _faces in parts:
        hull = reduce_hull(vertices, config.max_ch_vertex, config.hull_tolerance_m)
        if hull.volume > 0:
            hulls.append(hull)
    if not hulls:
        raise ValueError("coacd returned no hull with positive volume")
    return Decomposition(hulls=hulls, convex_input=convex)
