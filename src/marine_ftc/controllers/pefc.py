"""PEFC and PFC: the paper's controller (Eqs. 5-7, 15-24, 34-48), as printed and as repaired.

Data flow of one sample (``DESIGN.md``)::

    kinematic laws (Eqs. 5-7) -> observer sample: Delta = Y - Y_hat, Levant derivative (Lemma 1)
    -> RBF/MLP phi(z), Theta_hat (Eqs. 40, 46) -> fault factors zeta_hat (Eq. 45)
    -> control law L (Eq. 44) -> event trigger (Eqs. 47-48) -> projection P (Eq. 15)
    -> command; observer propagated over the sample with the applied input (Eqs. 21-24)

``variant = "printed"`` uses the equations exactly as printed (with the unavoidable readings of
typos listed in docs/interpretation.md); ``"repaired"`` (default) applies each repair whose
switch in ``[controller.pefc.repairs]`` is on.  PFC is PEFC with the trigger off.

The repaired control law, with ``Y_e = Y - Y_d`` (Eq. 2), in the force domain::

    tau   = M (dY_d/dt - D_hat - a Theta_hat phi^2 Y_e) - delta Y_e - u_p
    theta = diag(1/(sigma theta_max)) G^+ tau - diag(1/sigma) G^+ G zeta_hat      (Eq. 44)
    command = P(theta_held)                                                       (Eq. 15)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from marine_ftc.config.controllers import (
    FaultAwareConfig,
    ObserverConfig,
    PEFCConfig,
    RBFConfig,
    RepairsConfig,
    TriggerConfig,
    pefc_fa_defaults,
    printed_config,
)
from marine_ftc.controllers.base import CompiledController
from marine_ftc.controllers.common import ControlContext, gmat, gpinv, header_size, pack_header
from marine_ftc.controllers.fault_aware import allocate_fault_aware, rls_update
from marine_ftc.controllers.kinematic import KIN_SIZE, kinematic_step
from marine_ftc.controllers.observer import levant_step, levant_step_implicit, tsmo_propagate
from marine_ftc.controllers.projection import log_projection, log_projection_inverse
from marine_ftc.controllers.rbf import grid_centers, mlp_rate, rbf_phi
from marine_ftc.controllers.trigger import trigger_update
from marine_ftc.vehicle import hydrodynamic_forces

KIND = 1

__all__ = ["KIND", "FaultAwareConfig", "ObserverConfig", "PEFCConfig", "PEFCController", "RBFConfig",
           "RepairsConfig", "TriggerConfig", "build_pefc", "build_pefc_fa", "build_pfc", "pefc_fa_defaults",
           "pefc_step", "printed_config"]


# --- parameter layout after the shared header (offsets from H) -----------------------------
_B, _EPS, _GAM, _ETA, _ZO, _NSUB, _LD, _L1, _L0 = 0, 3, 6, 9, 10, 11, 12, 13, 14
_DELTA, _A, _CHI = 15, 18, 21
_TEN, _TD, _TM, _TVEC, _THELD = 24, 25, 26, 27, 28
_SW = 29  # 14 repair switches + fault_compensation
_DLIM = 44
_DIMP = 47
_HLEAK, _HMAX, _TF = 48, 49, 50
_NC, _WIDTH, _CENT = 51, 52, 53
# per-thruster blocks follow the centres: sigma, gamma, psi


def _per_thruster(value, n: int) -> np.ndarray:
    """A gain given once or per thruster (checked by the config layer) as an (n,) array."""
    arr = np.full(n, float(value)) if isinstance(value, float | int) else np.asarray(value, float)
    assert arr.shape == (n,), "per-thruster gains are checked by config.controller_problems"
    return arr


_AXES = {"surge": 0, "sway": 1, "yaw": 2}
_FA_LEN = 18


def _pack_fault_aware(fa: FaultAwareConfig, ts: float) -> np.ndarray:
    return np.array([
        float(fa.identification), float(fa.allocation), float(fa.dead_latch),
        float(fa.observer_uses_identified), fa.forgetting, fa.p0, fa.p_max, fa.bias_scale,
        fa.zeta_dead, max(1.0, round(fa.latch_time / ts)), fa.commanded_min,
        *[float(_AXES[a]) for a in fa.priority], fa.zeta_floor, fa.l2_weight, fa.bias_limit,
        fa.excitation_min])


def diagnostic_names(n: int) -> tuple[str, ...]:
    per_thruster = ("zeta_hat", "theta_virtual", "law", "event", "zeta_id", "latched")
    return ("D_hat_u", "D_hat_v", "D_hat_r", "H_hat", "Theta_hat_1", "Theta_hat_2", "Theta_hat_3",
            "phi", "n_events", "allocation_status",
            *(f"{name}_{i + 1}" for name in per_thruster for i in range(n)))


class PEFCController(CompiledController):
    kind = KIND

    def __init__(self, cfg: PEFCConfig, ctx: ControlContext, name: str = "pefc",
                 variant: str = "repaired"):
        n = ctx.n_thrusters
        if variant == "printed":
            cfg = printed_config(cfg)
        o, r, t, rp = cfg.observer, cfg.rbf, cfg.trigger, cfg.repairs
        centers = grid_centers(r.centers_u, r.centers_v, r.centers_r)
        sw = [rp.up_sign, rp.delta_force_domain, rp.leakage_sign, rp.fault_drive_sign,
              rp.zeta_hat_bounds, rp.robust_term_sign, rp.observer_applied_input,
              rp.observer_lumped_f, rp.observer_substeps, rp.observer_antiwindup,
              rp.virtual_input_clip, rp.exact_projection_inverse, rp.observer_h_bound,
              rp.compensation_filter, cfg.fault_compensation]
        own = np.concatenate([
            o.b, o.epsilon, o.gamma,
            [o.eta, o.zeta, float(o.substeps if rp.observer_substeps else 1), o.differentiator_L,
             o.differentiator_lambda1, o.differentiator_lambda0],
            cfg.delta, cfg.a, cfg.chi,
            [1.0 if t.enabled else 0.0, t.d, t.m, 1.0 if t.mode == "vector" else 0.0,
             1.0 if t.relative_to == "held" else 0.0],
            [1.0 if s else 0.0 for s in sw],
            o.d_hat_limit,
            [1.0 if o.differentiator_discretization == "implicit" else 0.0],
            [o.h_leakage if rp.observer_h_bound else 0.0, o.h_max if rp.observer_h_bound else np.inf,
             o.filter_time_constant],
            [float(centers.shape[0]), r.width], centers.ravel(),
            _per_thruster(cfg.sigma, n), _per_thruster(cfg.gamma, n), _per_thruster(cfg.psi, n),
            _pack_fault_aware(cfg.fault_aware, ctx.sample_time),
        ])
        p = np.concatenate([pack_header(ctx), own])
        m = n + 3
        s0 = np.zeros(STATE_BASE + 3 * n + m + m * m + 3 * n)
        s0[_S_THETA:_S_THETA + 3] = cfg.theta_hat0
        s0[STATE_BASE:STATE_BASE + n] = cfg.zeta_hat0
        fa = STATE_BASE + 3 * n
        s0[fa:fa + n] = 1.0  # identified effectiveness starts healthy
        s0[fa + m:fa + m + m * m] = (np.eye(m) * cfg.fault_aware.p0).ravel()
        super().__init__(name, p, s0, n, diagnostic_names(n), cfg)
        self.variant = variant


# --- state layout ----------------------------------------------------------------------------
_S_PREV, _S_INIT, _S_YHAT, _S_DHAT, _S_H, _S_Z0, _S_Z1, _S_THETA = 0, 3, 4, 7, 10, 11, 14, 17
_S_DMEAN = 20  # mean D_hat over the previous sample
_S_DFILT = 23  # low-passed D_hat used by the control law (R14)
STATE_BASE = 26  # then zeta_hat (n), theta_held (n), applied command (n)


@njit(cache=True)
def pefc_step(p, s, t, x, ref, cmd, diag):
    n = int(p[0])
    ts = p[1]
    H = header_size(n)
    plant = p[6:15]
    q = p[H:]
    nc = int(q[_NC])
    centers = q[_CENT:_CENT + 3 * nc].reshape((nc, 3))
    off = _CENT + 3 * nc
    sigma = q[off:off + n]
    gam = q[off + n:off + 2 * n]
    psi_l = q[off + 2 * n:off + 3 * n]
    sw_up, sw_force, sw_leak, sw_drive = q[_SW], q[_SW + 1], q[_SW + 2], q[_SW + 3]
    sw_bounds, sw_robust, sw_applied, sw_lumped = q[_SW + 4], q[_SW + 5], q[_SW + 6], q[_SW + 7]
    sw_pred, sw_aw, sw_clip, sw_inv = q[_SW + 8], q[_SW + 9], q[_SW + 10], q[_SW + 11]
    sw_filt, fault_comp = q[_SW + 13], q[_SW + 14]
    zeta_hat = s[STATE_BASE:STATE_BASE + n]
    held = s[STATE_BASE + n:STATE_BASE + 2 * n]
    applied = s[STATE_BASE + 2 * n:STATE_BASE + 3 * n]
    first = s[_S_INIT] == 0.0
    fq = q[off + 3 * n:off + 3 * n + _FA_LEN]
    fa_id, fa_alloc, fa_latch, fa_obs = fq[0] > 0.0, fq[1] > 0.0, fq[2] > 0.0, fq[3] > 0.0
    m_id = n + 3
    fb = STATE_BASE + 3 * n
    rls_theta = s[fb:fb + m_id]
    rls_P = s[fb + m_id:fb + m_id + m_id * m_id].reshape((m_id, m_id))
    latch_count = s[fb + m_id + m_id * m_id:fb + m_id + m_id * m_id + n]
    latched = s[fb + m_id + m_id * m_id + n:fb + m_id + m_id * m_id + 2 * n]
    applied_before = s[fb + m_id + m_id * m_id + 2 * n:fb + m_id + m_id * m_id + 3 * n]

    # 0. PEFC-FA: identify the effectiveness from the last sample's response (RLS)
    excited = False
    for i in range(n):  # only a change of the held commands tells effectiveness from bias
        if abs(applied[i] - applied_before[i]) >= fq[17]:
            excited = True
        applied_before[i] = applied[i]
    if fa_id and not first and excited:
        Phi = np.zeros((3, m_id))
        y = np.zeros(3)
        fprev = np.zeros(3)
        hydrodynamic_forces(s[_S_PREV], s[_S_PREV + 1], s[_S_PREV + 2], plant, fprev)
        for a in range(3):
            y[a] = plant[a] * (x[3 + a] - s[_S_PREV + a]) / ts + fprev[a]
            for i in range(n):
                Phi[a, i] = gmat(p, n, a, i) * applied[i]
            Phi[a, n + a] = fq[7]
        rls_update(rls_theta, rls_P, Phi, y, fq[4], fq[6])
        for i in range(n):
            rls_theta[i] = min(max(rls_theta[i], 0.0), 1.0)
        for a in range(3):  # a bias cannot explain the thrust away: bound it physically
            rls_theta[n + a] = min(max(rls_theta[n + a], -fq[16]), fq[16])
    zeta_eff = np.ones(n)
    for i in range(n):
        if fa_id:
            zeta_eff[i] = max(rls_theta[i], fq[14])
        if fa_latch and latched[i] == 0.0 and fa_id:
            if rls_theta[i] < fq[8]:
                if abs(applied[i]) > fq[10]:
                    latch_count[i] += 1.0
                    if latch_count[i] >= fq[9]:
                        latched[i] = 1.0
            else:
                latch_count[i] = 0.0
        if latched[i] > 0.0:
            zeta_eff[i] = 0.0

    # 1. kinematic laws (Eqs. 5-7), accelerations by backward difference
    acc = np.zeros(3)
    kin = np.zeros(KIN_SIZE)
    kinematic_step(p, s, x, ref, acc, kin)  # s[_S_PREV:_S_PREV + 4]: previous velocity, flag
    if first:
        for a in range(3):
            s[_S_YHAT + a] = x[3 + a]  # observer starts on the measurement
            s[_S_Z0 + a] = 0.0

    # 2. observer sample: Delta = Y - Y_hat (Eq. 20) and its derivative (Lemma 1)
    delta = np.zeros(3)
    w = np.zeros(3)
    z = np.zeros(2)
    for a in range(3):
        delta[a] = x[3 + a] - s[_S_YHAT + a]
        z[0] = s[_S_Z0 + a]
        z[1] = s[_S_Z1 + a]
        if q[_DIMP] > 0.0:
            levant_step_implicit(z, delta[a], ts, q[_LD], q[_L1], q[_L0])
        else:
            levant_step(z, delta[a], ts, q[_LD], q[_L1], q[_L0])
        s[_S_Z0 + a] = z[0]
        s[_S_Z1 + a] = z[1]
        w[a] = z[1]

    # 3. RBF / MLP (Eqs. 40, 46)
    phi = rbf_phi(x[3:6], centers, q[_WIDTH])
    leak = -1.0 if sw_leak > 0.0 else 1.0
    ye = np.zeros(3)  # Y - Y_d (Eq. 2)
    for a in range(3):
        ye[a] = kin[12 + a]
    for a in range(3):
        th = s[_S_THETA + a]
        s[_S_THETA + a] = th + ts * mlp_rate(q[_A + a], phi, ye[a], q[_CHI + a], th, leak)

    # 4. fault factors (Eq. 45): drive = gamma_i ||Y_e|| ||M^-1|| ||G_i|| theta_max_i
    ye_norm = np.sqrt(ye[0] ** 2 + ye[1] ** 2 + ye[2] ** 2)
    minv = 1.0 / min(plant[0], min(plant[1], plant[2]))
    for i in range(n):
        gi = np.sqrt(gmat(p, n, 0, i) ** 2 + gmat(p, n, 1, i) ** 2 + gmat(p, n, 2, i) ** 2)
        drive = gam[i] * ye_norm * minv * gi * p[15 + i]
        rate = (drive if sw_drive > 0.0 else -drive) + leak * psi_l[i] * zeta_hat[i]
        zh = zeta_hat[i] + ts * rate
        if sw_bounds > 0.0:
            zh = min(max(zh, 0.0), 1.0)
        zeta_hat[i] = zh

    # 5. control law (Eq. 44) -> generalized force tau, then virtual input L
    d_use = np.zeros(3)
    alpha = ts / (q[_TF] + ts)
    for a in range(3):
        if sw_filt > 0.0:
            s[_S_DFILT + a] += alpha * (s[_S_DHAT + a] - s[_S_DFILT + a])
            d_use[a] = s[_S_DFILT + a]
        else:
            d_use[a] = s[_S_DHAT + a]
    tau = np.zeros(3)
    for a in range(3):
        m_a = plant[a]
        gain = q[_DELTA + a] if sw_force > 0.0 else q[_DELTA + a] * m_a
        up_scale = 1.0 if sw_force > 0.0 else m_a
        up = -kin[9 + a] if sw_up > 0.0 else kin[9 + a]
        rob_term = q[_A + a] * s[_S_THETA + a] * phi * phi
        robust = -rob_term * ye[a] if sw_robust > 0.0 else rob_term * ye[a] * ye[a]
        tau[a] = m_a * (kin[6 + a] - d_use[a] + robust) - gain * ye[a] + up_scale * up
    L = np.zeros(n)
    alloc_status = 0
    if fa_alloc:  # PEFC-FA: least-|command| allocation on G diag(zeta_eff), exact P^-1
        Gm = p[15 + 4 * n:15 + 7 * n].reshape((3, n))
        prio = np.empty(3, dtype=np.int64)
        for r in range(3):
            prio[r] = int(fq[11 + r])
        thr = np.zeros(n)
        alloc_status = allocate_fault_aware(Gm, zeta_eff, tau, p[15:15 + n], prio, fq[8], thr,
                                            fq[15])
        for i in range(n):
            L[i] = log_projection_inverse(min(max(thr[i], -p[15 + i]), p[15 + i]), p[15 + i])
    for i in range(n):
        if fa_alloc:
            break
        v = 0.0
        for a in range(3):
            v += gpinv(p, n, i, a) * tau[a]
        v /= sigma[i] * p[15 + i]
        if fault_comp > 0.0:
            c = 0.0
            for k in range(n):
                gg = 0.0
                for a in range(3):
                    gg += gpinv(p, n, i, a) * gmat(p, n, a, k)
                c += gg * zeta_hat[k]
            v -= c / sigma[i]
        if sw_inv > 0.0:  # demanded thrust sigma*theta_max*v, realised exactly by P^-1
            u_dem = sigma[i] * p[15 + i] * v
            if sw_clip > 0.0:
                u_dem = min(max(u_dem, -p[15 + i]), p[15 + i])
            v = log_projection_inverse(u_dem, p[15 + i])
        elif sw_clip > 0.0:  # P(theta_max) = theta_max: beyond it the thruster saturates anyway
            v = min(max(v, -p[15 + i]), p[15 + i])
        L[i] = v

    # 6. event trigger (Eqs. 47-48)
    events = np.zeros(n)
    if q[_TEN] > 0.0:
        n_ev = trigger_update(L, held, events, q[_TD], q[_TM], q[_TVEC] > 0.0, q[_THELD] > 0.0,
                              first)
    else:
        for i in range(n):
            held[i] = L[i]
            events[i] = 1.0
        n_ev = n

    for i in range(n):  # a latched (dead) thruster is commanded 0, whatever the trigger holds
        if latched[i] > 0.0:
            held[i] = 0.0

    # 7. projection (Eq. 15) -> thruster command, and what the observer is told was applied
    a_model = np.zeros(3)
    for i in range(n):
        c = log_projection(held[i], p[15 + i])
        cmd[i] = c
        lim = p[15 + i]
        applied[i] = min(max(c, -lim), lim)
    for a in range(3):
        acc_a = 0.0
        for i in range(n):
            if sw_applied > 0.0:
                u_i = applied[i] * (zeta_eff[i] if fa_obs else 1.0)
            else:  # printed Eq. 21: linearised input plus the additive fault term
                u_i = p[15 + i] * (sigma[i] * held[i] + zeta_hat[i])
            acc_a += gmat(p, n, a, i) * u_i
        a_model[a] = acc_a / plant[a]
    if sw_lumped == 0.0:
        f = np.zeros(3)
        hydrodynamic_forces(x[3], x[4], x[5], plant, f)
        for a in range(3):
            a_model[a] -= f[a] / plant[a]

    # 8. observer over the coming sample (Eqs. 21-24)
    D_hat = s[_S_DHAT:_S_DHAT + 3]
    Hh = s[_S_H:_S_H + 1]
    D_mean = s[_S_DMEAN:_S_DMEAN + 3]
    D_ref = D_mean.copy() if sw_pred > 0.0 else D_hat.copy()
    tsmo_propagate(delta, w, D_ref, D_hat, Hh, s[_S_YHAT:_S_YHAT + 3], a_model, D_mean,
                   q[_B:_B + 3], q[_EPS:_EPS + 3], q[_GAM:_GAM + 3], q[_ETA], q[_ZO], ts,
                   int(q[_NSUB]), sw_pred > 0.0, q[_HLEAK], q[_HMAX])
    if sw_aw > 0.0:
        for a in range(3):
            lim = q[_DLIM + a]
            D_hat[a] = min(max(D_hat[a], -lim), lim)

    diag[0] = D_hat[0]
    diag[1] = D_hat[1]
    diag[2] = D_hat[2]
    diag[3] = Hh[0]
    diag[4] = s[_S_THETA]
    diag[5] = s[_S_THETA + 1]
    diag[6] = s[_S_THETA + 2]
    diag[7] = phi
    diag[8] = n_ev
    diag[9] = alloc_status
    for i in range(n):
        diag[10 + i] = zeta_hat[i]
        diag[10 + n + i] = held[i]
        diag[10 + 2 * n + i] = L[i]
        diag[10 + 3 * n + i] = events[i]
        diag[10 + 4 * n + i] = zeta_eff[i]
        diag[10 + 5 * n + i] = latched[i]


def _build(cfg: PEFCConfig, ctx: ControlContext, name: str, variant: str | None, trigger: bool):
    if not trigger:
        cfg = cfg.model_copy(update={"trigger": cfg.trigger.model_copy(update={"enabled": False})})
    return PEFCController(cfg, ctx, name=name, variant=variant or "repaired")


def build_pefc(cfg: PEFCConfig, ctx: ControlContext, variant: str | None = None) -> PEFCController:
    """The paper's PEFC from ``[controller.pefc]``."""
    return _build(cfg, ctx, "pefc", variant, trigger=True)


def build_pfc(cfg: PEFCConfig, ctx: ControlContext, variant: str | None = None) -> PEFCController:
    """PFC: PEFC with the event trigger off (``[controller.pefc]`` gains)."""
    return _build(cfg, ctx, "pfc", variant, trigger=False)


def build_pefc_fa(cfg: PEFCConfig, ctx: ControlContext, variant: str | None = None) -> PEFCController:
    """PEFC-FA from ``[controller.pefc_fa]`` (docs/pefc_fa.md)."""
    return _build(cfg, ctx, "pefc-fa", variant, trigger=True)
