"""Closed-form dive planners: the paper's energy-efficient trajectory (EET) and a time-optimal baseline.

Both reduce to one "leg" in the frame of the direction of travel: drive at a constant net force
towards the target, optionally cruise, then brake at another constant net force to a stop exactly
at the target (paper Eqs. 19-36). The EET descends with U2 and brakes with U1 (thrust off, coast);
it ascends the mirrored way the paper recommends, thrust U1 (off) floating up on the net buoyancy,
then braking with U2 -- the same Eqs. 19-25 with z -> -z and F -> -F. The time-optimal baseline
(Loc et al. 2014) drives and brakes at the thrust bounds.

The EET with a boost (kind 'eet-boost', beyond the paper) starts a descent's drive with a harder
boost thrust U3 (PlannerConfig.boost_n), then goes on as the paper's EET from the speed it reached:
the U2 acceleration towards xi v_m is slow and the hotel load runs all the while, so a short boost
at the power curve's efficient knot saves energy (bench/energy_optimum.py). The boost ends at a
fraction of the way from the start speed to the speed from which coasting alone would stop at the
target (Eqs. 33-36 with U3), at most at xi v_m: one closed-form speed per dive, no search. Every
segment is still a constant-thrust arc. Ascents are the paper's: they float up on the buoyancy
with the thrusters off, cheaper than any powered boost.

Beyond the paper, a plan may start at any depth and velocity: moving away from the target it
first stops; too fast to stop by braking force alone it brakes harder, with the constant thrust
that stops exactly at the target (or, beyond the thrust bounds, stops past it and comes back).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_sim.errors import PlanError
from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.control.trajectory import Segment, Trajectory

_EPS_Z = 1e-9
_EPS_V = 1e-9
_MAX_STAGES = 4
_DRIVES = ("boost", "accelerate")


@dataclass(frozen=True)
class _Frame:
    """Forces of one travel direction, in its own frame (positive = along the motion), N."""

    sign: int
    drive: float
    brake: float
    hardest_brake: float


def _coast_distance(u: float, brake: float, A: float, C: float) -> float:
    """Distance to stop from speed u under a braking net force brake < 0 (Eq. 32 generalised), m."""
    return (A / (2.0 * C)) * math.log1p(C * u * u / -brake)


def _drive_distance(u_a: float, u_b: float, drive: float, A: float, C: float) -> float:
    """Distance to change speed from u_a to u_b under a driving net force (Eq. 20), m."""
    vt2 = drive / C
    return (A / (2.0 * C)) * math.log((vt2 - u_a * u_a) / (vt2 - u_b * u_b))


def _drive_time(u_a: float, u_b: float, drive: float, A: float, C: float,
                log_gap_b: float | None = None) -> float:
    """Time to change speed from u_a to u_b under a driving net force (inverse of Eq. 19), s.

    Near the terminal speed vt the inverse tanh is ill-conditioned, so it is taken as the rapidity
    ln((vt + u)^2 / |vt^2 - u^2|) / 2, with log_gap_b = ln|vt^2 - u_b^2| when known without cancellation.
    """
    vt = math.sqrt(drive / C)
    k = math.sqrt(C * drive) / A

    def rapidity(u: float, log_gap: float) -> float:
        return math.log(vt + u) - 0.5 * log_gap

    if log_gap_b is None:
        log_gap_b = math.log(abs(vt * vt - u_b * u_b))
    return abs(rapidity(u_b, log_gap_b) - rapidity(u_a, math.log(abs(vt * vt - u_a * u_a)))) / k


def _brake_time(u: float, brake: float, A: float, C: float) -> float:
    """Time to stop from speed u under a braking net force (Eq. 29, second line), s."""
    return math.atan(u / math.sqrt(-brake / C)) * A / math.sqrt(-C * brake)


def _switch_speed(dz: float, u0: float, drive: float, brake: float, A: float, C: float) -> tuple[float, float]:
    """Speed u1 at which to start braking so drive-then-brake from u0 covers exactly dz (Eqs. 33-36),
    and ln|vt^2 - u1^2|, both computed without overflow or cancellation for long legs.

    From drive and brake distances: (vt^2 - u0^2)(w^2 + u1^2) = L w^2 (vt^2 - u1^2), L = exp(2 C dz / A).
    """
    vt2 = drive / C
    w2 = -brake / C
    log_l = 2.0 * C * dz / A
    inv_l = math.exp(-log_l)
    head = vt2 - u0 * u0
    tail = w2 + head * inv_l
    u1 = math.sqrt(w2 * (vt2 - head * inv_l) / tail)
    return u1, math.log(abs(head)) + math.log(vt2 + w2) - log_l - math.log(tail)


def _add_boost(b: _Builder, frame: _Frame, u: float, dist: float, force: float, cap: float, fraction: float,
               A: float, C: float) -> tuple[float, float]:
    """Drive at the boost net force from speed u: fraction of the way to the speed from which braking
    alone covers dist (Eqs. 33-36), at most cap. Returns the speed reached and the distance left (m/s, m)."""
    u_stop, _ = _switch_speed(dist, u, force, frame.brake, A, C)
    u_s = min(u + fraction * (u_stop - u), cap)
    if u_s - u <= _EPS_V:
        return u, dist
    d = _drive_distance(u, u_s, force, A, C)
    b.add("boost", _drive_time(u, u_s, force, A, C), frame, force, d, u_s)
    return u_s, dist - d


class _Builder:
    """Accumulates segments from a running state (t, z, v)."""

    def __init__(self, t: float, z: float, v: float, vehicle: VehicleModel) -> None:
        self.t, self.z, self.v = t, z, v
        self.vehicle = vehicle
        self.segments: list[Segment] = []

    def add(self, kind: str, duration: float, frame: _Frame, force: float, distance: float, end_speed: float,
            z_end: float | None = None) -> None:
        """Append a segment whose closed-form end state (distance travelled, end speed) is known.

        z_end, when given, is the exact planned stop that replaces z + sign * distance (round-off).
        """
        start_v = frame.sign * end_speed if kind == "cruise" else self.v
        z_stop = self.z + frame.sign * distance if z_end is None else z_end
        v_stop = frame.sign * end_speed
        thrust = self.vehicle.N + frame.sign * force
        self.segments.append(Segment(kind, self.t, self.t + duration, self.z, start_v, z_stop, v_stop, thrust, force,
                                     frame.sign, self.vehicle.A, self.vehicle.C))
        self.t, self.z, self.v = self.t + duration, z_stop, v_stop


def _frames(vehicle: VehicleModel, thrust: ThrustConfig, u_down: float, u_up: float) -> tuple[_Frame, _Frame]:
    f_down = u_down - vehicle.N
    f_up = u_up - vehicle.N
    if not f_down > 0.0:
        raise PlanError(
            f"cannot descend: the downward thrust {u_down:g} N does not exceed the net buoyancy N = {vehicle.N:g} N"
        )
    if not f_up < 0.0:
        raise PlanError(
            f"cannot ascend or brake a descent: the upward thrust {u_up:g} N is not below the net buoyancy N = {vehicle.N:g} N"
        )
    down = _Frame(+1, f_down, f_up, thrust.min_n - vehicle.N)
    up = _Frame(-1, -f_up, -f_down, -(thrust.max_n - vehicle.N))
    return down, up


def _check_inputs(z0: float, v0: float, z_target: float, t0: float, vehicle: VehicleModel,
                  thrust: ThrustConfig, cfg: PlannerConfig) -> None:
    for name, value in (("start depth", z0), ("start velocity", v0), ("target depth", z_target), ("start time", t0)):
        if not math.isfinite(value):
            raise PlanError(f"{name} must be a finite number, got {value!r}")
    if not 0.0 <= z_target <= cfg.max_depth_m:
        raise PlanError(f"target depth {z_target:g} m is outside [0, {cfg.max_depth_m:g}] m")
    if not (vehicle.A > 0.0 and vehicle.C > 0.0):
        raise PlanError("vehicle A and C must be positive")
    if not thrust.min_n < thrust.max_n:
        raise PlanError("thrust min must be below thrust max")


def _boost_force(vehicle: VehicleModel, thrust: ThrustConfig, cfg: PlannerConfig) -> float:
    """The boost's net force U3 - N of a descent (N), after checking U2 < U3 <= max and the fraction in [0, 1]."""
    if not thrust.u2_n < cfg.boost_n <= thrust.max_n:
        raise PlanError(f"boost thrust {cfg.boost_n!r} N must exceed U2 = {thrust.u2_n:g} N and not exceed the "
                        f"thrust max {thrust.max_n:g} N")
    if not 0.0 <= cfg.boost_fraction <= 1.0:
        raise PlanError(f"boost fraction {cfg.boost_fraction!r} must lie within [0, 1]")
    return cfg.boost_n - vehicle.N


def plan(z0: float, v0: float, z_target: float, vehicle: VehicleModel, thrust: ThrustConfig,
         cfg: PlannerConfig, t0: float = 0.0) -> Trajectory:
    """Plan a dive from depth z0 (m) and velocity v0 (m/s) at time t0 (s) to rest at z_target (m).

    cfg.kind selects the EET (thrust U2 down, U1 up), the EET with a boost before a descent's U2, or the
    time-optimal baseline (the bounds).
    """
    _check_inputs(z0, v0, z_target, t0, vehicle, thrust, cfg)
    boost = None
    if cfg.kind == "eet":
        down, up = _frames(vehicle, thrust, thrust.u2_n, thrust.u1_n)
        cruise = True
    elif cfg.kind == "eet-boost":
        down, up = _frames(vehicle, thrust, thrust.u2_n, thrust.u1_n)
        cruise = True
        boost = _boost_force(vehicle, thrust, cfg)
    elif cfg.kind == "time-optimal":
        down, up = _frames(vehicle, thrust, thrust.max_n, thrust.min_n)
        cruise = False
    else:
        raise PlanError(f"unknown planner {cfg.kind!r} (eet | eet-boost | time-optimal)")
    A, C = vehicle.A, vehicle.C
    b = _Builder(t0, z0, v0, vehicle)
    stages: list[str] = []
    first_leg: tuple[float, float] | None = None
    t1: float | None = None
    for _ in range(_MAX_STAGES):
        dz = z_target - b.z
        if abs(dz) <= _EPS_Z and abs(b.v) <= _EPS_V:
            break
        frame = down if (dz > 0.0 or (dz == 0.0 and b.v < 0.0)) else up
        u = frame.sign * b.v
        if u < -_EPS_V:
            away = up if frame is down else down
            b.add("brake", _brake_time(-u, away.brake, A, C), away, away.brake,
                  _coast_distance(-u, away.brake, A, C), 0.0)
            stages.append("stop")
            continue
        u = max(u, 0.0)
        dist = abs(dz)
        if _coast_distance(u, frame.brake, A, C) >= dist:
            grow = math.expm1(2.0 * C * dist / A)
            needed = -C * u * u / grow if grow > 0.0 else -math.inf  # at the goal still moving: no force stops there
            force = max(needed, frame.hardest_brake)
            exact = force == needed
            b.add("brake", _brake_time(u, force, A, C), frame, force, _coast_distance(u, force, A, C), 0.0,
                  z_target if exact else None)
            stages.append("brake")
            continue
        v_m = math.sqrt(frame.drive / C)
        accel_end = cfg.xi * v_m
        cruise_speed = accel_end if cfg.continuous else v_m
        threshold = math.inf
        boost_dist = 0.0
        if cruise and u < accel_end:
            if boost is not None and frame is down:
                u, rest = _add_boost(b, frame, u, dist, boost, accel_end, cfg.boost_fraction, A, C)
                boost_dist, dist = dist - rest, rest
            accel_dist = _drive_distance(u, accel_end, frame.drive, A, C)
            threshold = accel_dist + _coast_distance(cruise_speed, frame.brake, A, C)
        if first_leg is None:
            first_leg = (v_m, threshold + boost_dist)
        if dist > threshold:
            if u < accel_end:
                b.add("accelerate", _drive_time(u, accel_end, frame.drive, A, C), frame, frame.drive, accel_dist,
                      accel_end)
            if t1 is None:
                t1 = b.t
            cruise_dist = dist - threshold
            cruise_force = C * cruise_speed * cruise_speed
            b.add("cruise", cruise_dist / cruise_speed, frame, cruise_force, cruise_dist, cruise_speed)
            brake_from = cruise_speed
            stages.append("I")
        elif abs(u - v_m) <= _EPS_V:
            cruise_dist = dist - _coast_distance(u, frame.brake, A, C)
            b.add("cruise", cruise_dist / u, frame, C * u * u, cruise_dist, u)
            brake_from = u
            stages.append("I")
        else:
            u1, log_gap = _switch_speed(dist, u, frame.drive, frame.brake, A, C)
            if abs(u1 - u) > _EPS_V:
                drive_dist = (A / (2.0 * C)) * (math.log(abs(frame.drive / C - u * u)) - log_gap)
                b.add("accelerate", _drive_time(u, u1, frame.drive, A, C, log_gap), frame, frame.drive,
                      drive_dist, u1)
            if t1 is None and b.segments and b.segments[-1].kind in _DRIVES:
                t1 = b.t
            brake_from = u1
            stages.append("II")
        b.add("decelerate", _brake_time(brake_from, frame.brake, A, C), frame, frame.brake,
              _coast_distance(brake_from, frame.brake, A, C), 0.0, z_target)
    b.segments.append(Segment("hold", b.t, math.inf, z_target, 0.0, z_target, 0.0, vehicle.N, 0.0, +1, A, C))
    v_m, z_e_star = first_leg if first_leg is not None else (0.0, 0.0)
    t1 = t0 if t1 is None else t1
    t2 = next((s.t_start for s in b.segments if s.kind in ("decelerate", "brake") and s.t_start >= t1), t1)
    return Trajectory(cfg.kind, "+".join(stages) or "hold", tuple(b.segments), z_target, v_m, z_e_star, t1, t2)
