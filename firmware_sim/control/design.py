"""Closed-form design tools: the energy-optimal cruise thrust and boost, worst cases over the uncertainty
box, the thrust the SMC needs along a plan (Eqs. 44 and 46), so a thruster can be sized, and Table 1's
bounds checked against the mismatch between the firmware's nominal model and the plant it will fly.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.optimize import minimize_scalar

from firmware_sim.estimation.battery import CELL_EMPTY_V
from firmware_sim.control.energy import PowerModel, max_thrust_kgf, plan_energy_j
from firmware_sim.errors import PlanError
from firmware_sim.model import ControllerConfig, PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.control.planner import plan
from firmware_sim.control.trajectory import Trajectory

CURVE_VOLTS = {"t200_12v": 12.0, "t200_16v": 16.0}  # V, the supply of each Blue Robotics T200 table

@dataclass(frozen=True)
class CruiseOptimum:
    """The cruise that minimises energy per metre: thrust U (N), speed v (m/s), energy J/m."""

    thrust_n: float
    speed_mps: float
    energy_per_m_j: float


def cruise_energy_per_m(speed_mps: float, vehicle: VehicleModel, power: PowerModel) -> float:
    """(P(U) + P_hotel) / v at a steady descent, U = N + C v^2 (J per metre)."""
    thrust = vehicle.N + vehicle.C * speed_mps * speed_mps
    return float(power.power_w(thrust)) / speed_mps


def optimal_cruise_thrust(vehicle: VehicleModel, thrust: ThrustConfig, power: PowerModel) -> CruiseOptimum:
    """The energy-optimal U2 within the thrust bounds (a bounded 1-D minimisation of energy per metre)."""
    if not thrust.max_n > vehicle.N:
        raise PlanError(f"thrust max {thrust.max_n:g} N does not exceed the net buoyancy {vehicle.N:g} N")
    v_top = math.sqrt((thrust.max_n - vehicle.N) / vehicle.C)
    res = minimize_scalar(cruise_energy_per_m, bounds=(1e-4 * v_top, v_top), args=(vehicle, power),
                          method="bounded", options={"xatol": 1e-9})
    v = float(res.x)
    return CruiseOptimum(vehicle.N + vehicle.C * v * v, v, float(res.fun))


@dataclass(frozen=True)
class BoostOptimum:
    """The eet-boost that minimises one dive's energy: boost thrust U3 (N), boost fraction, and the
    dive's energy with it and with the plain EET (J), both at the same U2."""

    thrust_n: float
    fraction: float
    energy_j: float
    eet_energy_j: float


def optimal_boost(z0: float, z_target: float, vehicle: VehicleModel, thrust: ThrustConfig, planner: PlannerConfig,
                  power: PowerModel) -> BoostOptimum:
    """The boost thrust in (U2, max] and fraction in [0, 1] of the eet-boost planner that minimise the energy
    of the dive z0 -> z_target at thrust.u2_n: nested bounded 1-D searches (the best fraction for each thrust)."""
    boosted = replace(planner, kind="eet-boost")

    def energy(u3: float, fraction: float) -> float:
        return plan_energy_j(plan(z0, 0.0, z_target, vehicle, thrust,
                                  replace(boosted, boost_n=u3, boost_fraction=fraction)), power)

    def best_fraction(u3: float) -> tuple[float, float]:
        res = minimize_scalar(lambda f: energy(u3, f), bounds=(0.0, 1.0), method="bounded", options={"xatol": 1e-4})
        return float(res.fun), float(res.x)

    eet = plan_energy_j(plan(z0, 0.0, z_target, vehicle, thrust, replace(planner, kind="eet")), power)
    if not thrust.u2_n < thrust.max_n:
        return BoostOptimum(thrust.u2_n, 0.0, eet, eet)
    span = thrust.max_n - thrust.u2_n
    res = minimize_scalar(lambda u3: best_fraction(u3)[0], bounds=(thrust.u2_n + 1e-6 * span, thrust.max_n),
                          method="bounded", options={"xatol": 1e-3})
    u3 = float(res.x)
    e, fraction = best_fraction(u3)
    if e >= eet:
        return BoostOptimum(thrust.u2_n, 0.0, eet, eet)
    return BoostOptimum(u3, fraction, e, eet)


def peak_acceleration(traj: Trajectory) -> float:
    """Largest |z_d''| of a plan (m/s^2); |a| is monotone inside each constant-force segment."""
    moving = [s for s in traj.segments if s.kind != "hold"]
    edges = [float(s.sample(t)[2]) for s in moving for t in (s.t_start, s.t_end)]
    return max((abs(a) for a in edges), default=0.0)


def smc_thrust_envelope(traj: Trajectory, vehicle: VehicleModel, ctrl: ControllerConfig,
                        samples: int = 2000) -> tuple[float, float]:
    """Largest and smallest thrust (N) of Eq. 44 with the full switching gain K of Eq. 46, at zero
    tracking error: U = C^ v|v| + N^ + A^ a_d -/+ K, the bound a thruster must reach along the plan."""
    t = np.linspace(traj.t_start, traj.t_end, samples)
    _, v, a = traj.sample(t)
    gain = vehicle.dC * v * v + vehicle.dA * np.abs(a) + vehicle.dN + vehicle.d + ctrl.eta * (vehicle.A + vehicle.dA)
    u_hat = vehicle.C * v * np.abs(v) + vehicle.N + vehicle.A * a
    return float(np.max(u_hat + gain)), float(np.min(u_hat - gain))


def uncertainty_corners(vehicle: VehicleModel) -> list[VehicleModel]:
    """The vehicles at the corners of the (A, C, N) uncertainty box of Table 1."""
    corners = []
    for sa, sc, sn in itertools.product((-1, 1), repeat=3):
        corners.append(replace(vehicle, A=vehicle.A + sa * vehicle.dA, C=vehicle.C + sc * vehicle.dC,
                               N=vehicle.N + sn * vehicle.dN))
    return corners


def sag_thrust_factor(curve: str, cells: int) -> float:
    """Thrust at the empty battery (cells x 3.3 V) over the thrust at the curve's voltage, at most 1: T ~ V^x
    with x fitted to Blue Robotics' maximum forward thrusts at 12 and 16 V (3.71, 5.25 kgf: x = 1.21);
    1.0 for the power law, which has no voltage."""
    if curve not in CURVE_VOLTS:
        return 1.0
    x = math.log(max_thrust_kgf("t200_16v", False) / max_thrust_kgf("t200_12v", False)) / math.log(16.0 / 12.0)
    return min(1.0, (cells * CELL_EMPTY_V / CURVE_VOLTS[curve]) ** x)


@dataclass(frozen=True)
class PlantMismatch:
    """How far the plant may be from the firmware's nominal model (SI): a, the relative wobble of A and C
    (Eqs. 48-49); buoyancy_change_n, the largest change of N in flight (a payload released); disturbance_n, the
    amplitude of D (Eq. 51); current_n, the steady current's force; wave_force_n, the waves' heave force
    amplitude where the vehicle holds; thrust_factor, the least delivered over commanded thrust (battery sag:
    the firmware's motor output does not compensate the voltage, so the loss reaches the plant; 1 when the
    plant does not model sag)."""

    a: float = 0.0
    buoyancy_change_n: float = 0.0
    disturbance_n: float = 0.0
    current_n: float = 0.0
    wave_force_n: float = 0.0
    thrust_factor: float = 1.0


@dataclass(frozen=True)
class BoundCheck:
    """One of Table 1's bounds (value, unit) against the mismatch it must cover, and where that comes from."""

    bound: str
    value: float
    mismatch: float
    unit: str
    source: str

    @property
    def covered(self) -> bool:
        """The bound is at least the mismatch it must cover (the SMC's sliding condition then holds)."""
        return self.value >= self.mismatch


def bound_checks(vehicle: VehicleModel, mismatch: PlantMismatch, peak_thrust_n: float) -> list[BoundCheck]:
    """Table 1's dA, dC, dN and d against the mismatch: |A - A^| <= a A, |C - C^| <= a C, |N - N^| up to the
    buoyancy change, |D| up to the gusts plus the steady current, the waves' heave force and the thrust lost
    to battery sag at the peak SMC thrust, (1 - thrust_factor) |U|max, force errors the SMC meets as part of D."""
    sag_n = (1.0 - mismatch.thrust_factor) * peak_thrust_n
    sag = (f"thrust lost at the empty battery {sag_n:.2f} N ({1 - mismatch.thrust_factor:.0%} of |U|max "
           f"{peak_thrust_n:.1f} N, not compensated by the motor output)" if mismatch.thrust_factor < 1.0
           else "no battery sag (ideal thrusters or no voltage in the curve)")
    return [
        BoundCheck("dA", vehicle.dA, mismatch.a * vehicle.A, "kg", f"uncertainty.a {mismatch.a:g} x A (Eq. 48)"),
        BoundCheck("dC", vehicle.dC, mismatch.a * vehicle.C, "kg/m", f"uncertainty.a {mismatch.a:g} x C (Eq. 49)"),
        BoundCheck("dN", vehicle.dN, mismatch.buoyancy_change_n, "N",
                   "payload.weight released by a mission (a SIM_BUOYANCY set in flight: |SIM_BUOYANCY - vehicle.N|)"),
        BoundCheck("d", vehicle.d, mismatch.disturbance_n + abs(mismatch.current_n) + mismatch.wave_force_n + sag_n,
                   "N", f"gusts {mismatch.disturbance_n:g} N (uncertainty.disturbance, Eq. 51) + current "
                   f"{abs(mismatch.current_n):g} N (environment.current_n) + waves {mismatch.wave_force_n:.2f} N "
                   f"(significant heave force where it holds) + {sag}"),
    ]


def design_report(z0: float, z_target: float, vehicle: VehicleModel, thrust: ThrustConfig,
                  ctrl: ControllerConfig, planner: PlannerConfig, power: PowerModel,
                  mismatch: PlantMismatch = PlantMismatch()) -> dict:
    """What a designer sizes a vehicle with (SI units): optimal U2, the optimal boost for this dive at that
    U2 (eet-boost), worst cases, SMC thrust envelope, and Table 1's bounds against the plant's mismatch."""
    nominal = plan(z0, 0.0, z_target, vehicle, thrust, planner)
    best = optimal_cruise_thrust(vehicle, thrust, power)
    boost = optimal_boost(z0, z_target, vehicle, replace(thrust, u2_n=best.thrust_n), planner, power)
    worst_time, worst_accel = nominal.duration, peak_acceleration(nominal)
    for corner in uncertainty_corners(vehicle):
        traj = plan(z0, 0.0, z_target, corner, thrust, planner)
        worst_time = max(worst_time, traj.duration)
        worst_accel = max(worst_accel, peak_acceleration(traj))
    u_max, u_min = smc_thrust_envelope(nominal, vehicle, ctrl)
    return {
        "target_m": z_target,
        "optimal_U2_n": best.thrust_n,
        "optimal_cruise_speed_mps": best.speed_mps,
        "optimal_energy_per_m_j": best.energy_per_m_j,
        "optimal_boost_thrust_n": boost.thrust_n,
        "optimal_boost_fraction": boost.fraction,
        "optimal_boost_energy_j": boost.energy_j,
        "optimal_u2_eet_energy_j": boost.eet_energy_j,
        "configured_U2_n": thrust.u2_n,
        "configured_energy_per_m_j": cruise_energy_per_m(math.sqrt((thrust.u2_n - vehicle.N) / vehicle.C),
                                                         vehicle, power),
        "nominal_arrival_s": nominal.duration,
        "worst_case_arrival_s": worst_time,
        "nominal_peak_accel_mps2": peak_acceleration(nominal),
        "worst_case_peak_accel_mps2": worst_accel,
        "smc_thrust_max_n": u_max,
        "smc_thrust_min_n": u_min,
        "within_thrust_bounds": thrust.min_n <= u_min and u_max <= thrust.max_n,
        "bound_checks": [{**asdict(c), "covered": c.covered}
                         for c in bound_checks(vehicle, mismatch, max(abs(u_max), abs(u_min)))],
    }
