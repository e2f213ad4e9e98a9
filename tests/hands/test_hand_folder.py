"""A user's hand folder: every name checked against the MJCF, the model hash, the hand path."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from graspdata.config import PipelineConfig
from graspdata.hand_folders import HandFolderError
from graspdata.hands import HAND_PATH_VARIABLE, available_hands, get_hand
from graspdata.hands.spec import HAND_METADATA_FILE, load_hand_spec
from graspdata.release.assets import copy_hand_files

SHIPPED = get_hand("dlr_hit_2")
MJCF = SHIPPED.mjcf_path.name


def _copy(tmp_path: Path, name: str = "hand") -> Path:
    folder = tmp_path / name
    shutil.copytree(SHIPPED.folder, folder)
    return folder


def _edit_metadata(folder: Path, edit) -> None:
    path = folder / HAND_METADATA_FILE
    metadata = json.loads(path.read_text())
    edit(metadata)
    path.write_text(json.dumps(metadata))


def _edit_mjcf(folder: Path, old: str, new: str) -> None:
    path = folder / MJCF
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


def _rename_name(field: str, old: str, new: str):
    def edit(metadata):
        value = metadata[field]
        metadata[field] = (
            [new if v == old else v for v in value] if isinstance(value, list) else new
        )

    return edit


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (_rename_name("palm_site", "palm", "palmx"), "palm_site: 'palmx' is not a site of"),
        (_rename_name("joint_names", "thumb_j1", "thumb_jx"), "joint_names: 'thumb_jx' is not a"),
        (_rename_name("actuator_names", "index_a0", "index_ax"), "'index_ax' is not an actuator"),
        (_rename_name("wrist_weld", "wrist_weld", "weld"), "wrist_weld: 'weld' is not an equality"),
        (_rename_name("fingertip_sites", "ring_tip", "ring_end"), "fingertip_sites: 'ring_end'"),
        (
            lambda m: m["finger_bodies"]["thumb"].__setitem__(0, "thumb_basex"),
            "finger_bodies.thumb: 'thumb_basex' is not a body",
        ),
    ],
)
def test_a_name_the_mjcf_lacks_names_the_file_and_field(tmp_path, edit, words):
    folder = _copy(tmp_path)
    _edit_metadata(folder, edit)
    with pytest.raises(HandFolderError, match=str(folder / HAND_METADATA_FILE)) as error:
        load_hand_spec(folder)
    assert words in str(error.value)


def test_theta_must_hold_every_hinge_of_the_hand(tmp_path):
    """A hinge (and its actuator) dropped from hand.json: grasps could not be re-simulated."""
    folder = _copy(tmp_path)

    def drop(metadata):
        metadata["joint_names"].remove("little_j0")
        metadata["actuator_names"].remove("little_a0")

    _edit_metadata(folder, drop)
    with pytest.raises(HandFolderError, match=r"joint_names: .* has joints \['little_j0'\]"):
        load_hand_spec(folder)


def test_a_hand_whose_fingers_cannot_collide_is_refused(tmp_path):
    folder = _copy(tmp_path)
    _edit_mjcf(folder, 'contype="1" conaffinity="2"', 'contype="0" conaffinity="0"')
    with pytest.raises(HandFolderError, match="finger_bodies.thumb: no geom of these bodies"):
        load_hand_spec(folder)


def test_an_mjcf_that_does_not_load_names_its_path(tmp_path):
    folder = _copy(tmp_path)
    (folder / MJCF).write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(HandFolderError, match=f"{folder / MJCF}: MuJoCo cannot load it: .*XML"):
        load_hand_spec(folder)


def _add_mesh_geom(folder: Path, mesh_file: str) -> None:
    _edit_mjcf(
        folder,
        "<worldbody>",
        f'<asset><mesh name="pad" file="{mesh_file}"/></asset>\n  <worldbody>',
    )
    _edit_mjcf(
        folder,
        '<body name="thumb_base"',
        '<geom type="mesh" mesh="pad" contype="0" conaffinity="0" group="1"/>\n'
        '<body name="thumb_base"',
    )


def _write_box_stl(path: Path, half_m: float) -> None:
    import trimesh

    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box([2 * half_m] * 3).export(path)


def test_the_model_hash_covers_the_meshes_and_the_release_copies_them(tmp_path):
    folder = _copy(tmp_path)
    _write_box_stl(folder / "assets" / "pad.stl", 0.005)
    _add_mesh_geom(folder, "assets/pad.stl")
    small = load_hand_spec(folder).model_sha256
    _write_box_stl(folder / "assets" / "pad.stl", 0.015)
    assert load_hand_spec(folder).model_sha256 != small  # same hand.json and MJCF bytes
    bigger = load_hand_spec(folder).model_sha256
    (folder / "README.md").write_text("notes\n")
    (folder / "unused.xml").write_text("<mujoco/>")  # a file the model does not load
    assert load_hand_spec(folder).model_sha256 == bigger
    copied = tmp_path / "release-hand"
    copy_hand_files(load_hand_spec(folder), copied)
    assert (copied / "assets" / "pad.stl").is_file()
    assert load_hand_spec(copied).model_sha256 == load_hand_spec(folder).model_sha256


def test_the_shipped_hands_keep_their_model_hash():
    """Only hand.json and the MJCF: the hash the releases and caches already carry."""
    assert SHIPPED.model_sha256 == (
        "b65db7d97ef4b080dd61abd627fb698bf6f1f64e44fd3eba2045c86b2dba7f84"
    )


def test_a_mesh_outside_the_hand_folder_is_refused(tmp_path):
    folder = _copy(tmp_path)
    _write_box_stl(tmp_path / "shared" / "pad.stl", 0.005)
    _add_mesh_geom(folder, "../shared/pad.stl")
    with pytest.raises(HandFolderError, match="shared/pad.stl, outside the hand folder"):
        load_hand_spec(folder)


def test_an_mjcf_in_a_subfolder_travels_with_its_json_files(tmp_path):
    folder = _copy(tmp_path)
    (folder / "mjcf").mkdir()
    (folder / MJCF).rename(folder / "mjcf" / MJCF)
    _edit_metadata(folder, lambda m: m.update(mjcf=f"mjcf/{MJCF}"))
    copied = tmp_path / "release-hand"
    assert copy_hand_files(load_hand_spec(folder), copied) == f"mjcf/{MJCF}"
    assert load_hand_spec(copied).model_sha256 == load_hand_spec(folder).model_sha256


def test_a_hand_on_the_hand_path_is_registered_by_its_name(tmp_path, monkeypatch):
    folder = _copy(tmp_path, "myhand")
    _edit_metadata(folder, lambda m: m.update(name="myhand", version="0.1"))
    monkeypatch.setenv(HAND_PATH_VARIABLE, os.pathsep.join(["", str(folder)]))
    get_hand.cache_clear()
    assert "myhand" in available_hands()
    assert get_hand("myhand").folder == folder.resolve()
    config = {
        "pipeline": {"name": "mine", "stages": ["objects", "sample"]},
        "objects": {"sets": [{"source": "ycb-like", "count": 1}]},
        "sample": {"hand": "myhand"},
    }
    assert PipelineConfig.model_validate(config).sample.hand == "myhand"
    monkeypatch.delenv(HAND_PATH_VARIABLE)
    with pytest.raises(ValueError, match=f"unknown hand 'myhand'.*{HAND_PATH_VARIABLE}"):
        PipelineConfig.model_validate(config)
    get_hand.cache_clear()


def test_a_hand_path_folder_may_not_take_a_shipped_name(tmp_path, monkeypatch):
    folder = _copy(tmp_path, "impostor")
    monkeypatch.setenv(HAND_PATH_VARIABLE, str(folder))
    with pytest.raises(HandFolderError, match="already the hand in"):
        available_hands()


def test_a_registered_name_must_be_the_hand_json_name(tmp_path, monkeypatch):
    folder = _copy(tmp_path, "other")
    _edit_metadata(folder, lambda m: m.update(name="other"))
    monkeypatch.setattr("graspdata.hand_folders.SHIPPED_HANDS", {"renamed": folder})
    get_hand.cache_clear()
    with pytest.raises(HandFolderError, match="name: 'other', but the hand is registered as"):
        get_hand("renamed")
    get_hand.cache_clear()


def test_every_digit_drives_a_joint_through_a_role(tmp_path):
    folder = _copy(tmp_path)
    path = folder / "grasp_roles.json"
    roles = json.loads(path.read_text())
    index = roles["joints"].pop("index")
    for entries in index.values():
        for joint, *_ in entries:
            roles.setdefault("rest_fractions", {})[joint] = 0.0
    path.write_text(json.dumps(roles))
    with pytest.raises(ValueError, match=r"digits \['index'\] drive no joint"):
        load_hand_spec(folder)


def test_an_included_file_is_part_of_the_model(tmp_path):
    folder = _copy(tmp_path)
    (folder / "extra.xml").write_text('<mujoco><option timestep="0.002"/></mujoco>')
    before = load_hand_spec(folder).model_sha256
    _edit_mjcf(folder, "<worldbody>", '<include file="extra.xml"/>\n  <worldbody>')
    with_include = load_hand_spec(folder).model_sha256
    (folder / "extra.xml").write_text('<mujoco><option timestep="0.001"/></mujoco>')
    assert len({before, with_include, load_hand_spec(folder).model_sha256}) == 3


def test_a_broken_hand_stops_the_run_before_the_object_stage(tmp_path, monkeypatch):
    from graspdata.pipeline import run_pipeline
    from graspdata.stage import StageInputError

    folder = _copy(tmp_path, "myhand")
    _edit_metadata(folder, lambda m: m.update(name="myhand", palm_site="palmx"))
    monkeypatch.setenv(HAND_PATH_VARIABLE, str(folder))
    get_hand.cache_clear()
    config = PipelineConfig.model_validate(
        {
            "pipeline": {"name": "mine", "stages": ["objects", "sample"]},
            "objects": {"sets": [{"source": "ycb-like", "count": 1}]},
            "sample": {"hand": "myhand"},
        }
    )
    work = tmp_path / "work"
    with pytest.raises(StageInputError, match=r"\[sample\] hand 'myhand': .*palm_site: 'palmx'"):
        run_pipeline(config, work, executor_kind="inline", show_progress=False)
    assert not (work / "objects").exists() and not (work / "logs").exists()
    get_hand.cache_clear()


def test_cube_texture_faces_are_part_of_the_model(tmp_path):
    from PIL import Image

    folder = _copy(tmp_path)
    for side in ("right", "left", "up", "down", "front", "back"):
        Image.new("RGB", (4, 4), (10, 20, 30)).save(folder / f"{side}.png")
    faces = " ".join(f'file{side}="{side}.png"' for side in ("right", "left", "up", "down"))
    faces += ' filefront="front.png" fileback="back.png"'
    _edit_mjcf(
        folder,
        "<worldbody>",
        f'<asset><texture name="sky" type="cube" {faces}/></asset>\n  <worldbody>',
    )
    before = load_hand_spec(folder).model_sha256
    Image.new("RGB", (4, 4), (200, 20, 30)).save(folder / "up.png")
    assert load_hand_spec(folder).model_sha256 != before


def test_an_attached_model_file_is_refused(tmp_path):
    folder = _copy(tmp_path)
    (folder / "other.xml").write_text("<mujoco><worldbody/></mujoco>")
    _edit_mjcf(
        folder, "<worldbody>", '<asset><model name="o" file="other.xml"/></asset>\n  <worldbody>'
    )
    with pytest.raises(HandFolderError, match="attaches another model file"):
        load_hand_spec(folder)


def test_a_linked_mesh_inside_the_folder_counts_as_inside(tmp_path):
    folder = _copy(tmp_path)
    _write_box_stl(tmp_path / "shared" / "pad.stl", 0.005)
    (folder / "assets").mkdir()
    (folder / "assets" / "pad.stl").symlink_to(tmp_path / "shared" / "pad.stl")
    _add_mesh_geom(folder, "assets/pad.stl")
    copied = tmp_path / "release-hand"
    copy_hand_files(load_hand_spec(folder), copied)
    assert not (copied / "assets" / "pad.stl").is_symlink()
    assert load_hand_spec(copied).model_sha256 == load_hand_spec(folder).model_sha256


def test_a_stale_hand_path_entry_stops_no_other_hand(tmp_path, monkeypatch):
    monkeypatch.setenv(HAND_PATH_VARIABLE, str(tmp_path / "gone"))
    get_hand.cache_clear()
    assert set(available_hands()) >= {"dlr_hit_2", "shadow"}
    assert get_hand("dlr_hit_2").model_sha256 == SHIPPED.model_sha256
    with pytest.raises(KeyError, match=r"unknown hand 'mine'.*gone/hand.json: not a readable"):
        get_hand("mine")
    get_hand.cache_clear()


def test_a_worker_with_another_model_of_the_hand_is_refused():
    from graspdata.hands import get_hand_of_run

    assert get_hand_of_run("dlr_hit_2", SHIPPED.model_sha256).model_sha256 == SHIPPED.model_sha256
    with pytest.raises(HandFolderError, match="list the same hand folder in GRASPDATA_HAND_PATH"):
        get_hand_of_run("dlr_hit_2", "0" * 64)


def test_a_worker_without_the_hand_path_says_what_is_missing(tmp_path, monkeypatch):
    """A Ray worker lacks the driver's GRASPDATA_HAND_PATH unless its node has it: it said
    ``KeyError: "unknown hand 'mine'; …"``, quoted, as if a lookup had a bug."""
    from graspdata.evaluation.run import _hand
    from graspdata.executors import describe_exception
    from graspdata.hands import get_hand_of_run

    folder = _copy(tmp_path, "mine")
    _edit_metadata(folder, lambda m: m.update(name="mine"))
    monkeypatch.setenv(HAND_PATH_VARIABLE, str(folder))
    get_hand.cache_clear()
    model_sha256 = get_hand("mine").model_sha256  # the driver's
    monkeypatch.delenv(HAND_PATH_VARIABLE)
    get_hand.cache_clear()
    for lookup in (lambda: get_hand_of_run("mine", model_sha256), lambda: _hand(None, "mine")):
        with pytest.raises(HandFolderError) as raised:
            lookup()
        message = describe_exception(raised.value)
        assert message.startswith("HandFolderError: hand 'mine', which the run's driver found")
        assert f"{HAND_PATH_VARIABLE} is not set there" in message
        assert "runtime_env" in message and "same path" in message
    monkeypatch.setenv(HAND_PATH_VARIABLE, str(tmp_path / "elsewhere"))
    with pytest.raises(HandFolderError, match="elsewhere', which lists no hand of that name"):
        get_hand_of_run("mine", model_sha256)
    get_hand.cache_clear()


def test_the_shadow_hand_keeps_its_model_hash():
    assert get_hand("shadow").model_sha256 == (
        "951758c27a6f0da9653a5ada632efad36ab4994ac674c11122ede6c66803d458"
    )


def test_a_worker_with_other_grasp_roles_of_the_hand_is_refused(tmp_path):
    from graspdata.config import SampleStageConfig
    from graspdata.sampling.stage import SampleJob, sample_object

    roles = SHIPPED.require_grasp_roles().sha256
    job = SampleJob(
        "x", tmp_path, "key", SampleStageConfig(), 0, tmp_path, SHIPPED.model_sha256, "0" * 64
    )
    assert roles != "0" * 64
    with pytest.raises(HandFolderError, match="grasp_roles.json sha256 .* the run's has 0000"):
        sample_object(job)


def _evaluation_job(tmp_path: Path, hand_dir: Path | None, hand: str, hand_sha256: str):
    from graspdata.evaluation.pregrasp import PregraspRule
    from graspdata.evaluation.run import ObjectEvaluationJob
    from graspdata.trial_params import SimParams

    rule = PregraspRule(0.05, 0.5, 0.05)
    return ObjectEvaluationJob(
        "m", "x", tmp_path, hand_dir, hand, SimParams(), rule, False, (), tmp_path / "s", "key",
        hand_sha256,
    )  # fmt: skip


def _tactile_job(tmp_path: Path, hand: str, hand_sha256: str):
    from graspdata.tactile.conditions import FillModel
    from graspdata.tactile.protocol import TactileProtocol
    from graspdata.tactile.stage import TactileJob
    from graspdata.trial_params import SimParams

    return TactileJob(
        "x", tmp_path, "key", 1e-4, "empty", (), 0, hand, TactileProtocol(), SimParams(),
        FillModel(1000.0, 0.9, None), tmp_path, hand_sha256,
    )  # fmt: skip


def test_an_evaluate_or_tactile_worker_with_another_model_of_the_hand_is_refused(
    tmp_path, monkeypatch
):
    """Their workers looked the hand up by name without the driver's hash: a Ray node whose
    GRASPDATA_HAND_PATH lists another model of that name simulated with it, unsaid."""
    from graspdata.evaluation.run import _hand, evaluate_object
    from graspdata.tactile.stage import run_job

    driver = _copy(tmp_path / "driver", "mine")
    _edit_metadata(driver, lambda m: m.update(name="mine"))
    worker = _copy(tmp_path / "worker", "mine")
    _edit_metadata(worker, lambda m: m.update(name="mine"))
    _edit_mjcf(worker, "<worldbody>", '<option timestep="0.001"/>\n  <worldbody>')
    monkeypatch.setenv(HAND_PATH_VARIABLE, str(driver))
    get_hand.cache_clear()
    model_sha256 = get_hand("mine").model_sha256  # the run's, as its driver planned it
    monkeypatch.setenv(HAND_PATH_VARIABLE, str(worker))  # a node with another "mine"
    get_hand.cache_clear()
    _hand.cache_clear()
    assert get_hand("mine").model_sha256 != model_sha256
    refused = rf"hand 'mine' in this worker \({worker}\) has model sha256 .* the run's has "
    refused += model_sha256[:12]
    for task, job in (
        (evaluate_object, _evaluation_job(tmp_path, None, "mine", model_sha256)),
        (run_job, _tactile_job(tmp_path, "mine", model_sha256)),
    ):
        with pytest.raises(HandFolderError, match=refused):
            task(job)
    # a release's own hand folder, changed on this node since the driver read it
    job = _evaluation_job(tmp_path, SHIPPED.folder, SHIPPED.name, "0" * 64)
    with pytest.raises(HandFolderError, match="hand 'dlr_hit_2' in this worker .* has 0000"):
        evaluate_object(job)
    get_hand.cache_clear()
    _hand.cache_clear()


def test_a_release_copies_the_kinds_of_file_a_release_holds_and_what_the_model_loads(
    tmp_path, caplog
):
    """Notes, a license, meshes, MJCFs in a subfolder and a file of any type the model
    loads travel; a script and a file nothing loads stay out (the check would refuse them),
    with a warning naming them."""
    import numpy as np

    from graspdata.release.file_kinds import grasp_release_files

    folder = _copy(tmp_path)
    heights = np.zeros((2, 2), dtype=np.float32)
    header = np.array(heights.shape, dtype=np.int32).tobytes()
    (folder / "terrain.bin").write_bytes(header + heights.tobytes())  # MuJoCo's custom format
    _edit_mjcf(
        folder,
        "<worldbody>",
        '<asset><hfield name="t" file="terrain.bin" size="1 1 0.1 0.1"/></asset>\n  <worldbody>',
    )
    _write_box_stl(folder / "assets" / "pad.stl", 0.005)
    (folder / "LICENSE").write_text("BSD\n")
    (folder / "mjcf").mkdir()
    (folder / "mjcf" / "left.xml").write_text("<mujoco/>")
    (folder / "setup.sh").write_text("#!/bin/sh\n")
    (folder / "preview.jpg").write_bytes(b"\xff\xd8")
    copied = tmp_path / "release" / "hand"
    with caplog.at_level("WARNING", logger="graspdata.release.assets"):
        copy_hand_files(load_hand_spec(folder), copied)
    names = sorted(p.relative_to(copied).as_posix() for p in copied.rglob("*") if p.is_file())
    assert names == [
        "LICENSE",
        "README.md",
        "assets/pad.stl",
        MJCF,
        "grasp_roles.json",
        "hand.json",
        "mjcf/left.xml",
        "terrain.bin",
    ]
    assert "preview.jpg, setup.sh" in caplog.text
    allowed = grasp_release_files(tmp_path / "release", {"hand": {"mjcf": f"hand/{MJCF}"}})
    assert [allowed.problem(f"hand/{name}") for name in names] == [None] * len(names)
    assert "not a file of the hand folder" in allowed.problem("hand/setup.sh")
