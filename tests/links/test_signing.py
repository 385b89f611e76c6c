"""Access: MAVLink 2 signing on the real process (pymavlink clients that sign, that do not, a replay),
where the key comes from, and the warnings for endpoints that face other hosts."""

import hashlib
import socket

import pytest
from pymavlink import mavutil

from tests.support.ground_station import STABILIZE, Gcs
from tests.support.ground_station import mavlink2 as M
from tests.support.reliability_rig import exit_drops, udp_address
from uvsitl.links import signing
from uvsitl.links.exposure import exposure_warnings

PASSPHRASE = "correct horse battery staple"
KEY = hashlib.sha256(PASSPHRASE.encode()).digest()


def key_file(tmp_path, data: bytes):
    path = tmp_path / "signing.key"
    path.write_bytes(data)
    path.chmod(0o600)
    return path


def client(sitl, key: bytes | None, link_id: int = 1, check_incoming: bool = True,
           timestamp: int | None = None) -> Gcs:
    """A ground station; with a key it signs (from `timestamp`, default now), and checks the vehicle's
    signatures unless check_incoming is False (a station holding a wrong key must still hear the vehicle to
    be refused by it)."""
    conn = mavutil.mavlink_connection(sitl.mavlink_url, source_system=255, source_component=190,
                                      dialect="ardupilotmega")
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True, link_id=link_id, initial_timestamp=timestamp,
                           allow_unsigned_callback=None if check_incoming else (lambda mav, msg_id: True))
    return Gcs(conn)


@pytest.mark.parametrize("data", [KEY, KEY.hex().encode() + b"\n", PASSPHRASE.encode() + b"\n"])
def test_a_key_file_is_raw_hex_or_a_mavproxy_passphrase(tmp_path, data):
    assert signing.load_key(key_file(tmp_path, data), {}) == (KEY, None)


def test_the_key_comes_from_the_environment_and_bad_keys_are_one_line(tmp_path):
    assert signing.load_key(None, {signing.ENV: KEY.hex()}) == (KEY, None)
    assert signing.load_key(None, {signing.ENV: PASSPHRASE}) == (KEY, None)
    assert signing.load_key(None, {}) == (None, None)
    with pytest.raises(signing.SigningKeyError, match="empty"):
        signing.load_key(key_file(tmp_path, b"\n"), {})
    with pytest.raises(signing.SigningKeyError, match="No such file"):
        signing.load_key(tmp_path / "missing.key", {})
    path = key_file(tmp_path, KEY)
    path.chmod(0o644)
    assert "other users" in signing.load_key(path, {})[1]


def test_signed_frames_are_served_unsigned_wrongly_signed_and_replayed_ones_refused(running, tmp_path):
    path = key_file(tmp_path, PASSPHRASE.encode())
    with running("--signing-key-file", str(path), speedup=1) as sitl, client(sitl, KEY, link_id=1) as good, \
            client(sitl, None) as plain, client(sitl, b"\x01" * 32, 2, False) as wrong:
        hb = good.wait("HEARTBEAT", lambda m: m.get_srcSystem() == good.target)
        assert hb.get_signed()  # outgoing frames are signed
        assert good.set_param("SMC_LAMBDA", 2.0) == 2.0
        ack = good.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        assert ack.result == M.MAV_RESULT_ACCEPTED

        captured = M.MAVLink_param_set_message(good.target, 1, b"SMC_LAMBDA", 5.0, 9).pack(good.conn.mav)
        good.conn.write(captured)
        assert good.wait("PARAM_VALUE", lambda m: m.param_id == "SMC_LAMBDA").param_value == 5.0
        assert good.set_param("SMC_LAMBDA", 3.0) == 3.0

        for refused in (plain, wrong):
            refused.send(M.MAVLink_param_set_message(refused.target, 1, b"SMC_LAMBDA", 7.0, 9))
            refused.send(M.MAVLink_command_long_message(refused.target, 1, M.MAV_CMD_COMPONENT_ARM_DISARM,
                                                        0, 1, 0, 0, 0, 0, 0, 0))
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as replay:  # from another address...
            replay.sendto(captured, udp_address(sitl.ready["mavlink"]))
        good.conn.write(captured)  # ...and on the original link
        assert not [m for m in plain.collect(1.0, ["COMMAND_ACK"])]
        assert good.read_param("SMC_LAMBDA") == 3.0
        hb = good.wait("HEARTBEAT", lambda m: m.get_srcSystem() == good.target)
        assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    drops = exit_drops(sitl.output)
    assert drops.get("unsigned", 0) > 0 and drops.get("bad_signature", 0) >= 3, drops


def test_a_forged_frame_from_the_future_does_not_lock_the_genuine_station_out(running, tmp_path):
    """A station without the key forges the genuine station's stream (same link id, system and component)
    with timestamps a year ahead: its frames are refused and the genuine station's still served, so the
    GCS failsafe (disarm) never trips."""
    path = key_file(tmp_path, KEY)
    a_year_ahead = signing.now_timestamp() + 365 * 86400 * 100_000
    with running("--signing-key-file", str(path), speedup=1) as sitl, client(sitl, KEY, link_id=1) as good:
        assert good.set_param("FS_GCS_TIMEOUT", 2.0) == 2.0
        assert good.set_param("FS_GCS_ENABLE", 2) == 2
        good.set_mode(STABILIZE)
        good.arm()
        with client(sitl, b"\x02" * 32, 1, False, timestamp=a_year_ahead) as forger:
            forger.send(M.MAVLink_command_long_message(forger.target, 1, M.MAV_CMD_COMPONENT_ARM_DISARM,
                                                       0, 0, 21196, 0, 0, 0, 0, 0))
            good.collect(4.0)  # twice the failsafe timeout, the forger sending all along
            assert good.set_param("SMC_LAMBDA", 2.5) == 2.5
            hb = good.wait("HEARTBEAT", lambda m: m.get_srcSystem() == good.target)
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        assert not [t for t in good.texts if "failsafe" in t.lower()], good.texts
    assert exit_drops(sitl.output).get("bad_signature", 0) > 0


def test_without_a_key_unsigned_ground_stations_are_served(running):
    with running() as sitl, client(sitl, None) as plain:
        assert plain.set_param("SMC_LAMBDA", 2.0) == 2.0
        assert not plain.wait("HEARTBEAT", lambda m: m.get_srcSystem() == plain.target).get_signed()


def test_endpoints_facing_other_hosts_are_warned_about():
    assert exposure_warnings("MAVLink", ["udp:127.0.0.1:14551"]) == []
    assert exposure_warnings("Zenoh", ["tcp/127.0.0.1:7447", "tcp/[::1]:7447"]) == []
    warned = exposure_warnings("MAVLink", ["udp:0.0.0.0:14551"])
    assert len(warned) == 1 and "0.0.0.0" in warned[0] and "no MAVLink signing key" in warned[0]
    assert "signing key" in exposure_warnings("MAVLink", ["udp:192.168.2.2:14551"], signed=True)[0]
    zenoh = exposure_warnings("Zenoh", ["tcp/0.0.0.0:7447", "tcp/[::]:7447", "tls/10.1.2.3:7447", "tcp/localhost:1"])
    assert len(zenoh) == 3 and all("docs/security.md" in w for w in zenoh)


def test_the_key_itself_is_never_taken_from_the_command_line(capsys):
    from uvsitl.cli import main
    with pytest.raises(SystemExit) as stopped:  # no option takes a key, and none is abbreviated to one
        main(["run", "--no-zenoh", "--signing-key", KEY.hex()])
    assert stopped.value.code == 2
    assert "unrecognized arguments: --signing-key" in capsys.readouterr().err
