"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) as ArduPilot's GCS_FTP serves it, read-only and on virtual files only.

Ground stations (MAVProxy, QGroundControl 4.x) fetch the parameters as `@PARAM/param.pck` before they fall
back to PARAM_REQUEST_LIST. This server answers the requests ArduPilot answers for that: ResetSessions,
TerminateSession, None, OpenFileRO, ReadFile, BurstReadFile, ListDirectory of the root, `@PARAM` and `@SYS`,
with ArduPilot's session table (5 sessions per sender, system, component and link; an idle one is taken
over after SESSION_TIMEOUT_S), its retransmission of the last reply, and its NAK codes (errno in the
payload where ArduPilot puts it). Nothing is written and no real file is ever touched: writes NAK with
EROFS (or FileNotFound, FileExists where POSIX would say so), CalcFileCRC32, TruncateFile and unknown
opcodes NAK Fail as ArduPilot's default case does.

Files: `@PARAM/param.pck` in AP_Filesystem_Param's packed format (its `?start=`, `?count=` and
`?withdefaults=1` queries; the defaults are the parameter table's), and the `@SYS` files the firmware
passes in (a name and a function that makes the text when the file is opened). Listing `@PARAM` shows
param.pck, which ArduPilot's param backend does not list.

A BurstReadFile returns all its frames at once (the transport sends them in a few datagrams); a burst
ends after BURST_FRAMES frames with burst_complete set, so the client asks for the next burst and the
client's pace, not a timer, limits how much is in flight. Time is simulated seconds, passed in.
"""

from __future__ import annotations

import errno
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from enum import IntEnum

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle.params import ParamTable

HEADER = struct.Struct("<HBBBBBxI")   # seq, session, opcode, size, req_opcode, burst_complete, pad, offset
DATA_LEN = 239                        # data bytes after the 12-byte header in the 251-byte payload
PAYLOAD_LEN = HEADER.size + DATA_LEN
MAX_SESSIONS = 5                      # AP_MAVLINK_FTP_MAX_SESSIONS
SESSION_TIMEOUT_S = 3.0               # FTP_SESSION_TIMEOUT: an idle session this long may be taken over
MAX_PARAM_FILES = 4                   # AP_Filesystem_Param's max_open_file
BURST_FRAMES = 32                     # frames per BurstReadFile (ArduPilot: up to 2000, paced by link bandwidth)
PARAM_MAGIC, PARAM_MAGIC_DEFAULTS = 0x671B, 0x671C
AP_PARAM_INT32, AP_PARAM_FLOAT = 3, 4
PARAM_FILE = "param.pck"


class Op(IntEnum):
    """FTP opcodes (GCS_FTP.h FTP_OP)."""

    NONE = 0
    TERMINATE_SESSION = 1
    RESET_SESSIONS = 2
    LIST_DIRECTORY = 3
    OPEN_FILE_RO = 4
    READ_FILE = 5
    CREATE_FILE = 6
    WRITE_FILE = 7
    REMOVE_FILE = 8
    CREATE_DIRECTORY = 9
    REMOVE_DIRECTORY = 10
    OPEN_FILE_WO = 11
    TRUNCATE_FILE = 12
    RENAME = 13
    CALC_FILE_CRC32 = 14
    BURST_READ_FILE = 15
    ACK = 128
    NAK = 129


class Err(IntEnum):
    """NAK error codes (GCS_FTP.h FTP_ERROR), the first data byte of a NAK."""

    NONE = 0
    FAIL = 1
    FAIL_ERRNO = 2
    INVALID_DATA_SIZE = 3
    INVALID_SESSION = 4
    NO_SESSIONS_AVAILABLE = 5
    END_OF_FILE = 6
    UNKNOWN_COMMAND = 7
    FILE_EXISTS = 8
    FILE_PROTECTED = 9
    FILE_NOT_FOUND = 10


@dataclass(frozen=True)
class Frame:
    """One FTP payload: the header fields and the data (at most DATA_LEN bytes)."""

    seq: int
    session: int
    opcode: int
    size: int = 0
    req_opcode: int = 0
    burst_complete: bool = False
    offset: int = 0
    data: bytes = b""

    @classmethod
    def unpack(cls, payload: bytes) -> Frame:
        """The frame in a FILE_TRANSFER_PROTOCOL payload (shorter payloads are zero-padded, as MAVLink 2 trims)."""
        raw = bytes(payload[:PAYLOAD_LEN]).ljust(PAYLOAD_LEN, b"\0")
        seq, session, opcode, size, req_opcode, burst, offset = HEADER.unpack_from(raw)
        return cls(seq, session, opcode, size, req_opcode, bool(burst), offset, raw[HEADER.size:])

    def pack(self) -> bytes:
        """The 251-byte payload, data zero-filled."""
        head = HEADER.pack(self.seq & 0xFFFF, self.session, self.opcode, self.size, self.req_opcode,
                           int(self.burst_complete), self.offset & 0xFFFFFFFF)
        return head + self.data[:DATA_LEN].ljust(DATA_LEN, b"\0")


@dataclass(frozen=True)
class PackedParam:
    """One parameter as param.pck carries it: INT32 or FLOAT (as PARAM_VALUE types it), value, default."""

    name: str
    integer: bool
    value: float
    default: float


def table_params(table: ParamTable) -> list[PackedParam]:
    """The parameter table's entries in index order (read-only use of the table)."""
    return [PackedParam(name, table.specs[name].integer, table.values[name], table.specs[name].default)
            for name in table.names]


def _encode(integer: bool, value: float) -> bytes:
    return struct.pack("<i", int(round(value))) if integer else struct.pack("<f", value)


def pack_params(params: Sequence[PackedParam], total: int, with_defaults: bool, block: int) -> bytes:
    """param.pck (AP_Filesystem_Param::pack_param): header, then each name sharing a prefix with the one
    before it; with defaults a value that differs from its default carries it too. block is the read size
    of the transfer: zero pad bytes keep each entry's last value inside one block, so re-reading a lost
    block gives the same bytes (the format depends on it, which is why a file keeps its first read size)."""
    out = bytearray(struct.pack("<HHH", PARAM_MAGIC_DEFAULTS if with_defaults else PARAM_MAGIC, len(params), total))
    last = b""
    for p in params:
        name = p.name.encode("ascii", "replace")[:16]
        common = 0
        while common < min(len(name), len(last), 15) and name[common] == last[common]:
            common += 1
        if common == len(name):           # the same name again: repeat its last character
            common -= 1
        rest = name[common:]
        value = _encode(p.integer, p.value)
        default = _encode(p.integer, p.default)
        add_default = with_defaults and value != default
        body = bytes([(AP_PARAM_INT32 if p.integer else AP_PARAM_FLOAT) | (int(add_default) << 4),
                      common | ((len(rest) - 1) << 4)]) + rest + value + (default if add_default else b"")
        end_mod = (len(out) + len(body)) % block
        if 0 < end_mod < len(value):
            out += bytes(len(value) - end_mod)
        out += body
        last = name
    return bytes(out)


class _FsError(Exception):
    """A virtual file system call failed with errno (internal: becomes a NAK)."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.errno = code


class _SysFile:
    """An @SYS text, made when opened (as AP_Filesystem_Sys does)."""

    def __init__(self, content: bytes) -> None:
        self.content = content

    def read(self, offset: int, count: int) -> bytes:
        return self.content[offset:offset + count]


class _ParamFile:
    """@PARAM/param.pck: packed at the first read, whose size every later read must repeat (EINVAL otherwise)."""

    def __init__(self, table: ParamTable, start: int, count: int, with_defaults: bool) -> None:
        self.table, self.start, self.count, self.with_defaults = table, start, count, with_defaults
        self.read_size = 0
        self.content = b""

    def read(self, offset: int, count: int) -> bytes:
        total = len(self.table)
        if total <= self.start:
            raise _FsError(errno.EINVAL)
        if not self.read_size and count > 0:
            self.read_size = count
            params = table_params(self.table)[self.start:]
            if self.count:
                params = params[:self.count]
            self.content = pack_params(params, total, self.with_defaults, count)
        if self.read_size and count != self.read_size:
            raise _FsError(errno.EINVAL)
        return self.content[offset:offset + count]


@dataclass
class _Session:
    """One slot of the session table: who holds it, its open file, when it last replied (None: idle)."""

    owner: tuple[int, int, int, int] | None = None    # sysid, compid, link, session id
    file: _SysFile | _ParamFile | None = None
    last_send_s: float | None = None

    def close(self) -> None:
        self.file = None
        self.last_send_s = None


def _strtoul(text: str, start: int) -> int:
    end = start
    while end < len(text) and text[end].isdigit():
        end += 1
    return int(text[start:end]) if end > start else 0


def _param_query(name: str) -> tuple[int, int, bool]:
    """start, count, withdefaults of `param.pck?k=v&...` as AP_Filesystem_Param::open scans them (EINVAL if out
    of range; unknown keys are skipped)."""
    start, count, with_defaults = 0, 0, False
    i = name.find("?")
    while 0 <= i < len(name):
        i += 1
        for key in ("start=", "count=", "withdefaults="):
            if name.startswith(key, i):
                value = _strtoul(name, i + len(key))
                if value > (1 if key == "withdefaults=" else 65534):
                    raise _FsError(errno.EINVAL)
                if key == "start=":
                    start = value
                elif key == "count=":
                    count = value
                else:
                    with_defaults = value == 1
                i = name.find("&", i + len(key))
                break
    return start, count, with_defaults


class FtpServer:
    """The FTP server of one vehicle: a read-only view of its parameter table and its @SYS files.

    sys_files maps an @SYS file name to the function that makes its text when it is opened or listed.
    """

    def __init__(self, table: ParamTable, sys_files: Mapping[str, Callable[[], bytes]]) -> None:
        self.table = table
        self.sys_files = dict(sys_files)
        self.sessions = [_Session() for _ in range(MAX_SESSIONS)]
        self._last: tuple[tuple[int, int, int], Frame] | None = None   # (sysid, compid, link), last reply

    # ---- the protocol ------------------------------------------------------------------------------------

    def handle(self, payload: bytes, sysid: int, compid: int, link: int, now_s: float) -> list[bytes]:
        """Reply payloads (in order) to one request payload from sysid/compid on link at now_s."""
        req = Frame.unpack(payload)
        client = (sysid, compid, link)
        if req.opcode == Op.RESET_SESSIONS:
            for s in self.sessions:
                if s.owner is not None and s.owner[:3] == client:
                    s.close()
            return self._remember(client, self._reply(req, Op.ACK))
        session = self._session(client, req.session, now_s)
        if session is None:
            return self._remember(client, self._nak(req, Err.NO_SESSIONS_AVAILABLE))
        last = self._last
        if last is not None and last[0] == client and last[1].session == req.session \
                and last[1].seq == (req.seq + 1) & 0xFFFF and last[1].data[:1] != bytes([Err.NO_SESSIONS_AVAILABLE]):
            return self._push(session, client, [last[1]], now_s)     # a retransmitted request: the same reply
        if req.opcode in (Op.ACK, Op.NAK):
            return []                                                 # not a request: eaten, as ArduPilot does
        replies = self._dispatch(session, req, now_s)
        return self._push(session, client, replies, now_s)

    def _session(self, client: tuple[int, int, int], session_id: int, now_s: float) -> _Session | None:
        """The client's session, or a slot claimed for it (the longest idle); None when every slot is active."""
        owner = (*client, session_id)
        for s in self.sessions:
            if s.owner == owner:
                return s
        oldest = min(self.sessions, key=lambda s: -1.0 if s.last_send_s is None else s.last_send_s)
        if oldest.last_send_s is not None and now_s - oldest.last_send_s < SESSION_TIMEOUT_S:
            return None
        oldest.close()
        oldest.owner = owner
        return oldest

    def _push(self, session: _Session, client: tuple[int, int, int], replies: list[Frame],
              now_s: float) -> list[bytes]:
        if replies:
            session.last_send_s = None if replies[-1].req_opcode == Op.TERMINATE_SESSION else now_s
        return self._remember(client, *replies)

    def _remember(self, client: tuple[int, int, int], *replies: Frame) -> list[bytes]:
        if replies:
            self._last = (client, replies[-1])
        return [r.pack() for r in replies]

    def _dispatch(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        if req.size > DATA_LEN:
            return [self._nak(req, Err.INVALID_DATA_SIZE)]
        try:
            handler = self._HANDLERS.get(req.opcode, FtpServer._unsupported)
            return handler(self, session, req, now_s)
        except _FsError as exc:
            return [self._nak(req, Err.FAIL_ERRNO, exc.errno)]

    # ---- replies -----------------------------------------------------------------------------------------

    @staticmethod
    def _reply(req: Frame, opcode: int, size: int = 0, data: bytes = b"", offset: int = 0,
               burst_complete: bool = False) -> Frame:
        return Frame((req.seq + 1) & 0xFFFF, req.session, opcode, size, req.opcode, burst_complete, offset, data)

    @classmethod
    def _nak(cls, req: Frame, error: Err, code: int = 0, offset: int = 0) -> Frame:
        """A NAK as GCS_FTP::error: FailErrno becomes FileNotFound / FileExists for ENOENT / EEXIST, else
        carries the errno as a second byte."""
        if error == Err.FAIL_ERRNO and code in (errno.ENOENT, errno.EEXIST):
            error = Err.FILE_NOT_FOUND if code == errno.ENOENT else Err.FILE_EXISTS
        data = bytes([error, code]) if error == Err.FAIL_ERRNO else bytes([error])
        return cls._reply(req, Op.NAK, len(data), data, offset)

    # ---- the virtual file system ------------------------------------------------------------------------

    @staticmethod
    def _path(req: Frame) -> str | None:
        """The request's path (check_name_len: size is the name's length, or one more for its NUL), or None."""
        name_len = req.data.find(b"\0")
        name_len = DATA_LEN if name_len < 0 else name_len
        if req.size == 0 or not (name_len == req.size or (req.size - name_len == 1 and req.data[-1] == 0)):
            return None
        return req.data[:min(name_len, DATA_LEN - 1)].decode("latin-1")

    @staticmethod
    def _split(path: str) -> tuple[str, str]:
        """(volume, rest) as AP_Filesystem::backend_by_path: "@PARAM", "@SYS", or "" for the (absent) local disk."""
        bare = path[1:] if path.startswith("/") else path
        for volume in ("@PARAM", "@SYS"):
            if bare.startswith(volume):
                rest = bare[len(volume):]
                return volume, rest[1:] if rest.startswith("/") else rest
        return "", path

    def _is_param_file(self, rest: str) -> bool:
        return rest.startswith(PARAM_FILE) and rest[len(PARAM_FILE):len(PARAM_FILE) + 1] in ("", "?")

    def _listing(self, path: str) -> list[str]:
        """A directory's entries ("F<name>\\t<size>" or "D<name>"); ENOENT for anything that is not one."""
        stripped = path[:-1] if len(path) > 1 and path.endswith("/") else path
        if stripped in ("", "/"):
            return ["D@PARAM", "D@SYS"]
        volume, rest = self._split(stripped)
        if volume == "@PARAM" and not rest:
            return [f"F{PARAM_FILE}\t{self._param_size()}"]
        if volume == "@SYS" and not rest:
            return [f"F{name}\t{len(make())}" for name, make in self.sys_files.items()]
        raise _FsError(errno.ENOENT)

    def _param_size(self) -> int:
        return len(self.table) * 12          # AP_Filesystem_Param::stat's estimate; reads end at the real end

    def _exists(self, path: str) -> bool:
        volume, rest = self._split(path)
        if volume == "@PARAM":
            return not rest or self._is_param_file(rest)
        if volume == "@SYS":
            return not rest or rest in self.sys_files
        return path in ("", "/")

    def _open(self, path: str) -> tuple[_SysFile | _ParamFile, int]:
        """An open file and the size OpenFileRO reports (stat, then open, as GCS_FTP does)."""
        volume, rest = self._split(path)
        if volume == "@PARAM" and self._is_param_file(rest):
            start, count, with_defaults = _param_query(rest)
            if sum(isinstance(s.file, _ParamFile) for s in self.sessions) >= MAX_PARAM_FILES:
                raise _FsError(errno.ENFILE)
            return _ParamFile(self.table, start, count, with_defaults), self._param_size()
        if volume == "@SYS" and rest in self.sys_files:
            content = self.sys_files[rest]()
            return _SysFile(content), len(content)
        raise _FsError(errno.ENOENT)

    # ---- the operations ----------------------------------------------------------------------------------

    def _op_none(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        return [self._reply(req, Op.ACK)]

    def _op_terminate(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        session.close()
        return [self._reply(req, Op.ACK)]

    def _op_list(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        path = self._path(req)
        if path is None:
            return [self._nak(req, Err.INVALID_DATA_SIZE, offset=req.offset)]
        try:
            entries = [e.encode("latin-1") for e in self._listing(path)]
        except _FsError as exc:
            return [self._nak(req, Err.FAIL_ERRNO, exc.errno, offset=req.offset)]
        data = b""
        for entry in [e for e in entries if len(e) <= DATA_LEN][req.offset:]:
            if len(data) + len(entry) >= DATA_LEN:
                break
            data += entry + b"\0"
        if not data:
            return [self._nak(req, Err.END_OF_FILE, offset=req.offset)]
        return [self._reply(req, Op.ACK, len(data), data, req.offset)]

    def _op_open_ro(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        if session.file is not None and session.last_send_s is not None \
                and now_s - session.last_send_s > SESSION_TIMEOUT_S:
            session.file = None          # the client gave up on the reply to its last open
        if session.file is not None:
            return [self._nak(req, Err.FAIL)]
        path = self._path(req)
        if path is None:
            return [self._nak(req, Err.INVALID_DATA_SIZE)]
        session.file, size = self._open(path)
        return [self._reply(req, Op.ACK, 4, struct.pack("<I", size))]

    def _op_read(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        if session.file is None:
            return [self._nak(req, Err.FILE_NOT_FOUND)]
        data = session.file.read(req.offset, min(DATA_LEN, req.size))
        if not data:
            return [self._nak(req, Err.END_OF_FILE)]
        return [self._reply(req, Op.ACK, len(data), data, req.offset)]

    def _op_burst_read(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        """Frames from req.offset until a short read, the end, or BURST_FRAMES; each its own sequence number.
        As ArduPilot: the short last frame is burst_complete and a NAK EndOfFile follows it."""
        if session.file is None:
            return [self._nak(req, Err.FILE_NOT_FOUND)]
        chunk = req.size or DATA_LEN
        frames: list[Frame] = []
        offset = 0                       # ArduPilot's reply offset, which a closing NAK carries
        for i in range(BURST_FRAMES):
            seq = (req.seq + 1 + i) & 0xFFFF
            try:
                data = session.file.read(req.offset + i * chunk, chunk)
            except _FsError as exc:
                return frames + [replace(self._nak(req, Err.FAIL_ERRNO, exc.errno, offset), seq=seq)]
            if not data:
                return frames + [replace(self._nak(req, Err.END_OF_FILE, offset=offset), seq=seq)]
            offset = req.offset + i * chunk
            short = len(data) < chunk
            frames.append(replace(self._reply(req, Op.ACK, len(data), data, offset, short or i == BURST_FRAMES - 1),
                                  seq=seq))
            if short:
                offset += len(data)
        return frames

    def _op_write(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        return [self._nak(req, Err.FILE_NOT_FOUND if session.file is None else Err.FAIL)]

    def _op_open_for_write(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        """OpenFileWO / CreateFile: nothing here can be written (EROFS); opening a file that is not there
        for writing without creating it is ENOENT."""
        if session.file is not None:
            return [self._nak(req, Err.FAIL)]
        path = self._path(req)
        if path is None:
            return [self._nak(req, Err.INVALID_DATA_SIZE)]
        missing = req.opcode == Op.OPEN_FILE_WO and not self._exists(path)
        raise _FsError(errno.ENOENT if missing else errno.EROFS)

    def _op_change(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        """RemoveFile, RemoveDirectory, CreateDirectory: EROFS, or ENOENT / EEXIST as POSIX says first."""
        path = self._path(req)
        if path is None:
            return [self._nak(req, Err.INVALID_DATA_SIZE)]
        exists = self._exists(path)
        if req.opcode == Op.CREATE_DIRECTORY:
            raise _FsError(errno.EEXIST if exists else errno.EROFS)
        raise _FsError(errno.EROFS if exists else errno.ENOENT)

    def _op_rename(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        """Rename: two NUL-separated names (GCS_FTP's size check), then EROFS, or ENOENT for a missing source."""
        first = req.data[:DATA_LEN - 2].split(b"\0", 1)[0]
        second = req.data[len(first) + 1:].split(b"\0", 1)[0]
        n = len(first) + len(second)
        well_formed = req.data[len(first)] == 0 and req.size != 0 and (
            n + 1 == req.size or (req.size - n == 2 and req.data[-1] == 0))
        if not well_formed:
            return [self._nak(req, Err.INVALID_DATA_SIZE)]
        raise _FsError(errno.EROFS if self._exists(first.decode("latin-1")) else errno.ENOENT)

    def _unsupported(self, session: _Session, req: Frame, now_s: float) -> list[Frame]:
        return [self._nak(req, Err.FAIL)]

    _HANDLERS = {
        Op.NONE: _op_none,
        Op.TERMINATE_SESSION: _op_terminate,
        Op.LIST_DIRECTORY: _op_list,
        Op.OPEN_FILE_RO: _op_open_ro,
        Op.READ_FILE: _op_read,
        Op.BURST_READ_FILE: _op_burst_read,
        Op.WRITE_FILE: _op_write,
        Op.OPEN_FILE_WO: _op_open_for_write,
        Op.CREATE_FILE: _op_open_for_write,
        Op.REMOVE_FILE: _op_change,
        Op.REMOVE_DIRECTORY: _op_change,
        Op.CREATE_DIRECTORY: _op_change,
        Op.RENAME: _op_rename,
    }

    # ---- MAVLink -----------------------------------------------------------------------------------------

    def replies(self, msg, link: int, now_s: float) -> list[mavlink2.MAVLink_file_transfer_protocol_message]:
        """FILE_TRANSFER_PROTOCOL replies to msg (addressed to its sender, as GCS_FTP::send_reply)."""
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        return [mavlink2.MAVLink_file_transfer_protocol_message(0, sysid, compid, list(p))
                for p in self.handle(bytes(msg.payload), sysid, compid, link, now_s)]
