"""Planner speed: one closed-form EET plan against solving the same dive numerically with scipy.

The numerical baseline is what one writes without the paper's closed forms: integrate the dynamics
A v' = F - C v|v| with solve_ivp (events for "reached xi v_m" and "stopped"), and find the time to
start coasting with brentq so the coast ends at rest exactly at the target (shooting).
"""

from __future__ import annotations

import cProfile
import io
import math
import pstats
import time

from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from bench.common import Figure, Result, seconds_per_call
from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.control.planner import plan
from uvsitl.config import load_config

DEPTHS_M = (2.0, 12.0)  # Plan II and Plan I of the paper
TARGET_SPEEDUP = 1000.0
TARGET_US = 20.0
RTOL, ATOL = 1e-10, 1e-12


def _fly(z0: float, v0: float, force_n: float, vehicle: VehicleModel, t_max: float,
         stop_at_speed: float | None) -> tuple[float, float, float]:
    """Integrate A v' = force - C v|v| from (z0, v0) until t_max or until v reaches stop_at_speed: (t, z, v)."""
    def rhs(_t: float, y: list[float]) -> list[float]:
        return [y[1], (force_n - vehicle.C * y[1] * abs(y[1])) / vehicle.A]

    events = None
    if stop_at_speed is not None:
        def reached(_t: float, y: list[float]) -> float:
            return y[1] - stop_at_speed

        reached.terminal = True
        reached.direction = 1.0 if stop_at_speed > v0 else -1.0  # only the crossing the dive makes
        events = reached
    sol = solve_ivp(rhs, (0.0, t_max), [z0, v0], rtol=RTOL, atol=ATOL, events=events)
    if events is not None and sol.t_events[0].size:
        return float(sol.t_events[0][0]), float(sol.y_events[0][0][0]), float(sol.y_events[0][0][1])
    return float(sol.t[-1]), float(sol.y[0, -1]), float(sol.y[1, -1])


def numeric_eet(target_m: float, vehicle: VehicleModel, thrust: ThrustConfig, xi: float) -> tuple[float, float]:
    """The paper's EET descent from rest at 0 solved by shooting: (coast start time, arrival time), s."""
    f2, f1 = thrust.u2_n - vehicle.N, thrust.u1_n - vehicle.N
    v_m = math.sqrt(f2 / vehicle.C)
    horizon = 1e3 * vehicle.A / math.sqrt(vehicle.C * f2)
    t1, z1, v1 = _fly(0.0, 0.0, f2, vehicle, horizon, xi * v_m)

    def dive(t_switch: float) -> tuple[float, float]:
        """Depth where the coast started at t_switch comes to rest, and when."""
        if t_switch <= t1:
            _, z, v = _fly(0.0, 0.0, f2, vehicle, t_switch, None)
        else:
            z, v = z1 + v_m * (t_switch - t1), v_m
        t_coast, z_stop, _ = _fly(z, v, f1, vehicle, horizon, 0.0)
        return z_stop, t_switch + t_coast

    def miss(t_switch: float) -> float:
        return dive(t_switch)[0] - target_m

    upper = t1 if miss(t1) >= 0.0 else t1 + 2.0 * target_m / v_m
    t_switch = brentq(miss, 1e-3, upper, xtol=1e-12, rtol=1e-12)  # from 1e-9 s scipy 1.17 misplaces the stop
    return t_switch, dive(t_switch)[1]


def _profile(call, top: int = 8) -> str:
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(2000):
        call()
    profiler.disable()
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(top)
    return "\n".join(line for line in out.getvalue().splitlines() if line.strip())


def run() -> Result:
    began = time.perf_counter()
    config = load_config()
    vehicle, thrust, planner = config.vehicle(), config.thrust(), config.planner()
    eet = PlannerConfig("eet", planner.xi, False, planner.max_depth_m)
    details: dict = {}
    worst_speedup, worst_us = math.inf, 0.0
    for depth in DEPTHS_M:
        closed = plan(0.0, 0.0, depth, vehicle, thrust, eet)
        closed_s = seconds_per_call(lambda d=depth: plan(0.0, 0.0, d, vehicle, thrust, eet), min_time_s=0.05, repeat=15)
        numeric_s = seconds_per_call(lambda d=depth: numeric_eet(d, vehicle, thrust, eet.xi), min_time_s=0.5, repeat=3)
        t_switch, t_end = numeric_eet(depth, vehicle, thrust, eet.xi)
        details[f"{depth:g} m"] = {
            "plan": closed.plan, "closed_form_us": closed_s * 1e6, "scipy_shooting_ms": numeric_s * 1e3,
            "speedup": numeric_s / closed_s, "t_end_closed_s": closed.t_end, "t_end_scipy_s": t_end,
            "t_end_difference_s": abs(t_end - closed.t_end), "coast_start_closed_s": closed.t2,
            "coast_start_scipy_s": t_switch,
        }
        worst_speedup = min(worst_speedup, numeric_s / closed_s)
        worst_us = max(worst_us, closed_s * 1e6)
    notes = []
    if worst_us > TARGET_US:
        details["profile_12m"] = _profile(lambda: plan(0.0, 0.0, 12.0, vehicle, thrust, eet))
        notes.append(f"plan() takes {worst_us:.1f} us, over the {TARGET_US:g} us target: see details.profile_12m")
    baseline = "scipy solve_ivp + brentq shooting of the same dive, " + ", ".join(
        f"{d['scipy_shooting_ms']:.1f} ms at {k}" for k, d in details.items() if k.endswith(" m"))
    figures = [
        Figure("closed-form speedup over scipy shooting (worst depth)", worst_speedup, "x", baseline,
               f">= {TARGET_SPEEDUP:g}x", worst_speedup >= TARGET_SPEEDUP),
        Figure("time per closed-form plan (worst depth)", worst_us, "us", baseline, f"<= {TARGET_US:g} us",
               worst_us <= TARGET_US),
    ]
    return Result("planner_speed", figures, details, notes, time.perf_counter() - began)
