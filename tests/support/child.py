"""A child process whose output lines a thread reads as it prints them, for tests that wait on what it says."""

from __future__ import annotations

import queue
import signal
import subprocess
import threading
import time
from collections.abc import Callable

from tests.support.waiting import WAIT_S


class Child:
    """A subprocess (stdout and stderr as one stream of text lines, in a session of its own) whose lines are
    kept in self.lines by a reader thread and waited on by the test."""

    def __init__(self, argv: list[str], **kwargs) -> None:
        self.proc = subprocess.Popen(argv, stdin=kwargs.pop("stdin", subprocess.DEVNULL), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, start_new_session=True, **kwargs)
        self.lines: list[str] = []
        self._new: queue.Queue = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            self._new.put(line)

    def wait_line(self, predicate: Callable[[str], bool], timeout_s: float = WAIT_S) -> str:
        """The first line (already printed or to come) for which predicate holds; AssertionError after timeout_s
        (wall s) or once the child has exited without one."""
        deadline = time.monotonic() + timeout_s
        seen = 0
        while True:
            for line in self.lines[seen:]:
                if predicate(line):
                    return line
            seen = len(self.lines)
            left = deadline - time.monotonic()
            if left <= 0 or self.proc.poll() is not None and self._new.empty():
                raise AssertionError(f"no such line within {timeout_s} s; last: {self.lines[-8:]}")
            try:
                self._new.get(timeout=min(left, 0.2))
            except queue.Empty:
                pass

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 20.0) -> int:
        """Signal it (then SIGKILL if it lingers past timeout_s, wall s); its exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                return self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        return self.proc.wait()
