"""Load: four ground stations (sysids 240-243, each on its own socket) send heartbeats and ~100 requests a
second each while a separate measuring client flies an 8 m dive at speedup 2; the same dive without them,
on a fresh vehicle, is the baseline.

The dive tracks as without the load, every request is answered exactly once on the station's own link,
and no stream starves. On loopback a datagram is lost only when a receive buffer overflows, which the
kernel counts (/proc/net/udp): none may be lost at the vehicle's socket (a full buffer there means the
vehicle did not keep up, which is what this test is about); at a station's own socket, an overflow is the
test process falling behind, so that station may miss at most as many answers as its socket dropped.
"""

import pytest

from firmware_sim.control.planner import plan
from firmware_sim.vehicle.config import StreamRates
from tests.support.load_rig import REQUESTS, STREAMS, fly_dive

pytestmark = pytest.mark.sitl  # every test flies a dive on a `uvsitl run` of load_rig's

DEPTH_M = 8.0
SPEEDUP = 2.0
STATIONS = 4
RATE_HZ = 100.0
# NAV_CONTROLLER_OUTPUT at 20 Hz catches the sub-millimetre error spike at a segment switch or misses it,
# so the max over samples of two identical dives differs by up to ~1.7x: a factor of 3 is generous.
TRACKING_FACTOR = 3.0
MIN_DELIVERED = 0.7  # fraction of a stream's nominal count a loaded station must still get


@pytest.fixture(scope="module")
def dives(uvsitl_fleet):
    return (fly_dive(DEPTH_M, SPEEDUP, fleet=uvsitl_fleet),
            fly_dive(DEPTH_M, SPEEDUP, stations=STATIONS, rate_hz=RATE_HZ, fleet=uvsitl_fleet))


def test_the_dive_tracks_under_load_as_without_it(dives):
    baseline, loaded = dives
    for run in dives:
        assert abs(run.final_depth_m - DEPTH_M) < 0.02, run.final_depth_m
        assert run.tracking_error_m > 0.0  # the measuring client did see the dive's NAV_CONTROLLER_OUTPUT
    assert loaded.tracking_error_m <= TRACKING_FACTOR * baseline.tracking_error_m, \
        (loaded.tracking_error_m, baseline.tracking_error_m)


def test_every_request_of_every_station_is_answered_exactly_once(dives):
    _, loaded = dives
    assert [t.sysid for t in loaded.stations] == list(range(240, 240 + STATIONS))
    assert loaded.vehicle_drops == 0
    for t in loaded.stations:
        assert t.foreign == 0, f"station {t.sysid} got answers addressed to another system"
        for kind in REQUESTS:
            assert t.sent[kind] > 100, (t.sysid, kind, t.sent)  # the load did run
            assert t.sent[kind] - t.kernel_drops <= t.answered[kind] <= t.sent[kind], \
                (t.sysid, kind, t.sent[kind], t.answered[kind], t.kernel_drops)
        assert len(t.ack_latency_s) == t.answered["command"]


def test_no_stream_starves_under_load(dives, config):
    _, loaded = dives
    assert loaded.nominal_hz == pytest.approx({"HEARTBEAT": 1.0, "GLOBAL_POSITION_INT": StreamRates().POSITION},
                                             rel=1e-3)  # interval_us is whole microseconds
    dive_s = plan(0.0, 0.0, DEPTH_M, config.vehicle(), config.thrust(), config.planner()).t_end
    for t in loaded.stations:
        assert t.sim_span_s > dive_s, t.sim_span_s  # the station sent from before the goal to after the arrival
        for kind in STREAMS:
            delivered = t.delivered(kind, loaded.nominal_hz[kind])
            assert delivered >= MIN_DELIVERED, (t.sysid, kind, t.streams[kind], t.sim_span_s, delivered)
