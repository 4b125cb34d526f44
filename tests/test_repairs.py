"""Every repair switch of ``[controller.pefc.repairs]`` (RepairsConfig, docs/interpretation.md
"The repairs"): the repaired PEFC with that ONE switch turned off, against the fully repaired
PEFC on the same scenario, showing the failure the repair prevents.

Where no failure shows in closed loop with the paper's gains the test says so in its docstring
and asserts what can honestly be shown (a unit-level property, or the small effect measured).
Steady-state windows start at 10 s unless stated.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from marine_ftc.controllers.observer import levant_step_implicit, tsmo_propagate
from marine_ftc.controllers.pefc import ObserverConfig, PEFCConfig, RepairsConfig
from marine_ftc.controllers.projection import log_projection
from marine_ftc.scenario import builtin_scenario, compile_scenario, validate_scenario
from marine_ftc.simulate import simulate

N_THR = 4
OBS = ObserverConfig()
CFG = PEFCConfig()
D_LIMIT = np.array(OBS.d_hat_limit)

#: switch -> the test that demonstrates it (kept in step with RepairsConfig by a test below)
COVERED = {
    "up_sign": "test_R1_up_sign_cancels_the_cross_term",
    "delta_force_domain": "test_R2_delta_acceleration_domain_bang_bang",
    "leakage_sign": "test_R3_theta_hat_grows_exponentially_without_it",
    "fault_drive_sign": "test_R4_fault_factor_estimate_collapses_without_it",
    "zeta_hat_bounds": "test_R5_zeta_hat_unbounded_loses_the_vehicle",
    "robust_term_sign": "test_R6_unsigned_robust_term_loses_the_vehicle",
    "observer_applied_input": "test_R7_observer_winds_up_on_the_linearised_input",
    "observer_lumped_f": "test_R8_observer_with_F_misses_the_damping",
    "observer_substeps": "test_R9_single_step_observer_diverges",
    "observer_antiwindup": "test_R10_d_hat_winds_up_without_clamp",
    "virtual_input_clip": "test_R11_unclipped_virtual_input_overflows",
    "exact_projection_inverse": "test_R12_linearised_inverse_drifts_off_under_faults",
    "observer_h_bound": "test_R13_h_hat_grows_without_bound",
    "compensation_filter": "test_R14_unfiltered_compensation_limit_cycle",
}


def test_every_repair_switch_has_a_test():
    """A switch added to RepairsConfig must come with its demonstration here."""
    assert set(RepairsConfig.model_fields) == set(COVERED)
    assert all(RepairsConfig().model_dump().values())  # every repair on by default
    for test_name in COVERED.values():
        assert callable(globals().get(test_name)), test_name


# ------------------------------------------------------------------ helpers

#: A slow Levant bound (m/s^3, the default before the measurements of docs/interpretation.md):
#: below the |d2 Delta/dt2| the flickering thruster produces, so the differentiator rate-limits
#: and the observer is pushed to its limits. R10, R13 and R14 guard against what then happens;
#: with the default bound (100) those failures do not show on the paper scenario.
SLOW_L = 5.0


def scenario_dict(name: str, duration: float, off: str | None = None,
                  differentiator_L: float | None = None) -> dict:
    d = builtin_scenario(name).model_dump(mode="json")
    d["simulation"]["duration"] = duration
    d["simulation"]["transient"] = min(10.0, duration / 2)
    if differentiator_L is not None:
        d["controller"]["pefc"]["observer"]["differentiator_L"] = differentiator_L
    d["faults"] = [f for f in d["faults"] if f["start"] < duration]
    if off is not None:
        assert off in d["controller"]["pefc"]["repairs"]
        d["controller"]["pefc"]["repairs"][off] = False
    return d


@cache
def run(name: str, duration: float, off: str | None = None, controller: str = "pefc",
        differentiator_L: float | None = None):
    d = scenario_dict(name, duration, off, differentiator_L)
    return simulate(validate_scenario(d), controller=controller)


def pair(name, duration, switch, controller="pefc", differentiator_L=None):
    """(repaired, repaired with ``switch`` off) results."""
    return (run(name, duration, None, controller, differentiator_L),
            run(name, duration, switch, controller, differentiator_L))


def window(ds, t0=10.0, t1=np.inf):
    t = ds["time"].values
    return (t >= t0) & (t < t1)


def rms_pos(ds, m) -> float:
    return float(np.sqrt(np.mean(ds["e1"].values[m] ** 2 + ds["e2"].values[m] ** 2)))


def sat_share(ds, m) -> float:
    """Share of samples at which at least one thruster command is at its limit."""
    tm = np.asarray(ds.attrs["theta_max"])
    return float((np.abs(ds["command_raw"].values[m]) >= tm).any(axis=1).mean())


def diag(ds, name) -> np.ndarray:
    return ds[f"diag_{name}"].values


def d_hat(ds) -> np.ndarray:
    return np.stack([diag(ds, f"D_hat_{a}") for a in "uvr"], axis=1)


def zeta_hat(ds) -> np.ndarray:
    return np.stack([diag(ds, f"zeta_hat_{i}") for i in range(1, N_THR + 1)], axis=1)


# ------------------------------------------------------------------ R1 up_sign

def test_R1_up_sign_cancels_the_cross_term():
    """R1: Eq. 44 has +u_p; with Y_e = Y - Y_d (Eq. 2) the law needs -u_p to cancel Eq. 8's
    cross term Y_e^T u_p (printed, it doubles it).

    Closed loop this shows no failure with the paper's gains: u_p (m, entering as N) is about
    5 orders of magnitude below delta Y_e (delta k1 e = 4.8e5 e N), so flipping it changes
    nothing measurable (see the report).  What is shown here is the property itself: at one
    controller sample, everything else equal, the generalized force of the repaired law minus
    the printed-sign law is exactly -2 u_p.
    """
    laws = {}
    # one sample with small pose errors (no thruster clips), psi = 0.2 rad, the body velocity
    # matching the reference's world velocity (0.5, 0) so that dY_d/dt stays small
    psi = 0.2
    x = np.array([1e-4, -2e-4, psi, 0.5 * np.cos(psi), -0.5 * np.sin(psi), 0.0])
    ref = np.zeros(9)
    ref[2] = psi - 3e-5  # psi_d: e3 = 3e-5 rad
    ref[3] = 0.5  # dx_d
    for on in (True, False):
        sc = validate_scenario(scenario_dict("calm", 20.0, None if on else "up_sign"))
        ctrl = compile_scenario(sc, controller="pefc").controller
        ctrl.reset()
        _, dg = ctrl.step(0.0, x, ref)
        names = ctrl.diagnostic_names
        laws[on] = np.array([dg[names.index(f"law_{i}")] for i in range(1, N_THR + 1)])
    G = np.asarray(sc.thrusters.G)
    tm = sc.thrusters.theta_max_array()
    thrust = {on: np.array([log_projection(laws[on][i], tm[i]) for i in range(N_THR)])
              for on in laws}
    assert np.all(np.abs(thrust[True]) < 0.9 * tm) and np.all(np.abs(thrust[False]) < 0.9 * tm)
    e1, e2, e3 = x[0] - ref[0], x[1] - ref[1], x[2] - ref[2]
    u_p = np.array([e1 * np.cos(x[2]), e2 * np.cos(x[2]), e3])
    dtau = G @ (thrust[True] - thrust[False])
    scale = np.abs(G @ thrust[True]).max()
    np.testing.assert_allclose(dtau, -2.0 * u_p, rtol=1e-6, atol=1e-9 * scale)
    # repaired: the law's u_p force -u_p cancels Eq. 8's +Y_e^T u_p for any Y_e
    assert np.allclose(dtau / 2.0 + u_p, 0.0, atol=1e-9 * scale)


# ------------------------------------------------------------------ R2 delta_force_domain

def test_R2_delta_acceleration_domain_bang_bang():
    """R2: delta inside M[...] is a gain of 12000 1/s on the acceleration: at Ts = 10 ms the
    thrusters bang between +-theta_max for the whole run (a saturation limit cycle)."""
    on, off = pair("paper-fault-free", 20.0, "delta_force_domain")
    m = window(on.dataset)
    assert not on.diverged and not off.diverged
    s_on, s_off = sat_share(on.dataset, m), sat_share(off.dataset, m)
    raw = off.dataset["command_raw"].values[m]
    tm = np.asarray(off.dataset.attrs["theta_max"])
    flips = np.mean((np.sign(raw[1:]) != np.sign(raw[:-1])) & (np.abs(raw[1:]) >= tm))
    assert s_on <= 0.05 and s_off >= 0.9, (s_on, s_off)
    assert flips >= 0.05, flips  # saturated thrusters reversing: bang-bang, not a steady push
    assert rms_pos(off.dataset, m) > 3.0 * rms_pos(on.dataset, m)


# ------------------------------------------------------------------ R3 leakage_sign

def test_R3_theta_hat_grows_exponentially_without_it():
    """R3: Eq. 46 printed +chi Theta_hat: Theta_hat grows like exp(chi t) once Y_e is small;
    repaired (-chi) it decays."""
    on, off = pair("paper-fault-free", 30.0, "leakage_sign")
    chi = CFG.mlp_leakage[0]

    def rate(ds):
        t, th = ds["time"].values, diag(ds, "Theta_hat_1")
        i, j = np.searchsorted(t, 15.0), t.size - 1
        return np.log(th[j] / th[i]) / (t[j] - t[i])

    r_on, r_off = rate(on.dataset), rate(off.dataset)
    assert r_off == pytest.approx(chi, rel=0.2), r_off  # exponential growth at rate chi
    assert r_on < -0.5 * chi, r_on
    assert diag(off.dataset, "Theta_hat_1")[-1] > 2.5 * diag(on.dataset, "Theta_hat_1")[-1]


# ------------------------------------------------------------------ R4 fault_drive_sign

def test_R4_fault_factor_estimate_collapses_without_it():
    """R4: Eq. 45's driving term, printed negative, never changes sign: zeta_hat is driven to
    its lower bound -- 'every thruster lost' -- on a healthy vehicle.

    No tracking failure follows: G [1,1,1,1]^T = 0, so a uniform zeta_hat has no effect on the
    law (steady tracking within 20 %).  The failure is the estimate itself.
    """
    on, off = pair("paper-fault-free", 20.0, "fault_drive_sign")
    z_on, z_off = zeta_hat(on.dataset), zeta_hat(off.dataset)
    t = on.dataset["time"].values
    assert z_on.min() >= 0.999  # the healthy value, 1
    assert np.all(z_off[t >= 1.0] <= 0.01)  # all four at 0 within a second
    m = window(on.dataset)
    assert rms_pos(off.dataset, m) < 1.5 * rms_pos(on.dataset, m) + 1e-3


# ------------------------------------------------------------------ R5 zeta_hat_bounds

def test_R5_zeta_hat_unbounded_loses_the_vehicle():
    """R5: without the projection onto [0, 1], zeta_hat leaves its physical range (it reaches
    1e5 within 30 s) and the non-uniform zeta_hat compensation drives the vehicle off the path."""
    on, off = pair("paper-fault-free", 30.0, "zeta_hat_bounds")
    m = window(on.dataset)
    z_on, z_off = zeta_hat(on.dataset), zeta_hat(off.dataset)
    assert z_on.min() >= 0.0 and z_on.max() <= 1.0
    assert z_off.max() > 100.0
    assert rms_pos(on.dataset, m) < 0.05
    assert rms_pos(off.dataset, m) > 1.0  # metres off the path


# ------------------------------------------------------------------ R6 robust_term_sign

def test_R6_unsigned_robust_term_loses_the_vehicle():
    """R6: a Theta phi^2 |Y_e|^2 (printed, no sign) always pushes one way; it also feeds
    Theta_hat, which then grows without bound (a positive loop): the vehicle is lost."""
    on, off = pair("calm", 30.0, "robust_term_sign")
    m = window(on.dataset)
    th_on = max(diag(on.dataset, f"Theta_hat_{i}").max() for i in (1, 2, 3))
    th_off = max(diag(off.dataset, f"Theta_hat_{i}").max() for i in (1, 2, 3))
    assert rms_pos(on.dataset, m) < 0.05
    assert rms_pos(off.dataset, m) > 1.0
    assert th_off > 100.0 * th_on
    assert sat_share(off.dataset, m) > 0.5 and sat_share(on.dataset, m) <= 0.05


# ------------------------------------------------------------------ R7 observer_applied_input

def test_R7_observer_winds_up_on_the_linearised_input():
    """R7: fed the linearised input sigma theta_max theta (Eq. 21 as printed) instead of the
    thrust actually sent, the observer winds up during the saturated start: D_hat sits on its
    anti-windup clamp for long stretches, H_hat on its cap, and tracking is ~10x worse."""
    on, off = pair("paper-fault-free", 30.0, "observer_applied_input")
    at_clamp_on = np.mean(np.abs(d_hat(on.dataset)) >= D_LIMIT - 1e-9)
    at_clamp_off = np.mean(np.abs(d_hat(off.dataset)) >= D_LIMIT - 1e-9)
    assert at_clamp_on == 0.0 and at_clamp_off > 0.05, (at_clamp_on, at_clamp_off)
    assert np.abs(d_hat(on.dataset)).max() < 0.5 * D_LIMIT.min()
    assert diag(off.dataset, "H_hat").max() >= 0.99 * OBS.h_max
    m = window(on.dataset)
    assert rms_pos(off.dataset, m) > 3.0 * rms_pos(on.dataset, m)


# ------------------------------------------------------------------ R8 observer_lumped_f

def _straight_line(duration, off=None):
    d = scenario_dict("calm", duration, off)
    d["reference"] = {"kind": "line", "start": [0.0, 0.0], "heading": 0.0, "speed": 1.0}
    d["vehicle"]["initial_state"].update(x=0.0, y=0.0, psi=0.0, u=1.0, v=0.0, r=0.0)
    return validate_scenario(d)


def test_R8_observer_with_F_misses_the_damping():
    """R8: with -F(x) in Eq. 21 (printed) the observer estimates D without the damping and
    Coriolis terms, which Eq. 44 then compensates nowhere.

    With the paper's gains this is *not* a visible failure: delta_1 k1 = 4.8e5 N/m turns the
    uncompensated surge damping F_u = 186 N at 1 m/s into a steady lag of only
    F_u / (delta_1 k1) = 0.39 mm.  What is shown: the repaired D_hat is the lumped -F_u/m11,
    the printed one is ~0, and the predicted sub-millimetre lag appears (PFC, no trigger noise).
    """
    sc_on, sc_off = _straight_line(30.0), _straight_line(30.0, "observer_lumped_f")
    plant = sc_on.vehicle.plant()
    m11, X_u, X_uu = plant[0], plant[3], plant[4]
    F_u = -(X_u + X_uu * 1.0) * 1.0  # at u = 1 m/s
    for controller in ("pefc", "pfc"):
        on = simulate(sc_on, controller=controller).dataset
        off = simulate(sc_off, controller=controller).dataset
        m = window(on)
        assert np.mean(diag(on, "D_hat_u")[m]) == pytest.approx(-F_u / m11, abs=0.1 * F_u / m11)
        assert abs(np.mean(diag(off, "D_hat_u")[m])) < 0.1 * F_u / m11
        if controller == "pfc":
            lag = -F_u / (CFG.delta[0] * sc_on.controller.kinematic.k1)  # -0.39 mm
            e1_on, e1_off = np.mean(on["e1"].values[m]), np.mean(off["e1"].values[m])
            assert e1_off == pytest.approx(lag, rel=0.3), e1_off
            assert abs(e1_on) < 0.2 * abs(lag), e1_on


# ------------------------------------------------------------------ R9 observer_substeps

def _synthetic_observer(n_sub, predictive, D=(0.3, -0.2, 0.1), T=5.0, ts=0.01):
    """dY/dt = a + D on 3 axes, observer run as pefc_step runs it (see tests/test_observer.py)."""
    b, eps, gam = np.array(OBS.b), np.array(OBS.epsilon), np.array(OBS.switching_gain)
    D = np.asarray(D, float)
    Y, Y_hat = np.zeros(3), np.zeros(3)
    D_hat, D_mean, H, Z = np.zeros(3), np.zeros(3), np.zeros(1), np.zeros((3, 2))
    delta, w = np.zeros(3), np.zeros(3)
    a = np.array([0.05, -0.05, 0.02])
    err = []
    with np.errstate(all="ignore"):
        for _ in range(round(T / ts)):
            for i in range(3):
                delta[i] = Y[i] - Y_hat[i]
                levant_step_implicit(Z[i], delta[i], ts, OBS.differentiator_L,
                                     OBS.differentiator_lambda1, OBS.differentiator_lambda0)
                w[i] = Z[i, 1]
            D_ref = D_mean.copy() if predictive else D_hat.copy()
            tsmo_propagate(delta, w, D_ref, D_hat, H, Y_hat, a, D_mean, b, eps, gam, OBS.eta,
                           OBS.h_rate, ts, n_sub, predictive, OBS.h_leakage, OBS.h_max)
            Y = Y + ts * (a + D)
            err.append(np.abs(D_hat - D).max())
    return np.array(err)


def test_R9_single_step_observer_diverges():
    """R9, unit level: one Euler step per sample (printed integration) of the stiff
    sig(w)^(2-eta) term overshoots and blows up on a constant disturbance; the repaired
    predictive sub-steps converge."""
    rep = _synthetic_observer(OBS.substeps, True)
    prt = _synthetic_observer(1, False, T=8.0)
    assert rep[-100:].max() < 1e-3
    # |D_hat - D| reaches > 1000x the disturbance (|D| <= 0.3) and is still growing
    assert not np.all(np.isfinite(prt)) or np.nanmax(prt) > 300.0
    assert np.nanmax(prt[-100:]) > np.nanmax(prt[-300:-200])


def test_R9_single_step_observer_chatters_in_closed_loop():
    """R9, closed loop: the anti-windup clamp (R10) keeps it from blowing up, but the
    single-step observer chatters: D_hat's total variation is >5x the repaired one's."""
    on, off = pair("calm", 30.0, "observer_substeps")
    m = window(on.dataset)

    def tv_per_s(ds):
        return np.abs(np.diff(d_hat(ds)[m], axis=0)).sum(axis=0) / 20.0

    tv_on, tv_off = tv_per_s(on.dataset), tv_per_s(off.dataset)
    assert tv_off[1:].min() > 5.0 * tv_on[1:].max(), (tv_on, tv_off)  # sway and yaw


# ------------------------------------------------------------------ R10 observer_antiwindup

def test_R10_d_hat_winds_up_without_clamp():
    """R10: under the paper's faults the observer loop integrates in a direction the faulty
    thrusters cannot produce: D_hat grows to ~1e3 within 30 s, the thrusters sit at their limits
    and tracking degrades; over the full 200 s run it diverges (D_hat non-finite at ~177 s).
    Shown with the slow differentiator bound (SLOW_L)."""
    on, off = pair("paper", 30.0, "observer_antiwindup", differentiator_L=SLOW_L)
    m = window(on.dataset)
    assert np.all(np.abs(d_hat(on.dataset)) <= D_LIMIT + 1e-12)
    assert np.abs(d_hat(off.dataset)).max() > 100.0 * D_LIMIT.max()
    assert sat_share(off.dataset, m) > 0.5 and sat_share(on.dataset, m) <= 0.05
    assert rms_pos(off.dataset, m) > 10.0 * rms_pos(on.dataset, m)


# ------------------------------------------------------------------ R11 virtual_input_clip

def test_R11_unclipped_virtual_input_overflows():
    """R11: unclipped, the demanded thrust at the saturated start goes through P^-1 (an
    exponential) and overflows: the command becomes non-finite within a second."""
    on, off = pair("paper", 4.0, "virtual_input_clip")
    assert not on.diverged
    assert np.abs(on.dataset["command_raw"].values).max() <= on.dataset.attrs["theta_max"][0]
    assert off.diverged and off.divergence_signal == "command", off.divergence_signal
    assert off.divergence_time < 2.0


# ------------------------------------------------------------------ R12 exact_projection_inverse

def test_R12_linearised_inverse_drifts_off_under_faults():
    """R12: theta = demanded / (sigma theta_max) delivers a fraction of the demanded thrust at
    high demand; once T3 sticks (40 s) the vehicle drifts off the path (metres by 60-70 s)."""
    on, off = pair("paper", 70.0, "exact_projection_inverse")
    m = window(on.dataset, 60.0, 70.0)
    assert rms_pos(on.dataset, m) < 0.1
    assert rms_pos(off.dataset, m) > 1.0


# ------------------------------------------------------------------ R13 observer_h_bound

def test_R13_h_hat_grows_without_bound():
    """R13: Eq. 24 only ever grows H_hat (the switching gain): it rises steadily, without
    limit; repaired it stays below its cap. Shown with the slow differentiator bound (SLOW_L)."""
    on, off = pair("paper", 30.0, "observer_h_bound", differentiator_L=SLOW_L)
    t = on.dataset["time"].values
    H_on, H_off = diag(on.dataset, "H_hat"), diag(off.dataset, "H_hat")
    assert np.all(H_on <= OBS.h_max)
    samples = H_off[np.searchsorted(t, [10.0, 20.0, 29.99])]
    assert np.all(np.diff(samples) > 0.2), samples  # still climbing
    assert np.all(np.diff(H_off) >= -1e-12)  # never decreases
    assert H_off[-1] > 3.0 * OBS.h_max


# ------------------------------------------------------------------ R14 compensation_filter

def test_R14_unfiltered_compensation_limit_cycle():
    """R14: with the poor-contact thruster the lumped D is a white sequence; cancelling it raw,
    one sample late, closes a loop that oscillates at the thrust limits after T3 sticks.
    Shown with the slow differentiator bound (SLOW_L)."""
    on, off = pair("paper", 100.0, "compensation_filter", differentiator_L=SLOW_L)
    m = window(on.dataset, 60.0, 100.0)
    s_on, s_off = sat_share(on.dataset, m), sat_share(off.dataset, m)
    assert s_off > 0.5 and s_on < 0.25, (s_on, s_off)  # measured 0.70 vs 0.06
    # measured 2.2x here and 5.1x with another BLAS's kernels: the limit cycle's RMS moves with
    # the last bits, so the margin is wide; the saturation shares above are the robust part
    assert rms_pos(off.dataset, m) > 1.2 * rms_pos(on.dataset, m)
