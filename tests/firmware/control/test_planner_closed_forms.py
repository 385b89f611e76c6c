"""Each closed-form segment agrees with a numerical integration (scipy solve_ivp) of Eq. 7 under its thrust."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from firmware_sim.control.planner import plan

CASES = [
    (0.0, 0.0, 12.0),  # Plan I descent
    (0.0, 0.0, 2.0),  # Plan II descent
    (20.0, 0.0, 3.0),  # ascent, floating up on the net buoyancy
    (5.0, 0.6, 4.0),  # moving down past the goal: stop, then come back up
    (3.0, 0.9, 3.2),  # too fast to stop by coasting: brake
    (10.0, -0.4, 12.0),  # moving up, goal below
]


@pytest.mark.parametrize("z0,v0,ze", CASES)
def test_segments_match_numerical_integration(config, z0, v0, ze):
    vehicle = config.vehicle()
    traj = plan(z0, v0, ze, vehicle, config.thrust(), config.planner())
    for seg in traj.segments[:-1]:
        def rhs(_t, y, u=seg.thrust_n):
            return [y[1], (u - vehicle.C * y[1] * abs(y[1]) - vehicle.N) / vehicle.A]

        t_eval = np.linspace(seg.t_start, seg.t_end, 50)
        sol = solve_ivp(rhs, (seg.t_start, seg.t_end), [seg.z_start, seg.v_start], t_eval=t_eval,
                        method="DOP853", rtol=1e-12, atol=1e-12)
        z, v, _ = seg.sample(t_eval)
        np.testing.assert_allclose(z, sol.y[0], atol=1e-6)
        np.testing.assert_allclose(v, sol.y[1], atol=1e-6)
    z_end, v_end, _ = traj.sample(traj.t_end)
    assert z_end == pytest.approx(ze, abs=1e-9)
    assert v_end == pytest.approx(0.0, abs=1e-9)
