"""The tlog reads back with pymavlink; the params file is atomic and never lets a bad file through."""

import json
from dataclasses import asdict

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.gcs.mission import MissionItem, MissionStore
from firmware_sim.vehicle.params import ParamTable, param_specs
from uvsitl.sitl import params_file
from uvsitl.sitl.tlog import TlogWriter


def test_every_frame_of_a_tlog_reads_back(tmp_path):
    path = tmp_path / "run.tlog"
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    writer = TlogWriter(path)
    for i in range(50):
        writer.write(mavlink2.MAVLink_named_value_float_message(i, b"s", float(i)).pack(mav))
    writer.close()
    writer.close()
    log = mavutil.mavlink_connection(str(path))
    values = []
    while (msg := log.recv_match(type="NAMED_VALUE_FLOAT")) is not None:
        values.append(msg.value)
    assert values == [float(i) for i in range(50)]


def test_params_round_trip_atomically(tmp_path):
    path = tmp_path / "vehicle.params"
    stored = params_file.Stored({"SMC_LAMBDA": 4.0, "FS_GCS_ENABLE": 1}, [{"command": 16, "z": -5.0}])
    params_file.save(path, stored)
    params_file.save(path, stored)
    loaded = params_file.load(path)
    assert loaded.message is None and loaded.stored == stored
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vehicle.params"]


def test_a_missing_file_is_an_empty_store(tmp_path):
    loaded = params_file.load(tmp_path / "none.params")
    assert loaded.stored == params_file.Stored() and loaded.message is None and loaded.may_save


@pytest.mark.parametrize("text, reason", [
    ("{not json", "Expecting"),
    (json.dumps({"format": "something-else", "params": {}}), "not a uvsitl parameters file"),
    (json.dumps({"format": "uvsitl-params", "version": 99, "params": {}}), "version 99"),
    (json.dumps({"format": "uvsitl-params", "version": 1, "params": {"X": "high"}}), "finite numbers"),
    ("\udcff", ""),
])
def test_a_bad_file_is_kept_aside_and_defaults_are_used(tmp_path, text, reason):
    path = tmp_path / "vehicle.params"
    raw = text.encode("utf-8", "surrogateescape")
    path.write_bytes(raw)
    loaded = params_file.load(path)
    assert loaded.stored == params_file.Stored() and loaded.may_save
    assert reason in loaded.message and "vehicle.params.bad" in loaded.message
    assert not path.exists() and (tmp_path / "vehicle.params.bad").read_bytes() == raw


def test_a_second_bad_file_does_not_overwrite_the_first(tmp_path):
    path = tmp_path / "vehicle.params"
    for n in range(2):
        path.write_text(f"garbage {n}")
        params_file.load(path)
    assert (tmp_path / "vehicle.params.bad").read_text() == "garbage 0"
    assert (tmp_path / "vehicle.params.bad.1").read_text() == "garbage 1"


def test_the_largest_file_uvsitl_writes_is_well_within_the_size_a_file_may_have(config):
    names = ParamTable(param_specs(config.firmware(1))).names
    longest = -1.2345678901234567e-300  # a float's longest repr
    item = asdict(MissionItem(65535, 255, longest, longest, longest, longest, -2**31, -2**31, longest))
    stored = params_file.Stored(dict.fromkeys(names, longest), [item] * (MissionStore(100.0).max_items + 1))
    assert 4 * len(params_file.encode(stored)) < params_file.MAX_FILE_BYTES


def test_a_read_only_file_is_used_or_left_where_it_is_and_never_saved(tmp_path):
    good, bad = tmp_path / "good.params", tmp_path / "bad.params"
    params_file.save(good, params_file.Stored({"SMC_LAMBDA": 4.0}))
    bad.write_text("{not json")
    for path in (good, bad):
        path.chmod(0o444)
    used, kept = params_file.load(good), params_file.load(bad)
    assert used.stored.params == {"SMC_LAMBDA": 4.0} and not used.may_save and "read-only" in used.message
    assert kept.stored == params_file.Stored() and not kept.may_save and "left alone" in kept.message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.params", "good.params"]
