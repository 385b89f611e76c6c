"""The offline commands as a user runs them: exit codes, JSON keys, files, one-line errors."""

import csv
import json

import pytest


def test_plan_json(uvsitl):
    out = uvsitl("plan", "--target", "12", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    for key in ("plan", "t1", "t2", "t_end", "v_max", "z_e_star", "segments", "energy_j"):
        assert key in d
    assert d["plan"] == "I" and abs(d["t_end"] - 19.1) < 0.1 and d["energy_j"] > 0


def test_plan_text_and_time_optimal(uvsitl):
    out = uvsitl("plan", "--target", "2", "--start", "1", "--planner", "time-optimal")
    assert out.returncode == 0
    assert "time-optimal plan II" in out.stdout and "accelerate" in out.stdout


def test_simulate_writes_csv_plot_and_json(uvsitl, tmp_path):
    csv_path, png = tmp_path / "run.csv", tmp_path / "run.png"
    out = uvsitl("simulate", "--target", "2", "--dt", "0.002", "--out", str(csv_path), "--plot", str(png), "--json")
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    for key in ("arrival_time_s", "final_depth_m", "max_abs_error", "thrust_max_n", "thrust_min_n", "energy_j"):
        assert key in s
    assert set(s["max_abs_error"]) == {"depth_m", "velocity_mps", "accel_mps2"}
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["t", "z", "v", "a", "z_d", "v_d", "a_d", "U", "s", "energy_j"]
    assert float(rows[-1]["energy_j"]) == pytest.approx(s["energy_j"])
    assert png.stat().st_size > 10_000


def test_compare_and_design(uvsitl, tmp_path):
    png = tmp_path / "cmp.png"
    out = uvsitl("compare", "--target", "5", "--plot", str(png), "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    rows = d["planners"]
    assert list(rows) == ["eet", "time-optimal"] and d["reference"] == "eet"
    assert "thrust.U2 < planner.boost_thrust" in d["skipped"]["eet-boost"]  # the paper's U2 leaves no boost room
    assert rows["eet"]["planned_arrival_s"] > rows["time-optimal"]["planned_arrival_s"]
    assert rows["eet"]["energy_to_arrival_j"] < rows["time-optimal"]["energy_to_arrival_j"]
    assert rows["time-optimal"]["energy_ratio"] == pytest.approx(
        rows["time-optimal"]["energy_to_arrival_j"] / rows["eet"]["energy_to_arrival_j"])
    assert png.exists()
    out = uvsitl("compare", "--target", "5", "--plot", str(png), "--set", "thrust.U2=11.71")
    assert out.returncode == 0, out.stderr
    table = {line.split()[0]: line.split() for line in out.stdout.splitlines()[1:4]}
    assert list(table) == ["eet", "time-optimal", "eet-boost"] and out.stderr == ""
    assert float(table["eet-boost"][-1]) < 1.0 and float(table["eet-boost"][-2]) < 1.0  # less energy, sooner
    out = uvsitl("design", "--target", "12", "--json")
    d = json.loads(out.stdout)
    assert 6.0 < d["optimal_U2_n"] < 100.0
    assert d["optimal_energy_per_m_j"] <= d["configured_energy_per_m_j"]
    assert d["worst_case_arrival_s"] >= d["nominal_arrival_s"]


@pytest.mark.parametrize("args,fragment", [
    (["plan", "--target", "nan"], "must be finite"),
    (["plan", "--target", "500"], "outside [0, 100] m"),
    (["plan", "--target", "5", "--set", "thrust.U2=5"], "cannot descend"),
    (["plan", "--target", "5", "--set", "vehicle.X=5"], "unknown key 'vehicle.X'"),
    (["simulate", "--target", "5", "--config", "/nonexistent.yaml"], "cannot read config file"),
    (["simulate", "--target", "5", "--uncertainty", "1.5"], "--uncertainty must be in [0, 1)"),
    (["simulate", "--target", "5", "--planner", "eet-boost"], "--planner eet-boost: planner.kind eet-boost needs"),
    (["simulate", "--target", "5", "--dt", "-1"], "--dt -1: 'simulate.dt' must be"),
    (["compare", "--target", "5", "--planners", "eet", "eet-boost"], "--planners eet-boost: planner.kind eet-boost"),
    (["compare", "--target", "0"], "no dive to compare"),
])
def test_bad_input_is_one_line_exit_2(uvsitl, tmp_path, args, fragment):
    written = tmp_path / "x.csv"
    extra = ["--out", str(written)] if args[0] == "simulate" else ["--json"]
    out = uvsitl(*args, *extra)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    last = out.stderr.strip().splitlines()[-1]  # argparse prints its usage above; the error is one line
    assert last.startswith("uvsitl") and fragment in last
    assert out.stdout == ""
    assert not written.exists()
