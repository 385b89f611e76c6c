"""The SMC's integral surface (controller.integral, SMC_INTEGRAL): its closed form under a step of constant
force, its anti-windup clamp, its resets, and the offline simulation flying it."""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.control.energy import PowerModel
from firmware_sim.control.planner import plan
from firmware_sim.control.smc import smc_design, smc_integrate, smc_law
from firmware_sim.model import ControllerConfig, PlannerConfig, ThrustConfig, VehicleModel
from tests.support.fault_rig import FaultRig
from uvsitl.offline.simulate import simulate
from uvsitl.world.plant import PlantParams, rk4_step

VEHICLE, THRUST = VehicleModel(), ThrustConfig()
LAM, PHI = 5.0, 0.1
K0 = VEHICLE.dN + VEHICLE.d + 0.001 * (VEHICLE.A + VEHICLE.dA)  # Eq. 46 at rest: 5.107 N
TAU_S = VEHICLE.A * PHI / K0                                       # A s' = D - K0 s / phi: 1.74 s


def hold_under(force_n: float, integral: bool, seconds: float, dt: float = 0.0025) -> tuple[list, list]:
    """Hold 3 m from rest on the model plant plus a steady force_n (N, + down) applied from t = 0: the depth
    errors (m) and s (m/s) once a second."""
    design = smc_design(VEHICLE, ControllerConfig(integral=integral), THRUST)
    plant = PlantParams.nominal(VEHICLE, current_n=force_n).row
    z, v, ie, errors, surfaces = 3.0, 0.0, 0.0, [], []
    per_s = round(1.0 / dt)
    for k in range(round(seconds / dt) + 1):
        ie = smc_integrate(ie, z - 3.0, dt if k else 0.0, design)
        assert abs(LAM * LAM * ie) <= PHI * (1 + 1e-12)              # the anti-windup clamp
        u, s, _ = smc_law(z, v, 3.0, 0.0, 0.0, ie, design)
        if k % per_s == 0:
            errors.append(z - 3.0)
            surfaces.append(s)
        z, v = rk4_step(k * dt, z, v, u, dt, plant)
    return errors, surfaces


def test_a_step_of_constant_force_leaves_no_steady_error_with_the_integral_surface():
    """Inside the boundary layer, with C^ = C, A s' = D - K s / phi: s settles at phi D / K0 in either form.
    Eq. 38's s = e' + lambda e then holds e = phi D / (K0 lambda); the integral surface's s = lambda^2 int(e)
    at rest, so e -> 0 (the double pole at -lambda follows the slow pole of time constant TAU_S)."""
    d = 4.5
    plain_e, plain_s = hold_under(d, False, 30.0)
    integral_e, integral_s = hold_under(d, True, 30.0)
    assert plain_s[-1] == pytest.approx(PHI * d / K0, rel=1e-4)
    assert integral_s[-1] == pytest.approx(PHI * d / K0, rel=1e-4)
    assert plain_e[-1] == pytest.approx(PHI * d / (K0 * LAM), rel=1e-4)       # 17.6 mm
    assert abs(integral_e[-1]) < 1e-5
    assert abs(integral_e[math.ceil(5 * TAU_S)]) < 1e-3                      # below 1 mm within 5 TAU_S (8.7 s)


def test_beyond_the_design_the_integral_stops_at_its_clamp():
    design = smc_design(VEHICLE, ControllerConfig(integral=True), THRUST)
    assert smc_integrate(0.0, 1.0, 10.0, design) == PHI / LAM ** 2
    assert smc_integrate(0.0, -1.0, 10.0, design) == -PHI / LAM ** 2
    assert smc_integrate(0.3, 1.0, 10.0, smc_design(VEHICLE, ControllerConfig(), THRUST)) == 0.0  # off: none


def test_off_the_law_is_the_papers_whatever_the_integral():
    paper = smc_design(VEHICLE, ControllerConfig(), THRUST)
    assert smc_law(2.0, 0.4, 2.1, 0.5, 0.1, 0.0, paper) == smc_law(2.0, 0.4, 2.1, 0.5, 0.1, 7.0, paper)


def test_the_offline_simulation_flies_the_integral_surface():
    traj = plan(0.0, 0.0, 3.0, VEHICLE, THRUST, PlannerConfig())
    plant = PlantParams.nominal(VEHICLE, current_n=4.5)
    runs = {integral: simulate(traj, VEHICLE, ControllerConfig(integral=integral), THRUST, PowerModel(), plant,
                               0.002, traj.duration + 30.0) for integral in (False, True)}
    assert runs[False].z[-1] - 3.0 == pytest.approx(PHI * 4.5 / (K0 * LAM), rel=1e-3)
    assert abs(runs[True].z[-1] - 3.0) < 1e-5


def dived_with_integral() -> FaultRig:
    rig = FaultRig(autopilot_hz=100, physics_steps=10)
    assert rig.set_param("SMC_INTEGRAL", 1)[-1].param_value == 1
    rig.arm()
    rig.set_mode("GUIDED")
    rig.goal_global(2.0)
    rig.set_param("SIM_BUOYANCY", rig.config.vehicle.N - 4.0)  # 4 N heavier than the SMC's N^
    rig.run(rig.events_of("plan")[-1]["arrival_s"] - rig.t + 5.0)
    assert rig.ap.smc_integral[0] > 0.0
    return rig


@pytest.mark.parametrize("what", ["new plan", "mode change", "disarm"])
def test_the_integral_restarts_on_a_new_plan_a_mode_change_and_disarm(what):
    rig = dived_with_integral()
    if what == "new plan":
        rig.goal_global(3.0)
    elif what == "mode change":
        assert rig.set_mode("ALT_HOLD") == mavlink2.MAV_RESULT_ACCEPTED
    else:
        rig.ack(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert rig.ap.smc_integral[0] == 0.0 and math.isnan(rig.ap.smc_integral[1])
