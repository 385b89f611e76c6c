"""uvsitl sweep: a grid of --set values, a Monte Carlo a cell, whose rows are what `uvsitl montecarlo` gives."""

import csv
import json

import pytest

from uvsitl.cli import main
from uvsitl.offline.sweep import COLUMNS, parse_grid, pareto_front

DIVE = ["--target", "1", "--dt", "0.005", "--runs", "40", "--seed", "4", "--uncertainty", "0.5"]
GRID = {"controller.lambda": ("2", "8"), "thrust.U2": ("30", "46")}


def test_a_bad_grid_from_the_command_line_is_one_line_without_a_traceback(uvsitl):
    out = uvsitl("sweep", "--target", "1", "--runs", "3", "--grid", "uncertainty.amplitude=0.2,0.5")
    assert out.returncode == 2 and out.stdout == "" and "Traceback" not in out.stderr
    assert out.stderr == ("uvsitl: error: --grid uncertainty.amplitude=0.2,0.5: unknown key 'uncertainty.amplitude' "
                          "(known: a, disturbance, disturbance_omega, disturbance_phase)\n")


def in_process(capsys, *args):
    """The JSON `uvsitl ARGS` prints, run in this process (the command's own code, without a process start)."""
    capsys.readouterr()
    assert main(list(args)) == 0
    return json.loads(capsys.readouterr().out)


def test_a_2x2_sweep_is_four_montecarlo_runs(uvsitl, tmp_path, capsys):
    grid = [f"--grid={key}={','.join(values)}" for key, values in GRID.items()]
    out = uvsitl("sweep", *DIVE, *grid, "--scheduler", "local", "--workers", "2", "--chunk-runs", "25",
                 "--out", str(tmp_path), "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    cells = report["cells"]
    assert [list(c["params"].values()) for c in cells] == [[2.0, 30.0], [2.0, 46.0], [8.0, 30.0], [8.0, 46.0]]
    for cell in cells:
        sets = [f"--set={key}={value!r}" for key, value in cell["params"].items()]
        mc = in_process(capsys, "montecarlo", *DIVE, *sets, "--json")
        for column, name, q in COLUMNS:
            assert cell[column] == (mc[name] if q is None else mc[name][q]), (cell["params"], column)
    assert report["pareto_front"] and set(report["pareto_front"]) <= set(range(4))
    with open(tmp_path / "sweep.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 4 and float(table[3]["energy_p50_j"]) == cells[3]["energy_p50_j"]
    assert json.loads((tmp_path / "sweep.json").read_text())["cells"] == cells
    for png in ("heatmaps.png", "pareto.png"):
        assert (tmp_path / png).stat().st_size > 20_000, png
    again = in_process(capsys, "sweep", *DIVE, *grid, "--chunk-runs", "25", "--out", str(tmp_path), "--json")
    assert again["flown_runs"] == 0 and again["kept_runs"] == 5 * 40 and again["cells"] == cells


@pytest.mark.parametrize("grid, message", [
    ("controller.lamda=1,2", "--grid controller.lamda=1,2: unknown key 'controller.lamda' (known: lambda,"),
    ("control.lambda=1,2", "--grid control.lambda=1,2: unknown section 'control'"),
    ("controller.lambda=1,-2",
     "--grid controller.lambda=1,-2: 'controller.lambda' must be in [0.001, 100] 1/s (SMC_LAMBDA), got -2"),
    ("controller.lambda=1,x", "'controller.lambda' must be float, got 'x'"),
    ("controller.lambda", "--grid controller.lambda: expected section.key=V1,V2,..."),
    ("controller.lambda=1,,2", "expected section.key=V1,V2,..."),
    ("thrust.U2=30,120", "thrust.U2 must lie within [thrust.min, thrust.max]"),
])
def test_a_bad_grid_is_one_line_and_exit_2(grid, message, capsys):
    assert main(["sweep", "--target", "1", "--runs", "3", "--grid", grid]) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.count("\n") == 1 and message in out.err, out.err


def test_a_repeated_axis_or_value_is_refused(config):
    from uvsitl.config import ConfigError

    with pytest.raises(ConfigError, match="already an axis"):
        parse_grid(["controller.lambda=1,2", "controller.lambda=3"], config)
    with pytest.raises(ConfigError, match="repeated"):
        parse_grid(["controller.lambda=1,1.0"], config)


def test_the_pareto_front_keeps_the_rows_nothing_beats():
    rows = [{"energy_p50_j": e, "arrival_p50_s": t} for e, t in
            ((400, 5.0), (430, 4.7), (410, 5.1), (430, 4.7), (None, None), (390, 6.0))]
    assert pareto_front(rows) == [0, 1, 3, 5]  # 2 is beaten by 0; equal rows 1 and 3 both stay; 4 never arrived
