"""Mission files: the YAML schema, errors naming file, line and key, and the MAVLink items they become."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.mission_file import MissionFileError, MissionStep, load_mission, parse_mission, to_mission_items
from tests.support.paths import MISSIONS


def test_steps_with_defaults_and_surface():
    steps = parse_mission("- depth: 5.0\n  hold: 10\n  tolerance: 0.2\n- depth: 12\n- surface: true\n  hold: 1\n")
    assert steps == [MissionStep(5.0, 10.0, 0.2, False, 1), MissionStep(12.0, 0.0, 0.1, False, 4),
                     MissionStep(0.0, 1.0, 0.1, True, 5)]
    assert [s.label for s in steps] == ["5 m", "12 m", "surface"]


@pytest.mark.parametrize("text, line, fragment", [
    ("- depth: -1\n", 1, "step 1, key 'depth': must be a number >= 0 m"),
    ("- depth: 5\n- depth: 6\n  hodl: 3\n", 3, "step 2: unknown key 'hodl'"),
    ("- depth: 5\n  surface: true\n", 1, "step 1: needs exactly one of 'depth' or 'surface'"),
    ("- hold: 5\n", 1, "needs exactly one of 'depth' or 'surface'"),
    ("- surface: yes please\n", 1, "key 'surface': must be true"),
    ("- depth: 5\n  tolerance: 0\n", 2, "key 'tolerance': must be a number > 0 m"),
    ("- depth: 5\n  release: 1\n", 2, "key 'release': must be true or false"),
    ("- depth: 5\n  hold: ten\n", 2, "key 'hold': must be a number >= 0 s, not 'ten'"),
    ("- depth: .nan\n", 1, "key 'depth': must be a number"),
    ("- depth: true\n", 1, "key 'depth': must be a number"),
    ("- depth: 5\n  depth: 6\n", 2, "key 'depth' given twice"),
    ("depth: 5\n", 1, "non-empty list of steps"),
    ("[]\n", 1, "non-empty list of steps"),
    ("- 5\n", 1, "step 1: must be a mapping"),
    ("- depth: [1, 2\n", 2, "not valid YAML"),
    ("- depth: 1" + "0" * 399 + "\n", 1, "key 'depth': must be a number >= 0 m, not 10000"),
    ("- depth: 5\n  hold: &h 1\n- depth: 6\n  hold: *h\n", 2, "not valid YAML: anchors and aliases"),
    ("- depth: " + "1" * 5000 + "\n", 1, "an integer of more than 4300 digits"),
    ("- depth: 5\n  hold: \x07\n", 2, "not valid YAML: character #x0007 is not allowed"),
])
def test_errors_name_file_line_and_key(text, line, fragment):
    with pytest.raises(MissionFileError) as err:
        parse_mission(text, "dives/bad.yaml")
    message = str(err.value)
    assert message.startswith(f"dives/bad.yaml:{line}: ")
    assert fragment in message
    assert "\n" not in message


def test_empty_and_missing_files(tmp_path):
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing\n")
    with pytest.raises(MissionFileError, match=r"empty\.yaml: empty mission"):
        load_mission(empty)
    with pytest.raises(MissionFileError, match=r"missing\.yaml: cannot read mission file"):
        load_mission(tmp_path / "missing.yaml")


def test_mission_items_use_ardusub_conventions():
    items = to_mission_items(parse_mission("- depth: 7.5\n  hold: 3\n  tolerance: 0.05\n- surface: true\n"
                                           "- depth: 0\n"))
    assert [i.command for i in items] == [mavlink2.MAV_CMD_NAV_WAYPOINT] + [mavlink2.MAV_CMD_NAV_LAND] * 2
    assert all(i.frame == mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT for i in items)
    assert (items[0].z, items[0].param1, items[0].param2) == (-7.5, 3.0, 0.05)


def test_a_release_is_a_do_gripper_before_its_step():
    items = to_mission_items(parse_mission("- depth: 3\n  hold: 10\n- depth: 3\n  release: true\n"))
    assert [i.command for i in items] == [mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_CMD_DO_GRIPPER,
                                          mavlink2.MAV_CMD_NAV_WAYPOINT]
    assert items[1].param2 == mavlink2.GRIPPER_ACTION_RELEASE


def test_shipped_samples_are_valid():
    files = sorted(MISSIONS.glob("*.yaml"))
    assert any(f.name == "demo.yaml" for f in files)
    for f in files:
        steps = load_mission(f)
        assert steps and steps[-1].surface


def test_cli_reports_a_bad_file_in_one_line(uvgcs, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("- depth: 5\n  hold: -2\n")
    proc = uvgcs("mission", bad, "--wait", "1", timeout_s=60)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"uvgcs: error: {bad}:2: step 1, key 'hold': must be a number >= 0 s, not -2"
    assert proc.stdout == ""
