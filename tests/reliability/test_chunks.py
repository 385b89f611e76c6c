"""Kept campaign chunks carry their identity: a resume flies again, and says so, every chunk whose file is
emptied, torn, damaged, a zip header and garbage, a directory, a bare .npy of the right shape, or another
chunk's or campaign's valid file, and then gives the clean run's outcomes; no input makes the loader raise."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import uvsitl.offline.montecarlo as mc
from uvsitl.offline.campaign import Campaign, chunks, local_engine, run_chunks
from uvsitl.offline.chunk_store import ChunkStore, read_chunk
from uvsitl.offline.simulate import OUTCOME

RUNS, CHUNK = 60, 20
DIVE = ["--target", "1", "--dt", "0.005", "--seed", "11", "--uncertainty", "0.5"]
ZIP_AND_GARBAGE = b"PK\x03\x04" + bytes(range(256)) * 4


def campaign_of(config, seed=11) -> Campaign:
    config = config.with_overrides(["simulate.dt=0.005", "uncertainty.a=0.5"])
    return Campaign(config, 1.0, 0.0, seed)


class CountingEngine:
    """The local engine, keeping the chunks it is asked to fly."""

    def __init__(self):
        self.flown = []

    def __call__(self, todo):
        self.flown += todo
        return local_engine(1)(todo)


@pytest.fixture(scope="module")
def kept(config, tmp_path_factory):
    """A clean campaign's chunks, its outcomes, and the directory of its kept files."""
    root = tmp_path_factory.mktemp("clean")
    todo = chunks(campaign_of(config), RUNS, CHUNK)
    flown = run_chunks(todo, local_engine(1), ChunkStore(root, pytest.fail).open())
    return todo, flown.outcomes(todo), root


def assert_same_outcomes(a, b):
    for name in (*mc.METRICS, "saturated"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name


def another_campaigns_file(config, path, chunk):
    other = chunks(campaign_of(config, seed=12), RUNS, CHUNK)[0]  # the same range, another campaign
    store = ChunkStore(path.parent.parent, pytest.fail)
    store.save(other, run_chunks([other], local_engine(1)).rows[other.key])
    shutil.move(store.path(other), path)


def bare_npy(path, chunk):
    with open(path, "wb") as f:
        np.save(f, np.zeros((chunk.runs, OUTCOME.size)))


def flipped_byte(path, chunk):
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0x40  # inside the rows member: its CRC-32 no longer matches
    path.write_bytes(bytes(data))


def as_directory(path, chunk):
    path.unlink()
    (path / "inside").mkdir(parents=True)


DAMAGE = {
    "emptied": lambda path, chunk: path.write_bytes(b""),
    "zip header and garbage": lambda path, chunk: path.write_bytes(ZIP_AND_GARBAGE),
    "cut in half": lambda path, chunk: path.write_bytes(path.read_bytes()[:path.stat().st_size // 2]),
    "a byte flipped": flipped_byte,
    "a bare .npy of zeros of the right shape": bare_npy,
    "a directory": as_directory,
}


@pytest.mark.parametrize("damage", [*DAMAGE, "another chunk's file", "another campaign's file"])
def test_a_resume_flies_a_chunk_that_is_not_its_own_again_and_says_so(config, kept, tmp_path, damage):
    todo, expected, clean = kept
    shutil.copytree(clean / "chunks", tmp_path / "chunks")
    victim = todo[0]
    path = tmp_path / "chunks" / f"{victim.key}.npz"
    if damage == "another chunk's file":
        shutil.copy(tmp_path / "chunks" / f"{todo[2].key}.npz", path)  # valid, the same shape, not this chunk
    elif damage == "another campaign's file":
        another_campaigns_file(config, path, victim)
    else:
        DAMAGE[damage](path, victim)
    reports = []
    engine = CountingEngine()
    resumed = run_chunks(todo, engine, ChunkStore(tmp_path, reports.append).open())
    assert [c.key for c in engine.flown] == [victim.key] and resumed.kept_runs == RUNS - CHUNK
    assert_same_outcomes(resumed.outcomes(todo), expected)
    assert reports[0].startswith(f"{path} ") and reports[0].endswith(": flown again"), reports
    if damage == "a directory":
        assert len(reports) == 2 and "cannot keep the chunk" in reports[1] and path.is_dir()
    else:
        assert len(reports) == 1 and np.array_equal(read_chunk(path, victim), resumed.rows[victim.key])
    assert not list((tmp_path / "chunks").glob(".*"))  # no temporary file left


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.one_of(st.binary(max_size=2000), st.tuples(st.integers(0, 10**6), st.binary(min_size=1, max_size=8),
                                                          st.integers(0, 10**6))))
@example(data=b"")
@example(data=ZIP_AND_GARBAGE)
@example(data=b"\x93NUMPY")
def test_the_loader_never_raises_on_any_bytes(kept, tmp_path_factory, data):
    todo, _, clean = kept
    chunk = todo[1]
    original = (clean / "chunks" / f"{chunk.key}.npz").read_bytes()
    if isinstance(data, tuple):  # the chunk's own file with some bytes overwritten, then cut
        at, junk, cut = data
        at %= len(original)
        data = (original[:at] + junk + original[at + len(junk):])[:len(original) - cut % len(original)]
    path = tmp_path_factory.mktemp("fuzz") / f"{chunk.key}.npz"
    path.write_bytes(data)
    got = read_chunk(path, chunk)
    assert isinstance(got, str) or np.array_equal(got, read_chunk(clean / "chunks" / path.name, chunk))


@pytest.fixture
def montecarlo(uvsitl):
    """`uvsitl montecarlo` of the campaign's dive with ARGS, as JSON."""
    return lambda *args: uvsitl("montecarlo", *DIVE, *args, "--json", timeout_s=300)


def figures(report: dict) -> dict:
    return {k: v for k, v in report.items() if k not in ("wall_s", "vehicle_steps_per_s", "kept_runs")}


def test_the_cli_resumes_past_every_damaged_chunk_to_the_clean_runs_figures(montecarlo, tmp_path):
    args = ["--runs", 5 * CHUNK, "--chunk-runs", CHUNK, "--out", tmp_path]
    clean = montecarlo(*args)
    assert clean.returncode == 0 and clean.stderr == "", clean.stderr
    files = sorted((tmp_path / "chunks").glob("*.npz"), key=lambda p: int(p.stem.split("-")[1]))
    assert len(files) == 5
    files[0].write_bytes(b"")
    files[1].write_bytes(ZIP_AND_GARBAGE)
    as_directory(files[2], None)
    shutil.copy(files[4], files[3])
    resumed = montecarlo(*args)
    assert resumed.returncode == 0 and "Traceback" not in resumed.stderr, resumed.stderr
    assert figures(json.loads(resumed.stdout)) == figures(json.loads(clean.stdout))
    assert json.loads(resumed.stdout)["kept_runs"] == CHUNK  # only the last chunk's file was its own
    lines = resumed.stderr.splitlines()
    assert len(lines) == 5 and sum(line.endswith(": flown again") for line in lines) == 4, lines
    assert all(line.startswith(f"uvsitl: {tmp_path}") for line in lines)
    assert any(f"{files[2]} is a directory" in line for line in lines)
    assert any(f"{files[2]}: cannot keep the chunk" in line for line in lines)
    again = montecarlo(*args)  # everything but the directory is kept now
    assert again.returncode == 0 and json.loads(again.stdout)["kept_runs"] == 4 * CHUNK
    assert figures(json.loads(again.stdout)) == figures(json.loads(clean.stdout))


def test_an_out_directory_where_nothing_can_be_kept_is_one_line_and_exit_2(montecarlo, tmp_path):
    (tmp_path / "chunks").write_text("a file where the chunks' directory goes")
    out = montecarlo("--runs", 3, "--out", tmp_path)
    assert out.returncode == 2 and out.stdout == "" and len(out.stderr.splitlines()) == 1
    assert out.stderr.startswith(f"uvsitl: error: --out: cannot keep chunks in {tmp_path / 'chunks'}")
