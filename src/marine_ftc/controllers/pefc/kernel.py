"""PEFC's controller kernel: the stages of one sample, in the paper's loop order.

Data flow of one sample (``docs/interpretation.md``)::

    [PEFC-FA: identification, dead-thruster latch] -> kinematic laws (Eqs. 5-7)
    -> observer sample: Delta = Y - Y_hat, Levant derivative (Lemma 1)
    -> RBF/MLP phi(z), Theta_hat (Eqs. 40, 46) -> fault factors zeta_hat (Eq. 45)
    -> control law (Eq. 44) -> allocation L (Eq. 44, or PEFC-FA's fault-aware allocation)
    -> event trigger (Eqs. 47-48) -> projection P (Eq. 15)
    -> command; observer propagated over the sample with the applied input (Eqs. 21-24)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from marine_ftc.controllers.aofc import aofc_law
from marine_ftc.controllers.kinematic import KIN_SIZE, Kin, kinematic_law_again, kinematic_rotation, kinematic_step
from marine_ftc.controllers.layout import (
    HP,
    KS,
    STATUS_BAD_LAYOUT,
    STATUS_OK,
    at,
    flag,
    packed_for,
    put,
    put_array,
    put_field,
    value,
    view,
)
from marine_ftc.controllers.pefc.fault_aware_stages import (
    aofc_disturbance,
    effective_zeta,
    fallback_supervisor,
    fault_aware_allocation,
    hold_latched_at_zero,
    identify_effectiveness,
    lag_line_of_sight,
    lead_memory,
    lead_yaw_scale,
    update_every_sample,
    yaw_first_share,
)
from marine_ftc.controllers.pefc.layout import PEFC_DIAG, PEFC_PARAMS, PEFC_STATE
from marine_ftc.controllers.pefc.stages import (
    control_law,
    event_trigger,
    fault_factors,
    mlp_update,
    observer_input,
    observer_propagate,
    observer_sample,
    projection,
    virtual_input,
)
from marine_ftc.controllers.projection import log_projection_inverse

KIND = 1
P = PEFC_PARAMS.Index
S = PEFC_STATE.Index
D = PEFC_DIAG.Index
_P_SIGNATURE = PEFC_PARAMS.signature
_S_SIGNATURE = PEFC_STATE.signature


@njit(cache=True)
def pefc_step(p, s, t, x, ref, cmd, diag):
    """One PEFC / PFC / PEFC-FA sample: fill ``cmd`` (n) and ``diag``; update ``s``."""
    if not packed_for(p, s, _P_SIGNATURE, _S_SIGNATURE):
        return STATUS_BAD_LAYOUT
    n = int(value(p, HP.n))
    first = value(s, KS.has_prev) == 0.0
    identification = flag(p, P.fa_identification)
    zeta_eff = np.ones(n)
    if identification:  # PEFC-FA, from the last sample's response
        identify_effectiveness(p, s, x, first)
        effective_zeta(p, s, zeta_eff)
    acc = np.zeros(3)
    kin = np.zeros(KIN_SIZE)
    kinematic_step(p, s, x, ref, acc, kin)  # Eqs. 2, 5-7
    fallback = False
    rotated = False
    if identification and flag(p, P.fa_fallback):  # PEFC-FA: is the identified model wrong?
        fallback = fallback_supervisor(p, s, kin[Kin.e:Kin.e + 3], x[5] - ref[5])  # e, r - r_d
        if fallback:
            for i in range(n):
                zeta_eff[i] = 1.0
            if flag(p, P.fa_fb_rotation) and abs(np.cos(x[2])) <= value(p, P.fa_fb_rotation_cos):
                # the kinematic law that is not singular at +-pi/2
                kinematic_rotation(p, x, ref, acc, kin)
                rotated = True
    delta = np.zeros(3)
    w = np.zeros(3)
    observer_sample(p, s, x, first, delta, w)  # Eq. 20, Lemma 1
    ye = kin[Kin.y_e:Kin.y_e + 3]  # Y - Y_d (Eq. 2)
    phi = mlp_update(p, s, x, ye)  # Eqs. 40, 46
    fault_factors(p, s, ye)  # Eq. 45
    tau = np.zeros(3)
    control_law(p, s, kin, phi, tau, fallback)  # Eq. 44, force
    law = np.zeros(n)
    fb_aofc = flag(p, P.fa_fb_aofc)  # AOFC's law in a fallback the errors started
    cap_aofc = flag(p, P.fa_fb_capability_aofc)  # ... in one the capability started
    run_aofc = identification and (fb_aofc or cap_aofc)
    aofc_fallback = identification and (cap_aofc if value(s, S.fb_cause) > 0.0 else fb_aofc)
    aofc_fallback = aofc_fallback and value(s, S.fb_escaped) != 1.0  # ... unless handed over (escape)
    if run_aofc:  # AOFC's law runs every sample, so its adaptive gains are warm when needed
        lead_memory(p, s)  # the lateral lead's peak-held effectiveness, read only by this law
        aofc_cmd = np.zeros(n)
        kin_a = kin
        own = flag(p, P.fa_aofc_without_preview) and ref.shape[0] >= 18  # on the reference itself
        ref_a = ref[9:18] if own else ref[0:9]
        steered = False
        if fallback and aofc_fallback and value(p, P.fa_aofc_lag_lookahead) > 0.0:
            # only rear lateral thrust left: the heading steers the vehicle back (line of sight)
            ref_a = ref_a.copy()
            steered = lag_line_of_sight(p, s, x, ref_a)
        if own or steered:
            kin_a = np.zeros(KIN_SIZE)
            options = view(p, HP.kinematic_options).copy()
            if rotated:  # the fallback's kinematic law, as above
                options[3] = 1.0
            kinematic_law_again(p, x, ref_a, acc, kin_a, options)
        if fallback and aofc_fallback:  # the observer's disturbance estimate, as Eq. 44 uses it
            kin_a = aofc_disturbance(p, s, kin_a)
        aofc_law(p, s, x, kin_a, at(p, P.fa_aofc_surface_gain), value(p, P.fa_aofc_rho0),
                 value(p, P.fa_aofc_boundary_layer), at(p, P.fa_aofc_adaptation_rate),
                 at(p, P.fa_aofc_leakage), flag(p, P.fa_aofc_model_compensation),
                 at(s, S.aofc_k_hat), aofc_cmd, np.zeros(3), np.zeros(3),
                 lead_yaw_scale(p, s, x[3], kin_a[Kin.e + 2]),  # softer yaw while the lateral thrust leads
                 yaw_first_share(p, kin_a[Kin.e + 2]) if fallback and aofc_fallback else 0.0)
    if fallback and aofc_fallback:  # its command, realised exactly through P^-1 (Eq. 15)
        alloc_status = 3
        theta_max = view(p, HP.theta_max)
        for i in range(n):
            law[i] = log_projection_inverse(aofc_cmd[i], theta_max[i])
    elif flag(p, P.fa_allocation) and not fallback:
        alloc_status = fault_aware_allocation(p, s, zeta_eff, tau, law)
    else:
        alloc_status = 3 if fallback else 0
        virtual_input(p, s, tau, law)  # Eq. 44, virtual input (G+)
    events = np.zeros(n)
    # AOFC's law updates at every sample; fallback_every_sample while the error is still large
    if fallback and (aofc_fallback or (flag(p, P.fa_fb_every_sample) and value(s, S.fb_calm) == 0.0)):
        n_ev = update_every_sample(s, law, events)
    else:
        n_ev = event_trigger(p, s, law, events, first)  # Eqs. 47-48
    if identification and not fallback:
        hold_latched_at_zero(p, s)
    projection(p, s, cmd)  # Eq. 15
    a_model = np.zeros(3)
    observer_input(p, s, x, zeta_eff, a_model)
    observer_propagate(p, s, delta, w, a_model)  # Eqs. 21-24
    put_field(diag, p, D.D_hat, s, S.d_hat)
    put_field(diag, p, D.H_hat, s, S.h_hat)
    put_field(diag, p, D.Theta_hat, s, S.theta_hat)
    put(diag, p, D.phi, phi)
    put(diag, p, D.n_events, n_ev)
    put(diag, p, D.allocation_status, alloc_status)
    put_field(diag, p, D.zeta_hat, s, S.zeta_hat)
    put_field(diag, p, D.theta_virtual, s, S.theta_held)
    put_array(diag, p, D.law, law)
    put_array(diag, p, D.event, events)
    put_array(diag, p, D.zeta_id, zeta_eff)
    put_field(diag, p, D.latched, s, S.latched)
    return STATUS_OK
