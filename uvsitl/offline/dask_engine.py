"""Flying a campaign's chunks on Dask (dask.distributed): an embedded LocalCluster, or a running scheduler.

Why Dask: a campaign that outgrows one machine needs a scheduler, workers on other hosts, retries when one
dies, and a way onto the clusters people have (SSH, dask-jobqueue on SLURM/PBS, Kubernetes); dask.distributed
is all of that, pip installable, and the same code runs on a LocalCluster in this process's machine or
against any scheduler's address. Each chunk (about 1e4 runs, one compiled batch: uvsitl.offline.campaign) is one
task, never one task a run, so the scheduler's few milliseconds per task are nothing beside a task's
seconds. Results are gathered as they complete. fly_chunk is a pure function of its chunk, so a worker that
dies loses nothing: the scheduler runs its tasks again on the others.

Threads: the LocalCluster has `workers` processes of one Dask thread each, and a task uses
os.cpu_count() // workers of numba's threads, so the cores are neither idle nor oversubscribed. Against a
scheduler a task uses every numba thread of its worker's host (NUMBA_NUM_THREADS caps them): start one
`dask worker --nthreads 1` per host, or set NUMBA_NUM_THREADS when a host runs several.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

import numpy as np

from firmware_sim.errors import UvsitlError
from uvsitl.offline.campaign import Chunk, Engine, fly_chunk

if TYPE_CHECKING:
    from distributed import Client

CONNECT_TIMEOUT_S = 3.0  # an unreachable scheduler is an error after this long, not a hang
LOCAL = "local"


@contextmanager
def dask_client(scheduler: str, workers: int) -> Iterator[tuple[Client, int | None]]:
    """A Dask client and the numba threads a task should use: `local` starts a LocalCluster of `workers`
    processes on 127.0.0.1 (its HTTP server on a free loopback port), anything else is a scheduler's address
    (tcp://HOST:PORT). Everything started here is closed on the way out; an unreachable scheduler is a
    UvsitlError."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler == LOCAL:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               scheduler_port=0, dashboard_address=None, silence_logs=logging.ERROR,
                               scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
        try:
            with Client(cluster) as client:
                yield client, max(1, (os.cpu_count() or 1) // workers)
        finally:
            cluster.close()
        return
    with dask.config.set({"distributed.comm.timeouts.connect": f"{CONNECT_TIMEOUT_S}s"}):
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise UvsitlError(f"cannot reach the Dask scheduler at {scheduler!r} ({reason})") from None
    with client:
        yield client, None


def dask_engine(client: Client, threads: int | None) -> Engine:
    """An engine submitting one task a chunk to client's scheduler, yielding each as it completes."""
    from distributed import as_completed

    def fly_all(todo: list[Chunk]) -> Iterator[tuple[Chunk, np.ndarray]]:
        futures = {client.submit(fly_chunk, chunk, threads, key=f"uvsitl-chunk-{chunk.key}"): chunk
                   for chunk in todo}
        for future in as_completed(futures):
            rows = future.result()
            future.release()
            yield futures[future], rows

    return fly_all
