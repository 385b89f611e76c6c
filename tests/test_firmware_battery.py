"""Battery state from the power model: the tabulated power curve, energy and charge drawn, voltage."""

import pytest
from hypothesis import given, strategies as st

from firmware_sim.battery import CELL_EMPTY_V, CELL_FULL_V, Battery, PowerTable
from firmware_sim.energy import PowerModel

T200 = PowerModel()
POWER_LAW = PowerModel(curve="power_law")
TABLES = {"t200": PowerTable(T200, -100.0, 100.0), "power_law": PowerTable(POWER_LAW, -100.0, 100.0)}


@given(st.floats(-100.0, 100.0))
def test_the_table_matches_the_power_model(thrust):
    assert TABLES["t200"].power_w(thrust) == pytest.approx(float(T200.power_w(thrust)), rel=1e-3, abs=1e-9)
    assert TABLES["power_law"].power_w(thrust) == pytest.approx(float(POWER_LAW.power_w(thrust)), rel=2e-3)


def test_thrust_beyond_the_bounds_draws_the_bound_power():
    table = TABLES["t200"]
    assert table.power_w(250.0) == table.power_w(100.0) and table.power_w(-250.0) == table.power_w(-100.0)


def test_constant_thrust_drains_energy_and_charge_and_the_voltage_falls():
    battery = Battery(TABLES["t200"], cells=4)
    watts = float(T200.power_w(46.0))
    for _ in range(1000):
        battery.drain(46.0, 0.01, capacity_mah=5000.0)
    assert battery.energy_j == pytest.approx(watts * 10.0)
    assert battery.consumed_mah == pytest.approx(battery.energy_j / 3.6 / (4 * 3.9), rel=0.1)
    assert 4 * CELL_EMPTY_V < battery.voltage_v < 4 * CELL_FULL_V
    assert battery.remaining_pct(5000.0) == pytest.approx(100.0 * (1 - battery.consumed_mah / 5000.0))
    assert battery.remaining_pct(0.0) == 0.0
