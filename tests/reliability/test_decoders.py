"""Every decoder at the edge turns any input into a value or its own one-line error, never another exception:
the mavlink2rest JSON decoder, the Zenoh MAVLink link's inputs (raw and JSON, on a real Zenoh session), the
params file, mission YAML and configuration YAML (file and --set). Hypothesis draws the inputs around
valid documents; the @example()s are inputs that once escaped (lone surrogates, 400-digit numbers, alias
bombs, a 4 MB sample)."""

from __future__ import annotations

import json
import math
import tempfile
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
import zenoh
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as M

from firmware_sim.errors import UvsitlError
from firmware_sim.gcs.mission import MissionStore
from firmware_sim.vehicle.params import ParamTable, param_specs
from gcs_tools.client import mavlink_json
from gcs_tools.client.mission_file import STEP_KEYS, MissionFileError, parse_mission
from gcs_tools.client.zenoh_keys import MavlinkKeys
from gcs_tools.yaml_loader import MAX_FLOW_DEPTH, load
from tests.support.hostile_inputs import (
    HUGE,
    LONE_SURROGATE,
    LONGER_THAN_PYTHON,
    PARAM_REQUEST,
    RAW_GARBAGE,
    REQUEST_VERSION,
    billion_laughs,
    json_sample,
)
from uvsitl.sitl import params_file
from uvsitl.config import ConfigError, load_config
from uvsitl.links.mavlink_udp import decode_datagram, new_parser
from uvsitl.links.zenoh_mavlink import MAX_SAMPLE_BYTES, ZenohMavlink
from tests.support.waiting import WAIT_S, wait_until
from tests.support.zenoh_peers import peer_session

pytestmark = pytest.mark.long

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                        HealthCheck.data_too_large])
CLASSES = sorted(M.mavlink_map.values(), key=lambda cls: cls.msgname)

text = st.text(st.characters(categories=["Cs"]) | st.characters(), max_size=20)
scalars = st.none() | st.booleans() | st.integers() | st.integers(-HUGE, HUGE) | st.floats() | text
json_values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(text, inner,
                                                                                                 max_size=4),
                           max_leaves=12)


def zero_document(cls: type) -> dict:
    """The mavlink2rest document of a message of cls with every field zero (empty text, zero arrays)."""
    values = []
    for name, kind in zip(cls.fieldnames, cls.fieldtypes):
        length = cls.array_lengths[cls.ordered_fieldnames.index(name)]
        values.append(b"" if kind == "char" else [0] * length if length else 0)
    return json.loads(mavlink_json.encode(cls(*values), 255, 190, 0))


@st.composite
def documents(draw) -> bytes:
    """A valid mavlink2rest document of any message, then some of its fields (or header values, or its
    type) replaced by any JSON value or removed."""
    doc = zero_document(draw(st.sampled_from(CLASSES)))
    body = doc["message"]
    for key in draw(st.lists(st.sampled_from(sorted(body)), max_size=4, unique=True)):
        if draw(st.booleans()):
            body[key] = draw(json_values)
        else:
            del body[key]
    if draw(st.booleans()):
        doc["header"][draw(st.sampled_from(["system_id", "component_id", "sequence"]))] = draw(json_values)
    return json.dumps(doc).encode()


def one_line(message: str) -> bool:
    return bool(message) and "\n" not in message


@FUZZ
@given(sample=documents() | st.binary(max_size=300))
@example(json_sample(PARAM_REQUEST, param_id=LONE_SURROGATE))
@example(json_sample(PARAM_REQUEST, param_id=[LONE_SURROGATE] * 16))
@example(json_sample(REQUEST_VERSION, param1=HUGE))
@example(json_sample(REQUEST_VERSION, param1=-HUGE))
@example(json_sample(REQUEST_VERSION, target_system=HUGE))
@example(json_sample(REQUEST_VERSION, command={"bits": HUGE}))
@example(json_sample(REQUEST_VERSION).replace(b"148.0", LONGER_THAN_PYTHON.encode()))
@example(json_sample(REQUEST_VERSION).replace(b"148.0", b"1e400"))
@example(b"[" * 50_000)
def test_the_json_decoder_raises_nothing_but_its_own_one_line_error(sample):
    try:
        frame = mavlink_json.frame(sample)
    except mavlink_json.MavlinkJsonError as exc:
        assert one_line(str(exc))
        return
    msgs = M.MAVLink(None).parse_buffer(frame)
    assert len(msgs) == 1 and not isinstance(msgs[0], M.MAVLink_bad_data)


@FUZZ
@given(data=st.binary(max_size=600))
@example(RAW_GARBAGE * 4096)
@example(b"\xfd" * 1000)
@example(REQUEST_VERSION.pack(M.MAVLink(None, 255, 190)) * 3)
def test_the_raw_decoder_counts_what_it_drops_and_raises_nothing(data):
    out, dropped = [], Counter()
    decode_datagram(new_parser(None), -2, data, out, dropped)
    assert bool(out or dropped) == bool(data)  # every byte is a frame or counted in a drop
    assert sum(len(rx.raw) for rx in out) <= len(data)


@pytest.fixture(scope="module")
def zenoh_link():
    """A vehicle's Zenoh MAVLink link on a real session, and publishers on its two inputs."""
    with peer_session() as session:
        keys = MavlinkKeys("fuzz")
        link = ZenohMavlink(session, keys, 1, None, Counter())
        publishers = {kind: session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
                      for kind, key in (("raw", keys.raw_in), ("json", keys.json_in))}
        assert wait_until(lambda: all(p.matching_status.matching for p in publishers.values()))
        try:
            yield link, publishers
        finally:
            link.close()


def deliver(zenoh_link, kind: str, payload: bytes, seq: int) -> list:
    """Publish payload on an input, then a marker HEARTBEAT (from system 77, sequence seq) on the same key
    (Zenoh keeps one publisher's order), and poll the link until the marker is decoded: the frames received,
    the marker's last."""
    link, publishers = zenoh_link
    marker = M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    encoder = M.MAVLink(None, 77, 190)
    encoder.seq = seq
    publishers[kind].put(payload)
    publishers[kind].put(mavlink_json.encode(marker, 77, 190, seq) if kind == "json" else marker.pack(encoder))
    got, deadline = [], time.monotonic() + WAIT_S
    while not any(rx.msg.get_srcSystem() == 77 and rx.msg.get_seq() == seq for rx in got):
        assert time.monotonic() < deadline, "the marker never came through"
        got += link.poll()
        time.sleep(0.001)
    return got


@FUZZ
@given(kind=st.sampled_from(["raw", "json"]), payload=st.binary(max_size=600) | documents(),
       seq=st.integers(0, 255))
@example("raw", RAW_GARBAGE * (2 << 20), 1)                # 4 MB: over the cap, never parsed
@example("raw", bytes(MAX_SAMPLE_BYTES + 1), 2)
@example("raw", RAW_GARBAGE * (MAX_SAMPLE_BYTES // 2), 3)  # the largest garbage that is parsed
@example("json", b"[" * 50_000, 4)
@example("json", json_sample(PARAM_REQUEST, param_id=LONE_SURROGATE), 5)
@example("json", json_sample(REQUEST_VERSION, param1=HUGE), 6)
@example("json", json.dumps({"header": {}, "message": {}}).encode() * 20_000, 7)  # 640 kB: over the cap
def test_the_zenoh_link_takes_any_sample_and_counts_what_it_drops(zenoh_link, kind, payload, seq):
    link, _ = zenoh_link
    before = Counter(link.dropped)
    got = deliver(zenoh_link, kind, payload, seq)
    added = Counter(link.dropped) - before
    assert added["oversize"] == (len(payload) > MAX_SAMPLE_BYTES)
    if len(payload) > MAX_SAMPLE_BYTES:
        assert len(got) == 1 and sum(added.values()) == 1  # dropped whole and unread: only the marker came
    elif kind == "json" and len(got) == 1:
        assert added["json"] == 1  # not a message the vehicle could take: counted as such
    else:
        assert len(got) > 1 or sum(added.values()) > 0 or not payload  # decoded, or counted by reason


def test_a_poll_decodes_at_most_one_largest_sample_so_allowed_size_garbage_cannot_stall_a_tick(zenoh_link):
    link, publishers = zenoh_link
    largest = RAW_GARBAGE * (MAX_SAMPLE_BYTES // 2)
    for _ in range(4):
        publishers["raw"].put(largest)
    time.sleep(0.5)  # let them all wait in the inbox, as behind a slow tick
    one_sample = Counter()
    decode_datagram(new_parser(None), -2, largest, [], one_sample)
    per_poll, deadline = [], time.monotonic() + WAIT_S
    while sum(per_poll) < 4 * one_sample.total():
        assert time.monotonic() < deadline, per_poll
        before = link.dropped.total()
        link.poll()
        per_poll.append(link.dropped.total() - before)
    assert max(per_poll) == one_sample.total() and len([n for n in per_poll if n]) == 4, per_poll


@st.composite
def params_documents(draw) -> bytes:
    """A params file in the format uvsitl writes, with values, mission items or top-level fields of any JSON."""
    doc = {"format": "uvsitl-params", "version": 1,
           "params": draw(st.dictionaries(text, st.floats() | json_values, max_size=6)),
           "mission": draw(st.lists(st.dictionaries(st.sampled_from(["command", "frame", "param1", "x", "z"]),
                                                    json_values, max_size=5), max_size=3))}
    for key in draw(st.lists(st.sampled_from(sorted(doc)), max_size=2, unique=True)):
        doc[key] = draw(json_values)
    return json.dumps(doc).encode()


def params_document(**params: object) -> bytes:
    """A params file of these stored values and no mission."""
    return json.dumps({"format": "uvsitl-params", "version": 1, "params": params, "mission": []}).encode()


PARAM_SPECS = param_specs(load_config().firmware(1))


@FUZZ
@given(content=params_documents() | st.binary(max_size=400))
@example(params_document(SMC_LAMBDA=HUGE))
@example(params_document(SMC_LAMBDA=-HUGE, VEH_A=4.0))
@example(params_document(SMC_LAMBDA=5.0).replace(b"5.0", LONGER_THAN_PYTHON.encode()))
@example(params_document(SMC_LAMBDA=5.0).replace(b"5.0", b"1e309"))
@example(params_document(**{f"NOPE_{i}": 1.0 for i in range(50)}))
@example(params_document(**{"A\nB": 1.0, "C" * 400: HUGE}))
@example(params_document(SMC_LAMBDA=5.0) + b" " * params_file.MAX_FILE_BYTES)
@example(b"[" * 100_000)
@example(b"\xff\xfe")
def test_the_params_file_loader_uses_or_sets_aside_any_file_in_one_line(content):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "vehicle.params"
        path.write_bytes(content)
        loaded = params_file.load(path)
        if loaded.message is None:
            assert path.read_bytes() == content and all(math.isfinite(v) for v in loaded.stored.params.values())
        else:
            assert one_line(loaded.message) and loaded.message.startswith(str(path))
            assert not path.exists() and (path.parent / "vehicle.params.bad").read_bytes() == content
    problems = ParamTable(PARAM_SPECS).restore(loaded.stored.params)
    assert all(one_line(problem) for problem in problems)
    assert sum("nknown" in problem for problem in problems) <= 1  # however many unknown names: one line
    try:
        MissionStore(100.0).load_items(loaded.stored.mission)
    except UvsitlError as exc:  # the firmware's one refusal of a stored mission, announced in a STATUSTEXT
        assert one_line(str(exc))


@st.composite
def mission_texts(draw) -> str:
    """A mission as YAML: steps of known keys and any others with any values, dumped by PyYAML."""
    keys = st.sampled_from(STEP_KEYS) | text
    steps = draw(st.lists(st.dictionaries(keys, st.floats() | st.integers(-HUGE, HUGE) | json_values,
                                          max_size=4), max_size=4))
    return yaml.safe_dump(steps, allow_unicode=draw(st.booleans()))


@FUZZ
@given(source=mission_texts() | st.text(max_size=200))
@example(f"- depth: {HUGE}\n")
@example(f"- depth: 5\n  hold: {HUGE}\n")
@example(f"- depth: {LONGER_THAN_PYTHON}\n")
@example(f"- depth: 5\n  hold: {billion_laughs()}\n")
@example("- depth: 5\n  hold: &h 1\n- depth: 6\n  hold: *h\n")
@example("- depth: !!python/object/apply:os.system [echo]\n")
@example("[" * 5_000)
def test_the_mission_loader_raises_nothing_but_a_one_line_error_naming_the_file(source):
    try:
        steps = parse_mission(source, "dives/m.yaml")
    except MissionFileError as exc:
        assert one_line(str(exc)) and str(exc).startswith("dives/m.yaml")
        return
    assert steps and all(math.isfinite(s.depth_m) and s.depth_m >= 0 and s.tolerance_m > 0 for s in steps)


def test_flow_collections_nest_to_the_limit_and_one_level_more_is_refused_where_it_opens():
    value, depth = load("[" * MAX_FLOW_DEPTH + "]" * MAX_FLOW_DEPTH), 0
    while isinstance(value, list):
        value, depth = (value[0] if value else None), depth + 1
    assert depth == MAX_FLOW_DEPTH
    for text, opening in (("[" * (MAX_FLOW_DEPTH + 1), MAX_FLOW_DEPTH), ("[" * 50_000, MAX_FLOW_DEPTH),
                          ("a: " + "{b: " * (MAX_FLOW_DEPTH + 1), 3 + 4 * MAX_FLOW_DEPTH)):
        with pytest.raises(yaml.YAMLError, match="nested too deeply") as refused:
            load(text)
        assert (refused.value.problem_mark.line, refused.value.problem_mark.column) == (0, opening)


DEFAULTS = load_config().data
SETTABLE = [f"{section}.{key}" for section in sorted(DEFAULTS) for key in sorted(DEFAULTS[section])]


@st.composite
def config_texts(draw) -> str:
    """A configuration file: a real section's keys, or any others, with any values, dumped by PyYAML."""
    section = draw(st.sampled_from(sorted(DEFAULTS)) | text)
    keys = st.sampled_from(sorted(DEFAULTS.get(section, ["A"]))) | text
    values = draw(st.dictionaries(keys, st.floats() | st.integers(-HUGE, HUGE) | json_values, max_size=3))
    return yaml.safe_dump({section: values}, allow_unicode=draw(st.booleans()))


@FUZZ
@given(source=config_texts() | st.text(max_size=200), override=st.sampled_from(SETTABLE),
       raw=st.text(max_size=40) | st.integers(-HUGE, HUGE).map(str))
@example(f"vehicle:\n  A: {HUGE}\n", "vehicle.A", str(HUGE))
@example(f"sitl:\n  physics_hz: {LONGER_THAN_PYTHON}\n", "sitl.physics_hz", LONGER_THAN_PYTHON)
@example("autopilot: {}\n", "failsafe.pilot_input", str(HUGE))  # an integer parameter's default beyond a double
@example("autopilot: {}\n", "energy.thrusters", str(HUGE))  # a count a parameter's bitmask is made of
@example(f"vehicle: {billion_laughs()}\n", "vehicle.A", billion_laughs())
@example("vehicle: &v {A: 90}\nenvironment: *v\n", "controller.lambda", "&x 5")
@example("[" * 5_000, "vehicle.A", "[" * 5_000)
@example("vehicle:\n  \"A\\nB\": 1\n", "vehicle.A", "1")
@example("\"x\\ny\":\n  A: 1\n", "vehicle.A", "1")
def test_the_config_loader_raises_nothing_but_a_one_line_error(source, override, raw):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "c.yaml"
        path.write_text(source, encoding="utf-8", errors="surrogatepass")
        for overrides in ([], [f"{override}={raw}"]):
            try:
                load_config(path, overrides)
            except ConfigError as exc:
                assert one_line(str(exc))
