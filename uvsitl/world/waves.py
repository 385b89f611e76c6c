"""Surface waves as the plant feels them in heave: a JONSWAP spectrum cut into components with random
phases, deep-water linear (Airy) kinematics decaying with depth.

The spectrum is JONSWAP in the form of DNV-RP-C205 (2010), Sec. 3.5.5: S(w) = A_g S_PM(w) g^r, with the
Pierson-Moskowitz S_PM(w) = 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (wp/w)^4), r = exp(-(w - wp)^2 / (2 s^2 wp^2)),
s = 0.07 (w <= wp) or 0.09, A_g = 1 - 0.287 ln g; peak enhancement g = 1 is Pierson-Moskowitz. It is cut into
`count` equal bins from 0.5 wp to 4 wp (the tails beyond hold < 0.3 % of the variance), each a component of
amplitude sqrt(2 S dw) at the bin's centre with a phase drawn from a seed; deep water, k = w^2 / g.

Each component moves the water at depth z (m, + down) with the vertical velocity a w e^(-k z) sin(w t + phase)
and acceleration a w^2 e^(-k z) cos(w t + phase) (+ down). The plant (uvsitl.world.plant.rk4_in_water) applies them as
Morison's equation does for a body small against the wave length (DNV-RP-C205 Sec. 6): inertia, the
Froude-Krylov force plus the added mass's, (rho V + m_a) times the water's acceleration, which for a vehicle
close to neutral buoyancy is the plant's A (mass plus added mass) times it; and the quadratic drag on the
velocity relative to the water. A plant row carries the components after its fields, a WAVE row each.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from firmware_sim.control.energy import GRAVITY
from firmware_sim.jit import kernel
from firmware_sim.layout import layout

BAND = (0.5, 4.0)  # the spectrum's band, in multiples of the peak frequency


class WaveComponent(NamedTuple):
    """One component of the sea: the surface's amplitude_m (m) at omega_rps (rad/s), wavenumber_pm (rad/m) and
    phase_rad (rad) (the row WAVE)."""

    amplitude_m: float
    omega_rps: float
    wavenumber_pm: float
    phase_rad: float


WAVE = layout(WaveComponent)
WAVE_SIZE = WAVE.size  # for the kernels, which read a layout's members only


def jonswap_m2s(omega_rps: np.ndarray, hs_m: float, tp_s: float, gamma: float) -> np.ndarray:
    """The JONSWAP spectral density (m^2 s) at omega_rps (rad/s) for significant height hs_m (m), peak period
    tp_s (s) and peak enhancement gamma (1: Pierson-Moskowitz), DNV-RP-C205 Sec. 3.5.5."""
    w = np.asarray(omega_rps, dtype=float)
    wp = 2.0 * math.pi / tp_s
    pm = 5.0 / 16.0 * hs_m ** 2 * wp ** 4 * w ** -5.0 * np.exp(-1.25 * (wp / w) ** 4)
    sigma = np.where(w <= wp, 0.07, 0.09)
    r = np.exp(-((w - wp) ** 2) / (2.0 * sigma ** 2 * wp ** 2))
    return (1.0 - 0.287 * math.log(gamma)) * pm * gamma ** r


def wave_components(hs_m: float, tp_s: float, gamma: float, count: int, seed: int | tuple[int, ...]) -> np.ndarray:
    """count components (WAVE rows) of the JONSWAP sea (hs_m m, tp_s s, gamma), random phases from seed (an int or
    a tuple of ints, as numpy's default_rng takes it); none (an empty (0, WAVE.size) array) for a calm sea (hs_m
    0)."""
    if hs_m == 0.0 or count == 0:
        return np.empty((0, WAVE.size))
    wp = 2.0 * math.pi / tp_s
    edges = np.linspace(BAND[0] * wp, BAND[1] * wp, count + 1)
    omega = 0.5 * (edges[:-1] + edges[1:])
    amplitude = np.sqrt(2.0 * jonswap_m2s(omega, hs_m, tp_s, gamma) * np.diff(edges))
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, count)
    return np.column_stack(WaveComponent(amplitude_m=amplitude, omega_rps=omega, wavenumber_pm=omega ** 2 / GRAVITY,
                                         phase_rad=phase))  # a field a column, in WAVE's order


def significant_height_m(components: np.ndarray) -> float:
    """Hs = 4 sqrt(m0) (m), m0 the surface elevation's variance, the sum of a^2 / 2 over the components."""
    return 4.0 * math.sqrt(float(np.sum(components[:, WAVE.amplitude_m] ** 2)) / 2.0)


def significant_heave_force_n(components: np.ndarray, depth_m: float, inertia_kg: float) -> float:
    """The significant amplitude (N) of the waves' heave inertia force on a body of inertia_kg (the plant's A)
    at depth_m (m): twice the force's standard deviation, 2 sqrt(sum F_i^2 / 2) with F_i = A a_i w_i^2 e^(-k_i z),
    as the significant wave amplitude Hs / 2 = 2 sqrt(m0) (DNV-RP-C205 Sec. 3.5.5). A bound for the SMC's d
    that the force exceeds in about 14 % of its crests (Rayleigh), not its largest: the components' sum is."""
    a, omega, k = components[:, WAVE.amplitude_m], components[:, WAVE.omega_rps], components[:, WAVE.wavenumber_pm]
    force = inertia_kg * a * omega ** 2 * np.exp(-k * depth_m)
    return 2.0 * math.sqrt(float(np.sum(force ** 2)) / 2.0)


@kernel
def heave_water(t: float, z: float, p: np.ndarray, start: int) -> tuple[float, float]:
    """(vertical velocity m/s, acceleration m/s^2), + down, of the water at depth z (m) and time t (s) under the
    components that follow index start of the plant row p."""
    w = a = 0.0
    for i in range(start, p.size, WAVE_SIZE):
        amplitude, omega = p[i + WAVE.amplitude_m], p[i + WAVE.omega_rps]
        k, phase = p[i + WAVE.wavenumber_pm], p[i + WAVE.phase_rad]
        decay = amplitude * omega * math.exp(-k * z)
        angle = omega * t + phase
        w += decay * math.sin(angle)
        a += decay * omega * math.cos(angle)
    return w, a
