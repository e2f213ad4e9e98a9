"""Checks of the non-tabular parts: clouds, meshes, the hand model and the data card."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from graspdata.checks.report import CheckReport
from graspdata.release import layout
from graspdata.release.clouds import CLOUD_CHUNK_OBJECTS, cloud_chunk_shape
from graspdata.release.manifest_model import GraspManifest, Hand
from graspdata.release.paths import path_problem

NORMAL_NORM_TOLERANCE = 1e-3
DATASHEET_SECTIONS = (
    "Motivation",
    "Composition",
    "Collection process",
    "Preprocessing, cleaning and labelling",
    "Uses",
    "Distribution",
    "Maintenance",
)
FRONT_MATTER_KEYS = ("license", "task_categories", "size_categories", "configs", "pretty_name")
_IMAGE = re.compile(r"!\[[^\]]*\]\(([^)]+)\)")


def check_clouds(
    root: Path, manifest: GraspManifest, object_rows: dict[str, int], report: CheckReport
) -> None:
    """Arrays, shapes, chunking, dtype, object rows, names, finiteness and unit normals."""
    import zarr

    file = layout.CLOUDS
    order = manifest.experience_order
    n_points = manifest.counts.points_per_cloud
    group = zarr.open_group(root / layout.CLOUDS, mode="r")
    if group.metadata.zarr_format != layout.CLOUD_ZARR_FORMAT:
        message = (
            f"Zarr format {group.metadata.zarr_format}, the layout's is "
            f"{layout.CLOUD_ZARR_FORMAT} (what the writer and the readers use)"
        )
        report.add("clouds", file, message)
    extra = sorted(set(group.array_keys()) - set(layout.CLOUD_ARRAYS))
    extra += sorted(f"{name}/" for name in group.group_keys())
    if extra:
        message = f"holds {extra}, not in the layout (arrays {list(layout.CLOUD_ARRAYS)} only)"
        report.add("clouds", file, message)
    expected_shape = (len(order), n_points, 3)
    arrays = {}
    for name in (layout.CLOUD_POINTS, layout.CLOUD_NORMALS):
        if name not in group:
            report.add("clouds", file, f"array {name!r} missing")
            continue
        array = group[name]
        if array.shape != expected_shape:
            report.add("clouds", file, f"{name} has shape {array.shape}, expected {expected_shape}")
            continue
        if array.dtype != np.float32:
            report.add("clouds", file, f"{name} has dtype {array.dtype}, expected float32")
        expected_chunks = cloud_chunk_shape(len(order), n_points)
        if tuple(array.chunks) != expected_chunks:
            report.add(
                "clouds",
                file,
                f"{name} chunks {array.chunks} != {expected_chunks} "
                f"(up to {CLOUD_CHUNK_OBJECTS} consecutive experiences per chunk)",
            )
        arrays[name] = np.asarray(array[:])
    for name, values in arrays.items():
        for i in np.flatnonzero(~np.isfinite(values).all(axis=(1, 2)))[:5]:
            report.add("finite-values", file, f"{name} has NaN or Inf", object_id=order[i])
    if layout.CLOUD_NORMALS in arrays:
        norms = np.linalg.norm(arrays[layout.CLOUD_NORMALS], axis=2)
        bad = np.flatnonzero((np.abs(norms - 1.0) > NORMAL_NORM_TOLERANCE).any(axis=1))
        for i in bad[:5]:
            report.add("clouds", file, "normals are not unit vectors", object_id=order[i])
    ids = group.attrs.get("object_ids")
    if ids != order:
        report.add("clouds", file, "attribute object_ids != manifest experience_order")
    if layout.CLOUD_OBJECT_ROW not in group:
        report.add("clouds", file, f"array {layout.CLOUD_OBJECT_ROW!r} missing")
        return
    rows = np.asarray(group[layout.CLOUD_OBJECT_ROW][:]).tolist()
    expected = [object_rows.get(oid) for oid in order]
    for i, (found, wanted) in enumerate(zip(rows, expected, strict=False)):
        if found != wanted:
            message = f"object_row[{i}] = {found}, the object is row {wanted} of objects.parquet"
            report.add("clouds", file, message, object_id=order[i])
    if len(rows) != len(expected):
        report.add("clouds", file, f"object_row has {len(rows)} entries, {len(expected)} kept")


def _mjcf_files(path: Path) -> list[str]:
    """Asset files an MJCF references (relative to its folder)."""
    root = ET.parse(path).getroot()
    return [e.get("file", "") for e in root.iter() if e.get("file")]


def check_assets(
    root: Path, manifest: GraspManifest, objects: dict[str, dict[str, Any]], report: CheckReport
) -> None:
    """Everything a user needs to re-simulate: object meshes, hulls, MJCFs, the hand."""
    meshes = root / layout.MESHES_DIR
    kept = set(manifest.experience_order)
    for object_id in manifest.experience_order:
        folder = meshes / object_id
        where = f"{layout.MESHES_DIR}/{object_id}"
        for name in (layout.MESH_FILE, layout.MJCF_FILE):
            if not (folder / name).is_file():
                report.add("assets", f"{where}/{name}", "missing", object_id=object_id)
        hulls = len(list(folder.glob(layout.HULL_GLOB)))
        expected = objects.get(object_id, {}).get("n_hulls")
        if expected is not None and hulls != expected:
            message = f"{hulls} hull files, objects.parquet n_hulls = {expected}"
            report.add("assets", where, message, object_id=object_id)
        if (folder / layout.MJCF_FILE).is_file():
            referenced = _mjcf_files(folder / layout.MJCF_FILE)
            for name in referenced:
                if not (folder / name).is_file():
                    message = f"references {name}, which is missing"
                    report.add("assets", f"{where}/{layout.MJCF_FILE}", message, object_id)
            if all((folder / name).is_file() for name in referenced):
                mass = objects.get(object_id, {}).get("mass_kg")
                check_object_model(folder / layout.MJCF_FILE, where, object_id, report, mass)
        if (folder / layout.MESH_FILE).is_file():
            extents = objects.get(object_id, {}).get("extents_m")
            check_object_mesh(folder / layout.MESH_FILE, where, object_id, report, extents)
    if meshes.is_dir():
        for folder in sorted(p for p in meshes.iterdir() if p.name not in kept):
            report.add("assets", f"{layout.MESHES_DIR}/{folder.name}", "not a kept object")
    hand = manifest.hand
    mjcf = root / hand.mjcf
    if not mjcf.is_file():
        report.add("assets", hand.mjcf, "hand model (manifest hand.mjcf) missing")
        return
    import mujoco

    try:
        model = mujoco.MjModel.from_xml_path(str(mjcf))
    except ValueError as error:
        message = f"MuJoCo cannot load the hand model: {str(error).splitlines()[0]}"
        report.add("assets", hand.mjcf, message)
        return
    names = {model.joint(i).name for i in range(model.njnt)}
    missing = [n for n in hand.joint_names if n not in names]
    if missing:
        message = f"joints {missing} of manifest hand.joint_names are not in the model"
        report.add("assets", hand.mjcf, message)
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, hand.root_body) < 0:
        message = f"root_body {hand.root_body!r} is not a body of the model"
        report.add("assets", hand.mjcf, message)
    _check_hand_limits(model, hand, report)
    check_hand_folder(root, manifest.layout.hand, hand.name, hand.model_sha256, report)


def check_hand_folder(
    root: Path, hand_dir: str, name: str, model_sha256: str, report: CheckReport
) -> None:
    """The release's hand folder ``hand_dir`` loads as a hand, as replay and evaluation
    will load it: ``hand.json`` and ``grasp_roles.json`` match their schemas and the MJCF
    (which may sit in a subfolder), and it is the manifest's hand (every release kind that
    ships a hand checks it with this)."""
    from graspdata.hands.spec import GRASP_ROLES_FILE, HAND_METADATA_FILE, load_hand_spec

    folder = root / hand_dir
    where = f"{Path(hand_dir).as_posix()}/{HAND_METADATA_FILE}"
    try:
        spec = load_hand_spec(folder)
    except (ValueError, KeyError, OSError) as error:
        message = str(error).replace(f"{folder}/", "").splitlines()[0]
        named = message
        if isinstance(error, OSError):
            message = f"{type(error).__name__}: {error.strerror or error}"
            named = Path(str(error.filename or "")).name
        if GRASP_ROLES_FILE in named and HAND_METADATA_FILE not in named:
            where = f"{Path(hand_dir).as_posix()}/{GRASP_ROLES_FILE}"
        report.add("assets", where, f"the hand folder does not load: {message}")
        return
    if (spec.name, spec.model_sha256) != (name, model_sha256):
        message = (
            f"hand {spec.name!r}, model sha256 {spec.model_sha256[:12]}…: the manifest "
            f"names {name!r}, {model_sha256[:12]}… (the hash covers hand.json, the MJCF and "
            "every file it loads: one of them is not what the grasps were simulated with)"
        )
        report.add("assets", where, message)


# The MJCF writes the mass with 9 significant digits.
MASS_RELATIVE_TOLERANCE = 1e-6


def check_object_model(
    mjcf: Path, where: str, object_id: str, report: CheckReport, mass_kg: float | None = None
) -> None:
    """MuJoCo compiles the object with its hulls, as replay and evaluation will, it has a
    geom that collides (a hand cannot touch an object of visual geoms only), and its mass is
    ``mass_kg`` where the object table gives one (every release kind that ships object
    folders checks them with this)."""
    import mujoco

    file = f"{where}/{mjcf.name}"
    try:
        model = mujoco.MjModel.from_xml_path(str(mjcf))
    except ValueError as error:
        message = f"MuJoCo cannot load it: {str(error).splitlines()[0]}"
        report.add("assets", file, message, object_id=object_id)
        return
    if not ((model.geom_contype != 0) | (model.geom_conaffinity != 0)).any():
        message = "no geom collides (contype and conaffinity 0 on every geom): nothing to grasp"
        report.add("assets", file, message, object_id=object_id)
    mass = float(model.body_mass[1:].sum())
    if mass_kg is not None and abs(mass - mass_kg) > MASS_RELATIVE_TOLERANCE * abs(mass_kg):
        message = f"mass {mass:.6g} kg, objects.parquet mass_kg {mass_kg:.6g}"
        report.add("assets", file, message, object_id=object_id)


# The object stage stores the mesh's extents as float64; the OBJ keeps 8 decimals.
EXTENTS_TOLERANCE_M = 1e-6


def check_object_mesh(
    mesh_path: Path,
    where: str,
    object_id: str,
    report: CheckReport,
    extents_m: list[float] | None = None,
) -> None:
    """The visual mesh is a closed surface (penetration depth and volume are measured in it)
    and, where the object table gives them, has its ``extents_m`` (the object stage's
    ``mesh.extents``: the vertices' bounding box), so it is that object's mesh."""
    import trimesh

    file = f"{where}/{mesh_path.name}"
    try:
        mesh = trimesh.load(mesh_path, force="mesh")
    except Exception as error:  # noqa: BLE001  (any parser error: the file is not a mesh)
        report.add("assets", file, f"cannot be read as a mesh ({error})", object_id=object_id)
        return
    if len(mesh.faces) < 4:
        message = f"{len(mesh.faces)} faces: not a closed surface"
        report.add("assets", file, message, object_id=object_id)
    elif not mesh.is_watertight:
        report.add("assets", file, "not watertight", object_id=object_id)
    if extents_m is not None and len(mesh.vertices) and len(extents_m) == 3:
        actual = np.ptp(np.asarray(mesh.vertices, dtype=np.float64), axis=0)
        if np.abs(actual - np.asarray(extents_m, dtype=np.float64)).max() > EXTENTS_TOLERANCE_M:
            message = (
                f"extents {np.round(actual, 6).tolist()} m, objects.parquet extents_m "
                f"{np.round(extents_m, 6).tolist()} (another object's mesh, or a rescaled one)"
            )
            report.add("assets", file, message, object_id=object_id)


def _check_hand_limits(model: object, hand: Hand, report: CheckReport) -> None:
    """The manifest's joint limits are the model's ranges (the joint-limits check trusts them)."""
    lower, upper = hand.joint_lower_rad, hand.joint_upper_rad
    for index, name in enumerate(hand.joint_names):
        try:
            joint = model.joint(name)  # type: ignore[attr-defined]
        except KeyError:
            continue  # reported above
        claimed = (lower[index], upper[index]) if index < min(len(lower), len(upper)) else None
        actual = tuple(float(x) for x in joint.range)
        if claimed is None or any(abs(c - a) > 1e-6 for c, a in zip(claimed, actual, strict=True)):
            message = (
                f"manifest hand limits of {name} {claimed} differ from the model's range "
                f"({actual[0]:.6g}, {actual[1]:.6g}) rad"
            )
            report.add("assets", hand.mjcf, message)


def check_data_card(root: Path, report: CheckReport) -> None:
    """Front matter, the seven datasheet sections and every linked plot."""
    file = layout.DATA_CARD
    text = (root / file).read_text()
    match = re.match(r"^---\n(.*?)\n---\n", text, re.S)
    if not match:
        report.add("data-card", file, "no YAML front matter (--- … --- at the top)")
    else:
        keys = {line.split(":", 1)[0] for line in match.group(1).splitlines() if ":" in line}
        for key in FRONT_MATTER_KEYS:
            if key not in keys:
                report.add("data-card", file, f"front matter lacks {key!r}")
    headings = set(re.findall(r"^## (.+)$", text, re.M))
    for section in DATASHEET_SECTIONS:
        if section not in headings:
            report.add("data-card", file, f"datasheet section {section!r} missing")
    for link in _IMAGE.findall(text):
        unsafe = path_problem(root, link)
        if unsafe:
            report.add("data-card", file, f"plot link: {unsafe}")
        elif not (root / link).is_file():
            report.add("data-card", file, f"plot {link} missing")
