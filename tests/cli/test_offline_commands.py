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


def test_simulate_flies_arduSubs_controller_when_asked(uvsitl, tmp_path):
    png = tmp_path / "psc.png"
    out = uvsitl("simulate", "--target", "3", "--controller", "ardusub", "--duration", "30", "--plot", str(png),
                 "--json")
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["controller"] == "ardusub" and abs(s["final_depth_m"] - 3.0) < 0.02 and png.stat().st_size > 10_000
    text = uvsitl("simulate", "--target", "3", "--set", "controller.kind=ardusub")
    assert text.returncode == 0 and text.stdout.startswith("ArduSub's depth controller, against plan I"), text.stdout


def test_compare_controllers_tables_both_on_one_dive_and_plots_them(uvsitl, tmp_path):
    png = tmp_path / "controllers.png"
    out = uvsitl("compare", "--target", "5", "--controllers", "smc,ardusub", "--hold", "10", "--plot", str(png),
                 "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    rows = d["controllers"]
    assert list(rows) == ["smc", "ardusub"] and png.stat().st_size > 10_000
    for kind, row in rows.items():
        assert row["controller"] == kind and 0.0 < row["arrival_time_s"] < d["hold_from_s"] + 10.0
        assert 0.0 < row["energy_to_arrival_j"] < row["energy_j"] and row["hold_rms_m"] < 0.02
        assert row["at_bounds_s"] >= 0.0 and row["overshoot_m"] >= 0.0
    assert rows["smc"]["energy_j"] < rows["ardusub"]["energy_j"]  # the paper's claim, on this dive
    assert rows["smc"]["overshoot_m"] < 0.02 < rows["ardusub"]["overshoot_m"]  # ArduSub's default gains, 89 kg
    text = uvsitl("compare", "--target", "5", "--controllers", "ardusub,smc", "--plot", str(png))
    assert text.returncode == 0 and [line.split()[0] for line in text.stdout.splitlines()[1:3]] == ["ardusub", "smc"]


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
    (["compare", "--target", "5", "--controllers", "smc,pid"],
     "--controllers: 'smc,pid': expected distinct kinds of smc, ardusub"),
    (["compare", "--target", "5", "--controllers", "smc", "--hold", "0"], "--hold 0 must be > 0 s"),
    (["simulate", "--target", "5", "--set", "controller.kind=pid"], "'controller.kind' must be smc or ardusub"),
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
