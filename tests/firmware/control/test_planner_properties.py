"""Properties over random feasible vehicles, starts, velocities and targets (hypothesis)."""

import math
from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from firmware_sim.control.planner import plan
from firmware_sim.control.smc import smc_step
from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from uvsitl.world.plant import PlantParams, rk4_step

vehicles = st.builds(
    VehicleModel,
    A=st.floats(20.0, 300.0),
    C=st.floats(5.0, 200.0),
    N=st.floats(0.5, 30.0),
    dA=st.just(0.0), dC=st.just(0.0), dN=st.just(0.0), d=st.floats(0.0, 5.0),
)


@st.composite
def dives(draw):
    v = draw(vehicles)
    u2 = v.N + draw(st.floats(1.0, 80.0))
    thrust = ThrustConfig(0.0, u2, -150.0, 150.0)
    cfg = PlannerConfig(kind=draw(st.sampled_from(["eet", "time-optimal"])), continuous=draw(st.booleans()),
                        max_depth_m=100.0)
    z0 = draw(st.floats(0.0, 100.0))
    v0 = draw(st.floats(-1.0, 1.0))
    ze = draw(st.floats(0.0, 100.0))
    return v, thrust, cfg, z0, v0, ze


@settings(max_examples=300, deadline=None)
@given(dives())
def test_reference_is_continuous_bounded_and_ends_at_rest(d):
    vehicle, thrust, cfg, z0, v0, ze = d
    traj = plan(z0, v0, ze, vehicle, thrust, cfg)
    z_end, v_end, a_end = traj.sample(traj.t_end)
    assert math.isclose(z_end, ze, abs_tol=1e-7)
    assert abs(v_end) < 1e-7 and a_end == 0.0
    z_start, v_start, _ = traj.sample(traj.t_start)
    assert math.isclose(z_start, z0, abs_tol=1e-9) and math.isclose(v_start, v0, abs_tol=1e-9)
    for prev, nxt in zip(traj.segments, traj.segments[1:]):
        assert math.isclose(prev.z_end, nxt.z_start, abs_tol=1e-7), (prev, nxt)
        assert nxt.t_start == prev.t_end
    for seg in traj.segments[:-1]:
        z_seg, v_seg, _ = seg.sample(seg.t_end)
        assert math.isclose(float(z_seg), seg.z_end, abs_tol=1e-7), seg
        assert math.isclose(float(v_seg), seg.v_end, abs_tol=1e-6), seg
    for seg in traj.segments:
        assert thrust.min_n - 1e-9 <= seg.thrust_n <= thrust.max_n + 1e-9
        assert seg.t_end >= seg.t_start
    t = np.linspace(traj.t_start, traj.t_end, 400)
    z, _, _ = traj.sample(t)
    assert np.all(np.isfinite(z))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(dives(), st.floats(0.3, 30.0), st.floats(5.0, 60.0), st.floats(5.0, 100.0))
def test_closed_loop_arrives(d, distance, drive_n, drag):
    """Plan and fly with the SMC on a nominal plant: at rest at the goal soon after the planned arrival.

    Dives are kept to 30 m at a cruise speed of at least 0.2 m/s so each example stays short.
    """
    from firmware_sim.model import ControllerConfig

    vehicle, thrust, cfg, z0, v0, _ = d
    vehicle = replace(vehicle, C=drag)
    thrust = replace(thrust, u2_n=vehicle.N + drive_n)
    ze = min(z0 + distance, 100.0) if z0 < 50.0 else max(z0 - distance, 0.0)
    traj = plan(z0, v0, ze, vehicle, thrust, replace(cfg, kind="eet"))
    ctrl = ControllerConfig()
    plant = PlantParams.nominal(vehicle)
    dt = 0.004
    z, v = z0, v0
    n = int((traj.duration + 5.0) / dt)
    t_grid = traj.t_start + dt * np.arange(n)
    zd, vd, ad = traj.sample(t_grid)
    for k in range(n):
        u = float(smc_step(z, v, zd[k], vd[k], ad[k], vehicle, ctrl, thrust).thrust_n)
        z, v = rk4_step(t_grid[k], z, v, u, dt, plant.row)
    assert abs(z - ze) < 0.02
    assert abs(v) < 0.02
