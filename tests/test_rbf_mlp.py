"""RBF network with the minimal-learning-parameter bound (Eqs. 34, 40, 42) and its adaptive law
(Eq. 46): phi(z) = ||psi(z)|| + 1 and dTheta_i/dt = a_i phi^2 Y_ei^2 + s chi_i Theta_i, with the
leakage sign s = -1 repaired (R3) and +1 as printed.

The adaptation is integrated as ``pefc_step`` does it: one Euler step of Ts = 10 ms per sample.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from marine_ftc.controllers.pefc import PEFCConfig, RBFConfig
from marine_ftc.controllers.rbf import grid_centers, mlp_rate, rbf_phi

FAST = settings(deadline=None)
RBF = RBFConfig()
CENTERS = grid_centers(RBF.centers_u, RBF.centers_v, RBF.centers_r)
CFG = PEFCConfig()
TS = 0.01

velocity = st.floats(min_value=-20.0, max_value=20.0, allow_nan=False)


def psi(z, centers, width):
    d2 = ((np.asarray(z)[None, :] - centers) ** 2).sum(axis=1)
    return np.exp(-d2 / (2.0 * width * width))


def test_grid_has_the_documented_nodes():
    assert CENTERS.shape == (4 * 3 * 3, 3)
    assert {tuple(c) for c in CENTERS} == {(u, v, r) for u in RBF.centers_u
                                          for v in RBF.centers_v for r in RBF.centers_r}


@FAST
@given(velocity, velocity, velocity, st.floats(min_value=0.05, max_value=10.0))
def test_phi_is_one_plus_norm_of_psi(u, v, r, width):
    z = np.array([u, v, r])
    phi = rbf_phi(z, CENTERS, width)
    expected = 1.0 + np.linalg.norm(psi(z, CENTERS, width))
    assert phi == pytest.approx(expected, rel=1e-12)
    assert 1.0 <= phi <= 1.0 + math.sqrt(CENTERS.shape[0]) + 1e-12


@FAST
@given(st.lists(st.tuples(velocity, velocity, velocity), min_size=1, max_size=12),
       st.tuples(velocity, velocity, velocity), st.floats(min_value=0.05, max_value=10.0))
def test_phi_on_arbitrary_centres(centres, z, width):
    c = np.ascontiguousarray(centres, dtype=float)
    z = np.array(z)
    phi = rbf_phi(z, c, width)
    assert phi >= 1.0
    assert phi == pytest.approx(1.0 + np.linalg.norm(psi(z, c, width)), rel=1e-12)


def test_phi_at_a_centre_and_far_away():
    phi_c = rbf_phi(np.array([0.0, 0.0, 0.0]), CENTERS, RBF.width)
    assert phi_c > 2.0  # the node at the origin contributes 1 on its own
    assert rbf_phi(np.array([1e3, 1e3, 1e3]), CENTERS, RBF.width) == 1.0  # psi -> 0: phi -> 1


@FAST
@given(st.floats(0.0, 1.0), st.floats(1.0, 7.0), st.floats(-2.0, 2.0), st.floats(0.0, 1.0),
       st.floats(0.0, 100.0), st.sampled_from([-1.0, 1.0]))
def test_mlp_rate_is_eq46(a, phi, ye, chi, theta, sign):
    assert mlp_rate(a, phi, ye, chi, theta, sign) == pytest.approx(
        a * phi * phi * ye * ye + sign * chi * theta, rel=1e-12, abs=1e-15)


def simulate_theta(leak_sign, ye_seq, phi_seq, axis=0, theta0=None):
    a, chi = CFG.a[axis], CFG.mlp_leakage[axis]
    th = CFG.theta_hat0 if theta0 is None else theta0
    out = np.empty(len(ye_seq))
    for k, (ye, phi) in enumerate(zip(ye_seq, phi_seq, strict=True)):
        th = th + TS * mlp_rate(a, phi, ye, chi, th, leak_sign)
        out[k] = th
    return out


def bounded_inputs(seed, n, ye_max):
    rng = np.random.default_rng(seed)
    # piecewise-constant bounded velocity errors and nodes, held 0.5 s at a time
    ye = np.repeat(rng.uniform(-ye_max, ye_max, n // 50 + 1), 50)[:n]
    z = np.repeat(rng.uniform(-2.0, 2.0, (n // 50 + 1, 3)), 50, axis=0)[:n]
    phi = np.array([rbf_phi(np.ascontiguousarray(zz), CENTERS, RBF.width) for zz in z[::50]])
    return ye, np.repeat(phi, 50)[:n]


@settings(deadline=None, max_examples=10)
@given(st.integers(0, 2**32 - 1), st.floats(0.01, 1.0), st.sampled_from([0, 1, 2]),
       st.floats(0.0, 50.0))
def test_theta_hat_with_leakage_stays_bounded(seed, ye_max, axis, theta0):
    """Repaired (s = -1): Theta_hat <= max(Theta0, a phi_max^2 Ye_max^2 / chi) for all time.

    With Euler, Theta' = (1 - Ts chi) Theta + Ts a phi^2 Ye^2 maps [0, B] into itself.
    """
    n = 30000  # 300 s = 6 leakage time constants (1/chi = 50 s)
    ye, phi = bounded_inputs(seed, n, ye_max)
    th = simulate_theta(-1.0, ye, phi, axis, theta0)
    a, chi = CFG.a[axis], CFG.mlp_leakage[axis]
    bound = max(theta0, a * phi.max() ** 2 * ye_max**2 / chi)
    assert np.all(np.isfinite(th))
    assert th.min() >= 0.0
    assert th.max() <= bound * (1.0 + 1e-12)
    # and it forgets its initial value: Theta0 decays like exp(-chi t)
    assert th[-1] <= theta0 * math.exp(-chi * 300.0) * 1.01 + a * phi.max() ** 2 * ye_max**2 / chi


def test_theta_hat_printed_leakage_grows_exponentially():
    """Printed (s = +1): the same bounded input, Theta_hat grows like exp(chi t)."""
    n = 30000
    ye, phi = bounded_inputs(1, n, 0.1)
    rep = simulate_theta(-1.0, ye, phi, theta0=1.0)
    prt = simulate_theta(+1.0, ye, phi, theta0=1.0)
    chi = CFG.mlp_leakage[0]
    t = (np.arange(n) + 1) * TS
    # growth rate between 100 s and 300 s
    i1, i2 = np.searchsorted(t, 100.0), n - 1
    rate = math.log(prt[i2] / prt[i1]) / (t[i2] - t[i1])
    assert rate == pytest.approx(chi, rel=0.05)
    assert prt[-1] >= math.exp(chi * 300.0) * 0.99  # >= Theta0 e^(chi t) = 403
    assert prt[-1] > 50.0 * rep.max()


def test_theta_hat_printed_leakage_grows_even_without_error():
    """With Y_e = 0 the printed law is dTheta/dt = chi Theta: pure exponential, rate chi."""
    n = 20000
    th = simulate_theta(+1.0, np.zeros(n), np.ones(n), theta0=1.0)
    assert th[-1] == pytest.approx((1.0 + TS * CFG.mlp_leakage[0]) ** n, rel=1e-9)
    rep = simulate_theta(-1.0, np.zeros(n), np.ones(n), theta0=1.0)
    assert rep[-1] == pytest.approx((1.0 - TS * CFG.mlp_leakage[0]) ** n, rel=1e-9)
