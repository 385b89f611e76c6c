"""A fleet vehicle's log lines are whole when its stop() returns, as a `uvsitl run`'s are once it has exited: the
fleet writes a vehicle's summary line to stderr before its reply on stdout, but FleetProcess reads the two on
threads of their own, so the reply may be read first. A fleet stand-in here answers the stop at once and lets
its summary line be read a moment later."""

from __future__ import annotations

import threading

from gcs_tools.simulator.fleet import SUMMARY_PREFIX, FleetVehicle
from gcs_tools.simulator.launcher import SummaryFile

READY = "uvsitl ready: sysid=1 mavlink=udp:127.0.0.1:14551"
SUMMARY = SUMMARY_PREFIX + "12.000 s simulated, real-time factor 1.0x; bad frames dropped 3 (unsigned=3)"


class LateStderrFleet:
    """A running fleet whose reply to `stop K` is read before the summary line it wrote first."""

    running = True

    def __init__(self) -> None:
        self.vehicle: FleetVehicle | None = None

    def command(self, line: str, timeout_s: float) -> str:
        key = int(line.split()[1])
        threading.Timer(0.3, self.vehicle.logged, [SUMMARY]).start()
        return f"uvsitl fleet stopped vehicle {key}: code=0"


def test_stop_returns_with_the_summary_line_read_though_the_reply_came_first():
    fleet = LateStderrFleet()
    vehicle = fleet.vehicle = FleetVehicle(fleet, 3, READY, SummaryFile([]), 1.0)
    vehicle.logged("uvsitl: INFO: MAVLink 2 signing on")
    assert vehicle.stop() == 0
    assert list(vehicle.output) == ["uvsitl: INFO: MAVLink 2 signing on", SUMMARY]


def test_a_vehicle_ended_by_itself_is_waited_for_to_its_summary_line():
    fleet = LateStderrFleet()
    vehicle = FleetVehicle(fleet, 4, READY, SummaryFile([]), 1.0)
    threading.Timer(0.3, vehicle.logged, [SUMMARY]).start()
    vehicle.ended(0)  # the fleet's "exited vehicle 4: code=0", read before the summary
    assert vehicle.wait(5.0) == 0
    assert list(vehicle.output) == [SUMMARY]
