"""The closed loop reproduces the paper's tracking figures (docs/paper.md, Figures reproduced)."""

import pytest

from uvsitl.offline.simulate import simulate_dive

# The paper's figures, and half a unit of their last printed digit as the rounding allowance.
NOMINAL_PLAN_I = {"accel_mps2": (24.3e-3, 0.05e-3), "velocity_mps": (3.5e-3, 0.05e-3), "depth_m": (0.58e-3, 0.005e-3)}


def test_nominal_plan_one_tracks_no_worse_than_the_paper(config):
    summary = simulate_dive(config, 12.0).summary(0.02)
    for key, (paper, rounding) in NOMINAL_PLAN_I.items():
        assert summary["max_abs_error"][key] <= paper + rounding, key
    # the velocity error is the reference's (1 - xi) v_m step at t1 (docs/paper.md, Errata)
    assert summary["max_abs_error"]["velocity_mps"] == pytest.approx(0.004 * 0.877, rel=0.01)
    assert summary["final_depth_m"] == pytest.approx(12.0, abs=1e-4)


def test_nominal_hold_force_balances_buoyancy(config):
    result = simulate_dive(config, 12.0)
    holding = result.thrust[result.t > result.trajectory.t_end + 2.0]
    assert holding.mean() == pytest.approx(6.0, abs=0.05)


def paper_uncertain(config, a):
    return config.with_overrides([f"uncertainty.a={a}", "uncertainty.disturbance=5.0"])


def test_plan_one_with_75_percent_uncertainty(config):
    s = simulate_dive(paper_uncertain(config, 0.75), 12.0).summary(0.02)
    assert s["thrust_max_n"] == pytest.approx(74.55, rel=0.02)
    assert s["max_abs_error"]["depth_m"] == pytest.approx(38.6e-3, rel=0.15)
    assert s["max_abs_error"]["velocity_mps"] == pytest.approx(89.1e-3, rel=0.15)
    assert s["max_abs_error"]["accel_mps2"] == pytest.approx(1.287, rel=0.15)


def test_plan_two_with_75_percent_uncertainty(config):
    s = simulate_dive(paper_uncertain(config, 0.75), 2.0).summary(0.02)
    assert s["thrust_max_n"] == pytest.approx(73.15, rel=0.02)
    assert s["thrust_min_n"] == pytest.approx(-9.68, rel=0.02)
    assert s["max_abs_error"]["depth_m"] == pytest.approx(36.4e-3, rel=0.15)


def test_sign_switching_chatters_more_than_sat(config):
    """Fig. 4(a) against 4(b): sgn(s) makes the thrust chatter, sat(s/phi) does not."""
    import numpy as np

    sat = simulate_dive(config, 2.0)
    sign = simulate_dive(config.with_overrides(["controller.switch=sign"]), 2.0)
    assert np.abs(np.diff(sign.thrust)).sum() > 10 * np.abs(np.diff(sat.thrust)).sum()
