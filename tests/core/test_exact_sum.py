"""The accumulator behind the angular-momentum projection's global sums (src/core/exact_sum.h):
exact (an integer multiple of 2^-1074 per quantity, rounded to double once), so its result does
not depend on the order of the terms -- which is what makes trajectories bitwise identical on any
number of ranks, threads and after restarts. Checked through the LAMMPS-free core library against
math.fsum (the correctly rounded sum) on adversarial inputs and under permutations."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from _physics_helpers import core


def exact_sum(x, nth=1):
    lib = core()
    f = lib.pfsph_exact_sum
    f.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_int, ctypes.c_int]
    f.restype = ctypes.c_double
    a = np.ascontiguousarray(x, dtype=float)
    return f(a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), len(a), nth)


def ulps(a, b):
    return abs(a - b) / max(math.ulp(max(abs(a), abs(b))), 5e-324)


@pytest.mark.parametrize(
    "x,expected",
    [
        ([], 0.0),
        ([0.0, -0.0], 0.0),
        ([1e300, 1.0, -1e300], 1.0),  # catastrophic cancellation: plain summation gives 0
        ([1.0, 1e-300, -1.0], 1e-300),
        ([5e-324] * 10, 5e-323),  # subnormals
        ([-1.5, -2.25, 0.5], -3.25),
        ([2.0**1000, 2.0**1000, -(2.0**1001)], 0.0),
        ([0.1] * 10, math.fsum([0.1] * 10)),
    ],
)
def test_exact_cases(x, expected):
    assert exact_sum(x) == expected


def test_random_wide_range_matches_fsum_and_is_order_independent():
    rng = np.random.default_rng(7)
    for trial in range(20):
        n = int(rng.integers(1, 3000))
        x = rng.standard_normal(n) * 10.0 ** rng.integers(-200, 200, size=n)
        if trial % 3 == 0:  # heavy cancellation: the sum is tiny
            x = np.concatenate([x, -x[::-1], [rng.standard_normal() * 1e-250]])
        ref = math.fsum(x)
        s = exact_sum(x)
        assert ulps(s, ref) <= 1, (trial, s, ref)
        for _ in range(3):
            assert exact_sum(rng.permutation(x)) == s  # bitwise, whatever the order
        assert exact_sum(x, nth=2) == s


def test_physical_magnitudes_bitwise_under_permutation():
    """Sums of the projection's kinds of terms (volumes, moments, forces) mixed in one quantity:
    correctly rounded to 1 ulp, and bitwise the same in any order."""
    rng = np.random.default_rng(3)
    x = np.concatenate(
        [rng.uniform(1e-6, 1e-5, 4000), rng.standard_normal(4000) * 1e4, rng.standard_normal(4000) * 1e-9]
    )
    whole = exact_sum(x)
    assert ulps(whole, math.fsum(x)) <= 1
    perm = rng.permutation(len(x))
    assert exact_sum(x[perm]) == whole
