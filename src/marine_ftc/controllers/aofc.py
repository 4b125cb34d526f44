"""AOFC: the paper's baseline, "traditional adaptive overdrive fault-tolerant control" (Hao 2020).

A **reconstruction**, not Hao et al.'s published law (only the abstract of Hao, Zhang, Yue & Li,
IJCAS 18(3), 2020 is available; see ``docs/aofc.md``).
It keeps the structure that abstract describes -- a linear sliding surface, allocation through
the configuration matrix (full-rank decomposition ``M^-1 G = B_v N`` with ``B_v = M^-1``,
``N = G``) and an adaptive unit-vector term whose gain learns the unknown bound of the lumped
fault + disturbance term, with no fault detection -- on this plant, with the kinematic loop
every controller shares (Eqs. 2, 5-7).  No neural network, no projection, no event trigger:
it updates at every sample.

Per sample, with ``Y_e = Y - Y_d`` (Eq. 2 convention, :func:`.kinematic.kinematic_law`)::

    s       = Y_e                                           sliding variable (m/s, m/s, rad/s)
    tau_n   = M (dY_d/dt - K s) - u_p [+ f_hat(Y)]          nominal generalized force
    phi     = [1, |Y|, |Y|^2, |sat(G^+ tau_n)| / |theta_max|]   regressor of the bound
    kappa   = k_hat . phi                                   estimated bound of |Delta| (N)
    theta   = sat( G^+ tau_n - (kappa / rho0) G^T s / (|s| + eps) )
    dk_hat_j/dt = gamma_j (|s| phi_j - sigma_j k_hat_j)     sigma-modification, k_hat(0) = k0

The lumped uncertainty ``Delta = G chi theta_s + d - f(x) [+ f_hat] - G (I - zeta) G^+ tau_n``
is assumed to satisfy ``|Delta| <= k^T phi``; the multiplicative part is bounded through the
*saturated* nominal allocation, since a fault can only remove thrust the thrusters could give
(with ``|tau_n|`` itself the k_hat_3 loop winds up on the kinematic transients).  With
``V = V_kin + 1/2 s^T M s + sum_j (k_j - k_hat_j)^2 / (2 gamma_j)`` and
``rho0 <= lambda_min(G zeta G^T)`` this gives uniform ultimate boundedness (the sigma terms
and the boundary layer ``eps`` set the residual set).  The kernel is scalar loops; its only
scratch space lives at the end of the state array, so a step allocates nothing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from marine_ftc.config.controllers import AOFCConfig
from marine_ftc.controllers.base import CompiledController
from marine_ftc.controllers.common import (
    ControlContext,
    gmat,
    gpinv,
    header_size,
    pack_header,
)
from marine_ftc.controllers.kinematic import KIN_SIZE, kinematic_step
from marine_ftc.vehicle import hydrodynamic_forces

KIND = 2
N_REGRESSORS = 4
DIAGNOSTICS = ("k_hat_0", "k_hat_1", "k_hat_2", "k_hat_3", "kappa_hat", "s_norm",
               "tau_u", "tau_v", "tau_r")

# state layout: [0:3] previous velocity, [3] initialised flag, [4:8] k_hat,
# then scratch (not state): kinematic outputs, accelerations, f_hat, tau_n
_S_KHAT = 4
_S_KIN = 8
_S_ACC = _S_KIN + KIN_SIZE
_S_F = _S_ACC + 3
_S_TAU = _S_F + 3
_S_SIZE = _S_TAU + 3

# parameter layout after the shared header (offsets from header_size(n))
_P_KS = 0  # 3: K = diag(k_s)
_P_RHO0 = 3
_P_EPS = 4
_P_GAMMA = 5  # 4
_P_SIGMA = 9  # 4
_P_MODEL = 13
_P_SIZE = 14


class AOFCController(CompiledController):
    """The AOFC reconstruction as a compiled controller (kernel :func:`aofc_step`)."""

    kind = KIND

    def __init__(self, cfg: AOFCConfig, ctx: ControlContext):
        p = np.concatenate([
            pack_header(ctx),
            np.asarray(cfg.surface_gain, float),
            [cfg.rho0, cfg.boundary_layer],
            np.asarray(cfg.adaptation_rate, float),
            np.asarray(cfg.leakage, float),
            [1.0 if cfg.model_compensation else 0.0],
        ])
        assert p.size == header_size(ctx.n_thrusters) + _P_SIZE
        s0 = np.zeros(_S_SIZE)
        s0[_S_KHAT:_S_KHAT + N_REGRESSORS] = cfg.initial_gain
        super().__init__("aofc", p, s0, ctx.n_thrusters, DIAGNOSTICS, cfg)


@njit(cache=True)
def aofc_step(p, s, t, x, ref, cmd, diag):
    """One AOFC sample: fill ``cmd`` (n, saturated) and ``diag`` (DIAGNOSTICS); update ``s``."""
    n = int(p[0])
    ts = p[1]
    H = header_size(n)
    plant = p[6:15]
    acc = s[_S_ACC:_S_ACC + 3]
    kin = s[_S_KIN:_S_KIN + KIN_SIZE]
    f = s[_S_F:_S_F + 3]
    tau = s[_S_TAU:_S_TAU + 3]
    # body accelerations for dY_d/dt: backward difference of the measured velocity
    kinematic_step(p, s, x, ref, acc, kin)  # Eqs. 2, 5-7
    if p[H + _P_MODEL] > 0.0:
        hydrodynamic_forces(x[3], x[4], x[5], plant, f)
    else:
        f[0] = 0.0
        f[1] = 0.0
        f[2] = 0.0
    # nominal force; s = Y_e = kin[12:15]; -u_p cancels the kinematic cross term of Eq. 8
    s2 = 0.0
    y2 = x[3] * x[3] + x[4] * x[4] + x[5] * x[5]
    for a in range(3):
        sa = kin[12 + a]
        s2 += sa * sa
        tau[a] = plant[a] * (kin[6 + a] - p[H + _P_KS + a] * sa) - kin[9 + a] + f[a]
    s_norm = math.sqrt(s2)
    y_norm = math.sqrt(y2)
    # regressor phi = [1, |Y|, |Y|^2, |sat(G^+ tau_n)| / |theta_max|] (|Y| read in m/s, so
    # phi is dimensionless and every k_hat_j is in N); the estimated bound kappa = k_hat . phi
    phi0 = 1.0
    phi1 = y_norm
    phi2 = y2
    kh = s[_S_KHAT:_S_KHAT + N_REGRESSORS]
    # nominal allocation G^+ tau_n into cmd; phi3 = |sat(G^+ tau_n)| / |theta_max|: the
    # multiplicative faults can only remove thrust the saturated thrusters could have given
    phi3 = 0.0
    tm2 = 0.0
    for i in range(n):
        tm2 += p[15 + i] * p[15 + i]
        c = 0.0
        for a in range(3):
            c += gpinv(p, n, i, a) * tau[a]
        cmd[i] = c
        lim = p[15 + i]
        c = min(max(c, -lim), lim)
        phi3 += c * c
    phi3 = math.sqrt(phi3 / tm2)
    kappa = kh[0] * phi0 + kh[1] * phi1 + kh[2] * phi2 + kh[3] * phi3
    gain = kappa / (p[H + _P_RHO0] * (s_norm + p[H + _P_EPS]))
    for i in range(n):
        r = 0.0
        for a in range(3):
            r += gmat(p, n, a, i) * kin[12 + a]
        lim = p[15 + i]
        cmd[i] = min(max(cmd[i] - gain * r, -lim), lim)
    # sigma-modified adaptive laws, Euler over the sample (gamma sigma Ts < 1 is checked)
    for j in range(N_REGRESSORS):
        ph = phi0 if j == 0 else (phi1 if j == 1 else (phi2 if j == 2 else phi3))
        g = p[H + _P_GAMMA + j]
        kh[j] += ts * g * (s_norm * ph - p[H + _P_SIGMA + j] * kh[j])
    for j in range(N_REGRESSORS):
        diag[j] = kh[j]
    diag[4] = kappa
    diag[5] = s_norm
    for a in range(3):
        diag[6 + a] = tau[a]


def build(cfg: AOFCConfig, ctx: ControlContext, variant: str | None = None) -> AOFCController:
    """AOFC from ``[controller.aofc]`` (one variant; checked by the config layer)."""
    return AOFCController(cfg, ctx)
