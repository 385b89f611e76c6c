"""The power model's float and array paths, and its tabulated curves as straight pieces."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from firmware_sim.energy import GRAVITY, T200_CURVES, PowerModel, power_lines

THRUSTS = st.floats(min_value=-300.0, max_value=300.0, allow_nan=False)


@pytest.mark.parametrize("curve", sorted(T200_CURVES))
def test_the_table_points_are_hit_and_the_float_path_matches_the_array_path(curve):
    power = PowerModel(curve=curve, thrusters=3, hotel_w=7.0)
    kgf, watts = T200_CURVES[curve]
    thrust = np.asarray(kgf) * 3 * GRAVITY
    assert np.allclose(power.power_w(thrust), 7.0 + 3 * np.asarray(watts), rtol=1e-12)
    assert [power.power_w(float(u)) for u in thrust] == pytest.approx(list(power.power_w(thrust)), rel=1e-12)


@pytest.mark.parametrize("curve", sorted(T200_CURVES))
@given(thrust_n=THRUSTS)
def test_power_lines_give_the_same_power(curve, thrust_n):
    power = PowerModel(curve=curve)
    knots, slopes, intercepts = power_lines(power)
    i = int(np.searchsorted(knots, abs(thrust_n), side="right")) - 1
    assert power.hotel_w + intercepts[i] + slopes[i] * abs(thrust_n) == pytest.approx(power.power_w(thrust_n), rel=1e-12,
                                                                                        abs=1e-9)
    assert power.power_w(thrust_n) == power.power_w(-thrust_n)


def test_the_power_law_has_no_lines():
    assert power_lines(PowerModel(curve="power_law")) is None
