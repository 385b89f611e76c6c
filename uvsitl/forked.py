"""Independent work items shared among forked worker processes, with their progress summed in the parent.

For numpy batch work made of many short array ops: threads would hand the GIL back and forth around
every op (measured: ~1.4x the CPU of one thread, scaling 1.0-1.3x on two cores), separate processes
scale with the cores. fork makes the children start with the parent's data, so the work can be a
closure; only results travel (pickled, through a pipe). Where there is no fork (Windows) the work runs
in this process, one item after the other. fork copies only the calling thread: call it from a command
or a benchmark, not beside threads that may hold locks the work needs.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import signal
from collections.abc import Callable, Sequence
from typing import TypeVar

from firmware_sim.errors import UvsitlError

T = TypeVar("T")
Work = Callable[[int, Callable[[float], None]], T]
POLL_S = 0.1  # how often the parent forwards the children's progress


def map_forked(work: Work, count: int, workers: int, progress: Callable[[float], None] | None = None) -> list[T]:
    """[work(i, report) for i in range(count)], the items dealt round-robin to up to `workers` processes.

    report(fraction) tells how far item i is (0..1); progress gets the mean over all items. A child's
    exception is raised here; whatever happens (Ctrl-C included: children ignore SIGINT and leave it to
    the parent) no child outlives the call, nor, for long, a killed parent. One worker, one item or no fork:
    all in this process.
    """
    forkable = "fork" in multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if forkable else None)
    done = ctx.RawArray("d", count)

    def forward() -> None:
        if progress is not None:
            progress(sum(done) / count)

    if workers <= 1 or count <= 1 or not forkable:
        def report_for(i: int) -> Callable[[float], None]:
            def report(fraction: float) -> None:
                done[i] = fraction
                forward()
            return report

        return [work(i, report_for(i)) for i in range(count)]
    results: list = [None] * count
    children = []
    try:
        for w in range(min(workers, count)):
            receive, send = ctx.Pipe(duplex=False)
            child = ctx.Process(target=_child, args=(work, range(w, count, workers), done, send), daemon=True)
            child.start()
            send.close()
            children.append((child, receive))
        pending = {receive: child for child, receive in children}
        while pending:
            for receive in multiprocessing.connection.wait(list(pending), timeout=POLL_S):
                child = pending.pop(receive)
                try:
                    ok, payload = receive.recv()
                except EOFError:
                    child.join()
                    raise UvsitlError(f"a worker process ended without its results (exit code {child.exitcode})")
                if not ok:
                    raise payload
                for i, result in payload:
                    results[i] = result
            forward()
        return results
    finally:
        for child, receive in children:
            if child.is_alive():
                child.terminate()
            child.join()
            receive.close()


def _child(work: Work, items: Sequence[int], done: Sequence[float], send: multiprocessing.connection.Connection) -> None:
    """Run items in a forked child and send back (True, [(i, result)]) or (False, the exception).

    A child whose parent is gone (killed before it could end its children) stops at its next report.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    try:
        out = []
        for i in items:
            def report(fraction: float, i: int = i) -> None:
                done[i] = fraction
                if os.getppid() != parent:
                    os._exit(1)
            out.append((i, work(i, report)))
        message = (True, out)
    except Exception as e:  # sent to the parent, which raises it
        message = (False, e)
    send.send(message)
    send.close()
