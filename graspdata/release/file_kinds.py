"""The files a release may hold: each kind's names and path patterns, as its writer makes them.

``graspdata check`` held every listed file to its size and sha256, so a file listed with
the right hash passed whatever it was: a ``notes.pkl``, a ``grasps/extra.parquet`` that a
reader globbing ``grasps/*.parquet`` takes for grasps, a script. Each release kind names
here (or in its checks module) the files its writer puts in a release, as
:class:`FileRule` patterns over the release-relative path, and the ``file-kinds`` check
(:func:`graspdata.checks.runner.check_file_kinds`) holds every listed and every present
file to them. The rules are the writers' names (``graspdata.release.layout``, the plots
of ``graspdata.release.datacard``, the hull names of ``graspdata.objects.mjcf``) and the
same for every format a kind has had: no format so far changed which files a release
holds (grasp formats 2.0 to 3.2, visual-tactile and Cornell 1.0 and 1.1).

A hand folder is the user's: its files are those a release's hand folder holds
(:func:`graspdata.hands.spec.shipped_hand_file`: the MJCF and every file it loads, MJCF,
JSON, Markdown and text files, the mesh and texture types MuJoCo reads without a plugin
(stl, obj, msh, png, and an OBJ's mtl), license files), which is what the release writers
copy of it (``graspdata.release.assets.copy_hand_files``).

Pickle-like files (``PICKLE_SUFFIXES``: pickles, joblib and torch files, NumPy
``.npy``/``.npz``, which may hold object arrays that unpickle) are named as such
anywhere, even where a model loads one: no writer writes one (an object folder's
``cloud.npz`` stays in the workdir; its points go to ``clouds.zarr``), and loading one can
run code.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from graspdata.hands.spec import HAND_FILES_RULE, hand_loaded_files, shipped_hand_file
from graspdata.release import layout
from graspdata.release.paths import path_problem

PICKLE_SUFFIXES = frozenset(
    {".pkl", ".pickle", ".joblib", ".dill", ".npy", ".npz", ".pt", ".pth", ".ckpt"}
)


@dataclass(frozen=True)
class FileRule:
    """Files of one kind: ``pattern`` matches a release-relative path whole; ``shown`` is
    how messages name the kind (``grasps/part-NNNNN.parquet``)."""

    pattern: str
    shown: str


def exact(path: str) -> FileRule:
    """The rule of the one file at ``path``."""
    return FileRule(re.escape(path), path)


def zarr_rules(store: str, arrays: dict[str, int]) -> tuple[FileRule, ...]:
    """A Zarr v3 store's files as the release writers make them: the group's and each
    array's ``zarr.json`` and the array's chunks under the default chunk key encoding
    (``c/<i>/<j>/…``, one index per dimension); ``arrays`` maps a name to its dimensions."""
    rules = [exact(f"{store}/zarr.json")]
    for name, ndim in arrays.items():
        rules.append(exact(f"{store}/{name}/zarr.json"))
        chunk = "/".join([r"c"] + [r"\d+"] * ndim)
        shown = "/".join(["c"] + ["N"] * ndim)
        rules.append(
            FileRule(f"{re.escape(store)}/{re.escape(name)}/{chunk}", f"{store}/{name}/{shown}")
        )
    return tuple(rules)


def object_folder_rules(meshes_dir: str) -> tuple[FileRule, ...]:
    """``<meshes_dir>/<object_id>/``: what ``copy_object_files`` copies of an object folder
    (the object stage writes the mesh as ``mesh.obj`` whatever the source's type)."""
    folder = f"{re.escape(meshes_dir)}/[^/]+"
    return (
        FileRule(
            f"{folder}/{re.escape(layout.MESH_FILE)}", f"{meshes_dir}/<id>/{layout.MESH_FILE}"
        ),
        FileRule(
            f"{folder}/{re.escape(layout.MJCF_FILE)}", f"{meshes_dir}/<id>/{layout.MJCF_FILE}"
        ),
        FileRule(rf"{folder}/hull_\d{{3,}}\.stl", f"{meshes_dir}/<id>/hull_NNN.stl"),
    )


@dataclass(frozen=True)
class ReleaseFiles:
    """The files a release of one kind may hold: ``rules``, and under ``hand_dir`` (when
    the kind ships a hand) those of a hand folder, with ``hand_loaded`` the files its
    MJCFs load (relative to the hand folder)."""

    kind: str
    rules: tuple[FileRule, ...]
    hand_dir: str | None = None
    hand_loaded: frozenset[str] = frozenset()

    def problem(self, relpath: str) -> str | None:
        """Why a release of this kind holds no file at ``relpath``; None when it may."""
        suffix = PurePosixPath(relpath).suffix.lower()
        if suffix in PICKLE_SUFFIXES:
            return (
                f"a pickle-like file ({suffix}): loading one can run code, and no {self.kind} "
                "release holds one"
            )
        if any(re.fullmatch(rule.pattern, relpath) for rule in self.rules):
            return None
        if self.hand_dir is not None and relpath.startswith(f"{self.hand_dir}/"):
            if shipped_hand_file(relpath[len(self.hand_dir) + 1 :], self.hand_loaded):
                return None
            return f"not a file of the hand folder: {HAND_FILES_RULE}"
        return f"no {self.kind} release holds such a file ({self._expected(relpath)})"

    def _expected(self, relpath: str) -> str:
        shown = [rule.shown for rule in self.rules]
        if self.hand_dir is not None:
            shown.append(f"{self.hand_dir}/…")
        top, _, rest = relpath.partition("/")
        inside = [s for s in shown if rest and s.startswith(f"{top}/")]
        if inside:
            return f"{top}/ holds " + ", ".join(inside)
        tops = list(dict.fromkeys(s.split("/")[0] + ("/" if "/" in s else "") for s in shown))
        return "it holds " + ", ".join(tops)


def hand_folder_loads(root: Path, hand_dir: str, mjcfs: list[Any]) -> frozenset[str]:
    """The files the release's hand MJCFs (manifest paths, ``hand/…``) load, relative to
    the hand folder; an MJCF that is missing, unsafe or does not parse adds only itself."""
    loaded: set[str] = set()
    for mjcf in mjcfs:
        prefix = f"{hand_dir}/"
        if not isinstance(mjcf, str) or not mjcf.startswith(prefix) or path_problem(root, mjcf):
            continue
        if (root / mjcf).is_file():
            loaded |= hand_loaded_files(root / hand_dir, root / mjcf)
        else:
            loaded.add(mjcf.removeprefix(prefix))
    return frozenset(loaded)


def grasp_release_files(root: Path, manifest: dict[str, Any]) -> ReleaseFiles:
    """What ``graspdata.release.writer`` writes: the tables, the part files
    (``layout.grasp_part_name``), the clouds, the object folders, the hand folder, the
    trial settings, the card and its plots."""
    from graspdata.release.datacard import PLOT_FILES

    hand = manifest.get("hand")
    mjcf = hand.get("mjcf") if isinstance(hand, dict) else None
    clouds = {layout.CLOUD_POINTS: 3, layout.CLOUD_NORMALS: 3, layout.CLOUD_OBJECT_ROW: 1}
    rules = (
        exact(layout.OBJECTS_TABLE),
        FileRule(
            rf"{re.escape(layout.GRASPS_DIR)}/part-\d{{5,}}\.parquet", "grasps/part-NNNNN.parquet"
        ),
        *zarr_rules(layout.CLOUDS, clouds),
        *object_folder_rules(layout.MESHES_DIR),
        exact(layout.TRIAL_PARAMS),
        exact(layout.DATA_CARD),
        *(exact(path) for path in PLOT_FILES.values()),
    )
    loaded = hand_folder_loads(root, layout.HAND_DIR, [mjcf])
    return ReleaseFiles(layout.KIND, rules, layout.HAND_DIR, loaded)
