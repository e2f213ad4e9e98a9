"""The hand folder's JSON files against their models and the published schemas."""

import json
import shutil

import jsonschema
import pytest

from graspdata.hands import available_hands, get_hand
from graspdata.hands.spec import GRASP_ROLES_FILE, HAND_METADATA_FILE, load_hand_spec
from graspdata.resources import schemas_dir


@pytest.mark.parametrize("name", available_hands())
def test_shipped_hand_files_match_the_published_schemas(name):
    folder = get_hand(name).mjcf_path.parent
    for file, schema in ((HAND_METADATA_FILE, "hand"), (GRASP_ROLES_FILE, "grasp-roles")):
        contract = json.loads((schemas_dir() / f"{schema}.schema.json").read_text())
        jsonschema.validate(json.loads((folder / file).read_text()), contract)


def _edited_copy(tmp_path, edit):
    folder = tmp_path / "hand"
    shutil.copytree(get_hand("dlr_hit_2").mjcf_path.parent, folder)
    metadata = json.loads((folder / HAND_METADATA_FILE).read_text())
    edit(metadata)
    (folder / HAND_METADATA_FILE).write_text(json.dumps(metadata))
    return folder


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda m: m.pop("palm_site"), "palm_site: Field required"),
        (lambda m: m.update(fingers="thumb"), "fingers: Input should be a valid array"),
        (lambda m: m.update(extra_key=1), "extra_key: Extra inputs are not permitted"),
        (lambda m: m.update(mjcf="../elsewhere.xml"), "must name a file inside the hand folder"),
        (lambda m: m.update(mjcf="model.urdf"), "mjcf: String should match pattern"),
        (lambda m: m["finger_bodies"].pop("little"), "finger_bodies names"),
        (lambda m: m["fingertip_sites"].pop(), "one site per finger"),
        (lambda m: m["joint_names"].append("thumb_j0"), "joint_names repeats a name"),
    ],
)
def test_a_wrong_hand_json_names_the_file_and_the_field(tmp_path, edit, message):
    folder = _edited_copy(tmp_path, edit)
    with pytest.raises(ValueError, match=f"{HAND_METADATA_FILE}: not a valid") as error:
        load_hand_spec(folder)
    assert message in str(error.value)
    assert str(folder / HAND_METADATA_FILE) in str(error.value)


def test_an_unchanged_copy_loads_as_the_shipped_hand(tmp_path):
    folder = _edited_copy(tmp_path, lambda metadata: None)
    hand = get_hand("dlr_hit_2")
    copy = load_hand_spec(folder)
    assert (copy.joint_names, copy.actuated_joint_names) == (
        hand.joint_names,
        hand.actuated_joint_names,
    )
    assert copy.grasp_roles == hand.grasp_roles


def test_a_schema_key_a_byte_order_mark_and_any_name_are_accepted(tmp_path):
    def edit(metadata):
        metadata.update({"$schema": "https://graspdata.dev/schemas/hand.schema.json"})
        metadata.update(name="My-Hand", version="1.0")

    folder = _edited_copy(tmp_path, edit)
    roles = folder / GRASP_ROLES_FILE
    roles.write_bytes(b"\xef\xbb\xbf" + roles.read_bytes())
    hand = load_hand_spec(folder)
    assert (hand.name, hand.version) == ("My-Hand", "1.0")
    assert hand.grasp_roles == get_hand("dlr_hit_2").grasp_roles.__class__(
        **{**vars(get_hand("dlr_hit_2").grasp_roles), "sha256": hand.grasp_roles.sha256}
    )
