"""Waiting, by polling, for a condition another thread or process makes true."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")
WAIT_S = 10.0  # generous: behaviour, not timing, is what the tests check


def wait_until(check: Callable[[], T], timeout_s: float = WAIT_S, what: str = "the condition",
               period_s: float = 0.05) -> T:
    """check()'s first truthy value, polled every period_s (wall s); AssertionError naming what once timeout_s
    (wall s) has passed without one."""
    deadline = time.monotonic() + timeout_s
    while not (value := check()):
        if time.monotonic() >= deadline:
            raise AssertionError(f"{what}: not within {timeout_s} s")
        time.sleep(period_s)
    return value
