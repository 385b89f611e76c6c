"""An MCAP recording survives SIGKILL. The real `uvsitl run --speedup 10 --mcap` killed mid-run leaves a file that
`uvgcs log` reads (exit 0) to within 1 s of the simulated time the vehicle had reached; a file cut at any byte
reads every message of its whole chunks, and a damaged one is read as far as it goes or refused in one line
(the mcap library's own readers), never a traceback."""

from __future__ import annotations

import pytest

import io
import json
import os
import signal
import subprocess
import sys

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk

from gcs_tools.logs.foxglove_sinks import FoxgloveSinks
from gcs_tools.logs.foxglove_topics import MAVLINK, STATE
from gcs_tools.logs.mcap_log import McapFrames, McapLogError
from gcs_tools.simulator.launcher import SitlProcess
from tests.support.ground_station import Gcs, mavlink2

pytestmark = pytest.mark.sitl  # every test here starts `uvsitl run` or a CLI of its own

# The publisher flushes the file at the first /vehicle/state sample of every 0.25 s of simulated time (20 Hz:
# within 0.05 s of it), behind every sample the loop had queued by then. So once the publisher thread has
# taken a flush from its queue, everything before it is in the file, and a SIGKILL loses only the last
# 0.3 s of simulated time the thread had reached. The rest of the second (70 ms of wall time at speedup 10)
# is for what the thread had not yet taken: it drains the queue every 5 ms.
LOSS_S = 1.0
FRAMES, FLUSH_EVERY = 240, 16  # the synthetic file: frames, and a flush after every FLUSH_EVERY of them


def uvgcs(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gcs_tools.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=120)


def last_vehicle_time_s(messages, kind: str | None = None) -> float:
    """The latest time_boot_ms (as s) among the vehicle's (sysid 1) messages, of kind if given."""
    return max(m.time_boot_ms / 1000 for m in messages if m.get_srcSystem() == 1 and hasattr(m, "time_boot_ms")
               and (kind is None or m.get_type() == kind))


def test_a_sigkilled_run_reads_to_within_a_second_of_the_simulated_time_it_reached(tmp_path):
    path = tmp_path / "killed.mcap"
    sitl = SitlProcess(args=["--mcap", str(path)], speedup=10.0).start()
    try:
        gcs = Gcs(sitl)
        received = gcs.collect(3.0)  # about 30 s of simulated time
        os.kill(sitl.pid, signal.SIGKILL)
        assert sitl.wait(10.0) == -signal.SIGKILL
        received += gcs.collect(0.5)  # what was already on its way when the vehicle died
        gcs.close()
    finally:
        sitl.stop()
    reached_s = last_vehicle_time_s(received)
    assert reached_s > 2.0  # several flush periods in
    frames = McapFrames(path)
    recovered = list(frames)
    assert frames.recovery is not None and frames.recovery.messages > 0  # no summary: read without one
    assert reached_s - LOSS_S <= last_vehicle_time_s(recovered) <= reached_s + 0.001
    out = uvgcs("log", path, "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert info["recovery"]["messages"] == frames.recovery.messages
    assert info["end_s"] >= last_vehicle_time_s(received, "GLOBAL_POSITION_INT") - LOSS_S
    text = uvgcs("log", path)
    assert text.returncode == 0 and "no summary" in text.stdout and text.stderr == ""


def frame(i: int) -> bytes:
    """The i-th frame of the synthetic recording: a vehicle HEARTBEAT, then SYSTEM_TIMEs at i * 10 ms."""
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = (mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_SUBMARINE, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, 0,
                                              0, mavlink2.MAV_STATE_ACTIVE, 3) if i == 0 else
           mavlink2.MAVLink_system_time_message(0, i * 10))
    return bytes(msg.pack(mav))


def recording(path) -> list[bytes]:
    """Write FRAMES frames (and a /vehicle/state message beside every one) as `uvsitl run --mcap` does, a flush
    every FLUSH_EVERY frames; the frames."""
    frames = [frame(i) for i in range(FRAMES)]
    sinks = FoxgloveSinks(mcap=path)
    for i, data in enumerate(frames):
        sinks.log_frame(data, 10**18 + i * 10**7)
        sinks.log(STATE, json.dumps({"time_s": i / 100}).encode(), 10**18 + i * 10**7)
        if i % FLUSH_EVERY == FLUSH_EVERY - 1:
            sinks.flush()
    sinks.close()
    return frames


def chunk_ends(data: bytes) -> list[tuple[int, int]]:
    """(end offset, /mavlink messages in it) of every chunk of a whole file, from its summary's chunk index."""
    f = io.BytesIO(data)
    summary = make_reader(f).get_summary()
    mavlink = next(c.id for c in summary.channels.values() if c.topic == MAVLINK)
    ends = []
    for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        f.seek(index.chunk_start_offset + 9)  # past the record's opcode and length
        records = breakup_chunk(Chunk.read(ReadDataStream(f)))
        ends.append((index.chunk_start_offset + index.chunk_length,
                     sum(isinstance(r, Message) and r.channel_id == mavlink for r in records)))
    return ends


def test_a_finished_recording_reads_through_its_summary(tmp_path):
    path = tmp_path / "whole.mcap"
    frames = recording(path)
    read = McapFrames(path)
    assert [bytes(m.get_msgbuf()) for m in read] == frames and read.recovery is None
    assert len(chunk_ends(path.read_bytes())) >= FRAMES // FLUSH_EVERY  # a chunk a flush, at least


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0.0, 1.0))
@example(cut=0.0)
@example(cut=1.0)
def test_a_recording_cut_anywhere_reads_every_message_of_its_whole_chunks(tmp_path_factory, cut):
    whole = tmp_path_factory.mktemp("cut") / "whole.mcap"
    frames = recording(whole)
    data = whole.read_bytes()
    size = 8 + int(cut * (len(data) - 8))  # from the magic alone to the whole file
    path = whole.with_name("cut.mcap")
    path.write_bytes(data[:size])
    read = McapFrames(path)
    got = [bytes(m.get_msgbuf()) for m in read]
    whole_chunks = sum(n for end, n in chunk_ends(data) if end <= size)
    assert got == frames[:len(got)] and len(got) >= whole_chunks  # a prefix, every whole chunk's
    if size < len(data):
        assert read.recovery is not None and read.recovery.messages == len(got)
        assert read.recovery.read_bytes <= size


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.lists(st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.binary(min_size=1, max_size=9)),
                        min_size=1, max_size=4),
       cut=st.floats(0.0, 1.0))
def test_a_damaged_recording_is_read_as_far_as_it_goes_or_refused_in_one_error(tmp_path_factory, changes, cut):
    path = tmp_path_factory.mktemp("bad") / "bad.mcap"
    frames = recording(path)
    data = bytearray(path.read_bytes())
    for where, junk in changes:
        at = 8 + int(where * (len(data) - 8))  # the magic stays: without it the file is a tlog to `uvgcs log`
        data[at:at + len(junk)] = junk
    path.write_bytes(bytes(data[:8 + int(cut * (len(data) - 8))]))
    try:
        got = [m for m in McapFrames(path) if m.get_type() != "BAD_DATA"]
    except McapLogError as exc:
        assert str(exc).startswith(f"{path}: cannot read the MCAP file")
        return
    assert len(got) <= len(frames)


def test_uvgcs_log_of_a_damaged_or_empty_recording_is_one_line(tmp_path):
    path = tmp_path / "header.mcap"
    recording(path)
    path.write_bytes(path.read_bytes()[:40])  # the magic and part of the header: no frame at all
    out = uvgcs("log", path)
    assert out.returncode == 2 and out.stdout == "" and len(out.stderr.splitlines()) == 1
    assert "no vehicle HEARTBEAT" in out.stderr and "0 /mavlink messages read" in out.stderr
