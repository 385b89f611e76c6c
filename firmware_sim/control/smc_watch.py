"""The SMC beyond its design, made visible: thrust pinned at a bound, or s outside the boundary layer.

Within its design (Eq. 46: |D| <= d and model errors within dA, dC, dN; Eq. 44 never clipped) the SMC brings
|s| within phi and keeps it there, so the depth error stays within phi / lambda. When either condition holds
for longer than HOLD_S the vehicle is beyond that design and tracks only as well as its thrust allows; the
operator is told once per episode, at most every REPEAT_S.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from firmware_sim.model import ControllerConfig, ThrustConfig

HOLD_S = 1.0      # s of simulated time a condition must hold before it is reported
REPEAT_S = 10.0   # s, at most one report of a kind this often


@dataclass(slots=True)
class Persistence:
    """Reports a condition once it has held for hold_s (s): once per episode, at most every repeat_s."""

    hold_s: float = HOLD_S
    repeat_s: float = REPEAT_S
    since_s: float | None = None
    reported: bool = False
    last_report_s: float = -math.inf

    def update(self, t: float, condition: bool) -> bool:
        """True exactly when the condition's report is due at simulated time t (s)."""
        if not condition:
            self.since_s, self.reported = None, False
            return False
        if self.since_s is None:
            self.since_s = t
        if self.reported or t - self.since_s < self.hold_s or t - self.last_report_s < self.repeat_s:
            return False
        self.reported, self.last_report_s = True, t
        return True

    def reset(self) -> None:
        """The condition is no longer watched (the SMC is not flying): the next one starts a new episode."""
        self.since_s, self.reported = None, False


@dataclass(slots=True)
class SmcWatch:
    """Thrust saturation and boundary-layer exits of the SMC's output, as STATUSTEXT lines when due."""

    thrust: Persistence = field(default_factory=Persistence)
    boundary: Persistence = field(default_factory=Persistence)

    def update(self, t: float, thrust_n: float, s_mps: float, bounds: ThrustConfig,
               ctrl: ControllerConfig) -> list[str]:
        """The warnings due at t (s) for the clipped command thrust_n (N) and the sliding variable s (m/s)."""
        texts = []
        if self.thrust.update(t, thrust_n <= bounds.min_n or thrust_n >= bounds.max_n):
            texts.append(f"Thrust saturated: {thrust_n:.0f} N for {HOLD_S:g} s")
        if self.boundary.update(t, ctrl.switch == "sat" and abs(s_mps) > ctrl.phi):
            texts.append(f"SMC beyond design: |s| {abs(s_mps):.2f} > phi {ctrl.phi:.2f} m/s")
        return texts

    def reset(self) -> None:
        """The SMC stopped flying (disarmed, pilot throttle): forget the running episodes."""
        self.thrust.reset()
        self.boundary.reset()
