"""PEFC-FA blocks: identification, fault-aware allocation, latch; and the controller end to end."""

from pathlib import Path

import numpy as np
import pytest
import tomlkit
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from support import assert_check_and_run_refuse

from marine_ftc.campaign import set_path
from marine_ftc.config.controllers import pefc_fa_defaults
from marine_ftc.config.loading import load_scenario
from marine_ftc.config.toml_io import to_toml
from marine_ftc.controllers.allocation import allocate_fault_aware, solve_min_l1
from marine_ftc.controllers.fault_aware import rls_update
from marine_ftc.errors import ConfigError
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate
from marine_ftc.thrusters import PAPER_G

LIM = np.full(4, 1000.0)


def lp_min_l1(B, tau, lim):
    """Reference: min sum|theta| s.t. B theta = tau, |theta| <= lim, as an LP (theta = p - q)."""
    n = B.shape[1]
    c = np.ones(2 * n)
    A_eq = np.hstack([B, -B])
    res = linprog(c, A_eq=A_eq, b_eq=tau, bounds=[(0, lim[i % n]) for i in range(2 * n)],
                  method="highs")
    return res


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.2, 1.0), min_size=4, max_size=4),
       st.lists(st.floats(-800, 800), min_size=3, max_size=3))
def test_null_space_solver_matches_linprog(zeta, tau):
    zeta = np.array(zeta)
    tau = np.array(tau)
    B = PAPER_G * zeta
    out = np.zeros(4)
    ok = solve_min_l1(B, np.arange(4), 4, tau, LIM, out)
    ref = lp_min_l1(B, tau, LIM)
    assert ok == (ref.status == 0)
    if ok:
        np.testing.assert_allclose(B @ out, tau, atol=1e-6)
        assert np.abs(out).sum() == pytest.approx(ref.fun, rel=1e-7, abs=1e-6)
        assert np.all(np.abs(out) <= 1000 + 1e-6)


def test_l2_term_makes_allocation_continuous():
    zeta = np.array([0.5, 0.7, 1.0, 0.9])
    B = PAPER_G * zeta
    taus = [np.array([200.0, 100.0 * np.sin(t), 300.0 * np.cos(t)]) for t in np.linspace(0, 6.3, 1261)]
    jumps = {}
    for l2 in (0.0, 0.01):
        prev = None
        worst = 0.0
        for tau in taus:
            out = np.zeros(4)
            solve_min_l1(B, np.arange(4), 4, tau, LIM, out, l2)
            if prev is not None:
                worst = max(worst, np.abs(out - prev).max())
            prev = out
        jumps[l2] = worst
    assert jumps[0.01] < 10.0  # N per step of a demand moving by < 1.5 N


def test_l2_term_picks_the_symmetric_split_of_a_degenerate_l1_optimum():
    # pure surge on a healthy vehicle: every split theta = (a, b, -b, -a) with a + b fixed is
    # L1-optimal; the quadratic term selects the even one
    out = np.zeros(4)
    solve_min_l1(PAPER_G.copy(), np.arange(4), 4, np.array([200.0, 0.0, 0.0]), LIM, out, 0.01)
    np.testing.assert_allclose(np.abs(out), np.full(4, 200.0 / (4 * PAPER_G[0, 0])), rtol=1e-9)


def test_dead_thruster_gets_nothing_and_square_system_is_solved():
    zeta = np.array([0.5, 0.5, 0.0, 1.0])
    tau = np.array([150.0, 20.0, -10.0])
    out = np.zeros(4)
    status = allocate_fault_aware(PAPER_G, zeta, tau, LIM, np.array([0, 2, 1]), 0.05, out, 0.0)
    assert status == 0
    assert out[2] == 0.0
    np.testing.assert_allclose((PAPER_G * zeta) @ out, tau, atol=1e-9)


def test_infeasible_demand_keeps_surge_first():
    zeta = np.array([0.3, 0.5, 0.0, 1.0])  # thruster 3 dead, 1 weak
    B = PAPER_G * zeta
    surge_only = np.zeros(4)
    assert solve_min_l1(B, np.array([0, 1, 3]), 3, np.array([300.0, 0.0, 0.0]), LIM, surge_only)
    tau = np.array([300.0, 900.0, 700.0])
    probe = np.zeros(4)
    assert not solve_min_l1(B, np.array([0, 1, 3]), 3, tau, LIM, probe)  # infeasible as a whole
    out = np.zeros(4)
    status = allocate_fault_aware(PAPER_G, zeta, tau, LIM, np.array([0, 2, 1]), 0.05, out, 0.0)
    assert status == 1
    produced = (PAPER_G * zeta) @ out
    assert produced[0] == pytest.approx(300.0, rel=1e-6)  # surge kept whole
    assert np.all(np.abs(out) <= 1000 + 1e-6)


def test_rls_recovers_effectiveness_and_bias():
    rng = np.random.default_rng(1)
    zeta = np.array([0.3, 0.5, 0.0, 1.0])
    bias = np.array([40.0, -25.0, 10.0])
    m = 7
    theta = np.r_[np.ones(4), np.zeros(3)]
    P = np.eye(m) * 0.01
    for _ in range(3000):
        u = rng.uniform(-300, 300, 4)
        Phi = np.zeros((3, m))
        Phi[:, :4] = PAPER_G * u
        Phi[:, 4:] = np.eye(3) * 100.0
        y = (PAPER_G * zeta) @ u + bias + rng.normal(0, 1.0, 3)
        rls_update(theta, P, Phi, y, 0.99, 0.1)
    np.testing.assert_allclose(theta[:4], zeta, atol=0.02)
    np.testing.assert_allclose(theta[4:] * 100.0, bias, atol=3.0)


def pefc_fallback(d: dict) -> dict:
    """Set a scenario dict's pefc-fa fallback back to the one before the eighth session: started
    by the errors only, on the pefc law (G^+), no escape (docs/pefc_fa.md, "The escape"), ended at
    the start level (no end level: tenth session)."""
    fa = d["controller"]["pefc_fa"]["fault_aware"]
    fa.update(fallback_capability=0.0, fallback_law="pefc", fallback_aofc_escape_rate=0.0,
              fallback_capability_end=0.0)
    fa["fallback_aofc"]["surface_gain"] = list(d["controller"]["aofc"]["surface_gain"])
    return d


def previous_defaults(d: dict) -> dict:
    """Set a scenario dict's pefc-fa back to the defaults before the heading-step change
    (yaw delta halved: 8000 -> 4000 on the paper, scaled alike on the BlueROV2; saturation by
    priority; the fallback of :func:`pefc_fallback`; no reference preview, ninth session; every
    commanded sample counting toward the latch, tenth; no infeasibility start, thirteenth): the
    tests that pin a measurement of those defaults (docs/pefc_fa.md) use it."""
    fa = d["controller"]["pefc_fa"]
    fa["delta"] = [fa["delta"][0], fa["delta"][1], fa["delta"][2] / 2.0]
    fa["fault_aware"]["saturation"] = "priority"
    fa["reference_preview"] = 0.0
    fa["fault_aware"]["latch_excitation_window"] = 0.0
    fa["fault_aware"]["fallback_infeasible"] = 1.0
    return pefc_fallback(d)


def _paper(previous=False, **over):
    d = builtin_scenario("paper").model_dump(mode="json")
    if previous:
        previous_defaults(d)
    for k, v in over.items():
        set_path(d, k, v)
    return validate_scenario(d)


@pytest.fixture(scope="module")
def fa_run():
    return simulate(_paper(**{"simulation.duration": 80.0}), controller="pefc-fa")


def test_identifies_the_papers_faults(fa_run):
    ds = fa_run.dataset
    late = ds["time"].values > 60
    z = np.stack([ds[f"diag_zeta_id_{i}"].values[late] for i in range(1, 5)], 1).mean(0)
    assert abs(z[1] - 0.5) < 0.12  # thruster 2: 50 % loss
    assert z[2] < 0.15  # thruster 3 stuck: effectiveness 0
    assert z[3] > 0.8  # thruster 4 healthy
    assert 0.25 < z[0] < 0.75  # thruster 1: flickering contact, mean 0.5


def test_stuck_thruster_is_no_longer_commanded(fa_run):
    ds = fa_run.dataset
    late = ds["time"].values > 60
    # latched (commanded 0) except while a re-test (latch_retest) probes it again
    assert np.median(np.abs(ds["command"].values[late, 2])) == 0.0
    assert np.abs(ds["command"].values[late, 2]).mean() < 60.0
    assert not fa_run.diverged
    assert fa_run.metrics["rms_position_error_steady"] < 0.1


def test_latch_counts_only_commanded_samples(fa_run):
    # thruster 1 interrupted but never commanded (zeta_floor keeps it in the allocation, so it
    # is commanded); with commanded_min above theta_max no sample counts and nothing latches
    sc = _paper(**{"simulation.duration": 50.0, "controller.pefc_fa.fault_aware.commanded_min": 2000.0})
    res = simulate(sc, controller="pefc-fa")
    assert np.all(res.dataset["diag_latched_3"].values == 0)  # stuck, but no sample counted
    ds = fa_run.dataset
    assert ds["diag_latched_3"].values[ds["time"].values > 45].max() == 1.0  # the stuck one is latched
    assert np.all(ds["diag_latched_1"].values == 0)  # the flickering (poor-contact) one is not


def test_every_switch_off_is_plain_pefc_structure():
    sc = _paper(**{"simulation.duration": 5.0, "simulation.transient": 1.0, "faults": []})
    d = sc.model_dump(mode="json")
    d["controller"]["pefc"] = d["controller"]["pefc_fa"]
    for k in d["controller"]["pefc"]["fault_aware"]:
        if isinstance(d["controller"]["pefc"]["fault_aware"][k], bool):
            d["controller"]["pefc"]["fault_aware"][k] = False
    a = simulate(validate_scenario(d), controller="pefc").dataset
    d2 = sc.model_dump(mode="json")
    d2["controller"]["pefc_fa"] = d["controller"]["pefc"]
    b = simulate(validate_scenario(d2), controller="pefc-fa").dataset
    np.testing.assert_array_equal(a["command"].values, b["command"].values)


# --- issue 10: re-testable latch and pseudo-inverse fallback -----------------------------------

#: pefc-fa before issue 10 (commit c7aa741), paper scenario, 60 s: what the new switches off must give
_BEFORE_ISSUE_10 = {"thrust_command_total": 50404.91961880467, "thrust_applied_total": 35087.14112263599,
                    "rms_position_error_steady": 0.010764671518377893,
                    "update_frequency": 0.13198033005500917}


def test_new_switches_off_is_pefc_fa_before_issue_10():
    sc = _paper(previous=True, **{"simulation.duration": 60.0, "controller.pefc_fa.fault_aware.latch_retest": False,
                   "controller.pefc_fa.fault_aware.fallback": False,
                   "controller.pefc_fa.trigger.m": 1.0,  # the gains before issue 10
                   "controller.pefc_fa.observer.filter_time_constant": 1.0})
    res = simulate(sc, controller="pefc-fa")
    for k, v in _BEFORE_ISSUE_10.items():
        assert res.metrics[k] == pytest.approx(v, rel=1e-9), k
    assert res.dataset["diag_latched_3"].values[-1] == 1.0
    assert np.all(res.dataset["diag_allocation_status"].values != 3)  # no fallback


def _stuck_then_back(**over):
    """The paper's faults, but thruster 3's stuck fault ends at 55 s (healthy again)."""
    faults = builtin_scenario("paper").model_dump(mode="json")["faults"]
    faults[2]["end"] = 55.0
    return _paper(**{"simulation.duration": 90.0, "faults": faults, **over})


def test_latched_thruster_returns_after_recovery():
    res = simulate(_stuck_then_back(), controller="pefc-fa")
    ds = res.dataset
    t = ds["time"].values
    lat = ds["diag_latched_3"].values
    assert lat[(t > 45) & (t < 50)].min() == 1.0  # stuck: latched
    period = 10.0  # retest_period's default: re-tested within a period of the latch
    assert np.all(lat[t > 55.0 + period] == 0.0)  # re-admitted after recovery and kept
    assert ds["diag_zeta_id_3"].values[t > 75].mean() > 0.8
    assert np.abs(ds["command"].values[t > 75, 2]).mean() > 20.0  # used again
    assert res.metrics["rms_position_error_steady"] < 0.1


def test_without_retest_the_latch_is_permanent():
    res = simulate(_stuck_then_back(**{"controller.pefc_fa.fault_aware.latch_retest": False}),
                   controller="pefc-fa")
    ds = res.dataset
    t = ds["time"].values
    assert ds["diag_latched_3"].values[t > 45].min() == 1.0
    assert np.all(ds["command"].values[t > 56, 2] == 0.0)


def test_dead_thruster_relatches_after_each_retest(fa_run):
    # paper: thruster 3 stuck from 40 s; each re-test re-admits it, identification finds it
    # dead again and it is latched again within a few seconds
    ds = fa_run.dataset
    t = ds["time"].values
    lat = ds["diag_latched_3"].values
    assert lat[t > 45].mean() > 0.6
    starts = np.flatnonzero(np.diff(lat) > 0)  # each latch
    assert len(starts) >= 2


def test_fallback_runs_the_pseudo_inverse_while_the_error_is_large():
    # a threshold below the start transient's error: the fallback runs (status 3), then ends
    sc = _paper(**{"simulation.duration": 30.0, "faults": [],
                   "controller.pefc_fa.fault_aware.fallback_position": 0.2,
                   "controller.pefc_fa.fault_aware.fallback_hold": 2.0})
    ds = simulate(sc, controller="pefc-fa").dataset
    st = ds["diag_allocation_status"].values
    t = ds["time"].values
    assert np.any(st[t < 5] == 3)
    assert np.all(st[t > 20] != 3)
    on = st == 3
    np.testing.assert_array_equal(ds["diag_zeta_id_1"].values[on], 1.0)  # G+ assumes healthy
    # the default thresholds never fire on the fault-free paper run
    ds0 = simulate(_paper(**{"simulation.duration": 30.0, "faults": []}), controller="pefc-fa").dataset
    assert np.all(ds0["diag_allocation_status"].values != 3)


def test_random_fault_draw_lost_before_is_held():
    # run 46 of the seed-2024 random-faults campaign (docs/pefc_fa.md): poor contact on T1, T3
    # stuck 58-102 s, T4 stuck 130-184 s; pefc and aofc hold it, pefc-fa before issue 10 lost it,
    # the re-test and the fallback hold it -- with the previous defaults: today's (direction-keeping
    # saturation, yaw delta 8000) lose it again (docs/pefc_fa.md, "The failure classes")
    faults = [
        {"thruster": 1, "start": 51.00038906608778, "kind": "poor_contact", "lo": 0.1066719790468002,
         "hi": 0.8494624821522113, "hold": 1.354847451752905},
        {"thruster": 3, "start": 58.492175266801404, "end": 101.66302633170184, "kind": "stuck",
         "bias": 193.2721756845312},
        {"thruster": 4, "start": 129.93605776256464, "end": 183.5088689253488, "kind": "stuck",
         "bias": -231.54054096287868},
    ]
    over = {"faults": faults, "simulation.seed": 1779819785,
            "disturbance.amplitude": [32.22819976228261] * 3}
    res = simulate(_paper(previous=True, **over), controller="pefc-fa")
    assert not res.diverged
    assert res.metrics["rms_position_error_steady"] < 0.5
    old = simulate(_paper(previous=True, **over, **{"controller.pefc_fa.fault_aware.latch_retest": False,
                                     "controller.pefc_fa.fault_aware.fallback": False}),
                   controller="pefc-fa")
    assert old.metrics["rms_position_error_steady"] > 5.0


_DRAWS = Path(__file__).resolve().parents[1] / "docs" / "pefc_fa_draws"
_BEFORE_KEYS = {"fault_aware": {"latch_retest": False, "fallback": False}, "trigger": {"m": 1.0},
                "observer": {"filter_time_constant": 1.0}}


def test_documented_draws_load_and_use_todays_defaults():
    files = sorted(_DRAWS.glob("run-*.toml"))
    assert len(files) == 4
    for f in files:
        sc = load_scenario(f)
        assert sc.controller.name == "pefc-fa"
        assert sc.controller.pefc_fa == pefc_fa_defaults()


def test_documented_recovered_thruster_draw_before_and_after():
    # docs/pefc_fa.md, run-000023: T2 interrupted 91-126 s then healthy
    sc = load_scenario(_DRAWS / "run-000023.toml")
    after = simulate(sc, controller="pefc-fa").metrics["rms_position_error_steady"]
    d = previous_defaults(sc.model_dump(mode="json"))
    for section, keys in _BEFORE_KEYS.items():
        d["controller"]["pefc_fa"][section].update(keys)
    before = simulate(validate_scenario(d), controller="pefc-fa").metrics["rms_position_error_steady"]
    assert after < 0.05
    assert before > 1.0


@pytest.mark.parametrize("key, value", [("retest_period", 0.0), ("fallback_position", -1.0),
                                        ("fallback_heading", 0.0), ("fallback_hold", 0.0),
                                        ("fallback_sustained", -0.1), ("fallback_sustained_level", 0.0),
                                        ("fallback_sustained_level", 1.5), ("direction_time", -1.0),
                                        ("direction_min_scale", 1.5), ("saturation", "both"),
                                        ("fallback_capability", 1.5), ("fallback_capability", -0.1),
                                        ("fallback_capability_time", -1.0), ("fallback_capability_law", "g+")])
def test_bad_issue_10_keys_name_their_field(key, value):
    d = builtin_scenario("paper").model_dump(mode="json")
    d["controller"]["pefc_fa"]["fault_aware"][key] = value
    with pytest.raises(ConfigError) as exc:
        validate_scenario(d)
    assert exc.value.lines[0].startswith(f"controller.pefc_fa.fault_aware.{key}:"), exc.value.lines


# --- issue 11: identification under thruster lag and noisy estimates ----------------------

def _rov(**over):
    d = previous_defaults(builtin_scenario("bluerov2").model_dump(mode="json"))  # T200: 0.1 s lag
    d["faults"] = d["faults"][:2]  # T1 poor contact, T2 at 0.5 (T3's stuck starts at 40 s)
    over = {"simulation.duration": 12.0, "controller.pefc_fa.observer.filter_time_constant": 1.0,
            **over}
    for k, v in over.items():
        set_path(d, k, v)
    return validate_scenario(d)


def _latched_ever(ds, i):
    return bool(np.any(ds[f"diag_latched_{i}"].values > 0.0))


def test_lagged_thrust_latches_a_healthy_thruster_with_one_sample_differences():
    """The cause: the one-sample regression reads the T200's lag as lost effectiveness and
    latches the healthy thruster 3 within 12 s."""
    ds = simulate(_rov(), controller="pefc-fa").dataset
    assert _latched_ever(ds, 3)


def test_filtered_regression_with_lag_model_keeps_healthy_thrusters():
    """With the filtered regression and the lag model no healthy thruster (3 and 4 here) is
    latched, and the trajectory is tracked."""
    fa = "controller.pefc_fa.fault_aware."
    res = simulate(_rov(**{fa + "regression_filter": 0.5, fa + "thruster_lag": 0.1}), controller="pefc-fa")
    ds = res.dataset
    assert not _latched_ever(ds, 3) and not _latched_ever(ds, 4)
    assert res.metrics["rms_position_error_steady"] < 0.2


def test_filtered_regression_reads_a_healthy_lagged_vehicle_as_healthy():
    """Healthy BlueROV2 with the T200 lag: the filtered, lag-modelled identification keeps
    every thruster's identified effectiveness above zeta_dead (no latch)."""
    fa = "controller.pefc_fa.fault_aware."
    ds = simulate(_rov(**{fa + "regression_filter": 0.5, fa + "thruster_lag": 0.1, "faults": []}),
                  controller="pefc-fa").dataset
    for i in range(1, 5):
        assert not _latched_ever(ds, i), i
        assert ds[f"diag_zeta_id_{i}"].values.min() > 0.05, i  # never below zeta_dead


@pytest.mark.parametrize("key", ["regression_filter", "thruster_lag"])
def test_bad_issue_11_keys_name_their_field(key):
    d = builtin_scenario("paper").model_dump(mode="json")
    d["controller"]["pefc_fa"]["fault_aware"][key] = -0.1
    with pytest.raises(ConfigError) as exc:
        validate_scenario(d)
    assert exc.value.lines[0].startswith(f"controller.pefc_fa.fault_aware.{key}:"), exc.value.lines


# pefc-fa's defaults (the issue-10 version), 50 s of the paper, measured before issue 11
_ISSUE_10 = {"thrust_applied_total": 26608.118738875703, "thrust_command_total": 36210.86566583254,
             "rms_position_error_steady": 0.0021886532603329362, "update_frequency": 0.08101620324064814}


def test_issue_11_switches_off_is_pefc_fa_of_issue_10():
    res = simulate(_paper(previous=True, **{"simulation.duration": 50.0}), controller="pefc-fa")
    for k, v in _ISSUE_10.items():
        assert res.metrics[k] == pytest.approx(v, rel=1e-9), k


def test_a_slower_compensation_filter_holds_the_bluerov2_with_its_t200_thrusters():
    """docs/pefc_fa.md "Under realistic conditions": with the defaults' 0.05 s filter pefc-fa
    loses the built-in (5.05 m, seed 0); with 0.5 s it holds it (0.18 m)."""
    d = builtin_scenario("bluerov2").model_dump(mode="json")
    assert d["thrusters"]["dynamics"]["time_constant"] == pytest.approx(0.1)
    d["controller"]["pefc_fa"]["observer"]["filter_time_constant"] = 0.5
    res = simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False)
    assert not res.diverged
    assert res.metrics["rms_position_error_steady"] < 0.3


def test_filtered_regression_filters_match_scipy_lfilter():
    """The kernel's filters against SciPy: w = F[velocity], d = lag model of the held command,
    F[d] the regressor, with F(z) = (1 - a) / (1 - a z^-1) and the lag (1 - b) z^-1 / (1 - b z^-1)."""
    from scipy.signal import lfilter

    from marine_ftc.controllers.layout import KS, view
    from marine_ftc.controllers.pefc.fault_aware_stages import filtered_regression
    from marine_ftc.controllers.pefc.layout import PEFC_STATE
    from marine_ftc.controllers.registry import build_controller
    from marine_ftc.scenario import control_context

    fa = "controller.pefc_fa.fault_aware."
    sc = _paper(**{fa + "regression_filter": 0.5, fa + "thruster_lag": 0.1})
    ctrl = build_controller("pefc-fa", sc.controller, control_context(sc))
    p, s = ctrl.params, ctrl.state.copy()
    S_ = PEFC_STATE.Index
    ts = sc.simulation.sample_time
    a, b = np.exp(-ts / 0.5), np.exp(-ts / 0.1)
    rng = np.random.default_rng(0)
    k_n = 300
    vel = np.cumsum(rng.normal(0, 0.01, (k_n, 3)), axis=0) + 0.5
    held = np.repeat(rng.uniform(-800, 800, (k_n // 20, 4)), 20, axis=0)  # commands held 20 samples
    w_out, uf_out = np.zeros((k_n, 3)), np.zeros((k_n, 4))
    for k in range(k_n):
        x = np.zeros(6)
        x[3:] = vel[k]
        view(s, S_.applied)[:] = held[k - 1] if k > 0 else 0.0  # the command over the last sample
        filtered_regression(p, s, x, k == 0, False)
        view(s, KS.prev_velocity)[:] = vel[k]
        w_out[k] = view(s, S_.reg_w)
        uf_out[k] = view(s, S_.reg_u)
    # velocity: initialised at the first sample, then w_k = a w_{k-1} + (1 - a) v_k
    w_ref = lfilter([1 - a], [1, -a], vel[1:], axis=0, zi=a * vel[:1])[0]
    np.testing.assert_allclose(w_out[1:], w_ref, rtol=1e-12, atol=1e-12)
    # command: d_k = b d_{k-1} + (1 - b) u_{k-1}, then F; both start at 0
    u_prev = np.vstack([np.zeros((1, 4)), held[:-1]])[1:]
    d_ref = lfilter([1 - b], [1, -b], u_prev, axis=0)
    uf_ref = lfilter([1 - a], [1, -a], d_ref, axis=0)
    np.testing.assert_allclose(uf_out[1:], uf_ref, rtol=1e-10, atol=1e-9)


# --- the kinematic lag retune (issue 11): the identification follows its thruster lag ---------

_LAGGED = {"thrusters.dynamics.time_constant": 0.2, "thrusters.dynamics.rate_limit": 2000.0,
           "controller.kinematic.thruster_lag": 0.2, "controller.kinematic.thruster_rate_limit": 2000.0}
_FOLLOW = "controller.pefc_fa.fault_aware.follow_kinematic_lag"


def test_lag_aware_follows_the_kinematic_lag_only_when_asked():
    from marine_ftc.controllers.pefc.controller import lag_aware
    from marine_ftc.scenario import control_context

    fa = "controller.pefc_fa.fault_aware."
    sc = _paper(**_LAGGED, **{_FOLLOW: True})
    got = lag_aware(sc.controller.pefc_fa, control_context(sc)).fault_aware
    assert (got.regression_filter, got.thruster_lag) == (0.2, 0.2)
    for over in ({_FOLLOW: False}, {fa + "regression_filter": 0.5}, {fa + "thruster_lag": 0.1},
                 {fa + "identification": False}, {"controller.kinematic.thruster_lag": 0.0}):
        sc = _paper(**{**_LAGGED, _FOLLOW: True, **over})
        assert lag_aware(sc.controller.pefc_fa, control_context(sc)) == sc.controller.pefc_fa
    for name in ("paper", "bluerov2"):  # the default: off
        sc = builtin_scenario(name)
        assert not sc.controller.pefc_fa.fault_aware.follow_kinematic_lag


def test_without_the_lag_retune_the_switch_changes_nothing():
    over = {"simulation.duration": 3.0, "simulation.transient": 1.0, "thrusters.dynamics.time_constant": 0.2,
            "faults": builtin_scenario("paper").model_dump(mode="json")["faults"][:2]}
    a = simulate(_paper(**over, **{_FOLLOW: True}), controller="pefc-fa")
    b = simulate(_paper(**over), controller="pefc-fa")
    np.testing.assert_array_equal(a.dataset["command"].values, b.dataset["command"].values)


def test_lagged_retuned_paper_is_held_with_the_lag_aware_identification():
    """0.2 s lag + 2000 N/s, the kinematic retune on: with the identification's one-sample
    regression healthy thrusters read dead, get latched, and the run is lost (~60 s);
    following the kinematic lag (0.2 s regressor lag and regression filter) it holds."""
    res = {}
    for follow in (False, True):
        sc = _paper(previous=True, **{**_LAGGED, "simulation.duration": 70.0, _FOLLOW: follow})
        ds = simulate(sc, controller="pefc-fa").dataset
        t = ds["time"].values
        e = np.hypot(ds["e1"].values, ds["e2"].values)[t > 60.0]
        res[follow] = float(np.sqrt(np.mean(e ** 2)))
    assert res[False] > 1.0  # lost: metres and growing
    assert res[True] < 0.5


def test_todays_fallback_holds_the_lagged_retuned_paper_without_following_the_lag():
    # the same run with today's defaults (docs/pefc_fa.md, "The escape"; realism's
    # thrusters-repaired 14/20 -> 20/20): the fallback that takes over once the one-sample
    # regression has misread the lag holds the vehicle, with the identification as it is
    sc = _paper(**{**_LAGGED, "simulation.duration": 70.0})
    ds = simulate(sc, controller="pefc-fa").dataset
    t = ds["time"].values
    e = np.hypot(ds["e1"].values, ds["e2"].values)[t > 60.0]
    assert float(np.sqrt(np.mean(e ** 2))) < 0.3
    assert (ds["diag_allocation_status"].values == 3).any()


# --- the fallback's start and its held commands (held-out draws 190 and 229) ---------------

#: draws 190 and 229 of the seed-2 random-faults campaign (docs/pefc_fa.md, "Held-out draws"):
#: infeasible, held by pefc and aofc, lost by pefc-fa with the fallback's 0.2 rad threshold
#: (measured with the previous defaults, which these tests set)
_RUN_190 = {"simulation.seed": 3461943319, "disturbance.amplitude": [58.57568747480437] * 3, "faults": [
    {"kind": "poor_contact", "thruster": 1, "start": 142.29401632561738, "lo": 0.051308566277703305,
     "hi": 0.2558327328247779, "hold": 0.6021251389820178},
    {"kind": "stuck", "thruster": 3, "start": 149.80574814406882, "bias": -179.88013279224833},
    {"kind": "loss_of_effectiveness", "thruster": 4, "start": 85.1413349950765, "zeta": 0.43160531240117783}]}
_RUN_229 = {"simulation.seed": 2180553164, "disturbance.amplitude": [38.52902198550942] * 3, "faults": [
    {"kind": "poor_contact", "thruster": 1, "start": 142.48494431138826, "lo": 0.4714898293204154,
     "hi": 0.8072939397225194, "hold": 1.2026901622048893},
    {"kind": "interruption", "thruster": 2, "start": 98.44292144261689},
    {"kind": "loss_of_effectiveness", "thruster": 3, "start": 105.71233797953596, "zeta": 0.20609238009829156}]}


def _fb(draw, duration, **fa):
    over = {f"controller.pefc_fa.fault_aware.{k}": v for k, v in fa.items()}
    res = simulate(_paper(previous=True, **draw, **{"simulation.duration": duration}, **over), controller="pefc-fa",
                   record_scenario=False)
    ds = res.dataset
    t = ds["time"].values
    ep = np.hypot(ds["e1"].values, ds["e2"].values)
    return t, ds["diag_allocation_status"].values == 3, ep, ds


def _first(t, on, after):
    return t[np.flatnonzero(on & (t > after))[0]]


def _first_excess(t, e, level, after):
    return t[np.flatnonzero((np.abs(e) > level) & (t > after))[0]]


def test_run_190_needs_an_earlier_fallback_start():
    # the fallback starts at the first sample the heading error passes its threshold; at 0.2 rad
    # (~162 s) that is too late, the pseudo-inverse does not recover the draw; the same fallback
    # started at 0.1 rad (~161 s) holds it. (The times move by ~1 s between CPUs -- numba
    # compiles for the host, BLAS picks its kernels -- and the end error at 0.2 rad from 1.1 m to
    # over 2 m; the order does not, so the window is wide.)
    t, on, ep, ds = _fb(_RUN_190, 180.0, fallback_heading=0.2)
    late = _first(t, on, 100.0)
    assert late == _first_excess(t, ds["e3"].values, 0.2, 100.0)
    assert 150.0 < late < 175.0
    assert ep[t > 175].max() > 0.5
    t, on, ep, ds = _fb(_RUN_190, 180.0, fallback_heading=0.1)
    early = _first(t, on, 100.0)
    assert early == _first_excess(t, ds["e3"].values, 0.1, 100.0)
    assert early < late
    assert ep[t > 150].max() < 0.1


def test_run_229_starts_the_fallback_earlier_from_0_1_rad():
    # 0.2 rad: the fallback starts at ~119.6 s with the position error at 0.55 m and the draw
    # is lost (steady RMS ~0.8 m); from 0.1 rad it starts ~1 s earlier. Whether that holds the
    # draw depends on the CPU (held, 0.2 m, on the fourth and fifth sessions' machines; 0.87 m
    # on an AMD EPYC znver3), so only the start and the 0.2 rad loss are asserted here
    t, on, ep, ds = _fb(_RUN_229, 200.0, fallback_heading=0.2)
    late = _first(t, on, 100.0)
    assert late == _first_excess(t, ds["e3"].values, 0.2, 100.0)
    assert 110.0 < late < 130.0  # 119.6 s here; a window, not a time (it moves between CPUs)
    assert ep.max() > 2.0
    t, on, _, ds = _fb(_RUN_229, 150.0, fallback_heading=0.1)
    early = _first(t, on, 100.0)
    assert early == _first_excess(t, ds["e3"].values, 0.1, 100.0)
    assert early < late


def test_sustained_error_starts_the_fallback_in_time():
    # fallback_sustained: the errors low-passed over 0.25 s start it at half the thresholds,
    # before the heading error has passed the instant threshold (0.2 rad). When is not asserted:
    # the low-passed error peaks near its 0.1 rad level, so the start moves by ~10 s (161.4 s
    # here, 173.2 s with another BLAS's kernels) where the peak falls just short
    t, on, ep, ds = _fb(_RUN_190, 180.0, fallback_heading=0.2, fallback_sustained=0.25)
    start = _first(t, on, 100.0)
    assert start > 150.0
    e3 = np.abs(ds["e3"].values)
    assert e3[(t > 100.0) & (t <= start)].max() < 0.2  # before the instant threshold
    assert np.all(~on[(t > 10.0) & (t < 150.0)])  # not before the faults bite
    assert ep[t > 150].max() < 0.2
    assert ds["diag_zeta_id_1"].values[on].min() == 1.0  # the pseudo-inverse's healthy model


def test_fallback_every_sample_drops_the_held_commands_while_the_error_is_large():
    # run 229: in the fallback (from ~119.6 s) the trigger holds T2's and T3's commands for tens
    # of seconds while the position error grows past 2.5 m; updating every sample holds it
    t, on, ep, _ = _fb(_RUN_229, 165.0, fallback_heading=0.2)
    first = _first(t, on, 100.0)
    assert 110.0 < first < 130.0
    assert ep.max() > 2.5
    t, on2, ep2, ds = _fb(_RUN_229, 165.0, fallback_heading=0.2, fallback_every_sample=True)
    np.testing.assert_array_equal(on2[t < first], on[t < first])  # the same until the fallback
    assert ep2.max() < 2.0
    events = ds["diag_n_events"].values
    start = _first(t, on2, 100.0)
    fresh = on2 & (t >= start) & (t < start + 0.5)  # the error is still large: every sample
    assert np.all(events[fresh] == 4)
    assert np.mean(events[~on2 & (t > 20)] == 4) < 0.1  # outside the fallback the trigger holds


def test_fallback_switches_off_change_nothing():
    base = _fb(_RUN_229, 150.0)
    off = _fb(_RUN_229, 150.0, fallback_every_sample=False, fallback_sustained=0.0,
              fallback_sustained_level=0.3)
    for a, b in zip(base[:3], off[:3], strict=True):
        np.testing.assert_array_equal(a, b)


_GAINS = [9000.0, 7000.0, 20000.0]


@pytest.mark.parametrize(("key", "same"), [
    # fallback_delta = X is the control law's gain while the fallback runs: delta = X
    ({"fallback_delta": _GAINS}, {"controller.pefc_fa.delta": _GAINS}),
    # fallback_rotation is the kinematic law while it runs: law = "rotation"
    ({"fallback_rotation": True}, {"controller.kinematic.law": "rotation"}),
])
def test_a_fallback_key_acts_exactly_while_the_fallback_runs(key, same):
    # a threshold no error stays below: the fallback (on the pefc law, which the keys are of) runs
    # from the first sample to the end, so the key must give bit for bit the run with its
    # equivalent set for the whole run
    fa = "controller.pefc_fa.fault_aware."
    always = {"simulation.duration": 45.0, fa + "fallback_position": 1e-9, fa + "fallback_hold": 100.0,
              fa + "fallback_law": "pefc"}
    with_key = {fa + k: v for k, v in key.items()}

    def run(**over):
        return simulate(_paper(**over), controller="pefc-fa", record_scenario=False).dataset

    a, b, c = run(**always, **with_key), run(**always, **same), run(**always)
    assert np.all(a["diag_allocation_status"].values == 3)
    for name in ("e1", "e2", "e3", "command_raw"):
        np.testing.assert_array_equal(a[name].values, b[name].values)
    assert not np.array_equal(a["command_raw"].values, c["command_raw"].values)
    # the default thresholds never start the fallback in paper's first 45 s: the key changes nothing
    short = {"simulation.duration": 45.0}
    np.testing.assert_array_equal(run(**short, **with_key)["e3"].values, run(**short)["e3"].values)


def test_fallback_rotation_cos_keeps_eqs_5_6_away_from_the_singularity():
    # the fallback from the first sample; paper's heading stays within ~0.6 rad of 0, where
    # |cos psi| > 0.8: with fallback_rotation_cos = 0.5 the rotation form never applies (bit
    # for bit the run without fallback_rotation), with 1.0 (the default) it always does
    fa = "controller.pefc_fa.fault_aware."
    always = {"simulation.duration": 45.0, fa + "fallback_position": 1e-9, fa + "fallback_hold": 100.0}

    def e3(**over):
        ds = simulate(_paper(**always, **over), controller="pefc-fa", record_scenario=False).dataset
        return ds["e3"].values, ds["psi"].values

    plain, psi = e3()
    assert np.abs(np.cos(psi)).min() > 0.5
    gated, _ = e3(**{fa + "fallback_rotation": True, fa + "fallback_rotation_cos": 0.5})
    np.testing.assert_array_equal(gated, plain)
    rotated, _ = e3(**{fa + "fallback_rotation": True})
    assert not np.array_equal(rotated, plain)


def test_the_aofc_fallback_commands_what_aofc_commands():
    # fallback_law = "aofc" with a threshold no error stays below: the fallback runs from the
    # first sample, and pefc-fa commands AOFC's law -- AOFC's own run, to rounding (P^-1 then
    # P, Eq. 15) -- updating every thruster at every sample. The lateral lead (PEFC-FA's own
    # softer yaw gain, tests/test_lateral_lead.py) and the lag's line of sight (its heading
    # reference turned to the path, tests/test_lag_line_of_sight.py) are off here; on, they depart
    # from AOFC's law only once the identified sideways thrust leads or lags
    fa = "controller.pefc_fa.fault_aware."
    over = {"simulation.duration": 45.0, fa + "fallback_law": "aofc", fa + "fallback_position": 1e-9,
            fa + "fallback_hold": 100.0, fa + "fallback_aofc_escape_rate": 0.0,
            fa + "fallback_aofc.surface_gain": [2.0, 2.0, 40.0], fa + "fallback_aofc_lead_yaw": 1.0,
            fa + "fallback_aofc_lag_lookahead": 0.0}
    a = simulate(_paper(**over), controller="pefc-fa", record_scenario=False).dataset
    b = simulate(_paper(**over), controller="aofc", record_scenario=False).dataset
    assert np.all(a["diag_allocation_status"].values == 3)
    assert np.all(a["diag_n_events"].values == 4)
    np.testing.assert_allclose(a["command_raw"].values, b["command_raw"].values, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(a["e1"].values, b["e1"].values, rtol=0, atol=1e-9)
    led = simulate(_paper(**{**over, fa + "fallback_aofc_lead_yaw": 0.25}), controller="pefc-fa",
                   record_scenario=False).dataset
    early = a["time"].values < 20.0
    np.testing.assert_allclose(led["command_raw"].values[early], b["command_raw"].values[early],
                               rtol=1e-6, atol=1e-6)
    assert np.abs(led["command_raw"].values - b["command_raw"].values).max() > 1.0
    # its gains are fallback_aofc's, not [controller.aofc]'s
    c = simulate(_paper(**{**over, fa + "fallback_aofc.surface_gain": [4.0, 4.0, 4.0]}), controller="pefc-fa",
                 record_scenario=False).dataset
    assert not np.allclose(c["command_raw"].values, a["command_raw"].values, rtol=1e-3, atol=1e-3)


def test_the_aofc_fallback_acts_only_while_the_fallback_runs():
    # paper's first 45 s never start the fallback: the AOFC law runs alongside (its gains
    # adapt) and the commands are bit for bit those of the default law
    short = {"simulation.duration": 45.0}
    fa = "controller.pefc_fa.fault_aware."
    a = simulate(_paper(**short, **{fa + "fallback_law": "aofc"}), controller="pefc-fa",
                 record_scenario=False).dataset
    b = simulate(_paper(**short, **{fa + "fallback_law": "pefc"}), controller="pefc-fa",
                 record_scenario=False).dataset
    assert not np.any(a["diag_allocation_status"].values == 3)
    np.testing.assert_array_equal(a["command_raw"].values, b["command_raw"].values)


def test_a_fallback_after_settling_ignores_the_start_transient_only():
    # paper starts 0.5 m off and the error peaks at ~0.75 m in the first seconds: a 0.5 m
    # threshold starts the fallback there; after_settling waits until both errors have been
    # below half the thresholds, and the 45 s then never need it
    fa = "controller.pefc_fa.fault_aware."
    short = {"simulation.duration": 45.0, fa + "fallback_position": 0.5}

    def status(**over):
        ds = simulate(_paper(**short, **over), controller="pefc-fa", record_scenario=False).dataset
        return ds["time"].values, ds["diag_allocation_status"].values == 3

    t, on = status()
    assert on[t < 5.0].any()
    _, on = status(**{fa + "fallback_after_settling": True})
    assert not on.any()
    # a later loss of tracking still starts it, at the same sample: run 229's heading error
    # passes 0.2 rad at ~119.6 s
    t, on, _, _ = _fb(_RUN_229, 145.0, fallback_heading=0.2)
    t2, on2, _, _ = _fb(_RUN_229, 145.0, fallback_heading=0.2, fallback_after_settling=True)
    assert _first(t2, on2, 100.0) == _first(t, on, 100.0)
    assert 110.0 < _first(t, on, 100.0) < 130.0
    np.testing.assert_array_equal(on2, on)


_TWO_LOST = [{"kind": "interruption", "thruster": 1, "start": 60.0, "end": 80.0},
             {"kind": "interruption", "thruster": 2, "start": 60.0, "end": 80.0}]


def test_the_capability_fallback_starts_on_the_identified_loss_and_ends_after_recovery():
    # two of four thrusters dead over 60-80 s: fewer than three left, which the identification
    # sees before the tracking error does; the fallback starts on it seconds earlier than on
    # the error, ends once the thrusters are back, and they are used again. The lag's line of
    # sight is off: with it, AOFC's law has the vehicle back on the path (peak 1.0 m, not 2.2 m)
    # before the thrusters return, and the identification, seeing only small commands, re-learns
    # them only once the reference next turns (the fallback ends ~115 s; docs/pefc_fa.md, "The
    # lag's line of sight")
    fa = "controller.pefc_fa.fault_aware."

    def run(**over):
        ds = simulate(_paper(**{"simulation.duration": 120.0, "faults": _TWO_LOST,
                                fa + "fallback_aofc_lag_lookahead": 0.0}, **over), controller="pefc-fa",
                      record_scenario=False).dataset
        return ds["time"].values, ds["diag_allocation_status"].values == 3, ds

    t, on, _ = run(**{fa + "fallback_capability": 0.0})
    t_error = _first(t, on, 50.0)
    assert t_error > 63.0  # without it the position error passes 1 m seconds after the loss
    for law in ("pefc", "aofc"):
        t, on, ds = run(**{fa + "fallback_capability": 0.2, fa + "fallback_law": law})
        t_cap = _first(t, on, 50.0)
        assert 60.0 < t_cap < 64.0 and t_cap < t_error - 1.0
        assert not on[t > 100.0].any()  # ended after the recovery at 80 s
        np.testing.assert_array_equal(ds["diag_latched_1"].values[t > 100.0], 0.0)
        assert np.abs(ds["command"].values[t > 100.0, :2]).mean() > 20.0  # both used again


def test_the_capability_fallback_ends_only_once_three_thrusters_regain_the_end_level():
    # T2 dead and T4 at 0.25 over 60-100 s: two thrusters left above 0.3, T4 between the
    # start level (0.2) and the end level. Without an end level the fallback ends while T4 is
    # still weak, on an estimate that has recovered to just above 0.2; with 0.3 it runs without
    # a break until after the recovery, and the thrusters are used again
    fa = "controller.pefc_fa.fault_aware."
    faults = [{"kind": "interruption", "thruster": 2, "start": 60.0, "end": 100.0},
              {"kind": "loss_of_effectiveness", "thruster": 4, "start": 50.0, "end": 100.0, "zeta": 0.25}]

    def run(end):
        ds = simulate(_paper(**{"simulation.duration": 130.0, "faults": faults, fa + "fallback_capability_end": end}),
                      controller="pefc-fa", record_scenario=False).dataset
        return ds["time"].values, ds["diag_allocation_status"].values == 3, ds

    t, on, _ = run(0.0)
    t0 = _first(t, on, 50.0)
    assert 60.0 < t0 < 100.0
    assert not on[(t > t0) & (t < 100.0)].all()  # ended while T4 was still at 0.25
    t, on, ds = run(0.3)
    assert _first(t, on, 50.0) == t0  # the start is the same
    assert on[(t >= t0) & (t < 100.0)].all()
    # after the recovery at 100 s: T2 re-admitted within a re-test period and its probe (10 + 1
    # s), then the fallback's hold (5 s)
    back = 100.0 + 10.0 + 1.0 + 5.0
    assert not on[t > back + 0.5].any()
    assert np.abs(ds["command"].values[t > back + 0.5, 1]).mean() > 20.0  # T2 used again


def test_a_thruster_held_at_one_command_is_not_latched_on_its_estimate():
    # T3 out over 12-39 s, then healthy; T1 stuck at -220 N over 54-75 s. After its recovery the
    # allocation holds T3 at one small command: its column cannot be told from the bias, and its
    # estimate drifts to zero, so the latch drops a healthy thruster (at ~51 s) just before T1
    # sticks. Counting only samples soon after T3's own command moved keeps it in the allocation,
    # and the vehicle on its track
    fa = "controller.pefc_fa.fault_aware."
    faults = [{"kind": "interruption", "thruster": 3, "start": 12.0, "end": 39.0},
              {"kind": "stuck", "thruster": 1, "start": 54.0, "end": 75.0, "bias": -220.0}]

    def run(window):
        ds = simulate(_paper(**{"simulation.duration": 120.0, "faults": faults,
                                fa + "latch_excitation_window": window}), controller="pefc-fa",
                      record_scenario=False).dataset
        return ds["time"].values, ds

    t, ds = run(0.0)
    after = (t > 40.0) & (t < 60.0)
    assert ds["diag_latched_3"].values[after].any()  # a healthy thruster latched
    t, ds = run(1.0)
    assert not ds["diag_latched_3"].values[t > 40.0].any()
    ep = np.hypot(ds["e1"].values, ds["e2"].values)
    assert ep[t > 40.0].max() < 0.05
    assert not np.any(ds["diag_allocation_status"].values[t > 40.0] == 3)
    # a dead thruster that the allocation keeps asking for is still latched: paper's T3, stuck
    # from 40 s
    ds = simulate(_paper(**{"simulation.duration": 60.0, fa + "latch_excitation_window": 1.0}),
                  controller="pefc-fa", record_scenario=False).dataset
    assert ds["diag_latched_3"].values[ds["time"].values > 40.0].mean() > 0.5


def test_the_capability_fallbacks_own_law_runs_only_when_the_capability_started_it():
    fa = "controller.pefc_fa.fault_aware."
    hybrid = {fa + "fallback_capability": 0.2, fa + "fallback_law": "pefc", fa + "fallback_capability_law": "aofc"}
    # two thrusters lost: the capability starts the fallback, and AOFC's law updates every
    # thruster at every sample while it runs (the pefc law keeps its event trigger)
    sc = _paper(**{"simulation.duration": 100.0, "faults": _TWO_LOST}, **hybrid)
    ds = simulate(sc, controller="pefc-fa", record_scenario=False).dataset
    on = ds["diag_allocation_status"].values == 3
    assert on.sum() > 500
    assert np.all(ds["diag_n_events"].values[on] == 4)
    # a fallback the errors start (a threshold no error stays below: from the first sample)
    # keeps fallback_law: bit for bit the run without the capability's own law
    always = {"simulation.duration": 45.0, fa + "fallback_position": 1e-9, fa + "fallback_hold": 100.0}

    def cmd(**over):
        ds = simulate(_paper(**always, **over), controller="pefc-fa", record_scenario=False).dataset
        return ds["command_raw"].values

    np.testing.assert_array_equal(cmd(**hybrid), cmd(**{fa + "fallback_law": "pefc"}))


def test_the_capability_fallback_leaves_paper_alone():
    # paper's faults leave three thrusters above 0.2 once the start transient has settled (T1 in
    # poor contact 0-1 identified near its mean, T2 at 0.5, T3 stuck from 40 s): bit for bit
    # the defaults' run; the start transient itself, when the identification has not yet
    # converged, does not start it
    fa = "controller.pefc_fa.fault_aware."

    def run(**over):
        return simulate(_paper(**over), controller="pefc-fa", record_scenario=False).dataset

    a = run(**{fa + "fallback_capability": 0.2, fa + "fallback_law": "aofc"})
    b = run()
    assert not np.any(a["diag_allocation_status"].values == 3)
    np.testing.assert_array_equal(a["command_raw"].values, b["command_raw"].values)
    # with no wait (capability_time 0) a demanding bound (0.5: T1 and T2 read below it from the
    # first samples) does start it, but only once both errors have settled below half the
    # thresholds (0.5 m, 0.1 rad; paper starts 0.5 m off)
    c = run(**{fa + "fallback_capability": 0.5, fa + "fallback_capability_time": 0.0})
    t, on = c["time"].values, c["diag_allocation_status"].values == 3
    settled = (np.hypot(c["e1"].values, c["e2"].values) < 0.5) & (np.abs(c["e3"].values) < 0.1)
    assert on.any() and settled.any()
    assert t[np.argmax(on)] >= t[np.argmax(settled)] > 1.0


def test_the_aofc_fallbacks_gains_scale_with_the_vehicle_like_aofcs():
    # the BlueROV2 built-ins are the paper's gains carried by the scaling rules: the nested
    # fallback_aofc table gets exactly [controller.aofc]'s scaled gains (AOFC's own in pefc-fa's
    # defaults since the ninth session; docs/pefc_fa.md, "Reference preview")
    for name in ("paper", "bluerov2", "bluerov2-station"):
        c = builtin_scenario(name).controller
        assert c.pefc_fa.fault_aware.fallback_aofc == c.aofc
        if name != "paper":
            assert c.aofc != builtin_scenario("paper").controller.aofc


def test_bad_fallback_aofc_gains_are_refused_by_check_and_run_alike(tmp_path):
    d = tomlkit.parse(to_toml(builtin_scenario("calm"))).unwrap()
    d["simulation"].update(duration=2.0, transient=0.0)
    d["controller"]["pefc_fa"]["fault_aware"]["fallback_law"] = "aofc"
    d["controller"]["pefc_fa"]["fault_aware"]["fallback_aofc"]["adaptation_rate"] = [1e6, 1.0, 1.0, 1.0]
    d["controller"]["name"] = "pefc-fa"
    assert_check_and_run_refuse(tmp_path, d, "controller.pefc_fa.fault_aware.fallback_aofc.adaptation_rate[0]")
    d["controller"]["pefc_fa"]["fault_aware"]["fallback_aofc"]["adaptation_rate"] = [1.0, 1.0, 1.0, 1.0]
    d["controller"]["pefc_fa"]["fault_aware"]["fallback_law"] = "sliding"
    assert_check_and_run_refuse(tmp_path, d, "controller.pefc_fa.fault_aware.fallback_law")


def test_bad_capability_and_escape_keys_are_refused_by_check_and_run_alike(tmp_path):
    d = tomlkit.parse(to_toml(builtin_scenario("calm"))).unwrap()
    d["simulation"].update(duration=2.0, transient=0.0)
    d["controller"]["name"] = "pefc-fa"
    fa = d["controller"]["pefc_fa"]["fault_aware"]
    for key, bad in (("fallback_capability", 1.2), ("fallback_capability_time", -0.5),
                     ("fallback_capability_law", "simplex"), ("fallback_aofc_escape", 0.5),
                     ("fallback_aofc_escape", -1.0), ("fallback_aofc_escape_rate", -1.0),
                     ("fallback_capability_end", 1.5),
                     ("latch_excitation_window", -1.0)):
        good = fa[key]
        fa[key] = bad
        assert_check_and_run_refuse(tmp_path, d, f"controller.pefc_fa.fault_aware.{key}")
        fa[key] = good


def test_negative_fallback_delta_is_refused_by_check_and_run_alike(tmp_path):
    d = tomlkit.parse(to_toml(builtin_scenario("calm"))).unwrap()
    d["simulation"].update(duration=2.0, transient=0.0)
    d["controller"]["pefc_fa"]["fault_aware"]["fallback_delta"] = [1.0, 1.0, -1.0]
    d["controller"]["name"] = "pefc-fa"
    assert_check_and_run_refuse(tmp_path, d, "controller.pefc_fa.fault_aware.fallback_delta[2]")


def _bluerov2_realism(condition: str, run: int, **over):
    from marine_ftc.campaign import CampaignPlan
    from marine_ftc.campaign.load import validate_campaign
    from marine_ftc.realism import study_campaigns

    camp = validate_campaign(study_campaigns(["pefc-fa"], base="bluerov2", seeds=3,
                                             conditions=[condition])[condition])
    d, _ = CampaignPlan(camp).scenario_dict(run, "pefc-fa")
    for k, v in over.items():
        set_path(d, k, v)
    res = simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False)
    assert not res.diverged
    return res.metrics["rms_position_error_steady"]


@pytest.mark.parametrize("run", [0, 2])
def test_the_fallbacks_yaw_gain_decides_the_bluerov2_with_lagging_thrusters(run):
    # docs/realism.md, "The fifth session's candidate defaults": with everything on (model
    # error, sensors, T200-like lag) the fallback on its own gains (the default) holds the
    # BlueROV2 without the kinematic lag retune and loses it with; on AOFC's gains M K (the
    # BlueROV2's scaled, candidate B) the other way round; with PEFC's yaw delta in place of
    # AOFC's yaw gain (candidate C) it holds both
    scale = builtin_scenario("bluerov2").model_dump(mode="json")["controller"]["pefc_fa"]["delta"]
    paper = builtin_scenario("paper").model_dump(mode="json")["controller"]["pefc_fa"]["delta"]
    ratio = [s / p for s, p in zip(scale, paper, strict=True)]  # the scaling rule's, per axis
    key = "controller.pefc_fa.fault_aware.fallback_delta"
    b = {key: [r * g for r, g in zip(ratio, (4690.0, 5800.0, 54960.0), strict=True)]}
    c = {key: [r * g for r, g in zip(ratio, (4690.0, 5800.0, 16000.0), strict=True)]}
    assert _bluerov2_realism("all", run) < 0.3
    assert _bluerov2_realism("all-repaired", run) > 2.0
    # B and C were measured without the reference preview (ninth session), as here
    b["controller.pefc_fa.reference_preview"] = c["controller.pefc_fa.reference_preview"] = 0.0
    assert _bluerov2_realism("all", run, **b) > 2.0
    assert _bluerov2_realism("all-repaired", run, **b) < 0.3
    assert _bluerov2_realism("all", run, **c) < 0.3
    assert _bluerov2_realism("all-repaired", run, **c) < 0.3


#: the capability fallback on AOFC's law with a 20 1/s yaw gain and no escape (K20)
_K20 = {"fallback_capability": 0.2, "fallback_law": "aofc", "fallback_aofc.surface_gain": [2.0, 2.0, 20.0],
        "fallback_aofc_escape_rate": 0.0}


def _fa(**keys):
    return {f"controller.pefc_fa.fault_aware.{k}": v for k, v in keys.items()}


def test_the_aofc_fallback_hands_over_to_the_pefc_law_at_the_first_sample_past_the_escape():
    # two thrusters lost over 60-80 s: the capability starts an AOFC-law fallback (~61 s, after
    # settling). An escape rate no yaw-rate error reaches changes nothing, bit for bit; one every
    # error passes hands over at the fallback's first sample: the commands are the same up to
    # that sample and differ from it on
    def run(**keys):
        ds = simulate(_paper(**{"simulation.duration": 75.0, "faults": _TWO_LOST}, **_fa(**{**_K20, **keys})),
                      controller="pefc-fa", record_scenario=False).dataset
        return ds["time"].values, ds["diag_allocation_status"].values == 3, ds["command_raw"].values

    t, on, aofc = run()
    k = np.flatnonzero(on)[0]
    assert 60.0 < t[k] < 64.0
    np.testing.assert_array_equal(run(fallback_aofc_escape_rate=1e3)[2], aofc)
    _, on_h, handed = run(fallback_aofc_escape_rate=1e-9)
    np.testing.assert_array_equal(on_h[:k + 1], on[:k + 1])
    np.testing.assert_array_equal(handed[:k], aofc[:k])
    assert np.abs(handed[k] - aofc[k]).max() > 1.0


def test_with_an_escape_a_fallback_of_the_start_transient_runs_the_pefc_law():
    # a 0.5 m threshold starts the fallback in paper's start transient (above): with an escape
    # and fallback_aofc_escape_transient it runs the pefc law there, bit for bit the
    # fallback_law = "pefc" run, while without one it runs AOFC's law (the 45 s have no later
    # fallback)
    def cmd(**keys):
        sc = _paper(**{"simulation.duration": 45.0},
                    **_fa(**{"fallback_position": 0.5, "fallback_aofc_escape_rate": 0.0, **keys}))
        ds = simulate(sc, controller="pefc-fa", record_scenario=False).dataset
        assert (ds["diag_allocation_status"].values[ds["time"].values < 5.0] == 3).any()
        return ds["command_raw"].values

    pefc = cmd(fallback_law="pefc")
    aofc = cmd(fallback_law="aofc")
    assert not np.array_equal(aofc, pefc)
    for escape in ({"fallback_aofc_escape_rate": 1e3}, {"fallback_aofc_escape": 1e3}):
        np.testing.assert_array_equal(cmd(fallback_law="aofc", fallback_aofc_escape_transient=True, **escape), pefc)
        # off (pefc-fa's default since the fourteenth session): AOFC's law, as with no escape,
        # since neither escape is reached
        np.testing.assert_array_equal(cmd(fallback_law="aofc", fallback_aofc_escape_transient=False, **escape),
                                      aofc)


@pytest.mark.parametrize("escape", [{"fallback_aofc_escape": 2.0, "fallback_aofc_lead_memory": 0.0,
                                     "fallback_aofc_without_preview": True, "fallback_aofc_lag_lookahead": 5.0,
                                     "fallback_aofc_lag_turn_max": 0.0},
                                    {"fallback_aofc_escape_rate": 1.0}])
def test_the_escape_keeps_the_lagging_bluerov2_that_an_aofc_fallback_loses(escape):
    # docs/pefc_fa.md, "The escape from an AOFC fallback": with model error, sensors and the
    # T200-like lag the fallback starts early (~1.8 s) and runs almost the whole run; AOFC's law
    # there (as AOFC itself) rings in yaw (|r - r_d| ~2 rad/s within 0.25 s) and loses the vehicle
    # (~10 m); the default pefc law holds it (~0.2 m), and so does a hand-over to it. The rate
    # escape hands over in time on today's defaults; the position escape (2 x the thresholds)
    # only while the lead reads the sample's identification, whose misreadings of these healthy
    # thrusters soften the yaw now and then (with the lead's 4 s memory, or the lead off, it is
    # lost: docs/pefc_fa.md, "The lead's memory"), and only with the fallback's AOFC law on the
    # reference itself (the eighteenth session's default; on the preview, today's, the position
    # escape comes too late and the run is lost, ~10 m: docs/pefc_fa.md, "The AOFC fallback on
    # the preview again"), and with the nineteenth session's 5 m line of sight without a turn
    # limit (with today's 3 m and 0.3 rad it is lost, ~1 m: "A shorter line of sight with a turn
    # limit"); the rate escape holds it either way
    assert _bluerov2_realism("all", 0, **_fa(**_K20)) > 2.0
    assert _bluerov2_realism("all", 0, **_fa(**{**_K20, **escape})) < 0.35


def test_a_partial_pefc_fa_table_is_read_on_pefc_fas_defaults():
    # a hand-written [controller.pefc_fa] that names a few keys keeps every other pefc-fa
    # default (before: PEFC's -- identification, allocation and fallback silently off)
    d = builtin_scenario("paper").model_dump(mode="json")
    d["controller"]["pefc_fa"] = {"delta": [3000.0, 2500.0, 9000.0],
                                  "fault_aware": {"fallback_heading": 0.15},
                                  "observer": {"filter_time_constant": 0.1}}
    got = validate_scenario(d).controller.pefc_fa
    want = pefc_fa_defaults()
    assert got.delta == (3000.0, 2500.0, 9000.0)
    assert got.fault_aware.fallback_heading == 0.15
    assert got.observer.filter_time_constant == 0.1
    assert got.fault_aware.model_copy(update={"fallback_heading": want.fault_aware.fallback_heading}) \
        == want.fault_aware
    assert got.observer.model_copy(update={"filter_time_constant": 0.05}) == want.observer
    assert got.trigger == want.trigger and got.fault_compensation is False
    # a key under its old name still reads (and warns), in place of the new name's default
    d["controller"]["pefc_fa"] = {"gamma": 0.5}
    with pytest.warns(FutureWarning, match="fault_rate"):
        assert validate_scenario(d).controller.pefc_fa.fault_rate == 0.5
