"""firmware_sim.gcs.ftp alone: param.pck against pymavlink's own decoder, every NAK, sessions, sequence numbers, bursts."""

from __future__ import annotations

import errno
import struct

from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink2
from pymavlink.mavftp import MAVFTP

from firmware_sim.autopilot import Autopilot
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.gcs.ftp import (BURST_FRAMES, DATA_LEN, MAX_SESSIONS, PAYLOAD_LEN, SESSION_TIMEOUT_S, Err, Frame,
                              FtpServer, Op, PackedParam, pack_params, table_params)
from firmware_sim.vehicle.params import ParamTable, param_specs
from tests.support.firmware_rig import GCS_COMPID, GCS_SYSID, Rig

GCS = (GCS_SYSID, GCS_COMPID, 0)


def table() -> ParamTable:
    return ParamTable(param_specs(FirmwareConfig()))


class Client:
    """Requests as a ground station numbers them (seq counts up), replies decoded."""

    def __init__(self, server: FtpServer, client=GCS, session: int = 0) -> None:
        self.server, self.client, self.session, self.seq = server, client, session, 0
        self.now_s = 0.0

    def send(self, op: int, data: bytes = b"", size: int | None = None, offset: int = 0, seq: int | None = None,
             session: int | None = None) -> list[Frame]:
        if seq is None:
            seq, self.seq = self.seq, (self.seq + 1) & 0xFFFF
        frame = Frame(seq, self.session if session is None else session, op, len(data) if size is None else size,
                      0, False, offset, data)
        return [Frame.unpack(p) for p in self.server.handle(frame.pack(), *self.client, self.now_s)]

    def one(self, *args, **kwargs) -> Frame:
        replies = self.send(*args, **kwargs)
        assert len(replies) == 1, replies
        return replies[0]

    def open(self, path: str) -> Frame:
        return self.one(Op.OPEN_FILE_RO, path.encode())

    def burst(self, size: int = 0, offset: int = 0) -> list[Frame]:
        return self.send(Op.BURST_READ_FILE, size=size, offset=offset)


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def nak(frame: Frame) -> tuple[int, ...]:
    """A NAK's error code (and errno when it has one)."""
    assert frame.opcode == Op.NAK, frame
    return tuple(frame.data[:frame.size])


def fetch(client: Client, path: str, size: int = 0) -> bytes:
    """Open and burst-read a whole file as MAVProxy does (next burst from the end of a full last frame)."""
    assert client.open(path).opcode == Op.ACK
    data, offset = b"", 0
    while True:
        frames = client.burst(size, offset)
        data += b"".join(f.data[:f.size] for f in frames if f.opcode == Op.ACK)
        last = frames[-1]
        if last.opcode == Op.NAK or last.size < (size or DATA_LEN):
            return data
        offset = last.offset + last.size


# ---- param.pck ---------------------------------------------------------------------------------------------

def test_param_pck_decodes_with_pymavlinks_decoder_to_the_table():
    t = table()
    data = pack_params(table_params(t), len(t), False, DATA_LEN)
    decoded = MAVFTP.ftp_param_decode(data)
    assert decoded is not None and decoded.defaults is None
    assert [name.decode() for name, _, _ in decoded.params] == list(t.names)
    for name, value, ptype in decoded.params:
        spec = t.specs[name.decode()]
        assert ptype == (3 if spec.integer else 4)
        assert value == (t.values[spec.name] if spec.integer else f32(t.values[spec.name]))


def test_param_pck_with_defaults_carries_each_changed_default():
    t = table()
    t.set("SMC_LAMBDA", 2.5)
    t.set("THR_DZ", 150)
    data = pack_params(table_params(t), len(t), True, DATA_LEN)
    assert struct.unpack_from("<H", data)[0] == 0x671C
    decoded = MAVFTP.ftp_param_decode(data)
    values = {n.decode(): v for n, v, _ in decoded.params}
    defaults = {n.decode(): v for n, v, _ in decoded.defaults}
    assert values["SMC_LAMBDA"] == 2.5 and values["THR_DZ"] == 150
    for name, spec in t.specs.items():
        assert defaults[name] == (round(spec.default) if spec.integer else f32(spec.default)), name
    changed = pack_params(table_params(t), len(t), True, 10 ** 6)        # a block too large to need padding
    unchanged = pack_params(table_params(table()), len(t), True, 10 ** 6)
    assert len(changed) == len(unchanged) + 2 * 4                         # only the two changed carry a default


def test_param_pck_pads_so_no_value_crosses_a_read_block():
    params = [PackedParam(f"P{i:02d}_{'X' * (i % 7)}", bool(i % 2), float(i), 0.0) for i in range(60)]
    unpadded = pack_params(params, 60, False, 10 ** 6)
    for block in (80, 239, 17):
        data = pack_params(params, 60, False, block)
        assert MAVFTP.ftp_param_decode(data).params == MAVFTP.ftp_param_decode(unpadded).params
        assert len(data) > len(unpadded)          # some entry needed pad bytes at this block size
        pos = 6
        while pos < len(data):                    # walk the entries: each one ends inside its block
            while data[pos] == 0:
                pos += 1
            name_len = (data[pos + 1] >> 4) + 1
            end = pos + 2 + name_len + 4
            assert (end - 4) // block == (end - 1) // block, (block, pos)
            pos = end


def test_param_pck_names_share_their_prefix_with_the_one_before():
    data = pack_params([PackedParam("SR0_EXTRA1", True, 1, 1), PackedParam("SR0_EXTRA2", True, 2, 2)], 2, False,
                       DATA_LEN)
    second = data[6 + 2 + 10 + 4:]
    assert second[1] & 0x0F == 9 and second[2:3] == b"2"      # 9 characters in common, one new
    assert [n for n, _, _ in MAVFTP.ftp_param_decode(data).params] == [b"SR0_EXTRA1", b"SR0_EXTRA2"]


def test_param_file_queries_start_count_and_defaults():
    t = table()
    queries = (("?start=3&count=2", t.names[3:5]), ("?count=1", t.names[:1]), ("?foo=1&start=50", t.names[50:]))
    for query, names in queries:
        client = Client(FtpServer(t, {}))
        decoded = MAVFTP.ftp_param_decode(fetch(client, "@PARAM/param.pck" + query))
        assert [n.decode() for n, _, _ in decoded.params] == list(names)
    client = Client(FtpServer(t, {}))
    assert MAVFTP.ftp_param_decode(fetch(client, "@PARAM/param.pck?withdefaults=1")).defaults is not None


# ---- reading -----------------------------------------------------------------------------------------------

def test_open_reports_arduPilots_size_estimate_and_reads_end_at_the_real_end():
    t = table()
    client = Client(FtpServer(t, {}))
    ack = client.open("@PARAM/param.pck")
    assert ack.opcode == Op.ACK and ack.size == 4 and struct.unpack("<I", ack.data[:4])[0] == len(t) * 12
    data, offset = b"", 0
    while (reply := client.one(Op.READ_FILE, size=DATA_LEN, offset=offset)).opcode == Op.ACK:
        assert reply.offset == offset and reply.size <= DATA_LEN
        data += reply.data[:reply.size]
        offset += reply.size
    assert nak(reply) == (Err.END_OF_FILE,)
    assert data == pack_params(table_params(t), len(t), False, DATA_LEN)


def test_a_param_file_keeps_its_first_read_size():
    client = Client(FtpServer(table(), {}))
    client.open("@PARAM/param.pck")
    assert client.one(Op.READ_FILE, size=80).opcode == Op.ACK
    assert nak(client.one(Op.READ_FILE, size=100, offset=80)) == (Err.FAIL_ERRNO, errno.EINVAL)
    assert nak(client.burst(size=239)[0]) == (Err.FAIL_ERRNO, errno.EINVAL)
    assert client.one(Op.READ_FILE, size=80, offset=80).opcode == Op.ACK


def test_burst_sequence_numbers_count_up_from_the_request_and_end_with_eof():
    client = Client(FtpServer(table(), {}))
    client.open("@PARAM/param.pck")
    client.seq = 65534                                    # and wrap past 65535
    frames = client.burst(size=80)
    assert [f.seq for f in frames] == [(65535 + i) & 0xFFFF for i in range(len(frames))]
    data_frames, closing = frames[:-1], frames[-1]
    assert all(f.opcode == Op.ACK and f.req_opcode == Op.BURST_READ_FILE for f in data_frames)
    assert [f.offset for f in data_frames] == [80 * i for i in range(len(data_frames))]
    assert [f.burst_complete for f in data_frames] == [False] * (len(data_frames) - 1) + [True]
    assert data_frames[-1].size < 80
    assert nak(closing) == (Err.END_OF_FILE,) and closing.offset == data_frames[-1].offset + data_frames[-1].size


def test_a_burst_stops_after_burst_frames_and_the_next_one_goes_on():
    text = bytes(range(256)) * 40                         # 10240 bytes: more than one burst of 80-byte frames
    client = Client(FtpServer(table(), {"big.txt": lambda: text}))
    assert struct.unpack("<I", client.open("@SYS/big.txt").data[:4])[0] == len(text)
    first = client.burst(size=80)
    assert len(first) == BURST_FRAMES and first[-1].burst_complete and first[-1].size == 80
    assert all(f.opcode == Op.ACK for f in first)
    assert fetch(Client(FtpServer(table(), {"big.txt": lambda: text})), "@SYS/big.txt", 80) == text
    assert nak(client.burst(size=80, offset=len(text))[0]) == (Err.END_OF_FILE,)


def test_a_file_ending_on_a_frame_boundary_ends_the_burst_with_eof():
    client = Client(FtpServer(table(), {"even.txt": lambda: b"x" * 160}))
    client.open("@SYS/even.txt")
    frames = client.burst(size=80)
    assert [f.opcode for f in frames] == [Op.ACK, Op.ACK, Op.NAK] and nak(frames[-1]) == (Err.END_OF_FILE,)


def test_tasks_txt_lists_the_streams_and_their_rates():
    ap = Autopilot(FirmwareConfig())
    text = fetch(Client(ap.gcs.ftp), "@SYS/tasks.txt").decode()
    assert text.startswith("TasksV1") and "failsafe_checks" in text and "10 Hz" in text and "one_hz_loop" in text
    assert "stream HEARTBEAT" in text and "stream GLOBAL_POSITION_INT" in text and "3 Hz" in text


# ---- listings ----------------------------------------------------------------------------------------------

def listing(client: Client, path: str, offset: int = 0) -> list[str]:
    reply = client.one(Op.LIST_DIRECTORY, path.encode(), offset=offset)
    assert reply.opcode == Op.ACK and reply.offset == offset, reply
    return reply.data[:reply.size].decode().split("\0")[:-1]


def test_listings_of_the_root_param_and_sys():
    t = table()
    client = Client(FtpServer(t, {"tasks.txt": lambda: b"abc"}))
    assert listing(client, "/") == ["D@PARAM", "D@SYS"]
    assert nak(client.one(Op.LIST_DIRECTORY, b"")) == (Err.INVALID_DATA_SIZE,)
    assert listing(client, "@PARAM") == listing(client, "/@PARAM/") == [f"Fparam.pck\t{len(t) * 12}"]
    assert listing(client, "@SYS") == ["Ftasks.txt\t3"]
    assert listing(client, "/", offset=1) == ["D@SYS"]
    eof = client.one(Op.LIST_DIRECTORY, b"/", offset=2)
    assert nak(eof) == (Err.END_OF_FILE,) and eof.offset == 2
    for missing in ("@SYS/tasks.txt", "@ROMFS", "/home", "@PARAMS"):
        assert nak(client.one(Op.LIST_DIRECTORY, missing.encode())) == (Err.FILE_NOT_FOUND,)


# ---- NAKs --------------------------------------------------------------------------------------------------

def test_every_nak_of_the_read_path():
    client = Client(FtpServer(table(), {"tasks.txt": lambda: b"t"}))
    assert nak(client.one(Op.READ_FILE, size=10)) == (Err.FILE_NOT_FOUND,)
    assert nak(client.burst()[0]) == (Err.FILE_NOT_FOUND,)
    for missing in ("@SYS/threads.txt", "@SYS/uarts.txt", "@PARAM/other.pck", "/etc/passwd", "@ROMFS/x"):
        assert nak(client.open(missing)) == (Err.FILE_NOT_FOUND,), missing
    assert nak(client.one(Op.OPEN_FILE_RO, b"@SYS/tasks.txt", size=3)) == (Err.INVALID_DATA_SIZE,)
    assert nak(client.one(Op.OPEN_FILE_RO, b"", size=0)) == (Err.INVALID_DATA_SIZE,)
    assert nak(client.one(Op.OPEN_FILE_RO, size=DATA_LEN + 1)) == (Err.INVALID_DATA_SIZE,)
    assert nak(client.open("@PARAM/param.pck?withdefaults=2")) == (Err.FAIL_ERRNO, errno.EINVAL)
    assert nak(client.open("@PARAM/param.pck?start=70000")) == (Err.FAIL_ERRNO, errno.EINVAL)
    assert client.open("@PARAM/param.pck?start=500").opcode == Op.ACK          # past the end: refused at read
    assert nak(client.one(Op.READ_FILE, size=80)) == (Err.FAIL_ERRNO, errno.EINVAL)
    assert nak(client.open("@SYS/tasks.txt")) == (Err.FAIL,)                      # one open file per session
    assert nak(client.one(Op.READ_FILE, size=80, offset=1000)) == (Err.FAIL_ERRNO, errno.EINVAL)
    assert client.one(Op.TERMINATE_SESSION).opcode == Op.ACK
    assert client.open("@SYS/tasks.txt").opcode == Op.ACK
    assert nak(client.one(Op.READ_FILE, size=10, offset=1)) == (Err.END_OF_FILE,)


def test_nothing_is_ever_written():
    client = Client(FtpServer(table(), {"tasks.txt": lambda: b"t"}))
    rofs = (Err.FAIL_ERRNO, errno.EROFS)
    assert nak(client.one(Op.CREATE_FILE, b"/new.txt")) == rofs
    assert nak(client.one(Op.CREATE_FILE, b"@PARAM/param.pck")) == rofs
    assert nak(client.one(Op.OPEN_FILE_WO, b"@PARAM/param.pck")) == rofs
    assert nak(client.one(Op.OPEN_FILE_WO, b"/missing.txt")) == (Err.FILE_NOT_FOUND,)
    assert nak(client.one(Op.WRITE_FILE, b"data")) == (Err.FILE_NOT_FOUND,)
    assert nak(client.one(Op.REMOVE_FILE, b"@SYS/tasks.txt")) == rofs
    assert nak(client.one(Op.REMOVE_FILE, b"/missing.txt")) == (Err.FILE_NOT_FOUND,)
    assert nak(client.one(Op.REMOVE_DIRECTORY, b"@SYS")) == rofs
    assert nak(client.one(Op.CREATE_DIRECTORY, b"@SYS")) == (Err.FILE_EXISTS,)
    assert nak(client.one(Op.CREATE_DIRECTORY, b"/logs")) == rofs
    assert nak(client.one(Op.RENAME, b"@SYS/tasks.txt\0/t.txt")) == rofs
    assert nak(client.one(Op.RENAME, b"/a\0/b")) == (Err.FILE_NOT_FOUND,)
    assert nak(client.one(Op.RENAME, b"/a\0/b", size=9)) == (Err.INVALID_DATA_SIZE,)
    assert nak(client.one(Op.CREATE_FILE, b"/x", size=5)) == (Err.INVALID_DATA_SIZE,)
    client.open("@SYS/tasks.txt")
    assert nak(client.one(Op.WRITE_FILE, b"data")) == (Err.FAIL,)             # open, but for reading
    assert nak(client.one(Op.CREATE_FILE, b"/new.txt")) == (Err.FAIL,)        # a file is open in the session
    assert client.one(Op.READ_FILE, size=10).data[:1] == b"t"                 # and still reads


def test_unserved_opcodes_nak_fail_and_replies_are_eaten():
    client = Client(FtpServer(table(), {}))
    for op in (Op.TRUNCATE_FILE, Op.CALC_FILE_CRC32, 16, 99, 255):
        assert nak(client.one(op, b"@PARAM/param.pck")) == (Err.FAIL,), op
    assert client.send(Op.ACK) == [] and client.send(Op.NAK) == []
    none = client.one(Op.NONE)
    assert none.opcode == Op.ACK and none.req_opcode == Op.NONE


# ---- sessions and sequence numbers --------------------------------------------------------------------------

def test_replies_answer_the_request_seq_plus_one_in_its_session():
    client = Client(FtpServer(table(), {}), session=7)
    client.seq = 41
    ack = client.open("@PARAM/param.pck")
    assert (ack.seq, ack.session, ack.req_opcode) == (42, 7, Op.OPEN_FILE_RO)


def test_a_repeated_request_gets_the_same_reply_again():
    client = Client(FtpServer(table(), {}))
    first = client.one(Op.OPEN_FILE_RO, b"@PARAM/param.pck", seq=5)
    again = client.one(Op.OPEN_FILE_RO, b"@PARAM/param.pck", seq=5)   # its ACK was lost: not "already open"
    assert again == first and again.opcode == Op.ACK
    assert nak(client.one(Op.OPEN_FILE_RO, b"@PARAM/param.pck", seq=6)) == (Err.FAIL,)


def test_session_table_is_full_while_its_sessions_are_active():
    server = FtpServer(table(), {"t.txt": lambda: b"t"})
    clients = [Client(server, session=i) for i in range(MAX_SESSIONS)]
    for c in clients:
        assert c.open("@SYS/t.txt").opcode == Op.ACK
    late = Client(server, session=MAX_SESSIONS)
    late.now_s = SESSION_TIMEOUT_S / 2
    assert nak(late.one(Op.NONE)) == (Err.NO_SESSIONS_AVAILABLE,)
    assert nak(late.one(Op.NONE)) == (Err.NO_SESSIONS_AVAILABLE,)             # not taken for a retransmission
    late.now_s = SESSION_TIMEOUT_S + 0.1
    assert late.one(Op.NONE).opcode == Op.ACK                                  # the longest idle one is taken over
    clients[0].now_s = late.now_s
    assert nak(clients[0].one(Op.READ_FILE, size=80)) == (Err.FILE_NOT_FOUND,)  # ... and its file is closed


def test_a_terminated_session_is_free_at_once():
    server = FtpServer(table(), {})
    for i in range(MAX_SESSIONS):
        c = Client(server, session=i)
        c.open("@SYS/x")
        assert c.one(Op.TERMINATE_SESSION).opcode == Op.ACK
    assert Client(server, session=9).one(Op.NONE).opcode == Op.ACK


def test_at_most_four_param_files_are_open_at_once():
    server = FtpServer(table(), {})
    opened = [Client(server, session=i).open("@PARAM/param.pck").opcode for i in range(MAX_SESSIONS)]
    assert opened[:4] == [Op.ACK] * 4
    assert nak(Client(server, session=4).one(Op.OPEN_FILE_RO, b"@PARAM/param.pck", seq=1)) \
        == (Err.FAIL_ERRNO, errno.ENFILE)


def test_reset_sessions_closes_only_the_senders_sessions():
    server = FtpServer(table(), {})
    mine, other = Client(server), Client(server, client=(254, 190, 1))
    mine.open("@PARAM/param.pck")
    other.open("@PARAM/param.pck")
    reset = mine.one(Op.RESET_SESSIONS)
    assert reset.opcode == Op.ACK and reset.req_opcode == Op.RESET_SESSIONS
    assert nak(mine.one(Op.READ_FILE, size=80)) == (Err.FILE_NOT_FOUND,)
    assert other.one(Op.READ_FILE, size=80).opcode == Op.ACK


def test_the_same_session_number_on_another_link_is_another_session():
    server = FtpServer(table(), {})
    a, b = Client(server, client=(255, 190, 0)), Client(server, client=(255, 190, 1))
    a.open("@PARAM/param.pck")
    assert nak(b.one(Op.READ_FILE, size=80)) == (Err.FILE_NOT_FOUND,)
    assert b.open("@PARAM/param.pck").opcode == Op.ACK


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=PAYLOAD_LEN + 10), max_size=12))
def test_any_payload_gets_well_formed_replies_and_never_raises(payloads):
    server = FtpServer(table(), {"tasks.txt": lambda: b"abc"})
    for i, payload in enumerate(payloads):
        for reply in server.handle(payload, 255, 190, 0, i * 0.5):
            assert len(reply) == PAYLOAD_LEN
            frame = Frame.unpack(reply)
            assert frame.opcode in (Op.ACK, Op.NAK) and frame.size <= DATA_LEN


# ---- in the autopilot --------------------------------------------------------------------------------------

def ftp_message(frame: Frame, target_system: int = 1, target_component: int = 1):
    return mavlink2.MAVLink_file_transfer_protocol_message(0, target_system, target_component, list(frame.pack()))


def test_the_autopilot_answers_ftp_to_its_sender_and_ignores_other_targets():
    rig = Rig()
    replies = rig.send(ftp_message(Frame(3, 0, Op.OPEN_FILE_RO, 16, data=b"@PARAM/param.pck")))
    assert len(replies) == 1 and replies[0].get_type() == "FILE_TRANSFER_PROTOCOL"
    assert (replies[0].target_system, replies[0].target_component) == (GCS_SYSID, GCS_COMPID)
    assert Frame.unpack(bytes(replies[0].payload)).seq == 4
    assert rig.send(ftp_message(Frame(4, 0, Op.NONE), target_system=2)) == []
    assert rig.send(ftp_message(Frame(4, 0, Op.NONE), target_component=154)) == []
    assert len(rig.send(ftp_message(Frame(4, 0, Op.NONE), target_system=0, target_component=0))) == 1
