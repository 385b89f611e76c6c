"""uvsitl.world.sine against math.sin: the plant's sine, compiled and as plain Python."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from firmware_sim.jit import kernel
from uvsitl.world.sine import sine


@kernel
def sines(x: np.ndarray, out: np.ndarray) -> None:
    """out[i] = sine(x[i]), a loop the compiler vectorises."""
    for i in range(x.size):
        out[i] = sine(x[i])


@pytest.mark.parametrize("reach", [4.0, 1e2, 1e4, 1e6, 4e8])
def test_the_compiled_sine_is_within_4e_16_of_math_sin(reach):
    x = np.random.default_rng(7).uniform(-reach, reach, 200_000)
    out = np.empty_like(x)
    sines(x, out)
    assert np.max(np.abs(out - np.sin(x))) <= 4e-16


@given(st.floats(-4e8, 4e8))
def test_the_plain_python_sine_is_within_4e_16_of_math_sin(x):
    assert abs(sine.py_func(x) - math.sin(x)) <= 4e-16


def test_exact_points_and_non_finite_inputs():
    f = sine.py_func
    assert f(0.0) == 0.0 and f(math.pi / 2) == 1.0 and f(-math.pi / 2) == -1.0
    assert abs(f(math.pi)) < 2e-16 and f(1e-300) == 1e-300
    assert all(math.isnan(f(x)) for x in (math.nan, math.inf, -math.inf))
