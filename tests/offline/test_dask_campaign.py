"""Campaigns on real Dask processes on 127.0.0.1: the same outcomes as the local engine, run for run, whatever
the scheduler, a killed worker or a resumed --out; and the errors a user can make, one line, exit 2."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import uvsitl.offline.montecarlo as mc
from firmware_sim.control.thrusters import thrust_limits_n
from tests.support.loopback import free_port
from uvsitl.offline.campaign import Campaign, chunks, fly_chunk, local_engine, run_chunks
from uvsitl.offline.chunk_store import ChunkStore
from uvsitl.offline.dask_engine import dask_client, dask_engine
from uvsitl.offline.simulate import OUTCOME

DIVE = ["--target", "1", "--dt", "0.005", "--seed", "11", "--uncertainty", "0.5"]
RUNS, CHUNK = 240, 30  # 8 chunks


def local_outcomes(config, runs=RUNS, seed=11, a=0.5):
    """The campaign of DIVE and the local engine's outcomes of it, as `uvsitl montecarlo` without --scheduler
    flies them: every run drawn at once, then flown in one call of uvsitl.offline.montecarlo.fly."""
    config = config.with_overrides(["simulate.dt=0.005", f"uncertainty.a={a}",
                                    f"uncertainty.disturbance={config['vehicle']['d']}"])
    campaign = Campaign(config, 1.0, 0.0, seed)
    unc, sim = config["uncertainty"], config["simulate"]
    plants = mc.draw_plants(seed, runs, config.vehicle(), unc["a"], unc["disturbance"], unc["disturbance_omega"],
                            thrust_limits_n(config.power()))
    outcomes = mc.fly(campaign.trajectory(), config.vehicle(), config.controller(), config.thrust(),
                      config.power(), plants, sim["dt"], campaign.duration_s(), sim["arrival_tolerance"])
    return campaign, outcomes


def assert_same_outcomes(a, b):
    for name in (*mc.METRICS, "saturated"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name


def stored_outcomes(out: Path, campaign_chunks) -> mc.Outcomes:
    store = ChunkStore(out, pytest.fail)  # every kept file is used
    return mc.Outcomes.from_array(np.concatenate([store.load(c) for c in campaign_chunks]))


def test_a_chunk_draws_the_plants_of_its_runs(config):
    whole = mc.draw_plants(3, 3000, config.vehicle(), 0.5, 5.0)
    for first, runs in ((0, 10), (1000, 48), (1023, 2), (2047, 953)):
        assert np.array_equal(mc.draw_plants(3, runs, config.vehicle(), 0.5, 5.0, first=first),
                              whole[first:first + runs])


@pytest.mark.sitl  # a Dask LocalCluster of two worker processes
def test_a_local_cluster_of_two_processes_flies_the_local_engines_runs(config):
    campaign, expected = local_outcomes(config)
    todo = chunks(campaign, RUNS, CHUNK)
    with dask_client("local", 2) as (client, threads):
        assert len(client.scheduler_info()["workers"]) == 2 and threads >= 1
        assert all(w.startswith("tcp://127.0.0.1:") for w in client.scheduler_info()["workers"])
        flown = run_chunks(todo, dask_engine(client, threads))
    assert flown.flown_runs == RUNS and flown.kept_runs == 0
    assert_same_outcomes(flown.outcomes(todo), expected)


def test_a_worker_killed_mid_campaign_loses_nothing(config, tmp_path, spawn):
    from distributed import Client

    campaign, expected = local_outcomes(config)
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = Path(sys.executable).with_name("dask")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    spawn([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--dashboard-address",
           f"127.0.0.1:{free_port()}"], **quiet)
    victim, _ = [spawn([dask, "worker", address, "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1",
                        "--no-dashboard"], **quiet) for _ in range(2)]
    with Client(address, timeout=30) as watcher:
        watcher.wait_for_workers(2, timeout=30)
        victim_address = next(w for w, pid in watcher.run(os.getpid).items() if pid == victim.pid)
        campaign_cli = spawn([sys.executable, "-m", "uvsitl.cli", "montecarlo", *DIVE, "--runs", str(RUNS),
                              "--chunk-runs", str(CHUNK), "--scheduler", address, "--out", str(tmp_path), "--json"])
        deadline = time.monotonic() + 60
        while not watcher.processing().get(victim_address) and time.monotonic() < deadline:
            time.sleep(0.01)
        held = list(watcher.processing()[victim_address])
        victim.send_signal(signal.SIGKILL)
        finished_at_kill = len(list((tmp_path / "chunks").glob("*.npz")))
        stdout, stderr = campaign_cli.communicate(timeout=90)
    assert held, "the killed worker held no task"
    assert finished_at_kill < RUNS // CHUNK
    assert campaign_cli.returncode == 0, stderr
    report = json.loads(stdout)
    assert report["chunks"] == RUNS // CHUNK and report["kept_runs"] == 0
    assert_same_outcomes(stored_outcomes(tmp_path, chunks(campaign, RUNS, CHUNK)), expected)
    assert report["energy_j"] == json.loads(json.dumps(mc.summarise(expected)))["energy_j"]


class CountingEngine:
    """The local engine, counting the runs it is asked to fly."""

    def __init__(self):
        self.runs = 0

    def __call__(self, todo):
        self.runs += sum(c.runs for c in todo)
        return local_engine(1)(todo)


def test_out_resumes_flying_nothing_and_a_changed_config_reuses_nothing(config, tmp_path):
    campaign, expected = local_outcomes(config, runs=60)
    reports = []
    store = ChunkStore(tmp_path, reports.append).open()
    first = CountingEngine()
    run_chunks(chunks(campaign, 60, 20)[:2], first, store)  # a campaign stopped after two chunks
    again = CountingEngine()
    resumed = run_chunks(chunks(campaign, 60, 20), again, store)
    assert (first.runs, again.runs, resumed.kept_runs) == (40, 20, 40)
    assert_same_outcomes(resumed.outcomes(chunks(campaign, 60, 20)), expected)
    changed = Campaign(campaign.config.with_overrides(["controller.lambda=2.5"]), 1.0, 0.0, 11)
    other = CountingEngine()
    assert run_chunks(chunks(changed, 60, 20), other, store).kept_runs == 0 and other.runs == 60
    damaged = store.path(chunks(campaign, 60, 20)[0])
    damaged.write_bytes(b"not a chunk")
    assert not reports and store.load(chunks(campaign, 60, 20)[0]) is None and len(reports) == 1
    assert len(list(store.dir.glob("*.npz"))) == 6 and not list(store.dir.glob(".*"))


def test_a_chunk_is_a_pure_function_of_its_range(config):
    campaign, expected = local_outcomes(config, runs=40)
    rows = fly_chunk(chunks(campaign, 40, 25)[1])
    assert rows.shape == (15, OUTCOME.size)
    assert_same_outcomes(mc.Outcomes.from_array(rows), mc.Outcomes.from_array(
        np.column_stack([getattr(expected, n)[25:].astype(float) for n in OUTCOME.names])))


def test_the_cli_with_a_local_cluster_reports_the_local_engines_figures(uvsitl):
    local = json.loads(uvsitl("montecarlo", *DIVE, "--runs", "90", "--json").stdout)
    out = uvsitl("montecarlo", *DIVE, "--runs", "90", "--json", "--scheduler", "local", "--workers", "2",
                 "--chunk-runs", "40")
    assert out.returncode == 0 and out.stderr == "", out.stderr  # no progress bar on a pipe, no Dask chatter
    dask = json.loads(out.stdout)
    assert dask["scheduler"] == "local" and dask["chunks"] == 3
    for name in (*mc.METRICS, "within_thrust_bounds", "not_arrived"):
        assert dask[name] == local[name], name


@pytest.mark.parametrize("scheduler, message", [
    ("tcp://127.0.0.1:{port}", "cannot reach the Dask scheduler at 'tcp://127.0.0.1:{port}'"),
    ("nowhere", "cannot reach the Dask scheduler at 'nowhere'"),
])
def test_an_unreachable_scheduler_is_one_line_and_exit_2(uvsitl, scheduler, message):
    port = free_port()  # nobody listens there: refused until the connect timeout
    out = uvsitl("montecarlo", "--target", "1", "--runs", "3", "--scheduler", scheduler.format(port=port),
                 timeout_s=30)
    assert out.returncode == 2 and out.stdout == ""
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert out.stderr.startswith("uvsitl: error: " + message.format(port=port))
