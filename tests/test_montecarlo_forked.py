"""Work shared among forked processes: results in order, progress summed, errors raised, no child left."""

import os

import numpy as np
import pytest

from firmware_sim.errors import UvsitlError
from uvsitl.forked import map_forked

BIG = np.arange(1000.0)  # inherited by the children through fork, never pickled


def square_sum(i, report):
    report(0.5)
    report(1.0)
    return i, os.getpid(), float(np.sum(BIG * i))


@pytest.mark.parametrize("workers", [1, 3])
def test_results_come_back_in_item_order_with_progress(workers):
    seen = []
    results = map_forked(square_sum, 5, workers, progress=seen.append)
    assert [r[0] for r in results] == list(range(5))
    assert [r[2] for r in results] == [float(np.sum(BIG * i)) for i in range(5)]
    pids = {r[1] for r in results}
    assert (pids == {os.getpid()}) if workers == 1 else (len(pids) == 3 and os.getpid() not in pids)
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)


def test_without_fork_the_work_runs_in_this_process(monkeypatch):
    monkeypatch.setattr("multiprocessing.get_all_start_methods", lambda: ["spawn"])  # as on Windows
    results = map_forked(square_sum, 4, 2)
    assert [r[0] for r in results] == list(range(4)) and {r[1] for r in results} == {os.getpid()}


def test_a_childs_error_is_raised_in_the_parent():
    def work(i, report):
        if i == 3:
            raise ValueError(f"item {i} failed")
        return i

    with pytest.raises(ValueError, match="item 3 failed"):
        map_forked(work, 4, 2)


def test_a_child_that_dies_is_a_clear_error():
    def work(i, report):
        if i == 1:
            os._exit(7)
        return i

    with pytest.raises(UvsitlError, match="exit code 7"):
        map_forked(work, 2, 2)
