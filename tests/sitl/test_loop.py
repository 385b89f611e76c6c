"""The loop in-process: a fault stops it with exit code 1 and its cause, after saving what it can."""

import logging
from pathlib import Path

from uvsitl.cli.run import resolve_endpoints
from uvsitl.sitl import params_file
from uvsitl.sitl.vehicle import Sitl, SitlOptions, ready_line


def options(tmp_path: Path, **kw) -> SitlOptions:
    return SitlOptions(sysid=1, speedup=None, listen=("127.0.0.1", 0), outs=(),
                       params_file=tmp_path / "p.json", tlog=tmp_path / "run.tlog", **kw)


def test_a_fault_in_the_loop_exits_1_with_its_cause_and_saves_state(tmp_path, config, caplog):
    sitl = Sitl(config, options(tmp_path))
    real_tick, calls = sitl.autopilot.tick, []

    def failing_tick(reading):
        calls.append(reading.time_s)
        if len(calls) == 100:
            raise ZeroDivisionError("injected")
        return real_tick(reading)

    sitl.autopilot.tick = failing_tick
    sitl.autopilot.params.set("SMC_LAMBDA", 3.0)
    with caplog.at_level(logging.ERROR, logger="uvsitl"):
        assert sitl.run() == 1
    assert "ZeroDivisionError: injected" in caplog.text and f"t={calls[-1]:.3f} s" in caplog.text
    assert params_file.load(tmp_path / "p.json").stored.params == {"SMC_LAMBDA": 3.0}
    assert (tmp_path / "run.tlog").stat().st_size > 0
    assert sitl.transport.sock.fileno() == -1


def test_duration_stops_the_loop_at_that_simulated_time(tmp_path, config):
    sitl = Sitl(config, options(tmp_path, duration_s=2.0))
    assert sitl.run() == 0
    assert sitl.now_us == 2_000_000


def test_ready_line_format():
    line = ready_line(3, ("127.0.0.1", 14571), (("127.0.0.1", 14570), ("127.0.0.1", 15000)),
                      ["tcp/127.0.0.1:7467"], None)
    assert line == ("uvsitl ready: sysid=3 mavlink=udp:127.0.0.1:14571 out=udp:127.0.0.1:14570,udp:127.0.0.1:15000 "
                    "zenoh=tcp/127.0.0.1:7467 speedup=max")
    assert ready_line(1, ("127.0.0.1", 1), (), None, 20.0).endswith("out=none zenoh=off speedup=20")


def test_instance_offsets_the_default_ports_only():
    assert resolve_endpoints(None, None, 2) == (("127.0.0.1", 14571), (("127.0.0.1", 14570),))
    assert resolve_endpoints("udp:127.0.0.1:5000", ["none"], 2) == (("127.0.0.1", 5000), ())
    outs = ["udp:127.0.0.1:6000", "udp:127.0.0.1:6001", "udp:127.0.0.1:6000"]
    assert resolve_endpoints(None, outs, 0)[1] == (("127.0.0.1", 6000), ("127.0.0.1", 6001))


def test_the_system_id_is_the_vehicles_everywhere(config):
    sitl = Sitl(config, SitlOptions(sysid=9, speedup=None, listen=("127.0.0.1", 0), outs=(), duration_s=0.0))
    try:
        assert sitl.autopilot.param_values()["SYSID_THISMAV"] == 9 and sitl.transport.encoder.srcSystem == 9
        assert "sysid=9 " in sitl.ready_line()
    finally:
        sitl.close()
