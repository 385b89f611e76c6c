"""Battery state from the power model: energy and charge drawn, voltage."""

import pytest

from firmware_sim.control.energy import PowerModel
from firmware_sim.estimation.battery import CELL_EMPTY_V, CELL_FULL_V, Battery

T200 = PowerModel()


def test_constant_thrust_drains_energy_and_charge_and_the_voltage_falls():
    battery = Battery(T200, cells=4)
    watts = float(T200.power_w(46.0))
    for _ in range(1000):
        battery.drain(46.0, 0.01, capacity_mah=5000.0)
    assert battery.energy_j == pytest.approx(watts * 10.0)
    assert battery.consumed_mah == pytest.approx(battery.energy_j / 3.6 / (4 * 3.9), rel=0.1)
    assert 4 * CELL_EMPTY_V < battery.voltage_v < 4 * CELL_FULL_V
    assert battery.remaining_pct(5000.0) == pytest.approx(100.0 * (1 - battery.consumed_mah / 5000.0))
    assert battery.remaining_pct(0.0) == 0.0
