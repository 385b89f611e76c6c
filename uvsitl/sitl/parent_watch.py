"""Stop when the process that started this one is gone: a launcher hands its child the read end of a pipe whose
write end only it holds; the pipe's end (read gives nothing) means the launcher has exited, however it ended
(SIGKILL, a crash), and the child stops as SIGTERM would stop it, its state and logs saved.

A child in its own session (so a Ctrl-C reaches only the launcher, which stops it in order) would otherwise fly on
after a launcher killed without its clean-up, a test runner's SIGTERM among them.
"""

from __future__ import annotations

import logging
import os
import signal
import threading

PARENT_FD_ENV = "UVSITL_PARENT_FD"  # the pipe's read end, a file descriptor number, as the launcher names it

log = logging.getLogger("uvsitl.sitl")


def watch_parent() -> threading.Thread | None:
    """With PARENT_FD_ENV set, a daemon thread that sends this process SIGTERM once that pipe ends (None
    without it). The variable is taken out of the environment, so processes this one starts do not watch a
    descriptor they do not have; a value that names no open descriptor is logged and ignored."""
    text = os.environ.pop(PARENT_FD_ENV, None)
    if text is None:
        return None
    try:
        fd = int(text)
        os.fstat(fd)
    except (ValueError, OSError) as exc:
        log.warning("%s=%r: not an open file descriptor (%s); not watching the launcher", PARENT_FD_ENV, text, exc)
        return None
    watcher = threading.Thread(target=_wait_for_end, args=(fd,), name="uvsitl-parent-watch", daemon=True)
    watcher.start()
    return watcher


def _wait_for_end(fd: int) -> None:
    """Block until the pipe ends (its writer exited), then SIGTERM this process (its handler stops it)."""
    try:
        while os.read(fd, 1):
            pass  # the launcher writes nothing; were it to, the bytes mean nothing
    except OSError:
        pass  # a read that fails ends the pipe as well
    finally:
        os.close(fd)
    log.warning("the process that started this one is gone: stopping")
    os.kill(os.getpid(), signal.SIGTERM)
