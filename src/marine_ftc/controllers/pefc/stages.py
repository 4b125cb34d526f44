"""PEFC's stage kernels, one block of the paper's loop each, in loop order (docs/interpretation.md).

Every stage reads its gains from the packed parameters ``p`` and its memory from the state
``s`` through the field indices of :data:`marine_ftc.controllers.layout.PEFC_PARAMS` (``P``)
and ``PEFC_STATE`` (``S``), so each can be run alone on a packed controller (see
``tests/test_pefc_stages.py``).  :func:`.kernel.pefc_step` calls them in order.  Loops index
the packed arrays at a field's start (``p[i_sigma + i]``, :func:`.layout.at`); a ``view`` is
taken only to hand a block to another kernel (each costs a reference-count update).  The
stages are inlined into the loop (``inline="always"``: separate calls cost ~8 % of a step);
each is still a kernel of its own, callable alone.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from marine_ftc.controllers.kinematic import Kin
from marine_ftc.controllers.layout import HP, at, flag, value, view
from marine_ftc.controllers.observer import levant_step, levant_step_implicit, tsmo_propagate
from marine_ftc.controllers.pefc.layout import PEFC_PARAMS, PEFC_STATE
from marine_ftc.controllers.projection import log_projection, log_projection_inverse
from marine_ftc.controllers.rbf import mlp_rate, rbf_phi
from marine_ftc.controllers.trigger import trigger_update
from marine_ftc.vehicle import hydrodynamic_forces

P = PEFC_PARAMS.Index
S = PEFC_STATE.Index


@njit(cache=True, inline="always")
def leakage_sign(p):
    """-1 with repair R3 (sigma-modification in Eqs. 45-46), +1 as printed."""
    return -1.0 if flag(p, P.sw_leakage_sign) else 1.0


@njit(cache=True, inline="always")
def observer_sample(p, s, x, first, delta, w):
    """Observer sample: ``delta = Y - Y_hat`` (Eq. 20) and its derivative ``w`` (Lemma 1).

    Levant's differentiator, implicit or explicit (``lev_implicit``), sampled at the control
    instant; at the first sample the observer starts on the measurement.
    """
    ts = value(p, HP.sample_time)
    i_y_hat = at(s, S.y_hat)
    i_z0 = at(s, S.lev_z0)
    i_z1 = at(s, S.lev_z1)
    if first:
        for a in range(3):
            s[i_y_hat + a] = x[3 + a]
            s[i_z0 + a] = 0.0
    implicit = flag(p, P.lev_implicit)
    lev_L = value(p, P.lev_L)
    lam1 = value(p, P.lev_lambda1)
    lam0 = value(p, P.lev_lambda0)
    z = np.zeros(2)
    for a in range(3):
        delta[a] = x[3 + a] - s[i_y_hat + a]
        z[0] = s[i_z0 + a]
        z[1] = s[i_z1 + a]
        if implicit:
            levant_step_implicit(z, delta[a], ts, lev_L, lam1, lam0)
        else:
            levant_step(z, delta[a], ts, lev_L, lam1, lam0)
        s[i_z0 + a] = z[0]
        s[i_z1 + a] = z[1]
        w[a] = z[1]


@njit(cache=True, inline="always")
def mlp_update(p, s, x, ye):
    """RBF/MLP: ``phi = ||psi(Y)|| + 1`` (Eq. 40), Euler step of ``Theta_hat`` (Eq. 46).

    ``ye``: ``Y - Y_d`` (Eq. 2). Returns ``phi``.
    """
    ts = value(p, HP.sample_time)
    nc = int(value(p, P.rbf_n_centres))
    centres = view(p, P.rbf_centres).reshape((nc, 3))
    phi = rbf_phi(x[3:6], centres, value(p, P.rbf_width))
    leak = leakage_sign(p)
    i_mlp_a = at(p, P.mlp_a)
    i_chi = at(p, P.mlp_leakage)
    i_theta_hat = at(s, S.theta_hat)
    for a in range(3):
        th = s[i_theta_hat + a]
        s[i_theta_hat + a] = th + ts * mlp_rate(p[i_mlp_a + a], phi, ye[a], p[i_chi + a], th, leak)
    return phi


@njit(cache=True, inline="always")
def fault_factors(p, s, ye):
    """Fault factors ``zeta_hat`` (Eq. 45), one Euler step.

    ``dzeta_i/dt = +-gamma_i ||Y_e|| ||M^-1|| ||G_i|| theta_max_i + leak psi_i zeta_i`` (R4:
    the drive's sign, R3: the leakage's), projected onto [0, 1] with R5.
    """
    n = int(value(p, HP.n))
    ts = value(p, HP.sample_time)
    i_plant = at(p, HP.plant)
    i_g = at(p, HP.g)
    i_theta_max = at(p, HP.theta_max)
    i_gam = at(p, P.fault_rate)
    i_psi = at(p, P.fault_leakage)
    i_zeta_hat = at(s, S.zeta_hat)
    drive_positive = flag(p, P.sw_fault_drive_sign)
    bounded = flag(p, P.sw_zeta_hat_bounds)
    leak = leakage_sign(p)
    ye_norm = np.sqrt(ye[0] ** 2 + ye[1] ** 2 + ye[2] ** 2)
    minv = 1.0 / min(p[i_plant], min(p[i_plant + 1], p[i_plant + 2]))
    for i in range(n):
        gi = np.sqrt(p[i_g + i] ** 2 + p[i_g + n + i] ** 2 + p[i_g + 2 * n + i] ** 2)
        drive = p[i_gam + i] * ye_norm * minv * gi * p[i_theta_max + i]
        zeta_i = s[i_zeta_hat + i]
        rate = (drive if drive_positive else -drive) + leak * p[i_psi + i] * zeta_i
        zh = zeta_i + ts * rate
        if bounded:
            zh = min(max(zh, 0.0), 1.0)
        s[i_zeta_hat + i] = zh


@njit(cache=True, inline="always")
def control_law(p, s, kin, phi, tau, fallback=False):
    """Control law, force part of Eq. 44: ``tau`` (3) from the kinematic outputs ``kin``.

    ``tau = M (dY_d/dt - D_hat + robust) - delta Y_e - u_p`` with the robust MLP term
    ``-a Theta_hat phi^2 Y_e`` (R6; printed: ``+a Theta_hat phi^2 Y_e^2``), ``delta`` a force
    gain (R2; printed: inside M), ``-u_p`` (R1) and ``D_hat`` low-passed (R14).  While PEFC-FA's
    fallback runs (``fallback``), an axis with ``fa_fallback_delta > 0`` uses that gain instead.
    """
    ts = value(p, HP.sample_time)
    i_plant = at(p, HP.plant)
    i_d_hat = at(s, S.d_hat)
    i_d_filt = at(s, S.d_filt)
    i_delta = at(p, P.delta)
    i_fb_delta = at(p, P.fa_fallback_delta)
    i_transient = at(p, P.transient_delta)
    i_band = at(p, P.transient_band)
    i_mlp_a = at(p, P.mlp_a)
    i_theta_hat = at(s, S.theta_hat)
    force_domain = flag(p, P.sw_delta_force_domain)
    up_negative = flag(p, P.sw_up_sign)
    robust_signed = flag(p, P.sw_robust_term_sign)
    filtered = flag(p, P.sw_compensation_filter)
    d_use = np.zeros(3)
    alpha = ts / (value(p, P.filter_time_constant) + ts)
    for a in range(3):
        if filtered:
            s[i_d_filt + a] += alpha * (s[i_d_hat + a] - s[i_d_filt + a])
            d_use[a] = s[i_d_filt + a]
        else:
            d_use[a] = s[i_d_hat + a]
    for a in range(3):
        ye = kin[Kin.y_e + a]
        m_a = p[i_plant + a]
        d_a = p[i_delta + a]
        if fallback and p[i_fb_delta + a] > 0.0:
            d_a = p[i_fb_delta + a]
        gain = d_a if force_domain else d_a * m_a
        up_scale = 1.0 if force_domain else m_a
        up = -kin[Kin.u_p + a] if up_negative else kin[Kin.u_p + a]
        rob_term = p[i_mlp_a + a] * s[i_theta_hat + a] * phi * phi
        robust = -rob_term * ye if robust_signed else rob_term * ye * ye
        tau[a] = m_a * (kin[Kin.dy_d + a] - d_use[a] + robust) - gain * ye + up_scale * up
        extra = p[i_transient + a]
        if extra > 0.0:  # transient stiffness: the part of |Y_e| beyond the band
            band = p[i_band + a]
            tau[a] -= extra * (ye - min(max(ye, -band), band))


@njit(cache=True, inline="always")
def virtual_input(p, s, tau, law):
    """Allocation, virtual-input part of Eq. 44: ``law`` (n) from ``tau``.

    ``L = diag(1/(sigma theta_max)) G^+ tau - diag(1/sigma) G^+ G zeta_hat`` (the second term
    with ``fault_compensation``); R12 realises the demanded thrust exactly by ``P^-1``
    (Eq. 15), R11 clips to ``+-theta_max`` first.
    """
    n = int(value(p, HP.n))
    i_theta_max = at(p, HP.theta_max)
    i_g_pinv = at(p, HP.g_pinv)
    i_g = at(p, HP.g)
    i_sigma = at(p, P.sigma)
    i_zeta_hat = at(s, S.zeta_hat)
    compensate = flag(p, P.fault_compensation)
    exact_inverse = flag(p, P.sw_exact_projection_inverse)
    clip = flag(p, P.sw_virtual_input_clip)
    for i in range(n):
        gp = i_g_pinv + 3 * i  # row i of G^+
        sigma_i = p[i_sigma + i]
        tm_i = p[i_theta_max + i]
        v = 0.0
        for a in range(3):
            v += p[gp + a] * tau[a]
        v /= sigma_i * tm_i
        if compensate:
            c = 0.0
            for k in range(n):
                gg = 0.0
                for a in range(3):
                    gg += p[gp + a] * p[i_g + n * a + k]
                c += gg * s[i_zeta_hat + k]
            v -= c / sigma_i
        if exact_inverse:  # demanded thrust sigma*theta_max*v, realised exactly by P^-1
            u_dem = sigma_i * tm_i * v
            if clip:
                u_dem = min(max(u_dem, -tm_i), tm_i)
            v = log_projection_inverse(u_dem, tm_i)
        elif clip:  # P(theta_max) = theta_max: beyond it the thruster saturates anyway
            v = min(max(v, -tm_i), tm_i)
        law[i] = v


@njit(cache=True, inline="always")
def event_trigger(p, s, law, events, first):
    """Event trigger (Eqs. 47-48): update the held virtual input from ``law``; off, every
    sample is an event (PFC). Fills ``events`` (1 where a thruster updated); returns their count.
    """
    n = int(value(p, HP.n))
    held = view(s, S.theta_held)
    if flag(p, P.trig_enabled):
        return trigger_update(law, held, events, value(p, P.trig_d), value(p, P.trig_m),
                              flag(p, P.trig_vector), flag(p, P.trig_relative_to_held), first)
    for i in range(n):
        held[i] = law[i]
        events[i] = 1.0
    return n


@njit(cache=True, inline="always")
def projection(p, s, cmd):
    """Projection (Eq. 15): ``cmd = P(theta_held)``; the state keeps the saturated command
    (what the observer is told was applied, R7)."""
    n = int(value(p, HP.n))
    i_theta_max = at(p, HP.theta_max)
    i_held = at(s, S.theta_held)
    i_applied = at(s, S.applied)
    for i in range(n):
        c = log_projection(s[i_held + i], p[i_theta_max + i])
        cmd[i] = c
        lim = p[i_theta_max + i]
        s[i_applied + i] = min(max(c, -lim), lim)


@njit(cache=True, inline="always")
def observer_input(p, s, x, zeta_eff, a_model):
    """The model acceleration the observer integrates (Eq. 21): ``a_model = M^-1 G u``.

    ``u``: the applied command (R7; times ``zeta_eff`` for PEFC-FA's
    ``observer_uses_identified``), or as printed the linearised input plus the additive fault
    term, ``theta_max (sigma theta_held + zeta_hat)``; minus ``M^-1 F(x)`` unless R8.
    """
    n = int(value(p, HP.n))
    i_plant = at(p, HP.plant)
    i_g = at(p, HP.g)
    i_theta_max = at(p, HP.theta_max)
    i_sigma = at(p, P.sigma)
    i_held = at(s, S.theta_held)
    i_applied = at(s, S.applied)
    i_zeta_hat = at(s, S.zeta_hat)
    applied_input = flag(p, P.sw_observer_applied_input)
    identified = flag(p, P.fa_observer_uses_identified)
    for a in range(3):
        acc_a = 0.0
        for i in range(n):
            if applied_input:
                u_i = s[i_applied + i] * (zeta_eff[i] if identified else 1.0)
            else:  # printed Eq. 21: linearised input plus the additive fault term
                u_i = p[i_theta_max + i] * (p[i_sigma + i] * s[i_held + i] + s[i_zeta_hat + i])
            acc_a += p[i_g + n * a + i] * u_i
        a_model[a] = acc_a / p[i_plant + a]
    if not flag(p, P.sw_observer_lumped_f):
        f = np.zeros(3)
        hydrodynamic_forces(x[3], x[4], x[5], view(p, HP.plant), f)
        for a in range(3):
            a_model[a] -= f[a] / p[i_plant + a]


@njit(cache=True, inline="always")
def observer_propagate(p, s, delta, w, a_model):
    """Observer over the coming sample (Eqs. 21-24): ``D_hat``, ``H_hat``, ``Y_hat``.

    Sub-steps with the error model (R9, ``D_hat`` estimated from the previous sample's mean),
    ``H_hat`` bounded (R13, packed as ``h_leakage``/``h_max``), ``|D_hat|`` clamped (R10).
    """
    d_hat = view(s, S.d_hat)
    d_mean = view(s, S.d_mean)
    predictive = flag(p, P.sw_observer_substeps)
    d_ref = d_mean.copy() if predictive else d_hat.copy()
    tsmo_propagate(delta, w, d_ref, d_hat, view(s, S.h_hat), view(s, S.y_hat), a_model, d_mean,
                   view(p, P.obs_b), view(p, P.obs_eps), view(p, P.obs_switching_gain),
                   value(p, P.obs_eta), value(p, P.obs_h_rate), value(p, HP.sample_time),
                   int(value(p, P.obs_substeps)), predictive, value(p, P.h_leakage),
                   value(p, P.h_max))
    if flag(p, P.sw_observer_antiwindup):
        i_lim = at(p, P.d_hat_limit)
        for a in range(3):
            d_hat[a] = min(max(d_hat[a], -p[i_lim + a]), p[i_lim + a])
