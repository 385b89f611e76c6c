"""A first run on a fresh machine compiles the numerical core for tens of seconds before the ready line: the
launcher (gcs_tools.simulator.launcher) waits that out once the child says so, and still gives up on a silent one."""

from __future__ import annotations

import sys
import time

import pytest

from firmware_sim.jit import ANNOUNCE, COMPILED
from gcs_tools.simulator.launcher import (
    COMPILED_PREFIX,
    COMPILING_PREFIX,
    READY_PREFIX,
    SitlProcess,
    SitlStartError,
)

pytestmark = pytest.mark.sitl  # the launcher's tests start stand-in children

READY = f"{READY_PREFIX} sysid=1 mavlink=udp:127.0.0.1:1 out=none zenoh=off speedup=1"


def child(*lines_and_pauses: str | float) -> list[str]:
    """A stand-in child's argv: prints the lines and sleeps the pauses (s) in order, then idles until stopped."""
    steps = "".join(f"time.sleep({item})\n" if isinstance(item, float) else f"print({item!r}, flush=True)\n"
                    for item in lines_and_pauses)
    return [sys.executable, "-c", f"import time\n{steps}time.sleep(60)\n"]


def started(argv: list[str], ready_timeout_s: float, on_compile=None) -> SitlProcess:
    process = SitlProcess(ready_timeout_s=ready_timeout_s, on_compile=on_compile)
    process.argv = argv
    return process.start()


def test_the_launcher_knows_the_cores_announcements():
    assert ANNOUNCE.startswith(COMPILING_PREFIX)
    assert COMPILED.format(26.1).startswith(COMPILED_PREFIX)


def test_a_first_compile_longer_than_the_ready_timeout_is_waited_out_and_said():
    said: list[str] = []
    done = COMPILED.format(2.5)
    process = started(child("a warning", ANNOUNCE, 2.5, done, READY), ready_timeout_s=1.0, on_compile=said.append)
    try:
        assert process.ready_line == READY
        assert process.ready["mavlink"] == "udp:127.0.0.1:1"
        assert said == [ANNOUNCE, done]
    finally:
        process.stop()


def test_a_child_silent_past_the_ready_timeout_is_given_up_on_in_that_time():
    began_s = time.monotonic()
    with pytest.raises(SitlStartError, match="no ready line within 1 s"):
        started(child("a warning", 0.4, "another", 0.4, "a third", 30.0, READY), ready_timeout_s=1.0)
    # lines other than the announcement do not extend the wait: given up on long before the ready line would come
    assert time.monotonic() - began_s < 15.0
