"""sin(x) as plain arithmetic, so the compiler vectorises the plant across the Monte-Carlo's vehicles.

numba calls libm's scalar sin, which no loop over vehicles can vectorise (llvmlite ships no vector math
library), and the plant takes seven sines a step (Eqs. 48-51). sine() reduces x by Cody and Waite's method,
r = x - n pi with n = round(x / pi) and pi split in three parts (the first two of 26 bits, so n pi is exact
for |n| < 2^27), then sums sin's Taylor series on |r| <= pi / 2 to the term r^21 (the next is below 1.3e-18)
by Estrin's scheme, whose shorter dependency chain overlaps better than Horner's. For |x| < 4e8 rad it is
within 4e-16 of math.sin (tests/world/test_sine.py), every operation a multiply, add or compare: an AVX2 core
takes four lanes at once. It is compiled as a function of its own (counted=False; it takes no arrays): numba
would otherwise copy it into each of its thirty-odd call sites before LLVM sees any, which took the SITL's
first compile from 26 s to 42 s; LLVM still inlines it, and the Monte-Carlo's loop still vectorises.
"""

from __future__ import annotations

import math
from fractions import Fraction

from firmware_sim.jit import kernel

_PI = Fraction("3.14159265358979323846264338327950288419716939937510582097494459")


def _leading(x: Fraction, bits: int) -> float:
    """x rounded toward zero to its leading `bits` significant bits: a float whose products with small
    integers are exact."""
    mantissa, exponent = math.frexp(float(x))
    return math.ldexp(math.floor(math.ldexp(mantissa, bits)), exponent - bits)


PI_1 = _leading(_PI, 26)
PI_2 = _leading(_PI - Fraction(PI_1), 26)
PI_3 = float(_PI - Fraction(PI_1) - Fraction(PI_2))
INV_PI = float(1 / _PI)
ROUND = 1.5 * 2.0 ** 52  # (y + ROUND) - ROUND rounds y to the nearest integer for |y| < 2^51
S1, S2, S3, S4, S5, S6, S7, S8, S9, S10, S11 = ((-1) ** k / math.factorial(2 * k + 1) for k in range(1, 12))


@kernel(counted=False)
def sine(x: float) -> float:
    """sin(x) for x in rad (NaN and +-inf give NaN), to 4e-16 for |x| < 4e8."""
    n = (x * INV_PI + ROUND) - ROUND
    r = ((x - n * PI_1) - n * PI_2) - n * PI_3
    y = r * r
    y2 = y * y
    y4 = y2 * y2
    series = ((S1 + S2 * y) + (S3 + S4 * y) * y2) + ((S5 + S6 * y) + (S7 + S8 * y) * y2) * y4 \
        + ((S9 + S10 * y) + S11 * y2) * (y4 * y4)
    s = r + r * y * series
    odd = n != 2.0 * ((0.5 * n + ROUND) - ROUND)  # sin(x) = (-1)^n sin(r)
    return -s if odd else s
