"""MAVLink 2 signing for the vehicle: where the key comes from and how pymavlink is set up with it.

The key is read from a file (--signing-key-file) or the UVSITL_SIGNING_KEY environment variable, never
from the command line (argv is visible to every user of the machine). A key is 32 bytes: a file of
exactly 32 bytes is the raw key; 64 hex digits are the key in hex; anything else is a passphrase, hashed
with SHA-256 as MAVProxy's `signing setup PASSPHRASE` does, so both ends can be given the same words.

With a key, as ArduPilot (GCS_Signing.cpp): every outgoing frame is signed; an incoming frame is accepted
only when correctly signed with a timestamp newer than the last from its stream (link id, system,
component) and at most a minute older than the vehicle's clock; unsigned frames are accepted only for
RADIO_STATUS (what a radio in between inserts). One signing state is shared by every peer's parser, so a
frame captured on one link and replayed from another address is refused as well. The signature is checked
before a stream's timestamp moves (SignatureFirstParser), so a forged frame cannot lock a station out.
"""

from __future__ import annotations

import hashlib
import os
import re
import stat
import time
from collections.abc import Mapping
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.errors import UvsitlError

ENV = "UVSITL_SIGNING_KEY"
KEY_BYTES = 32
EPOCH_2015_S = 1420070400  # MAVLink signing timestamps count 10 us units since 2015-01-01 00:00 UTC
UNSIGNED_ACCEPTED = frozenset({mavlink2.MAVLINK_MSG_ID_RADIO_STATUS})
_HEX_KEY = re.compile(r"[0-9a-fA-F]{64}")


class SigningKeyError(UvsitlError):
    """A key file that cannot be read or an empty key."""


def passphrase_key(passphrase: str) -> bytes:
    """The 32-byte key of a passphrase: SHA-256 of its UTF-8 bytes (MAVProxy's `signing setup`)."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def key_from_bytes(data: bytes) -> bytes:
    """A key from a file's or variable's bytes: 32 raw bytes, 64 hex digits, or a passphrase (one trailing
    newline dropped); SigningKeyError when empty."""
    if len(data) == KEY_BYTES:
        return bytes(data)
    text = data.decode("utf-8", "surrogateescape").removesuffix("\n").removesuffix("\r")
    if _HEX_KEY.fullmatch(text.strip()):
        return bytes.fromhex(text.strip())
    if not text:
        raise SigningKeyError("the signing key is empty")
    return passphrase_key(text)


def load_key(path: str | Path | None, environ: Mapping[str, str] = os.environ) -> tuple[bytes | None, str | None]:
    """(key, warning): from path if given, else from $UVSITL_SIGNING_KEY, else (None, None). The warning
    says when the file can be read by other users (the key is a password)."""
    if path is None:
        value = environ.get(ENV)
        if value is None:
            return None, None
        try:
            return key_from_bytes(value.encode("utf-8", "surrogateescape")), None
        except SigningKeyError as exc:
            raise SigningKeyError(f"${ENV}: {exc}") from None
    try:
        data = Path(path).read_bytes()
        mode = Path(path).stat().st_mode
    except OSError as exc:
        raise SigningKeyError(f"--signing-key-file {path}: {exc.strerror}") from None
    try:
        key = key_from_bytes(data)
    except SigningKeyError as exc:
        raise SigningKeyError(f"--signing-key-file {path}: {exc}") from None
    warning = (f"--signing-key-file {path} can be read by other users (chmod 600 it)"
               if mode & (stat.S_IRGRP | stat.S_IROTH) else None)
    return key, warning


def now_timestamp(now_s: float | None = None) -> int:
    """The MAVLink signing timestamp (10 us units since 2015) of wall time now_s (default: now)."""
    return int((max(time.time() if now_s is None else now_s, EPOCH_2015_S) - EPOCH_2015_S) * 100_000)


def accept_unsigned(_mav: mavlink2.MAVLink, msg_id: int) -> bool:
    """pymavlink's allow_unsigned_callback: only RADIO_STATUS may arrive unsigned (as ArduPilot)."""
    return msg_id in UNSIGNED_ACCEPTED


class SignatureFirstParser(mavlink2.MAVLink):
    """pymavlink's parser, but a frame that fails its signature check leaves the stream's timestamp as it was.

    pymavlink records the timestamp before comparing signatures, so one forged frame with a far-future
    timestamp made every genuine frame of that stream a "replay" (and, with FS_GCS_ENABLE, tripped the GCS
    failsafe); the MAVLink signing spec adopts timestamps only from correctly signed frames, as ArduPilot does.
    """

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:  # noqa: N803
        stamps = self.signing.stream_timestamps
        stream = (msgbuf[-13], srcSystem, srcComponent)
        before = stamps.get(stream)
        if super().check_signature(msgbuf, srcSystem, srcComponent):
            return True
        if before is None:
            stamps.pop(stream, None)
        else:
            stamps[stream] = before
        return False


def signing_state(key: bytes, link_id: int = 0) -> mavlink2.MAVLinkSigning:
    """One pymavlink signing state for the vehicle: signs outgoing frames, checks incoming ones."""
    state = mavlink2.MAVLinkSigning()
    state.secret_key = key
    state.link_id = link_id
    state.sign_outgoing = True
    state.allow_unsigned_callback = accept_unsigned
    state.timestamp = now_timestamp()
    return state


def keep_up_with_clock(state: mavlink2.MAVLinkSigning) -> None:
    """Move the signing timestamp up to wall time (it only counts frames otherwise), so peers that check
    our frames never see them fall a minute behind their own clock (ArduPilot's update_signing_timestamp)."""
    state.timestamp = max(state.timestamp, now_timestamp())
