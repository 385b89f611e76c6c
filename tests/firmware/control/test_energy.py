"""The power model's float and array paths, and its tabulated curves as straight pieces."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from firmware_sim.control.energy import GRAVITY, T200_CURVES, T200_REVERSE_CURVES, PowerModel, max_thrust_kgf, power_lines

THRUSTS = st.floats(min_value=-300.0, max_value=300.0, allow_nan=False)


@pytest.mark.parametrize("tables, sign", [(T200_CURVES, 1.0), (T200_REVERSE_CURVES, -1.0)], ids=["forward", "reverse"])
@pytest.mark.parametrize("curve", sorted(T200_CURVES))
def test_the_table_points_are_hit_and_the_float_path_matches_the_array_path(curve, tables, sign):
    power = PowerModel(curve=curve, thrusters=3, hotel_w=7.0)
    kgf, watts = tables[curve]
    thrust = sign * np.asarray(kgf) * 3 * GRAVITY
    assert np.allclose(power.power_w(thrust), 7.0 + 3 * np.asarray(watts), rtol=1e-12)
    assert [power.power_w(float(u)) for u in thrust] == pytest.approx(list(power.power_w(thrust)), rel=1e-12)


# Blue Robotics' T200 performance data (September 2019), the 12 V and 16 V sheets: (kgf, W) of one thruster
# near the top of each direction, read off the published rows (the tables interpolate between such rows).
PUBLISHED = {
    ("t200_12v", False): (3.714, 202.9), ("t200_12v", True): (2.917, 205.0),
    ("t200_16v", False): (5.245, 382.4), ("t200_16v", True): (4.069, 388.8),
}


@pytest.mark.parametrize("curve, reverse", sorted(PUBLISHED))
def test_each_direction_reaches_the_published_maximum_at_its_power(curve, reverse):
    kgf, watts = PUBLISHED[curve, reverse]
    assert max_thrust_kgf(curve, reverse) == pytest.approx(kgf, abs=0.01)
    u = (-1.0 if reverse else 1.0) * kgf * GRAVITY
    assert PowerModel(curve=curve, thrusters=1, hotel_w=0.0).power_w(u) == pytest.approx(watts, rel=0.01)


@pytest.mark.parametrize("curve", sorted(T200_CURVES))
def test_reverse_thrust_is_weaker_and_costs_more(curve):
    power = PowerModel(curve=curve, hotel_w=0.0)
    assert max_thrust_kgf(curve, True) < max_thrust_kgf(curve, False)
    for u in (5.0, 20.0, 40.0):
        assert power.power_w(-u) > power.power_w(u)


@pytest.mark.parametrize("curve", sorted(T200_CURVES))
@given(thrust_n=THRUSTS)
def test_power_lines_give_the_same_power(curve, thrust_n):
    power = PowerModel(curve=curve)
    knots, slopes, intercepts = power_lines(power, reverse=thrust_n < 0.0)
    i = int(np.searchsorted(knots, abs(thrust_n), side="right")) - 1
    assert power.hotel_w + intercepts[i] + slopes[i] * abs(thrust_n) == pytest.approx(power.power_w(thrust_n), rel=1e-12,
                                                                                        abs=1e-9)


def test_the_power_law_has_no_lines():
    assert power_lines(PowerModel(curve="power_law")) is None
