"""A short scheduling slice for the fleet's loop thread, so that Linux runs it as soon as it wakes on a busy machine.

A paced loop sleeps until its next deadline and must run then. Linux's fair scheduler (EEVDF) lets a woken thread
wait behind the running one's slice (~3 ms by default) unless the woken thread asked for a shorter slice: the
sched_runtime of sched_setattr(2) for a SCHED_OTHER thread (Linux 6.12 and on, no privilege needed, clamped to
0.1-100 ms; the kernel's guidance is the thread's periodic run time, here a look's). The thread's share of the CPU
is unchanged, the scheduler stays fair: it runs sooner and in shorter pieces. Elsewhere (older kernels ignore the
field, other systems lack the call) nothing changes. Python's os module has no sched_setattr and glibc wraps it
only from 2.41, so this is the system call itself.
"""

from __future__ import annotations

import ctypes
import os
import sys

SLICE_S = 5e-4  # a look at a vehicle takes 0.2-0.6 ms of CPU on this project's 2-core test machine
SCHED_SETATTR = {"x86_64": 314, "aarch64": 274}  # the system call's number (asm/unistd.h) per machine


class _SchedAttr(ctypes.Structure):
    """struct sched_attr as sched_setattr(2) takes it (its first version, 48 bytes)."""

    _fields_ = [("size", ctypes.c_uint32), ("sched_policy", ctypes.c_uint32), ("sched_flags", ctypes.c_uint64),
                ("sched_nice", ctypes.c_int32), ("sched_priority", ctypes.c_uint32),
                ("sched_runtime", ctypes.c_uint64), ("sched_deadline", ctypes.c_uint64),
                ("sched_period", ctypes.c_uint64)]


def request() -> bool:
    """Ask for SLICE_S (s) as the calling thread's slice, its policy (SCHED_OTHER only) and nice value kept;
    whether the kernel took the request (True also where it accepts and ignores the field)."""
    number = SCHED_SETATTR.get(os.uname().machine) if sys.platform == "linux" else None
    if number is None or os.sched_getscheduler(0) != os.SCHED_OTHER:
        return False
    attr = _SchedAttr(size=ctypes.sizeof(_SchedAttr), sched_policy=os.SCHED_OTHER, sched_nice=os.nice(0),
                      sched_runtime=round(SLICE_S * 1e9))
    return ctypes.CDLL(None, use_errno=True).syscall(number, 0, ctypes.byref(attr), 0) == 0
