"""The SMC beyond its design bounds (Eqs. 44-47), quantified against closed forms, not magic numbers.

At rest (v = v_d = a_d = 0) Eq. 46's gain is K0 = dN + d + eta (A + dA). With the plant equal to the model:
- a steady force D with |D| <= K0 is held inside the boundary layer: s = phi D / K0, depth error s / lambda
  (a slow gust stays within that static bound);
- a force D > K0 (e.g. a current of 2 d) leaves it (|s| > phi): the vehicle drifts at the v* solving
  lambda (A + dA) v + dC v^2 = D - K0, so the depth error grows without bound (no integral action);
- a thrust factor f (SIM_ENGINE_*) is a force N (1/f - 1) to hold against: held while it is below K0, i.e.
  f >= N / (N + K0); below that the vehicle floats up.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.fault_rig import FaultRig


def hold_gain_n(p: dict) -> float:
    """K0 (N): Eq. 46 at rest."""
    return p["VEH_DN"] + p["VEH_D"] + p["SMC_ETA"] * (p["VEH_A"] + p["VEH_DA"])


def at_depth(depth_m: float = 5.0) -> FaultRig:
    rig = FaultRig(autopilot_hz=200, physics_steps=5)
    rig.arm()
    rig.set_mode("GUIDED")
    rig.goal_global(depth_m)
    rig.run(rig.events_of("plan")[-1]["arrival_s"] - rig.t + 3.0)
    rig.clear()
    return rig


def beyond_design(rig: FaultRig) -> list[str]:
    return [t for t in rig.texts() if t.startswith("SMC beyond design")]


def test_a_current_within_the_gain_is_held_in_the_boundary_layer_with_the_predicted_offset():
    rig = at_depth(5.0)
    p = rig.ap.param_values()
    current = p["VEH_D"]                          # exactly the designed bound d
    rig.set_param("SIM_CUR_N", current)
    rig.run(15.0)                                 # ~8 time constants phi A / K0 of the boundary layer
    s_expected = p["SMC_PHI"] * current / hold_gain_n(p)
    assert s_expected < p["SMC_PHI"]
    assert rig.ap.snapshot()["s_mps"] == pytest.approx(s_expected, rel=0.01)
    assert rig.z - 5.0 == pytest.approx(s_expected / p["SMC_LAMBDA"], rel=0.01)
    assert beyond_design(rig) == []


def test_a_gust_within_the_gain_keeps_the_error_within_its_static_bound():
    """A slow sinusoidal gust of amplitude d: the error follows it, never beyond phi d / (lambda K0)."""
    rig = at_depth(5.0)
    p = rig.ap.param_values()
    rig.set_param("SIM_CUR_GUST_N", p["VEH_D"])
    rig.set_param("SIM_CUR_GUST_T", 20.0)
    rig.run(40.0)
    bound = p["SMC_PHI"] * p["VEH_D"] / (p["SMC_LAMBDA"] * hold_gain_n(p))
    error = np.array(rig.trace[-4000:])[:, 1] - 5.0                 # the last 20 s: one gust period
    assert np.abs(error).max() <= bound
    assert error.max() > 0.5 * bound and error.min() < -0.5 * bound
    assert beyond_design(rig) == []


def test_a_current_of_twice_d_leaves_the_boundary_layer_and_drifts_at_the_predicted_rate():
    rig = at_depth(5.0)
    p = rig.ap.param_values()
    current = 2.0 * p["VEH_D"]
    excess = current - hold_gain_n(p)
    assert excess > 0.0
    rig.set_param("SIM_CUR_N", current)
    rig.run(20.0)
    lam, a, da, dc = p["SMC_LAMBDA"], p["VEH_A"], p["VEH_DA"], p["VEH_DC"]
    b = lam * (a + da)
    v_star = (-b + math.sqrt(b * b + 4.0 * dc * excess)) / (2.0 * dc)
    t, z, v = np.array(rig.trace[-1000:])[:, :3].T           # the last 5 s
    assert v.mean() == pytest.approx(v_star, rel=0.01)
    assert z[-1] - z[0] == pytest.approx(v_star * (t[-1] - t[0]), rel=0.02)   # the error keeps growing
    assert rig.z - 5.0 > 5.0 * p["SMC_PHI"] / lam            # well beyond the designed phi / lambda
    assert beyond_design(rig)
    s_values = [m.value for m in rig.received("NAMED_VALUE_FLOAT") if m.name == "SMC_S"]
    assert s_values and s_values[-1] > p["SMC_PHI"]
    nav = rig.received("NAV_CONTROLLER_OUTPUT")[-1]
    assert nav.alt_error == pytest.approx(rig.ap.snapshot()["depth_m"] - 5.0, abs=0.01)


def test_one_thruster_at_30_percent_arrives_late_reports_it_and_holds_with_the_predicted_offset():
    rig = FaultRig(autopilot_hz=200, physics_steps=5)
    rig.set_param("SIM_ENGINE_FAIL", 1)
    rig.set_param("SIM_ENGINE_MUL", 0.3)
    factor = rig.faults.settings.thrust_factor
    assert factor == pytest.approx((1 + 0.3) / 2)
    rig.arm()
    rig.set_mode("GUIDED")
    rig.goal_global(12.0)
    planned = rig.events_of("plan")[-1]["arrival_s"]
    rig.run(planned + 30.0)
    arrivals = rig.events_of("arrival")
    assert len(arrivals) == 1 and arrivals[0]["time_s"] > planned + 1.0
    assert beyond_design(rig)
    p = rig.ap.param_values()
    assert max(u for _, _, _, u in rig.trace) < p["THR_MAX"]     # the gain K, not the thrust bound, limits it
    offset = -p["SMC_PHI"] * p["VEH_N"] * (1.0 / factor - 1.0) / (p["SMC_LAMBDA"] * hold_gain_n(p))
    assert rig.z - 12.0 == pytest.approx(offset, rel=0.02)


def test_both_thrusters_at_30_percent_saturate_the_thrust_and_cannot_hold_against_buoyancy():
    rig = FaultRig(autopilot_hz=200, physics_steps=5)
    bits = (1 << rig.config.power.thrusters) - 1
    rig.set_param("SIM_ENGINE_FAIL", bits)
    rig.set_param("SIM_ENGINE_MUL", 0.3)
    p = rig.ap.param_values()
    factor = rig.faults.settings.thrust_factor
    assert factor == pytest.approx(0.3)
    assert factor * (p["VEH_N"] + hold_gain_n(p)) < p["VEH_N"]     # below the hold criterion
    rig.arm()
    rig.set_mode("GUIDED")
    rig.goal_global(12.0)
    planned = rig.events_of("plan")[-1]["arrival_s"]
    rig.run(planned + 30.0)
    saturated = [m for m in rig.received("STATUSTEXT") if m.text.startswith("Thrust saturated")]
    # uvsitl's own controller's news, which ArduSub has no text for: DEBUG, and the event with its figures
    assert saturated and saturated[0].severity == mavlink2.MAV_SEVERITY_DEBUG
    assert [e for e in rig.events if e["text"].startswith("Thrust saturated") and e["thrust_n"] >= p["THR_MAX"] * 0.3]
    assert rig.events_of("arrival") == []
    z = np.array(rig.trace)[:, 1]
    assert z.max() < 12.0 and rig.z < z.max() and rig.v < 0.0     # it floats up, short of the goal


def test_a_nominal_dive_warns_of_nothing():
    rig = FaultRig(autopilot_hz=200, physics_steps=5)
    rig.arm()
    rig.set_mode("GUIDED")
    rig.goal_global(12.0)
    rig.run(rig.events_of("plan")[-1]["arrival_s"] + 10.0)
    assert rig.events_of("arrival")
    assert not [t for t in rig.texts() if t.startswith(("SMC beyond design", "Thrust saturated"))]
