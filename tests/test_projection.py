"""Proportional logarithmic projection, paper Eq. 15-17 and Lemma 3 (inequality (11)/(16)).

P(theta) = theta_max sig(theta) ln(|theta| + 1) / ln(theta_max + 1) (Eq. 15); its inverse; the
projection error e_theta = P(theta)/theta_max - sigma theta (Eq. 17).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from marine_ftc.controllers.projection import (
    log_projection,
    log_projection_inverse,
    log_projection_vec,
    projection_error,
)
from marine_ftc.thrusters import PAPER_THETA_MAX

TM = float(PAPER_THETA_MAX)  # 1000 N on the paper's vehicle
#: numba kernels load at first call: no per-example deadline
FAST = settings(deadline=None)

thetas = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
theta_maxes = st.floats(min_value=1.0, max_value=1e4, allow_nan=False)
zetas = st.floats(min_value=0.0, max_value=1.0)


def reference_P(theta: float, tm: float) -> float:
    """Eq. 15 written independently of the implementation."""
    return tm * math.copysign(1.0, theta) * math.log1p(abs(theta)) / math.log1p(tm)


@FAST
@given(thetas, theta_maxes)
def test_projection_is_odd(theta, tm):
    assert log_projection(-theta, tm) == -log_projection(theta, tm)


@FAST
@given(thetas, theta_maxes)
def test_projection_matches_eq15(theta, tm):
    assert log_projection(theta, tm) == pytest.approx(reference_P(theta, tm), rel=1e-12, abs=1e-12)


@FAST
@given(theta_maxes)
def test_fixed_points_zero_and_theta_max(tm):
    assert log_projection(0.0, tm) == 0.0
    assert log_projection(tm, tm) == pytest.approx(tm, rel=1e-14)
    assert log_projection(-tm, tm) == pytest.approx(-tm, rel=1e-14)


def test_documented_values_and_unbounded_beyond_theta_max():
    # docs/interpretation.md: P(3) = 200 N, P(10) = 347 N, P(1e4) = 1333 N for theta_max = 1000 N
    assert log_projection(3.0, TM) == pytest.approx(200.66, abs=0.01)
    assert log_projection(10.0, TM) == pytest.approx(347.08, abs=0.01)
    assert log_projection(1e4, TM) == pytest.approx(1333.1, abs=0.1)
    assert log_projection(1e4, TM) > TM  # not a saturation: the thruster's own limit still applies


@FAST
@given(thetas, st.floats(min_value=1e-6, max_value=1e6), theta_maxes)
def test_strictly_increasing(a, gap, tm):
    # a gap large enough to be resolved in floating point at |theta| <= 2e6
    b = a + gap * (1.0 + abs(a))
    assert log_projection(b, tm) > log_projection(a, tm)


def test_strictly_increasing_on_a_dense_grid():
    grid = np.concatenate([-np.logspace(6, -6, 4000), [0.0], np.logspace(-6, 6, 4000)])
    p = np.array([log_projection(x, TM) for x in grid])
    assert np.all(np.diff(p) > 0.0)
    np.testing.assert_allclose(log_projection_vec(grid, TM), p, rtol=1e-13, atol=1e-12)


@FAST
@given(thetas, theta_maxes)
def test_inverse_of_projection(theta, tm):
    back = log_projection_inverse(log_projection(theta, tm), tm)
    assert back == pytest.approx(theta, rel=1e-9, abs=1e-12)


@FAST
@given(st.floats(min_value=-3.0, max_value=3.0), theta_maxes)
def test_projection_of_inverse(frac, tm):
    thrust = frac * tm  # up to 3 theta_max: P^-1 stays finite (expm1 of <= 3 ln(tm+1))
    assert log_projection(log_projection_inverse(thrust, tm), tm) == pytest.approx(
        thrust, rel=1e-12, abs=1e-9 * tm)


def test_inverse_of_theta_max_is_theta_max():
    # what R11 relies on: clipping theta to +-P^-1(theta_max) = +-theta_max
    assert log_projection_inverse(TM, TM) == pytest.approx(TM, rel=1e-12)
    assert log_projection_inverse(-TM, TM) == pytest.approx(-TM, rel=1e-12)


@FAST
@given(st.floats(min_value=-1.0, max_value=1.0), zetas, theta_maxes)
def test_inequality_11_16(frac, zeta, tm):
    """zeta p >= p + zeta - 1 for zeta in [0, 1] and p = P(theta)/theta_max in [-1, 1]."""
    theta = frac * tm  # |theta| <= theta_max  <=>  |p| <= 1
    p = log_projection(theta, tm) / tm
    assert -1.0 - 1e-15 <= p <= 1.0 + 1e-15
    tol = 1e-12
    assert zeta * p >= p + zeta - 1.0 - tol  # (11), rearranged
    assert -zeta * p <= -p + 1.0 - zeta + tol  # (11) as printed
    # (16): the same multiplied by theta_max, in thrust units
    assert zeta * tm * p >= tm * (p + zeta - 1.0) - tol * tm


@FAST
@given(st.floats(min_value=1.001, max_value=100.0), st.floats(min_value=0.0, max_value=0.99))
def test_inequality_fails_beyond_theta_max(ratio, zeta):
    """Outside |theta| <= theta_max (p > 1) (11) is false for zeta < 1: Lemma 3 needs the range."""
    p = log_projection(ratio * TM, TM) / TM
    assert p > 1.0
    assert zeta * p < p + zeta - 1.0


@FAST
@given(thetas, theta_maxes, st.floats(min_value=1e-3, max_value=1.0))
def test_projection_error_is_eq17(theta, tm, sigma):
    e = projection_error(theta, tm, sigma)
    expected = reference_P(theta, tm) / tm - sigma * theta
    assert e == pytest.approx(expected, rel=1e-9, abs=1e-12 * (1.0 + abs(sigma * theta)))
    # Eq. 17's decomposition of the bound of Eq. 16: P/theta_max = sigma theta + e_theta
    assert log_projection(theta, tm) / tm == pytest.approx(sigma * theta + e, rel=1e-9, abs=1e-12)


@FAST
@given(thetas, zetas)
def test_eq17_chain(theta, zeta):
    """theta_max (p + zeta - 1) = theta_max (sigma theta + e_theta + zeta - 1), Eq. 17's chain."""
    sigma = 0.1
    p = log_projection(theta, TM) / TM
    e = projection_error(theta, TM, sigma)
    lhs = TM * (p + zeta - 1.0)
    rhs = TM * sigma * theta + TM * e + TM * zeta - TM
    assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-9 * (1.0 + TM * abs(sigma * theta)))


def test_linearisation_is_tight_only_near_one():
    """sigma = 0.1 makes sigma*theta match P/theta_max at |theta| ~ 1 (Eq. 17 remark)."""
    assert projection_error(0.0, TM, 0.1) == 0.0
    assert abs(projection_error(1.0, TM, 0.1)) < 1e-3
    assert abs(projection_error(-1.0, TM, 0.1)) < 1e-3
    # far from 1 the linearisation is poor (what R12 repairs):
    # P(10) = 347 N where sigma theta_max 10 = 1000 N
    assert projection_error(10.0, TM, 0.1) == pytest.approx(0.347 - 1.0, abs=1e-3)


@settings(max_examples=50, deadline=None)
@given(st.lists(thetas, min_size=1, max_size=50), theta_maxes)
def test_vectorised_matches_scalar(values, tm):
    vec = log_projection_vec(np.array(values), tm)
    scal = np.array([log_projection(v, tm) for v in values])
    np.testing.assert_allclose(vec, scal, rtol=1e-12, atol=1e-12)


def test_relative_precision_near_zero():
    """Regression: np.log(|theta| + 1) gave P(1e-20) = 0 (not strictly increasing through 0);
    log1p (commit 3ce886f) keeps full relative precision."""
    for theta in (1e-20, 1e-12, 1e-9):
        assert log_projection(theta, TM) == pytest.approx(reference_P(theta, TM), rel=1e-12)
    assert log_projection(1e-20, TM) > 0.0  # strictly increasing through 0
