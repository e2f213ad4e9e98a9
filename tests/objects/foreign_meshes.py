"""Meshes written the way other tools write them, made here (no downloads).

- ``textured_obj``: a Blender-style OBJ with per-face texture coordinates and normals
  (``f v/vt/vn``), several ``usemtl`` groups and an ``.mtl`` beside it. Every corner
  of a face has its own ``vt``, so a loader that keeps texture coordinates splits the
  surface at every UV seam, as it split real YCB and simulator meshes.
- ``t_junction_stl``: a closed box whose top face meets an edge at its midpoint; a
  zero-area triangle along that edge is what closes the surface, as in exported STLs.
- ``pierced_sphere``: a closed sphere with one small many-sided hole, which hole filling
  cannot close and through which a plain voxel fill leaks (it left a real bottle hollow).
- ``open_shapenet_like``: a table-like model with its legs' bottoms open, in
  ShapeNet's unit-diagonal frame, so it needs a per-file scale.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh


def _obj_text(mesh: trimesh.Trimesh, materials: int, mtl_name: str) -> str:
    """OBJ text with one ``vt``/``vn`` per face corner and ``materials`` usemtl groups."""
    lines = ["# written like Blender's exporter", f"mtllib {mtl_name}", "o Object"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.vertices]
    corner_uv = np.random.default_rng(0).random((len(mesh.faces) * 3, 2))
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in corner_uv]
    lines += [f"vn {x:.4f} {y:.4f} {z:.4f}" for x, y, z in mesh.face_normals]
    groups = np.array_split(np.arange(len(mesh.faces)), materials)
    for material, faces in enumerate(groups):
        lines += [f"usemtl Material.{material:03d}", "s 1"]
        for face in faces:
            corners = [f"{mesh.faces[face][k] + 1}/{3 * face + k + 1}/{face + 1}" for k in range(3)]
            lines.append("f " + " ".join(corners))
    return "\n".join(lines) + "\n"


def textured_obj(path: Path, mesh: trimesh.Trimesh, materials: int = 3) -> Path:
    """Write ``mesh`` as a textured OBJ (plus its ``.mtl``) with a UV seam at every edge."""
    path.parent.mkdir(parents=True, exist_ok=True)
    mtl = path.with_suffix(".mtl")
    mtl.write_text(
        "".join(
            f"newmtl Material.{m:03d}\nKd 0.8 0.8 0.8\nmap_Kd texture.png\n"
            for m in range(materials)
        )
    )
    path.write_text(_obj_text(mesh, materials, mtl.name))
    return path


def t_junction_box(extents: tuple[float, float, float] = (0.03, 0.1, 0.15)) -> trimesh.Trimesh:
    """A closed box whose +z face has a vertex on the midpoint of one of its edges.

    The top's two triangles are split at M, the midpoint of edge A-B, while the side
    face across A-B keeps the plain edge; the zero-area triangle (A, M, B) closes it.
    """
    box = trimesh.creation.box(extents)
    vertices = np.asarray(box.vertices)
    top = [i for i, v in enumerate(vertices) if v[2] > 0]
    a, b = sorted((i for i in top if vertices[i][0] > 0), key=lambda i: vertices[i][1])
    c, d = sorted((i for i in top if vertices[i][0] < 0), key=lambda i: vertices[i][1])
    midpoint = len(vertices)
    vertices = np.vstack([vertices, (vertices[a] + vertices[b]) / 2])
    keep = [f for f in box.faces if not all(vertices[i][2] > 0 for i in f)]
    top_faces = [[a, midpoint, c], [midpoint, d, c], [midpoint, b, d], [a, b, midpoint]]
    mesh = trimesh.Trimesh(vertices, np.vstack([keep, top_faces]), process=False)
    trimesh.repair.fix_winding(mesh)
    return mesh


def t_junction_stl(path: Path, mesh: trimesh.Trimesh | None = None) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes((mesh or t_junction_box()).export(file_type="stl"))
    return path


def open_shapenet_like() -> trimesh.Trimesh:
    """A table (top and four legs, one body) with open leg ends, unit bounding diagonal."""
    top = trimesh.creation.box((1.2, 0.8, 0.05))
    top.apply_translation([0, 0, 0.7])
    legs = []
    for x in (-0.55, 0.55):
        for y in (-0.35, 0.35):
            leg = trimesh.creation.box((0.05, 0.05, 0.7))
            leg.apply_translation([x, y, 0.35 + 0.0125])
            legs.append(leg)
    table = trimesh.boolean.union([top, *legs])
    opened = table.faces[~(table.triangles_center[:, 2] < 0.02)]  # drop the leg bottoms
    model = trimesh.Trimesh(table.vertices, opened, process=False)
    model.remove_unreferenced_vertices()
    model.apply_scale(1.0 / np.linalg.norm(model.extents))
    return model


def pierced_sphere(radius_m: float = 0.04) -> trimesh.Trimesh:
    """An icosphere without the faces around one vertex and its neighbours (a 10-edge hole)."""
    sphere = trimesh.creation.icosphere(3, radius_m)
    fan = sphere.vertex_faces[0]
    ring = np.unique(sphere.faces[fan[fan >= 0]])
    kept = ~np.isin(sphere.faces, ring).any(axis=1)
    return trimesh.Trimesh(sphere.vertices, sphere.faces[kept], process=False)
