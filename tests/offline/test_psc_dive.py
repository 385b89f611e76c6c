"""The offline ArduSub-controller dive (uvsitl.offline.psc_dive): its figures on a short dive, and bad options refused."""

import math

import numpy as np
import pytest

from firmware_sim.control.ardusub_psc import PscParams
from uvsitl.offline.psc_dive import TOLERANCE_M, dive_figures, fly_psc_dive, main


def test_a_short_dive_arrives_and_its_figures_agree_with_its_trace(config):
    t, z, u = fly_psc_dive(config, 3.0, 30.0, PscParams())
    figures = dive_figures(t, z, u, 3.0, config, 20.0)
    arrived = t >= figures["arrival_time_s"]
    assert 0.0 < figures["arrival_time_s"] < 20.0
    assert np.all(np.abs(z[arrived] - 3.0) <= TOLERANCE_M) and abs(z[~arrived][-1] - 3.0) > TOLERANCE_M
    assert figures["overshoot_m"] == pytest.approx(max(np.max(z) - 3.0, 0.0))
    assert 0.0 < figures["energy_to_arrival_j"] < figures["energy_j"]
    assert figures["hold_rms_m"] < 0.02 and math.isfinite(figures["hold_rms_m"])
    assert figures["thrust_max_n"] <= config.thrust().max_n and figures["thrust_min_n"] >= config.thrust().min_n


@pytest.mark.parametrize("argv", [["--target", "12", "--param", "nope=1"], ["--target", "12", "--param", "accz_p=x"],
                                  ["--target", "-1"], ["--target", "12", "--hold-from", "90"]])
def test_bad_options_exit_2_with_one_line(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
