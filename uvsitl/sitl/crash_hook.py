"""A test-only fault: UVSITL_CRASH_AFTER_S=T makes the fixed-rate loop raise at simulated time T (s).

It exists so tests can check, against the real process, that a loop fault that should never happen is
logged with its cause and ends the run with a non-zero exit after saving state (and, in a fleet, that the
other vehicles fly on: UVSITL_CRASH_SYSID=N limits the fault to the vehicle of system id N). The variables
are read here only, once, when a vehicle is built; unset (the normal case) they change nothing.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable

ENV = "UVSITL_CRASH_AFTER_S"
SYSID_ENV = "UVSITL_CRASH_SYSID"


class InjectedCrash(RuntimeError):
    """The fault asked for by UVSITL_CRASH_AFTER_S."""


def crash_after_s(sysid: int, environ: dict[str, str] = os.environ) -> float | None:
    """The simulated time (s) of the fault injected into the vehicle of system id sysid, or None when the variable
    is unset or not a finite number, or UVSITL_CRASH_SYSID names another vehicle."""
    try:
        value = float(environ[ENV])
    except (KeyError, ValueError):
        return None
    only = environ.get(SYSID_ENV)
    if only is not None and only.strip() != str(sysid):
        return None
    return value if math.isfinite(value) else None


def wrap_tick(tick: Callable, after_s: float | None) -> Callable:
    """tick itself when after_s is None, else a tick that raises InjectedCrash from simulated time after_s on."""
    if after_s is None:
        return tick

    def crashing_tick(reading):
        if reading.time_s >= after_s:
            raise InjectedCrash(f"{ENV}={after_s:g}: injected loop fault at t={reading.time_s:.3f} s")
        return tick(reading)

    return crashing_tick
