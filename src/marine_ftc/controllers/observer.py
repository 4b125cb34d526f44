"""Terminal sliding-mode disturbance observer (paper Eqs. 19-24) and Levant's differentiator
(Lemma 1).  Scalar numba kernels over 3-axis arrays.

Observer, per axis i, with ``Delta = Y - Y_hat`` (Eq. 20) and ``w`` its derivative::

    dY_hat/dt = a_model + D_hat                              (Eq. 21)
    S_i       = Delta_i + b_i sig(w_i)^eta                   (Eq. 22; "Delta-hat^eta" read as w)
    dD_hat_i  = (1/eta)(1/b_i) sig(w_i)^(2-eta) + eps_i S_i + (gamma_i + H_hat) sign(S_i)  (Eq. 23)
    dH_hat    = eta * zeta_o * sum_i b_i |w_i|^(eta-1) |S_i|                               (Eq. 24)

``sig(x)^a = |x|^a sign(x)``: the odd-power reading of ``eta = p/q`` with p, q odd; it is
defined for any real ``eta`` (1.36 as printed), see docs/interpretation.md.

``w`` comes from the first-order robust exact differentiator (Levant 1998/2003)::

    dz0 = -lambda1 sqrt(L) |z0 - f|^(1/2) sign(z0 - f) + z1
    dz1 = -lambda0 L sign(z0 - f)

applied to ``Delta`` sampled at the control instants, discretised implicitly (chattering-free,
:func:`levant_step_implicit`) by default or by explicit Euler (:func:`levant_step`).  Between instants the observer is
integrated in ``n_sub`` sub-steps with the error model of Eq. 26 (``dDelta/dt = D - D_hat``,
``D`` frozen at ``D_hat + w`` of the sample): the superlinear ``sig(w)^(2-eta)`` term is stiff
near ``w = 0`` and one Euler step per sample overshoots.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def levant_step(z: np.ndarray, f: float, h: float, L: float, lam1: float, lam0: float) -> None:
    """One explicit-Euler step of Levant's first-order differentiator; z = [z0, z1]."""
    e = z[0] - f
    se = 1.0 if e > 0.0 else (-1.0 if e < 0.0 else 0.0)
    v0 = -lam1 * np.sqrt(L) * np.sqrt(abs(e)) * se + z[1]
    z[0] += h * v0
    z[1] += -h * lam0 * L * se


@njit(cache=True)
def levant_step_implicit(z: np.ndarray, f: float, h: float, L: float, lam1: float,
                         lam0: float) -> None:
    """One implicit-Euler step of Levant's differentiator (chattering-free discretisation).

    Solves ``s + h lam1 sqrt(L) |s|^(1/2) sign(s) + h^2 lam0 L Sign(s) = p`` for the new
    error ``s = z0' - f`` with ``p = z0 + h z1 - f`` and the set-valued Sign in closed form
    (Brogliato & Polyakov; Mojallizadeh et al. 2021): inside the band
    ``|p| <= h^2 lam0 L`` the error is zero and Sign takes the value p / (h^2 lam0 L).
    """
    p = z[0] + h * z[1] - f
    band = h * h * lam0 * L
    if abs(p) <= band:
        sgn = p / band if band > 0.0 else 0.0
        s_new = 0.0
    else:
        sgn = 1.0 if p > 0.0 else -1.0
        c = h * lam1 * np.sqrt(L)
        r = 0.5 * (-c + np.sqrt(c * c + 4.0 * (abs(p) - band)))
        s_new = sgn * r * r
    z[1] = z[1] - h * lam0 * L * sgn
    z[0] = f + s_new


@njit(cache=True)
def tsmo_propagate(
    delta: np.ndarray, w: np.ndarray, D_ref: np.ndarray, D_hat: np.ndarray, H: np.ndarray,
    Y_hat: np.ndarray, a_model: np.ndarray, D_mean: np.ndarray, b: np.ndarray, eps: np.ndarray,
    gam: np.ndarray, eta: float, zeta_o: float, ts: float, n_sub: int, predictive: bool,
    h_leak: float, h_max: float,
) -> None:
    """Advance D_hat (3), H (1-array) and Y_hat (3) over one sample of length ``ts``.

    ``delta`` and ``w`` are the error and its derivative at the sample; ``D_ref + w`` is the
    estimate of the true D (``D_ref``: the mean D_hat of the previous sample, the interval
    over which the differentiator measured ``w``).  With ``predictive`` the sub-steps propagate
    ``Delta`` and ``w`` by the error model (D frozen); otherwise they are held (with
    ``n_sub = 1`` that is the printed reading, one Euler step per sample).  ``D_mean``
    receives the mean D_hat over the sample; Y_hat integrates Eq. 21 with ``a_model``.
    ``h_leak`` (1/s) and ``h_max`` bound H_hat (``0`` and ``inf`` as printed): Eq. 24 only
    ever grows, and a growing switching gain sustains a discrete-time chattering limit cycle.
    """
    h = ts / n_sub
    dl = np.empty(3)
    ww = np.empty(3)
    Dtrue = np.empty(3)
    for i in range(3):
        dl[i] = delta[i]
        ww[i] = w[i]
        Dtrue[i] = D_ref[i] + w[i]
        D_mean[i] = 0.0
    for _ in range(n_sub):
        dH = 0.0
        for i in range(3):
            wi = ww[i]
            aw = abs(wi)
            f_i = aw ** (eta - 1.0) if aw > 0.0 else 0.0  # F of Eq. 24, |w|^(eta-1)
            S = dl[i] + b[i] * f_i * wi  # sig(w)^eta = |w|^(eta-1) w
            sS = 1.0 if S > 0.0 else (-1.0 if S < 0.0 else 0.0)
            sig2 = wi / f_i if f_i > 0.0 else 0.0  # sig(w)^(2-eta)
            rate = sig2 / (eta * b[i]) + eps[i] * S + (gam[i] + H[0]) * sS  # Eq. 23
            dH += eta * zeta_o * b[i] * f_i * abs(S)
            Y_hat[i] += h * (a_model[i] + D_hat[i])
            D_mean[i] += D_hat[i] / n_sub
            D_hat[i] += h * rate
            if predictive:
                dl[i] += h * wi
                ww[i] = Dtrue[i] - D_hat[i]
        H[0] += h * (dH - h_leak * H[0])
        if H[0] > h_max:
            H[0] = h_max
