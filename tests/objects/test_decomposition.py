"""Hull reduction covers the surface within its tolerance, and the gap measure sees when not."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspdata.objects.decomposition import hull_gap_m, reduce_hull
from graspdata.objects.pointcloud import farthest_point_indices


def _sphere() -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions=4, radius=0.04)  # 2562 vertices


def test_reduced_hull_covers_the_sphere_within_tolerance():
    sphere = _sphere()
    hull = reduce_hull(sphere.vertices, max_vertices=1024, tolerance_m=0.0005)
    assert len(hull.vertices) < len(sphere.vertices) / 4  # it did reduce
    assert hull_gap_m(sphere, [hull], samples=5000) <= 0.0005 + 1e-6
    assert set(map(tuple, np.round(hull.vertices, 12))) <= set(
        map(tuple, np.round(sphere.vertices, 12))
    )  # a subset of the mesh's own vertices: never outside the surface


def test_spaced_out_hull_of_the_same_size_leaves_a_larger_gap():
    sphere = _sphere()
    greedy = reduce_hull(sphere.vertices, max_vertices=1024, tolerance_m=0.0005)
    spaced = trimesh.convex.convex_hull(
        sphere.vertices[farthest_point_indices(sphere.vertices, len(greedy.vertices))]
    )
    assert hull_gap_m(sphere, [spaced], samples=5000) > hull_gap_m(sphere, [greedy], samples=5000)


def test_vertex_cap_wins_over_tolerance():
    sphere = _sphere()
    hull = reduce_hull(sphere.vertices, max_vertices=32, tolerance_m=0.0)
    assert len(hull.vertices) <= 32
    assert hull_gap_m(sphere, [hull], samples=5000) > 0.001  # 32 vertices cannot cover it


def test_zero_tolerance_keeps_every_hull_vertex_of_a_convex_mesh():
    box = trimesh.creation.box((0.02, 0.03, 0.04))
    hull = reduce_hull(box.vertices, max_vertices=256, tolerance_m=0.0)
    assert len(hull.vertices) == 8
    assert hull_gap_m(box, [hull], samples=2000) == pytest.approx(0.0, abs=1e-9)


def test_gap_measures_a_shrunken_hull_and_counts_points_inside_any_hull():
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    shrunk = box.copy()
    shrunk.apply_scale(0.9)  # each face 2 mm inside the box's
    assert hull_gap_m(box, [shrunk], samples=4000) == pytest.approx(0.002 * np.sqrt(3), rel=1e-6)
    left, right = box.copy(), box.copy()
    left.apply_translation([-0.01, 0, 0])
    right.apply_translation([0.01, 0, 0])
    union = trimesh.creation.box((0.06, 0.04, 0.04))
    assert hull_gap_m(union, [left, right], samples=4000) == pytest.approx(0.0, abs=1e-9)


def test_a_sharp_rim_is_covered_though_its_face_planes_say_it_is():
    """A lens: the faces beside a missing rim vertex are nearly parallel to the offset, so the
    plane distance understates it (the plane stop kept 10 vertices and left a 2.3 mm gap)."""
    angles = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    rim = np.stack([0.03 * np.cos(angles), 0.03 * np.sin(angles), np.zeros(64)], axis=1)
    lens = trimesh.convex.convex_hull(np.vstack([rim, [[0, 0, 0.006], [0, 0, -0.006]]]))
    hull = reduce_hull(lens.vertices, max_vertices=256, tolerance_m=0.0005)
    assert hull_gap_m(lens, [hull], samples=5000) <= 0.0005 + 1e-9


def test_plane_distances_in_chunks_give_the_same_gap(monkeypatch):
    from graspdata.objects import decomposition

    sphere = _sphere()
    hull = reduce_hull(sphere.vertices, max_vertices=64, tolerance_m=0.0)
    whole = hull_gap_m(sphere, [hull], samples=3000)
    monkeypatch.setattr(decomposition, "PLANE_CHUNK", 7)  # many chunks, a ragged last one
    assert hull_gap_m(sphere, [hull], samples=3000) == whole
    assert len(reduce_hull(sphere.vertices, max_vertices=64).vertices) == len(hull.vertices)
