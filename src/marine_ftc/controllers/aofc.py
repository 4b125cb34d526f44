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

Fields: :data:`.layout.AOFC_PARAMS`, :data:`.layout.AOFC_STATE`, :data:`.layout.AOFC_DIAG`.
"""

from __future__ import annotations

import math

from numba import njit

from marine_ftc.config.controllers import AOFCConfig
from marine_ftc.controllers.base import CompiledController
from marine_ftc.controllers.common import ControlContext, controller_dims, pack_controller
from marine_ftc.controllers.kinematic import Kin, kinematic_step
from marine_ftc.controllers.layout import (
    HP,
    STATUS_BAD_LAYOUT,
    STATUS_OK,
    Field,
    at,
    controller_layouts,
    flag,
    packed_for,
    put,
    put_array,
    put_field,
    value,
    view,
)
from marine_ftc.vehicle import hydrodynamic_forces

# the named layouts of the flat arrays (rules: marine_ftc.controllers.layout)
AOFC_N_REGRESSORS = 4
AOFC_PARAMS, AOFC_STATE, AOFC_DIAG = controller_layouts(
    "AOFC",
    params=(Field("surface_gain", 3, "K = diag(k_s), 1/s"),
            Field("rho0", 1, "lower bound of lambda_min(G zeta G^T)"),
            Field("boundary_layer", 1, "eps, m/s"),
            Field("adaptation_rate", 4, "gamma_j"),
            Field("leakage", 4, "sigma_j"),
            Field("model_compensation", 1, "add the nominal f_hat(Y)")),
    state=(Field("k_hat", 4, "adaptive gains k_hat_j, N"),
           # scratch (not state): lets a step allocate nothing
           Field("scratch_kin", 15, "kinematic outputs", default=0.0),
           Field("scratch_acc", 3, "accelerations", default=0.0),
           Field("scratch_f", 3, "f_hat", default=0.0),
           Field("scratch_tau", 3, "tau_n", default=0.0)),
    diagnostics=(Field("k_hat", 4, labels=tuple(f"k_hat_{j}" for j in range(4))),
                 Field("kappa_hat"), Field("s_norm"),
                 Field("tau", 3, labels=("tau_u", "tau_v", "tau_r"))),
)

KIND = 2
N_REGRESSORS = AOFC_N_REGRESSORS
LAYOUTS = (AOFC_PARAMS, AOFC_STATE, AOFC_DIAG)
DIAGNOSTICS = AOFC_DIAG.names({})
P = AOFC_PARAMS.Index
S = AOFC_STATE.Index
D = AOFC_DIAG.Index
_P_SIGNATURE = AOFC_PARAMS.signature
_S_SIGNATURE = AOFC_STATE.signature


@njit(cache=True, inline="always")
def _yaw_and_force(p, n, i, i_g_pinv, i_g, tau, kin, gain, nominal):
    """Thruster ``i``'s command split into its yaw part (``G^+`` on ``tau_r``, the robust term on
    ``s_r``) and its surge-sway part; ``nominal`` is its ``(G^+ tau_n)_i``."""
    yaw_nominal = p[i_g_pinv + 3 * i + 2] * tau[2]
    cy = yaw_nominal - gain * p[i_g + n * 2 + i] * kin[Kin.y_e + 2]
    cf = nominal - yaw_nominal - gain * (p[i_g + i] * kin[Kin.y_e] + p[i_g + n + i] * kin[Kin.y_e + 1])
    return cy, cf


@njit(cache=True, inline="always")
def yaw_first_scale(cy, cf, lim, lam):
    """The largest share ``<= lam`` of the surge-sway part ``cf`` that keeps ``|cy + share cf|
    <= lim`` beside the yaw part ``cy``; 0 when the yaw part alone saturates the thruster."""
    if abs(cy) >= lim:
        return 0.0
    if cf > 0.0:
        return min(lam, (lim - cy) / cf)
    if cf < 0.0:
        return min(lam, (-lim - cy) / cf)
    return lam


@njit(cache=True, inline="always")
def aofc_law(p, s, x, kin, i_k_s, rho0, eps, i_rate, i_leak, model_compensation, i_kh, cmd, f, tau,
             yaw_scale=1.0, yaw_first=0.0):
    """AOFC's law on the kinematic outputs ``kin``: fill ``cmd`` (n, saturated), ``f`` and
    ``tau`` (3, the nominal force); adapt the gains ``s[i_kh:i_kh + 4]`` over the sample.

    ``yaw_first`` (0 to 1; 0 in AOFC itself: each thruster clipped on its own) is PEFC-FA's
    ``fault_aware.fallback_aofc_yaw_first``: the command is split into its yaw part (the yaw
    column of ``G^+`` times ``tau_r`` and the robust term on ``s_r``) and its surge-sway part,
    and the latter is scaled by the largest ``lam`` in ``[1 - yaw_first, 1]`` with which no
    thruster saturates (:func:`yaw_first_scale`), the rest clipped.

    The gains are read at the offsets given (``i_k_s``: K, ``i_rate``: gamma, ``i_leak``:
    sigma), so that AOFC's kernel and PEFC-FA's AOFC fallback (``fault_aware.fallback_law``)
    run the same law on their own packed arrays; ``yaw_scale`` multiplies the yaw surface gain
    (PEFC-FA's ``fault_aware.fallback_aofc_lead_yaw``; 1 in AOFC itself). Returns ``(kappa, |s|)``.
    """
    n = int(value(p, HP.n))
    ts = value(p, HP.sample_time)
    plant = view(p, HP.plant)
    i_theta_max = at(p, HP.theta_max)
    i_g_pinv = at(p, HP.g_pinv)
    i_g = at(p, HP.g)
    if model_compensation:
        hydrodynamic_forces(x[3], x[4], x[5], plant, f)
    else:
        f[0] = 0.0
        f[1] = 0.0
        f[2] = 0.0
    # nominal force; s = Y_e; -u_p cancels the kinematic cross term of Eq. 8
    s2 = 0.0
    y2 = x[3] * x[3] + x[4] * x[4] + x[5] * x[5]
    for a in range(3):
        sa = kin[Kin.y_e + a]
        s2 += sa * sa
        k_a = p[i_k_s + a] * yaw_scale if a == 2 else p[i_k_s + a]
        tau[a] = plant[a] * (kin[Kin.dy_d + a] - k_a * sa) - kin[Kin.u_p + a] + f[a]
    s_norm = math.sqrt(s2)
    y_norm = math.sqrt(y2)
    # regressor phi = [1, |Y|, |Y|^2, |sat(G^+ tau_n)| / |theta_max|] (|Y| read in m/s, so
    # phi is dimensionless and every k_hat_j is in N); the estimated bound kappa = k_hat . phi
    phi0 = 1.0
    phi1 = y_norm
    phi2 = y2
    # nominal allocation G^+ tau_n into cmd; phi3 = |sat(G^+ tau_n)| / |theta_max|: the
    # multiplicative faults can only remove thrust the saturated thrusters could have given
    phi3 = 0.0
    tm2 = 0.0
    for i in range(n):
        tm2 += p[i_theta_max + i] * p[i_theta_max + i]
        c = 0.0
        for a in range(3):
            c += p[i_g_pinv + 3 * i + a] * tau[a]
        cmd[i] = c
        lim = p[i_theta_max + i]
        c = min(max(c, -lim), lim)
        phi3 += c * c
    phi3 = math.sqrt(phi3 / tm2)
    kappa = s[i_kh] * phi0 + s[i_kh + 1] * phi1 + s[i_kh + 2] * phi2 + s[i_kh + 3] * phi3
    gain = kappa / (rho0 * (s_norm + eps))
    if yaw_first > 0.0:
        # cmd holds G^+ tau_n: the largest share of its surge-sway part that fits beside the yaw
        lam = 1.0
        for i in range(n):
            cy, cf = _yaw_and_force(p, n, i, i_g_pinv, i_g, tau, kin, gain, cmd[i])
            lam = yaw_first_scale(cy, cf, p[i_theta_max + i], lam)
        lam = max(lam, 1.0 - yaw_first)
        for i in range(n):
            cy, cf = _yaw_and_force(p, n, i, i_g_pinv, i_g, tau, kin, gain, cmd[i])
            lim = p[i_theta_max + i]
            cmd[i] = min(max(cy + lam * cf, -lim), lim)
    else:
        for i in range(n):
            r = 0.0
            for a in range(3):
                r += p[i_g + n * a + i] * kin[Kin.y_e + a]
            lim = p[i_theta_max + i]
            cmd[i] = min(max(cmd[i] - gain * r, -lim), lim)
    # sigma-modified adaptive laws, Euler over the sample (gamma sigma Ts < 1 is checked)
    for j in range(N_REGRESSORS):
        ph = phi0 if j == 0 else (phi1 if j == 1 else (phi2 if j == 2 else phi3))
        s[i_kh + j] += ts * p[i_rate + j] * (s_norm * ph - p[i_leak + j] * s[i_kh + j])
    return kappa, s_norm


@njit(cache=True)
def aofc_step(p, s, t, x, ref, cmd, diag):
    """One AOFC sample: fill ``cmd`` (n, saturated) and ``diag`` (DIAGNOSTICS); update ``s``."""
    if not packed_for(p, s, _P_SIGNATURE, _S_SIGNATURE):
        return STATUS_BAD_LAYOUT
    acc = view(s, S.scratch_acc)
    kin = view(s, S.scratch_kin)
    f = view(s, S.scratch_f)
    tau = view(s, S.scratch_tau)
    # body accelerations for dY_d/dt: backward difference of the measured velocity
    kinematic_step(p, s, x, ref, acc, kin)  # Eqs. 2, 5-7
    kappa, s_norm = aofc_law(p, s, x, kin, at(p, P.surface_gain), value(p, P.rho0),
                             value(p, P.boundary_layer), at(p, P.adaptation_rate), at(p, P.leakage),
                             flag(p, P.model_compensation), at(s, S.k_hat), cmd, f, tau)
    put_field(diag, p, D.k_hat, s, S.k_hat)
    put(diag, p, D.kappa_hat, kappa)
    put(diag, p, D.s_norm, s_norm)
    put_array(diag, p, D.tau, tau)
    return STATUS_OK


def aofc_gain_values(cfg: AOFCConfig, prefix: str = "") -> dict[str, object]:
    """The packed values of AOFC's gain fields (:data:`AOFC_PARAMS`), each name after ``prefix``
    (PEFC-FA's AOFC fallback packs the same gains as ``fa_aofc_<name>``)."""
    return {prefix + k: v for k, v in (
        ("surface_gain", cfg.surface_gain), ("rho0", cfg.rho0), ("boundary_layer", cfg.boundary_layer),
        ("adaptation_rate", cfg.adaptation_rate), ("leakage", cfg.leakage),
        ("model_compensation", 1.0 if cfg.model_compensation else 0.0))}


class AOFCController(CompiledController):
    """The AOFC reconstruction as a compiled controller (kernel :func:`aofc_step`)."""

    kind = KIND
    kernel = staticmethod(aofc_step)

    def __init__(self, cfg: AOFCConfig, ctx: ControlContext):
        p, s0, names = pack_controller(ctx, LAYOUTS, controller_dims(ctx, AOFC_DIAG), aofc_gain_values(cfg),
                                       {"k_hat": cfg.initial_gain})
        super().__init__("aofc", p, s0, ctx.n_thrusters, names, cfg)


def build(cfg: AOFCConfig, ctx: ControlContext, variant: str | None = None) -> AOFCController:
    """AOFC from ``[controller.aofc]`` (one variant; checked by the config layer)."""
    return AOFCController(cfg, ctx)
