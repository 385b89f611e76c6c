"""Stop when the process that started this one is gone: a launcher (gcs_tools.simulator's SitlProcess and FleetProcess)
hands its `uvsitl run` or `uvsitl fleet` child the read end of a pipe whose write end only it holds; the pipe's end
(read gives nothing) means the launcher has exited, however it ended (SIGKILL, a crash), and the child stops as
SIGTERM would stop it, its state and logs saved.

A child in its own session (so a Ctrl-C reaches only the launcher, which stops it in order) would otherwise fly on
after a launcher killed without its clean-up, a test runner's SIGTERM among them.
"""

from __future__ import annotations

import logging
import os
import signal
import stat
import threading

PARENT_FD_ENV = "UVSITL_PARENT_FD"  # "FD:PID": the pipe's read end in this process, and the launcher's pid

log = logging.getLogger("uvsitl.sitl")


def watch_parent() -> threading.Thread | None:
    """With PARENT_FD_ENV set, a daemon thread that sends this process SIGTERM once that pipe ends (None
    without it). The variable is taken out of the environment, so processes this one starts do not watch a
    descriptor they do not have. A value that is not a pipe's read end handed down by this process's parent (a
    variable set by something else) is logged and ignored, its descriptor left alone."""
    text = os.environ.pop(PARENT_FD_ENV, None)
    if text is None:
        return None
    try:
        import fcntl  # POSIX, as a launcher that passes a pipe is
    except ImportError:
        return None
    try:
        fd_text, _, pid_text = text.partition(":")
        fd, pid = int(fd_text), int(pid_text)
        is_pipe = (fd > 2 and stat.S_ISFIFO(os.fstat(fd).st_mode)
                   and fcntl.fcntl(fd, fcntl.F_GETFL) & os.O_ACCMODE == os.O_RDONLY)  # its read end
    except (ValueError, OverflowError, OSError):
        is_pipe = False
    if not is_pipe or pid != os.getppid():
        log.warning("%s=%r: not a pipe from this process's launcher; not watching it", PARENT_FD_ENV, text)
        return None
    os.set_inheritable(fd, False)
    watcher = threading.Thread(target=_wait_for_end, args=(fd,), name="uvsitl-parent-watch", daemon=True)
    watcher.start()
    return watcher


def _wait_for_end(fd: int) -> None:
    """Block until the pipe ends (its writer exited), then SIGTERM this process (its handler stops it). A read
    that fails says nothing of the launcher: logged, and the pipe watched no more."""
    try:
        while os.read(fd, 1):
            pass  # the launcher writes nothing; were it to, the bytes mean nothing
    except OSError as exc:
        log.warning("%s: reading the launcher's pipe failed (%s); not watching it", PARENT_FD_ENV, exc)
        return
    finally:
        os.close(fd)
    log.warning("the process that started this one is gone: stopping")
    os.kill(os.getpid(), signal.SIGTERM)
