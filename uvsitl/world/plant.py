"""The depth plant: A z'' + C z'|z'| + N = U + D (Eq. 7 / 37) with the uncertainty of Eqs. 48-51.

The plant has its own true parameters; it never sees the controller's estimates. Its numerics are
compiled kernels (firmware_sim.jit) on plain floats, which read a plant as its ``row`` (PLANT, then any wave
components, a uvsitl.world.waves.WAVE row each), so one implementation serves the SITL loop, simulate()
and the Monte-Carlo engine; their sines are uvsitl.world.sine's, so a loop over vehicles vectorises. The sea surface
bounds the plant above, a floating vehicle stops at z = 0, and the seafloor at bottom_m below, where it rests.
The thrusters are ideal (the commanded thrust, clipped to the limits) unless the row's propulsion
(uvsitl.world.propulsion) has thrusters; then integrate carries their state and the battery's in a small array
(PLANT_STATE) from step to step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from firmware_sim.jit import kernel
from firmware_sim.layout import layout
from firmware_sim.model import VehicleModel
from uvsitl.world.propulsion import PLANT_STATE, PROPULSION, Propulsion, propulsion_step, start_state
from uvsitl.world.sine import sine
from uvsitl.world.waves import WAVE, heave_water


@dataclass(frozen=True)
class PlantParams:
    """True plant coefficients and the time-varying uncertainty.

    A (kg), C (kg/m), N (N) are the nominal values; the plant uses A (1 + a sin(2|z'| t + wobble_phase)) and
    C (1 + a_c sin(2|z'| t + wobble_phase)) (Eqs. 48-49, one sine; a_c None means a_c = a), N unchanged
    (Eq. 50), and the disturbance D = disturbance_n sin(omega t + phase) (Eq. 51) plus a steady current_n
    (N, positive down). The thrusters apply the commanded thrust clipped to [thrust_min_n, thrust_max_n]
    (N; unlimited by default), or, with propulsion.thrusters, what the T200s give (uvsitl.world.propulsion). The
    seafloor is at bottom_m (m; none by default); waves are uvsitl.world.waves.WAVE rows (calm: none). The kernels
    read it as its row: the number fields and the propulsion's (PLANT), then the waves'.
    """

    A: float = 89.0
    C: float = 52.0
    N: float = 6.0
    a: float = 0.0
    disturbance_n: float = 0.0
    omega: float = 2.0
    phase: float = math.pi
    current_n: float = 0.0
    a_c: float | None = None
    wobble_phase: float = 0.0
    thrust_min_n: float = -math.inf
    thrust_max_n: float = math.inf
    bottom_m: float = math.inf
    propulsion: Propulsion = Propulsion()
    waves: np.ndarray = field(default_factory=lambda: np.empty((0, WAVE.size)), compare=False)
    row: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        fixed = PLANT.pack(self, a_c=self.a if self.a_c is None else self.a_c)
        object.__setattr__(self, "row", np.concatenate((fixed, np.ravel(self.waves))))

    def start_state(self) -> np.ndarray:
        """A fresh state array for integrate (PLANT_STATE): thrusters stopped, battery at its start."""
        return start_state(self.propulsion)

    @classmethod
    def nominal(cls, vehicle: VehicleModel, **kw: Any) -> PlantParams:
        """A plant equal to the controller's estimates, with optional uncertainty keywords."""
        return cls(A=vehicle.A, C=vehicle.C, N=vehicle.N, **kw)

    @classmethod
    def from_row(cls, row: np.ndarray) -> PlantParams:
        """The plant whose row is row (PLANT, then its wave components)."""
        return PLANT.unpack(row[:WAVES], waves=np.reshape(row[WAVES:], (-1, WAVE.size)))


PLANT = layout(PlantParams)
WAVES = PLANT.size  # where a plant row's wave components start


def with_current(row: np.ndarray, extra_n: float) -> np.ndarray:
    """A copy of a plant row with extra_n (N, + down) added to its current: a force on the hull that is not
    the thrusters' (the SITL's SIM_CUR_* current), so the thrust limits do not clip it."""
    out = row.copy()
    out[PLANT.current_n] += extra_n
    return out


@kernel
def held_force(t: float, thrust_n: float, p: np.ndarray) -> float:
    """U + D(t) + current - N (N) at time t (s) for the commanded thrust_n (N): the forces other than drag.

    U is thrust_n clipped to the thrusters' limits; D is Eq. 51, its sine skipped when its amplitude is zero
    (the same result, bit for bit).
    """
    low, high = p[PLANT.thrust_min_n], p[PLANT.thrust_max_n]
    amplitude, omega, phase = p[PLANT.disturbance_n], p[PLANT.omega], p[PLANT.phase]
    u = low if thrust_n < low else high if thrust_n > high else thrust_n
    force = u + p[PLANT.current_n] - p[PLANT.N]
    if amplitude != 0.0:
        force += amplitude * sine(omega * t + phase)
    return force


@kernel
def accel_under(t: float, v: float, force_n: float, p: np.ndarray) -> float:
    """z'' (m/s^2) at time t (s) and velocity v (m/s) under held_force force_n (N): Eq. 37 with Eqs. 48-49.

    The wobble's sine is skipped when both amplitudes are zero (the same result, bit for bit).
    """
    mass, drag, amp, amp_c, phase = p[PLANT.A], p[PLANT.C], p[PLANT.a], p[PLANT.a_c], p[PLANT.wobble_phase]
    if amp != 0.0 or amp_c != 0.0:
        wobble = sine(2.0 * abs(v) * t + phase)
        mass, drag = mass * (1.0 + amp * wobble), drag * (1.0 + amp_c * wobble)
    return (force_n - drag * v * abs(v)) / mass


@kernel
def acceleration(t: float, z: float, v: float, thrust_n: float, p: np.ndarray) -> float:
    """z'' (m/s^2) at time t (s) from Eq. 37 with quadratic drag, the Eqs. 48-51 variations and the waves at
    depth z (m), p a plant row."""
    if p.size == WAVES:
        return accel_under(t, v, held_force(t, thrust_n, p), p)
    w, a_w = heave_water(t, z, p, WAVES)
    return accel_under(t, v - w, held_force(t, thrust_n, p) + p[PLANT.A] * a_w, p)


@kernel
def rk4_in_water(t: float, z: float, v: float, thrust_n: float, dt: float, p: np.ndarray, w: float,
                 inertia_n: float) -> tuple[float, float]:
    """rk4_step in water moving down at w (m/s) that pushes the hull with inertia_n (N), both held over the step:
    Morison's inertia on top of the forces, the drag on the velocity relative to the water (uvsitl.world.waves).

    Stages 2 and 3 share the time t + dt/2, so they share its held_force.
    """
    h = 0.5 * dt
    f_mid = held_force(t + h, thrust_n, p) + inertia_n
    a1 = accel_under(t, v - w, held_force(t, thrust_n, p) + inertia_n, p)
    v2 = v + h * a1
    a2 = accel_under(t + h, v2 - w, f_mid, p)
    v3 = v + h * a2
    a3 = accel_under(t + h, v3 - w, f_mid, p)
    v4 = v + dt * a3
    a4 = accel_under(t + dt, v4 - w, held_force(t + dt, thrust_n, p) + inertia_n, p)
    return z + dt * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0, v + dt * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0


@kernel
def rk4_step(t: float, z: float, v: float, thrust_n: float, dt: float, p: np.ndarray) -> tuple[float, float]:
    """Depth z (m) and velocity v (m/s) after one classic RK4 step of dt (s) from time t (s), thrust held.

    The waves' water moves as it does at the step's middle and depth z, held over the step as the thrust is
    (their periods are seconds, a step a millisecond); calm, the water's terms are constant zeros the compiler
    folds away, so the calm plant's numbers and speed are those it had before waves.
    """
    if p.size == WAVES:
        return rk4_in_water(t, z, v, thrust_n, dt, p, 0.0, 0.0)
    w, a_w = heave_water(t + 0.5 * dt, z, p, WAVES)
    return rk4_in_water(t, z, v, thrust_n, dt, p, w, p[PLANT.A] * a_w)


@kernel
def surface_step(t: float, z: float, v: float, thrust_n: float, dt: float, p: np.ndarray) -> tuple[float, float]:
    """rk4_step, then the sea surface and the seafloor: a vehicle above z = 0 is put back there, no longer
    rising; one below bottom_m is put back on the floor, no longer sinking (contact, no penetration)."""
    bottom = p[PLANT.bottom_m]
    z, v = rk4_step(t, z, v, thrust_n, dt, p)
    if z < 0.0:
        return 0.0, max(v, 0.0)
    if z > bottom:
        return bottom, min(v, 0.0)
    return z, v


@kernel
def surface_acceleration(t: float, z: float, v: float, thrust_n: float, p: np.ndarray) -> float:
    """acceleration, but 0 for a vehicle at the surface pushed up or on the floor pushed down."""
    bottom = p[PLANT.bottom_m]
    a = acceleration(t, z, v, thrust_n, p)
    return 0.0 if z <= 0.0 and a < 0.0 or z >= bottom and a > 0.0 else a


@kernel
def integrate(t: float, z: float, v: float, thrust_n: float, dt: float, steps: int, p: np.ndarray,
              x: np.ndarray) -> tuple[float, float, float]:
    """(z, v, z'') after `steps` surface_steps of dt (s) from time t (s) under a constant commanded thrust (the
    SITL's zero-order hold between two autopilot ticks). With thrusters in the row, each step gets what they
    give (uvsitl.world.propulsion.propulsion_step), advancing the state x (PLANT_STATE) in place; ideal, x is not
    read."""
    u = thrust_n
    thrusters = p[PLANT.propulsion + PROPULSION.thrusters] > 0.0
    for i in range(steps):
        if thrusters:
            u = propulsion_step(thrust_n, dt, x, p[PLANT.propulsion:WAVES])
        z, v = surface_step(t + i * dt, z, v, u, dt, p)
    if thrusters:
        u = p[PLANT.propulsion + PROPULSION.thrusters] * x[PLANT_STATE.thrust_each_n]
    return z, v, surface_acceleration(t + steps * dt, z, v, u, p)
