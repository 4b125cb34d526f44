"""PEFC-FA's stage kernels (``docs/pefc_fa.md``): effectiveness identification, the
dead-thruster latch and the fault-aware allocation.

:func:`.kernel.pefc_step` runs the first two when ``fault_aware.identification`` is on and the
allocation instead of :func:`.stages.virtual_input` when ``fault_aware.allocation`` is on; the
blocks themselves (RLS, least-|command| allocation) are in
:mod:`marine_ftc.controllers.fault_aware`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from marine_ftc.controllers.allocation import allocate_fault_aware
from marine_ftc.controllers.fault_aware import rls_update
from marine_ftc.controllers.kinematic import Kin
from marine_ftc.controllers.layout import HP, KS, flag, value, view
from marine_ftc.controllers.pefc.layout import PEFC_PARAMS, PEFC_STATE
from marine_ftc.controllers.projection import log_projection_inverse
from marine_ftc.vehicle import hydrodynamic_forces

P = PEFC_PARAMS.Index
S = PEFC_STATE.Index


@njit(cache=True)
def identify_effectiveness(p, s, x, first):
    """RLS identification of each thruster's effectiveness and a force bias from the last
    sample's response (``docs/pefc_fa.md``)::

        m_a (Y_a(t_k) - Y_a(t_{k-1})) / Ts + f_a(Y(t_{k-1})) = sum_i G[a, i] u_i zeta_i + c_a c_scale

    Updated only after a change of the held commands of at least ``fa_excitation_min`` (only
    that tells effectiveness from bias); ``zeta`` projected onto [0, 1], the bias bounded.
    Must run before :func:`.kinematic.kinematic_step` overwrites the previous velocity.
    """
    n = int(value(p, HP.n))
    ts = value(p, HP.sample_time)
    plant = view(p, HP.plant)
    g = view(p, HP.g)
    applied = view(s, S.applied)
    applied_before = view(s, S.applied_before)
    prev = view(s, KS.prev_velocity)
    m_id = n + 3
    rls_theta = view(s, S.rls_theta)
    rls_P = view(s, S.rls_P).reshape((m_id, m_id))
    own_age = view(s, S.own_change_age)
    excited = False
    for i in range(n):  # only a change of the held commands tells effectiveness from bias
        if abs(applied[i] - applied_before[i]) >= value(p, P.fa_excitation_min):
            excited = True
            own_age[i] = 0.0
        else:
            own_age[i] += 1.0
        applied_before[i] = applied[i]
    if flag(p, P.fa_reg_filter):
        filtered_regression(p, s, x, first, excited)
        return
    if first or not excited:
        return
    Phi = np.zeros((3, m_id))
    y = np.zeros(3)
    fprev = np.zeros(3)
    hydrodynamic_forces(prev[0], prev[1], prev[2], plant, fprev)
    for a in range(3):
        y[a] = plant[a] * (x[3 + a] - prev[a]) / ts + fprev[a]
        for i in range(n):
            Phi[a, i] = g[n * a + i] * applied[i]
        Phi[a, n + a] = value(p, P.fa_bias_scale)
    rls_update(rls_theta, rls_P, Phi, y, value(p, P.fa_forgetting), value(p, P.fa_p_max))
    for i in range(n):
        rls_theta[i] = min(max(rls_theta[i], 0.0), 1.0)
    bias_limit = value(p, P.fa_bias_limit)
    for a in range(3):  # a bias cannot explain the thrust away: bound it physically
        rls_theta[n + a] = min(max(rls_theta[n + a], -bias_limit), bias_limit)


@njit(cache=True)
def filtered_regression(p, s, x, first, excited):
    """The identification's regression through a low-pass ``F(z) = (1 - a) / (1 - a z^-1)``
    (``a = exp(-Ts / regression_filter)``) applied to both of its sides, with the thrust
    predicted by a first-order thruster lag (``thruster_lag``)::

        m_a (w_a(t_k) - w_a(t_{k-1})) / Ts + F[f_a(Y(t_{k-1}))] = sum_i G[a, i] F[d_i] zeta_i + c_a c_scale

    with ``w = F[Y]`` (the filtered form of the one-sample model: ``F`` commutes with the
    difference) and ``d`` the predicted delivered thrust, ``d_k = b d_{k-1} + (1 - b) u_{k-1}``.
    Noise on the (estimated) velocity enters through ``w``'s differences, ``(1 - a)`` of a raw
    difference's; a thrust that lags its command no longer reads as lost effectiveness.
    Updated while a command change of ``excitation_min`` is at most ``excitation_window``
    samples old (the filtered regressor keeps moving that long after a step).
    """
    n = int(value(p, HP.n))
    ts = value(p, HP.sample_time)
    plant = view(p, HP.plant)
    g = view(p, HP.g)
    applied = view(s, S.applied)
    prev = view(s, KS.prev_velocity)
    w = view(s, S.reg_w)
    ff = view(s, S.reg_f)
    uf = view(s, S.reg_u)
    ud = view(s, S.reg_d)
    since = view(s, S.reg_since)
    a = value(p, P.fa_reg_a)
    b = value(p, P.fa_lag_b)
    if first:
        fnow = np.zeros(3)
        hydrodynamic_forces(x[3], x[4], x[5], plant, fnow)
        for k in range(3):
            w[k] = x[3 + k]
            ff[k] = fnow[k]
        for i in range(n):
            ud[i] = 0.0
            uf[i] = 0.0
        return
    fprev = np.zeros(3)
    hydrodynamic_forces(prev[0], prev[1], prev[2], plant, fprev)
    m_id = n + 3
    Phi = np.zeros((3, m_id))
    y = np.zeros(3)
    for i in range(n):  # the thrust delivered over the last sample, then its filtered value
        ud[i] = b * ud[i] + (1.0 - b) * applied[i]
        uf[i] = a * uf[i] + (1.0 - a) * ud[i]
    for k in range(3):
        w_new = a * w[k] + (1.0 - a) * x[3 + k]
        ff[k] = a * ff[k] + (1.0 - a) * fprev[k]
        y[k] = plant[k] * (w_new - w[k]) / ts + ff[k]
        w[k] = w_new
        for i in range(n):
            Phi[k, i] = g[n * k + i] * uf[i]
        Phi[k, n + k] = value(p, P.fa_bias_scale)
    since[0] = 0.0 if excited else since[0] + 1.0
    if since[0] >= value(p, P.fa_excitation_window):
        return
    rls_theta = view(s, S.rls_theta)
    rls_P = view(s, S.rls_P).reshape((m_id, m_id))
    rls_update(rls_theta, rls_P, Phi, y, value(p, P.fa_forgetting), value(p, P.fa_p_max))
    for i in range(n):
        rls_theta[i] = min(max(rls_theta[i], 0.0), 1.0)
    bias_limit = value(p, P.fa_bias_limit)
    for k in range(3):
        rls_theta[n + k] = min(max(rls_theta[n + k], -bias_limit), bias_limit)


@njit(cache=True)
def effective_zeta(p, s, zeta_eff):
    """The effectiveness the allocation and observer use: ``max(zeta_id, zeta_floor)``, 0 for
    a latched thruster; with ``fa_dead_latch`` a thruster whose ``zeta_id`` stays below
    ``zeta_dead`` for ``fa_latch_samples`` commanded samples is latched dead for good. With
    ``fa_latch_excitation_samples`` > 0 a sample counts only that soon after the thruster's own
    command last changed by ``fa_excitation_min`` (``own_change_age``, kept by
    :func:`identify_effectiveness`): a thruster held at one command is not identifiable."""
    n = int(value(p, HP.n))
    rls_theta = view(s, S.rls_theta)
    latch_count = view(s, S.latch_count)
    latched = view(s, S.latched)
    applied = view(s, S.applied)
    use_latch = flag(p, P.fa_dead_latch)
    use_retest = flag(p, P.fa_latch_retest)
    latch_age = view(s, S.latch_age)
    own_age = view(s, S.own_change_age)
    window = value(p, P.fa_latch_excitation_samples)
    probe = value(p, P.fa_retest_probe)
    probe_left = view(s, S.probe_left)
    for i in range(n):
        if latched[i] == 0.0:  # re-admitted otherwise (a fallback's restart): no probe left running
            probe_left[i] = 0.0
        if use_retest and latched[i] > 0.0:
            if probe_left[i] > 0.0:  # a probing re-test runs
                probe_left[i] -= 1.0
                if probe_left[i] == 0.0:  # its verdict: the identified effectiveness
                    if rls_theta[i] >= value(p, P.fa_retest_probe_level):
                        zeta_seen = rls_theta[i]
                        readmit(p, s, i)
                        rls_theta[i] = zeta_seen
                    else:
                        latch_age[i] = 0.0
            else:  # re-test: back on probation, optimistic
                latch_age[i] += 1.0
                if latch_age[i] >= value(p, P.fa_retest_samples):
                    if probe > 0.0:  # ... or only once a probe has shown it works
                        probe_left[i] = value(p, P.fa_retest_probe_samples)
                        fresh_covariance(p, s, i)
                    else:
                        readmit(p, s, i)
        zeta_eff[i] = max(rls_theta[i], value(p, P.fa_zeta_floor))
        if use_latch and latched[i] == 0.0:
            if rls_theta[i] < value(p, P.fa_zeta_dead):
                if abs(applied[i]) > value(p, P.fa_commanded_min) and (window == 0.0 or own_age[i] < window):
                    latch_count[i] += 1.0
                    if latch_count[i] >= value(p, P.fa_latch_samples):
                        latched[i] = 1.0
            else:
                latch_count[i] = 0.0
        if latched[i] > 0.0:
            zeta_eff[i] = 0.0


@njit(cache=True)
def readmit(p, s, i):
    """Thruster ``i`` back in the allocation as healthy (``zeta_id = 1``) with a fresh RLS
    covariance for its effectiveness, so that a still-dead thruster is identified (and latched)
    again within ``latch_time`` and a recovered one stays."""
    rls_theta = view(s, S.rls_theta)
    view(s, S.latched)[i] = 0.0
    view(s, S.latch_count)[i] = 0.0
    view(s, S.latch_age)[i] = 0.0
    view(s, S.lead_hold)[i] = value(p, P.fa_latch_samples)  # the lead's memory: on trust, not evidence
    rls_theta[i] = 1.0
    fresh_covariance(p, s, i)


@njit(cache=True)
def fresh_covariance(p, s, i):
    """Thruster ``i``'s effectiveness estimate starts afresh: its RLS covariance row and column
    zero but for ``p0`` on the diagonal (no correlation with the others or the bias)."""
    n = int(value(p, HP.n))
    m_id = n + 3
    rls_P = view(s, S.rls_P).reshape((m_id, m_id))
    for j in range(m_id):
        rls_P[i, j] = 0.0
        rls_P[j, i] = 0.0
    rls_P[i, i] = value(p, P.fa_p0)


@njit(cache=True)
def probe_value(p, s, i):
    """The command of a probing re-test of thruster ``i`` this sample: ``+-fa_retest_probe``, the
    sign flipping every quarter of the probe (0 when none runs, and without the fault-aware
    allocation, which makes up the probed thruster's force)."""
    left = view(s, S.probe_left)[i]
    if left <= 0.0 or view(s, S.latched)[i] == 0.0 or not flag(p, P.fa_allocation):
        return 0.0
    total = value(p, P.fa_retest_probe_samples)
    quarter = int(4.0 * (total - left) / total)
    return value(p, P.fa_retest_probe) * (1.0 if quarter % 2 == 0 else -1.0)


@njit(cache=True)
def fallback_supervisor(p, s, e, rate_error):
    """The pseudo-inverse fallback (``fa_fallback``): starts when the position error
    ``hypot(e1, e2)`` exceeds ``fallback_position`` or ``|e3|`` exceeds ``fallback_heading`` --
    the fault-aware model is then not to be trusted: every thruster is re-admitted and the
    identification restarts from healthy -- and ends after ``fallback_hold`` samples with both
    errors below half their thresholds. With ``fa_fb_sustained`` it also starts when the errors,
    low-passed over ``fallback_sustained`` s, exceed ``fallback_sustained_level`` x the
    thresholds. With ``fa_fb_after_settling`` it starts only once both errors have first been
    below half the thresholds. With ``fa_fb_capability`` > 0 it also starts when fewer than three
    thrusters keep an identified effectiveness of at least that (a latched one: none) for
    ``fa_fb_capability_samples`` in a row, once the errors have settled -- then without
    restarting the identification, whose estimate is the evidence -- and any fallback's calm
    samples then count only while three keep ``fa_fb_capability_end`` (>= ``fa_fb_capability``:
    a hysteresis). With ``fa_fb_aofc_escape`` or ``fa_fb_aofc_escape_rate`` > 0, ``fb_escaped`` is set
    (the kernel then runs the pefc law, not AOFC's, for the rest of the fallback) at the
    start of a fallback before the errors have first settled (with ``fa_fb_aofc_escape_transient``),
    and once the errors pass that multiple of the thresholds or ``|rate_error|`` (r - r_d, rad/s)
    that rate. With ``fa_fb_aofc_escape_back`` > 0, a fallback so handed over sets ``fb_escaped``
    to 2 (AOFC's law again, and no escape, for the rest of it) once the errors pass that multiple
    of the thresholds: the pefc law is not holding the vehicle either. With
    ``fa_fb_infeasible`` < 1, once the errors have settled, the errors start it at that share of the
    thresholds while the fault-aware allocation has been infeasible (``sat_run``, kept by
    :func:`fault_aware_allocation`) for ``fa_fb_infeasible_samples`` in a row: the identified model
    says the demand is out of reach, so its errors are not waited for. Returns True while it runs."""
    n = int(value(p, HP.n))
    pos = value(p, P.fa_fallback_position)
    head = value(p, P.fa_fallback_heading)
    ep = np.hypot(e[0], e[1])
    eh = abs(e[2])
    fb = view(s, S.fb_active)
    calm = view(s, S.fb_calm)
    quiet = ep < 0.5 * pos and eh < 0.5 * head  # both errors below half their thresholds
    settled = view(s, S.fb_settled)
    infeasible = value(p, P.fa_fb_infeasible)
    share = 1.0  # of the thresholds: lower while the identified thrusters cannot meet the demand
    if infeasible < 1.0 and settled[0] > 0.0 and view(s, S.sat_run)[0] >= value(p, P.fa_fb_infeasible_samples):
        share = infeasible
    start = ep > share * pos or eh > share * head
    if flag(p, P.fa_fb_sustained):  # a sustained error starts it too, below the instant thresholds
        ef = view(s, S.fb_err_f)
        a = value(p, P.fa_fb_sustained_a)
        ef[0] += a * (ep - ef[0])
        ef[1] += a * (eh - ef[1])
        level = value(p, P.fa_fb_sustained_level)
        start = start or ef[0] > level * pos or ef[1] > level * head
    capability = value(p, P.fa_fb_capability)
    escape = value(p, P.fa_fb_aofc_escape)
    escape_rate = value(p, P.fa_fb_aofc_escape_rate)
    escaping = escape > 0.0 or escape_rate > 0.0
    if quiet:  # kept always; each of its readers below (and the infeasibility start) is gated by its own switch
        settled[0] = 1.0
    if flag(p, P.fa_fb_after_settling):  # the start transient is not a fault
        start = start and settled[0] > 0.0
    lacking = False
    regained = True
    lasting = False
    if capability > 0.0:  # the identified model: can three thrusters still meet any demand?
        rls_theta = view(s, S.rls_theta)
        latched = view(s, S.latched)
        capability_end = value(p, P.fa_fb_capability_end)
        capable = 0
        capable_end = 0
        for i in range(n):
            if latched[i] == 0.0 and rls_theta[i] >= capability:
                capable += 1
            if latched[i] == 0.0 and rls_theta[i] >= capability_end:
                capable_end += 1
        lacking = capable < 3
        regained = capable_end >= 3
        lack = view(s, S.fb_lack)
        lack[0] = lack[0] + 1.0 if lacking else 0.0
        lasting = lack[0] >= value(p, P.fa_fb_capability_samples) and settled[0] > 0.0
    if fb[0] == 0.0:
        if start or lasting:
            fb[0] = 1.0
            calm[0] = 0.0
            if infeasible < 1.0:  # the allocation does not run in the fallback: its count restarts after
                view(s, S.sat_run)[0] = 0.0
            view(s, S.fb_cause)[0] = 0.0 if start else 1.0
            # with an escape (and fa_fb_aofc_escape_transient), a fallback of the start transient
            # runs the pefc law from its start
            transient = escaping and settled[0] == 0.0 and flag(p, P.fa_fb_aofc_escape_transient)
            view(s, S.fb_escaped)[0] = 1.0 if transient else 0.0
        if start:  # the model is wrong: restart it from healthy (a capability start keeps it: it is the evidence)
            m_id = n + 3
            rls_theta = view(s, S.rls_theta)
            rls_P = view(s, S.rls_P).reshape((m_id, m_id))
            for i in range(m_id):
                rls_theta[i] = 1.0 if i < n else 0.0
                for j in range(m_id):
                    rls_P[i, j] = value(p, P.fa_p0) if i == j else 0.0
            for i in range(n):
                view(s, S.latched)[i] = 0.0
                view(s, S.latch_count)[i] = 0.0
                view(s, S.latch_age)[i] = 0.0
    elif quiet and regained:
        calm[0] += 1.0
        if calm[0] >= value(p, P.fa_fallback_hold_samples):
            fb[0] = 0.0
    else:
        calm[0] = 0.0
    far = escape > 0.0 and (ep > escape * pos or eh > escape * head)
    spinning = escape_rate > 0.0 and abs(rate_error) > escape_rate
    escaped = view(s, S.fb_escaped)
    if fb[0] > 0.0 and (far or spinning) and escaped[0] == 0.0:
        escaped[0] = 1.0  # AOFC's law, if it runs, is not holding the vehicle
    back = value(p, P.fa_fb_aofc_escape_back)
    if fb[0] > 0.0 and escaped[0] == 1.0 and back > 0.0 and (ep > back * pos or eh > back * head):
        escaped[0] = 2.0  # nor is the pefc law: AOFC's law again, for the rest of this fallback
    return fb[0] > 0.0


@njit(cache=True)
def update_every_sample(s, law, events):
    """The trigger bypassed (``fa_fb_every_sample``: while the fallback runs and an error is
    above half its threshold): every thruster's held virtual input is the law's. Returns the
    number of updates."""
    held = view(s, S.theta_held)
    n = held.shape[0]
    for i in range(n):
        held[i] = law[i]
        events[i] = 1.0
    return n


@njit(cache=True)
def hold_latched_at_zero(p, s):
    """A latched (dead) thruster is commanded 0, whatever the trigger holds -- but for the
    probe of a probing re-test (:func:`probe_value`), held as it is, past the trigger."""
    held = view(s, S.theta_held)
    latched = view(s, S.latched)
    theta_max = view(p, HP.theta_max)
    for i in range(held.shape[0]):
        if latched[i] > 0.0:
            v = probe_value(p, s, i)
            held[i] = log_projection_inverse(v, theta_max[i]) if v != 0.0 else 0.0


@njit(cache=True)
def fault_aware_allocation(p, s, zeta_eff, tau, law):
    """Least-|command| allocation of ``tau`` on ``G diag(zeta_eff)`` (live columns), then the
    exact ``P^-1`` (Eq. 15) of the clipped thrust into ``law``. Returns the allocation status
    (0 exact, 1 axes scaled, 2 rank < 3). With ``saturation = direction`` an infeasible demand
    keeps its direction for at most ``direction_time`` (``fa_direction_samples``; 0: always) of
    consecutive infeasible samples -- a transient such as a reference heading step -- and is met
    by the priority order after that (a lasting shortfall, where surge must come first)."""
    n = int(value(p, HP.n))
    theta_max = view(p, HP.theta_max)
    g = view(p, HP.g).reshape((3, n))
    fa_priority = view(p, P.fa_priority)
    prio = np.empty(3, dtype=np.int64)
    for r in range(3):
        prio[r] = int(fa_priority[r])
    thr = np.zeros(n)
    direction = flag(p, P.fa_direction)
    run = view(s, S.sat_run)
    limit = value(p, P.fa_direction_samples)
    if direction and limit > 0.0 and run[0] >= limit:
        direction = False
    probes = np.zeros(n)  # each thruster's probe this sample (0: none)
    probing = False
    if value(p, P.fa_retest_probe) > 0.0:
        for i in range(n):
            probes[i] = probe_value(p, s, i)
            probing = probing or probes[i] != 0.0
    demand = tau
    if probing:  # the others make up what a probed thruster gives if healthy
        demand = tau.copy()
        for i in range(n):
            for a in range(3):
                demand[a] -= g[a, i] * probes[i]
    status = allocate_fault_aware(g, zeta_eff, demand, theta_max, prio, value(p, P.fa_zeta_dead),
                                  thr, value(p, P.fa_l2_weight), direction,
                                  value(p, P.fa_direction_min))
    run[0] = run[0] + 1.0 if status == 1 else 0.0
    if probing:
        for i in range(n):
            if probes[i] != 0.0:
                thr[i] = probes[i]
    for i in range(n):
        law[i] = log_projection_inverse(min(max(thr[i], -theta_max[i]), theta_max[i]), theta_max[i])
    return status


@njit(cache=True)
def lateral_lead(p, s, u):
    """Where the identified lateral thrust acts along the vehicle, in the direction of travel:
    +1 all of it ahead of the centre, -1 all behind, 0 balanced (or ``|u|`` below
    ``fa_aofc_lead_speed``).

    Thruster i's sway force ``G[1, i] u_i`` comes with the yaw moment ``G[2, i] u_i``, so it acts
    as if applied on the centreline at ``x_i = G[2, i] / G[1, i]`` (its line of action's crossing).
    The lead is the mean of ``x_i`` weighted by ``|G[1, i]|`` x the identified effectiveness
    (a latched thruster: none), over the largest ``|x_i|``, signed by the surge velocity ``u``.
    With a memory (``fa_aofc_lead_decay`` > 0) the weight is the peak-held effectiveness of
    :func:`lead_memory` instead, a latched thruster included.
    With thrust only ahead, a sway demand turns the bow the way the vehicle must go and travel
    carries it there; with thrust only behind it turns the bow away (the non-minimum-phase case),
    so only a stiff heading keeps the position (docs/pefc_fa.md, "The lateral lead")."""
    n = int(value(p, HP.n))
    if abs(u) < value(p, P.fa_aofc_lead_speed):
        return 0.0
    g = view(p, HP.g)
    memory = value(p, P.fa_aofc_lead_decay) > 0.0
    zeta = view(s, S.lead_peak) if memory else view(s, S.rls_theta)
    latched = view(s, S.latched)
    lever = 0.0
    num = 0.0
    den = 0.0
    for i in range(n):
        gy = abs(g[n + i])
        if gy < 1e-9:  # no lateral force
            continue
        xi = g[2 * n + i] / g[n + i]
        lever = max(lever, abs(xi))
        if latched[i] != 0.0 and not memory:
            continue
        w = gy * min(max(zeta[i], 0.0), 1.0)
        num += w * xi
        den += w
    if den <= 0.0 or lever <= 0.0:
        return 0.0
    return num / (den * lever) * (1.0 if u > 0.0 else -1.0)


@njit(cache=True)
def lead_memory(p, s):
    """The lead's memory (``fa_aofc_lead_decay`` = Ts / ``fallback_aofc_lead_memory``), once per
    sample: each thruster's peak-held effectiveness ``max(zeta_id, peak - decay)``, so a thruster
    counts in :func:`lateral_lead` with the most it has shown within about the memory, and an
    alive one read as dead for a few seconds (a poor contact under slowly moving commands) keeps
    its weight. A thruster the re-test re-admits (:func:`readmit`, ``zeta_id = 1`` on trust)
    holds its peak for ``fa_latch_samples``: only what it shows after that is evidence. A
    restart of the identification (an error-started fallback) is not held: the peaks follow the
    estimates to 1."""
    decay = value(p, P.fa_aofc_lead_decay)
    if decay <= 0.0:
        return
    n = int(value(p, HP.n))
    zeta = view(s, S.rls_theta)
    peak = view(s, S.lead_peak)
    hold = view(s, S.lead_hold)
    for i in range(n):
        if hold[i] > 0.0:
            hold[i] -= 1.0
        else:
            peak[i] = max(min(max(zeta[i], 0.0), 1.0), peak[i] - decay)


@njit(cache=True)
def lead_ramp(p, lead):
    """0 up to a lead of ``fa_aofc_lead[0]``, rising linearly to 1 at ``fa_aofc_lead[1]``: how
    far the lateral lead (or, negated, the lag) has gone; :func:`lead_yaw_scale` and
    :func:`lag_line_of_sight` act in that proportion."""
    lo_hi = view(p, P.fa_aofc_lead)
    return min(max((lead - lo_hi[0]) / (lo_hi[1] - lo_hi[0]), 0.0), 1.0)


@njit(cache=True)
def lag_line_of_sight(p, s, x, ref):
    """The lag's line of sight (``fa_aofc_lag_lookahead`` > 0): while the identified lateral
    thrust acts behind the centre (:func:`lateral_lead` at or below ``-fa_aofc_lead[0]``, in
    full from ``-fa_aofc_lead[1]``), turn the heading reference ``ref[2]`` of the reference row
    ``ref`` (9, in place) towards it by ``atan(e_lat / lookahead)``, ``e_lat`` the position
    error across the reference heading, against the direction of travel's sign, and by at most
    ``fa_aofc_lag_turn_max`` (> 0; 0: no limit): far off, ``atan`` nears 90 deg, the singular
    heading of Eqs. 5-6. A sway push from behind turns the bow away from where the vehicle must
    go, so the surge velocity, steered by the heading (``u sin(psi - psi_d)`` across), is what
    brings it back. Returns whether the reference was turned."""
    lookahead = value(p, P.fa_aofc_lag_lookahead)
    if lookahead <= 0.0:
        return False
    share = lead_ramp(p, -lateral_lead(p, s, x[3]))  # no lead below fa_aofc_lead_speed: no travel
    if share <= 0.0:
        return False
    across = -math.sin(ref[2]) * (x[0] - ref[0]) + math.cos(ref[2]) * (x[1] - ref[1])
    turn = math.atan(across / lookahead)
    turn_max = value(p, P.fa_aofc_lag_turn_max)
    if turn_max > 0.0:  # away from the singular psi = +-pi/2 of Eqs. 5-6
        turn = min(max(turn, -turn_max), turn_max)
    ref[2] -= share * (1.0 if x[3] > 0.0 else -1.0) * turn
    return True


@njit(cache=True)
def aofc_disturbance(p, s, kin):
    """The AOFC fallback's disturbance compensation (``fa_aofc_disturbance`` > 0): ``kin`` with
    that share of the observer's lumped disturbance estimate taken off the acceleration demand
    ``dY_d/dt`` -- a copy, so that AOFC's law builds ``tau = M (dY_d/dt - D_hat - K s) - u_p
    (+ f)`` as PEFC's Eq. 44 does with ``D_hat`` (low-passed as :func:`.stages.control_law` left
    it this sample, R14). ``kin`` itself is returned with the key at 0."""
    share = value(p, P.fa_aofc_disturbance)
    if share <= 0.0:
        return kin
    d = view(s, S.d_filt) if flag(p, P.sw_compensation_filter) else view(s, S.d_hat)
    out = kin.copy()
    for a in range(3):
        out[Kin.dy_d + a] -= share * d[a]
    return out


@njit(cache=True)
def lead_yaw_scale(p, s, u, e3):
    """The AOFC fallback's yaw surface gain factor (``fa_aofc_lead_yaw`` < 1): 1 up to a lateral
    lead (:func:`lateral_lead`) of ``fa_aofc_lead[0]``, falling linearly to ``fa_aofc_lead_yaw``
    at ``fa_aofc_lead[1]``; the full gain returns linearly as ``|e3|`` goes from half
    ``fa_aofc_lead_heading`` to all of it, so the heading given away stays bounded."""
    share = value(p, P.fa_aofc_lead_yaw)
    if share >= 1.0:
        return 1.0
    give = lead_ramp(p, lateral_lead(p, s, u))
    h = value(p, P.fa_aofc_lead_heading)
    stiff = min(max(2.0 * abs(e3) / h - 1.0, 0.0), 1.0)
    return 1.0 - (1.0 - share) * give * (1.0 - stiff)


@njit(cache=True)
def yaw_first_share(p, e3):
    """The AOFC fallback's yaw-first share (``fa_aofc_yaw_first`` = [from, full] rad, [0, 0]:
    off): 0 up to ``|e3|`` = from, rising linearly to 1 at full."""
    lo_hi = view(p, P.fa_aofc_yaw_first)
    lo, hi = lo_hi[0], lo_hi[1]
    if hi <= 0.0:
        return 0.0
    return min(max((abs(e3) - lo) / (hi - lo), 0.0), 1.0)
