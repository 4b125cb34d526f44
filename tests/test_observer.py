"""Levant's first-order robust exact differentiator (Lemma 1) and the terminal sliding-mode
disturbance observer (Eqs. 20-24), on known signals and on a synthetic plant.

The synthetic plant is ``dY/dt = a_model + D(t)`` on three axes: ``a_model`` is what the
observer is told (piecewise constant per sample, like a held command), ``D`` is what it must
find.  The plant is integrated exactly over each 10 ms sample (``a_model`` constant, ``D``
constant or sinusoidal, both integrable in closed form), and the observer is run the way
``pefc_step`` runs it: at each sample ``Delta = Y - Y_hat``, its derivative ``w`` from
``levant_step_implicit`` at h = Ts, then ``tsmo_propagate`` with ``D_ref`` = the mean D_hat of
the previous sample, ``substeps`` predictive sub-steps and the H_hat bound of the defaults.
"""

from __future__ import annotations

import numpy as np
import pytest

from marine_ftc.controllers.observer import levant_step, levant_step_implicit, tsmo_propagate
from marine_ftc.controllers.pefc import ObserverConfig

OBS = ObserverConfig()  # the shipped observer table and differentiator gains
# the test signal sin t + 0.5 sin 1.3 t has |f''| <= 1.85: L = 5 bounds it (Levant's condition)
L_D, LAM1, LAM0 = 5.0, OBS.differentiator_lambda1, OBS.differentiator_lambda0
TS = 0.01  # controller sample time of every scenario (s)


def signal(t):
    """f(t) = 1 + sin t + 0.5 sin 1.3t: an offset the differentiator must not see, |f''| <= 1.85."""
    return 1.0 + np.sin(t) + 0.5 * np.sin(1.3 * t)


def dsignal(t):
    return np.cos(t) + 0.65 * np.cos(1.3 * t)


def run_differentiator(step, h, T, L=L_D):
    z = np.zeros(2)  # starts at 0 while f(0) = 1 and f'(0) = 1.65
    t = np.arange(round(T / h)) * h
    z1 = np.empty_like(t)
    for k in range(t.size):
        step(z, float(signal(t[k])), h, L, LAM1, LAM0)
        z1[k] = z[1]
    return t, z1


def test_levant_needs_l_above_the_second_derivative_bound():
    """Lemma 1's condition, shown on the signal itself: its |f''| stays below L_D (measured, not
    assumed), and a differentiator whose L is below sup |f''| loses the derivative."""
    t = np.linspace(0.0, 60.0, 600_001)
    h = t[1] - t[0]
    f2 = np.diff(signal(t), 2) / h**2
    assert np.abs(f2).max() <= L_D
    errs = []
    for L in (L_D, 0.2 * np.abs(f2).max()):
        tt, z1 = run_differentiator(levant_step_implicit, TS, 12.0, L=L)
        errs.append(np.abs(z1 - dsignal(tt))[tt >= 3.0].max())
    assert errs[0] <= 0.01  # L above the bound: tracks (see the implicit test below)
    assert errs[1] >= 10 * errs[0]  # L below it: the differentiator cannot follow f'


@pytest.mark.parametrize("h, bound", [(1e-3, 0.02), (2e-4, 0.004)])
def test_explicit_levant_recovers_derivative(h, bound):
    """Explicit Euler with a small step: |z1 - f'| <= bound (about 4 L h) after 3 s."""
    t, z1 = run_differentiator(levant_step, h, 8.0)
    err = np.abs(z1 - dsignal(t))
    assert err[t >= 3.0].max() <= bound
    # finite-time convergence: within 0.05 from 1.5 s on
    assert err[t >= 1.5].max() <= 0.05


def test_explicit_levant_error_shrinks_with_step():
    errs = []
    for h in (1e-3, 2e-4):
        t, z1 = run_differentiator(levant_step, h, 6.0)
        errs.append(np.abs(z1 - dsignal(t))[t >= 3.0].max())
    assert errs[1] < 0.4 * errs[0]


def test_implicit_levant_at_sample_rate_recovers_derivative():
    """Implicit Euler at h = Ts = 10 ms (the controller's discretisation).

    After the transient |z1(t) - f'(t)| <= 0.01 (about h sup|f''| / 2: z1 settles on the
    backward difference, i.e. on f' half a step back), and |z1(t) - f'(t - h/2)| <= 1e-4.
    """
    h = TS
    t, z1 = run_differentiator(levant_step_implicit, h, 12.0)
    late = t >= 3.0
    assert np.abs(z1 - dsignal(t))[late].max() <= 0.01
    assert np.abs(z1 - dsignal(t - 0.5 * h))[late].max() <= 1e-4
    assert np.abs(z1 - dsignal(t))[t >= 1.5].max() <= 0.05  # finite-time transient < 1.5 s


def test_implicit_levant_is_exact_on_a_ramp():
    z = np.array([0.0, 0.0])
    h = TS
    for k in range(400):
        levant_step_implicit(z, 2.0 + 0.7 * k * h, h, L_D, LAM1, LAM0)
    assert z[1] == pytest.approx(0.7, abs=1e-12)
    assert z[0] == pytest.approx(2.0 + 0.7 * 399 * h, abs=1e-12)


def test_implicit_levant_does_not_chatter_on_a_constant():
    z = np.array([0.0, 0.0])
    out = []
    for _ in range(300):
        levant_step_implicit(z, 3.0, TS, L_D, LAM1, LAM0)
        out.append(z[1])
    tail = np.array(out[200:])
    assert np.all(tail == tail[0])  # no chattering: the output is frozen, not oscillating
    assert abs(tail[0]) <= 1e-12
    assert z[0] == 3.0


# ------------------------------------------------------------------ TSM observer, synthetic plant

def a_model_of(t):
    """The known part of the acceleration (what the observer is told), held over each sample."""
    return np.array([0.1 * np.sin(0.5 * t), -0.05, 0.02 * np.cos(t)])


def run_observer(D_kind, T=15.0, n_sub=None, predictive=True, h_bound=True):
    """Return (t, D_hat after each sample, D(t) at each sample instant, H_hat history).

    ``D_kind``: ("const", D) or ("sin", A, omega).
    """
    b = np.array(OBS.b)
    eps = np.array(OBS.epsilon)
    gam = np.array(OBS.switching_gain)
    n_sub = OBS.substeps if n_sub is None else n_sub
    h_leak = OBS.h_leakage if h_bound else 0.0
    h_max = OBS.h_max if h_bound else np.inf
    Y = np.zeros(3)
    Y_hat = Y.copy()  # pefc_step starts the observer on the measurement
    D_hat = np.zeros(3)
    D_mean = np.zeros(3)
    H = np.zeros(1)
    Z = np.zeros((3, 2))
    N = round(T / TS)
    t = np.arange(N) * TS
    out = np.empty((N, 3))
    Dtrue = np.empty((N, 3))
    Hs = np.empty(N)
    delta = np.empty(3)
    w = np.empty(3)
    for j in range(N):
        tj = t[j]
        a = a_model_of(tj)
        for i in range(3):
            delta[i] = Y[i] - Y_hat[i]
            levant_step_implicit(Z[i], delta[i], TS, L_D, LAM1, LAM0)
            w[i] = Z[i, 1]
        D_ref = D_mean.copy() if predictive else D_hat.copy()
        tsmo_propagate(delta, w, D_ref, D_hat, H, Y_hat, a, D_mean, b, eps, gam, OBS.eta,
                       OBS.h_rate, TS, n_sub, predictive, h_leak, h_max)
        out[j] = D_hat
        Hs[j] = H[0]
        # exact plant step over [tj, tj + TS]
        if D_kind[0] == "const":
            D = np.asarray(D_kind[1])
            Dtrue[j] = D
            Y = Y + TS * (a + D)
        else:
            A, om = np.asarray(D_kind[1]), np.asarray(D_kind[2])
            Dtrue[j] = A * np.sin(om * tj)
            Y = Y + TS * a + A * (np.cos(om * tj) - np.cos(om * (tj + TS))) / om
    return t, out, Dtrue, Hs


def test_observer_converges_to_a_constant_disturbance():
    D = np.array([0.3, -0.2, 0.1])
    t, D_hat, _, H = run_observer(("const", D))
    err = np.abs(D_hat - D)
    assert err[t >= 1.0].max() <= 2e-3  # 1 % of the smallest component; measured 7e-4
    assert err[t >= 3.0].max() <= 1e-3  # measured 4e-4
    assert np.all(H <= OBS.h_max)


def test_observer_tracks_a_sinusoidal_disturbance():
    A = np.array([0.3, 0.2, 0.1])
    om = np.array([1.0, 0.7, 2.0])
    t, D_hat, Dtrue, _ = run_observer(("sin", A, om), T=20.0)
    m = t >= 5.0
    assert np.abs(D_hat - Dtrue)[m].max() <= 0.01  # 3 % of the largest amplitude
    for i in range(3):
        X = np.stack([np.sin(om[i] * t[m]), np.cos(om[i] * t[m]), np.ones(m.sum())], axis=1)
        (cs, cc, bias), *_ = np.linalg.lstsq(X, D_hat[m, i], rcond=None)
        amp = np.hypot(cs, cc) / A[i]
        phase = np.arctan2(cc, cs)  # > 0: estimate leads, < 0: lags
        assert amp == pytest.approx(1.0, abs=0.03), f"axis {i}: amplitude ratio {amp}"
        assert abs(phase) <= 0.03, f"axis {i}: phase error {phase} rad"
        assert abs(bias) <= 0.005 * A[i] + 1e-4


def test_observer_H_hat_bounded_by_cap():
    A = np.array([0.5, 0.5, 0.5])
    om = np.array([2.0, 2.0, 2.0])
    _, _, _, H = run_observer(("sin", A, om), T=10.0)
    assert np.all((H >= 0.0) & (H <= OBS.h_max))
