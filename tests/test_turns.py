"""The paper trajectory's heading steps, the yaw-only bound on recovering them, and the two
PEFC/PEFC-FA switches measured on them: transient stiffness and direction-keeping saturation."""

import math

import numpy as np
import pytest
import tomlkit
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from support import assert_check_and_run_refuse

from marine_ftc.campaign import set_path
from marine_ftc.config.toml_io import to_toml
from marine_ftc.controllers.allocation import allocate_fault_aware
from marine_ftc.lower_bound import heading_step_bound, reference_heading_steps
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate
from marine_ftc.thrusters import PAPER_G

LIM = np.full(4, 1000.0)
JUMP = math.atan(0.75) - math.atan(2.0 / 3.0)  # arc slope 6/8 against the line's 1/1.5


def _paper(**over):
    d = builtin_scenario("paper").model_dump(mode="json")
    for k, v in over.items():
        set_path(d, k, v)
    return validate_scenario(d)


@pytest.fixture(scope="module")
def turn():
    """The paper's reference up to the first heading step and 5 s past it, no faults; pefc-fa
    also with its reference preview off (the feedback alone, docs/pefc_fa.md "Heading")."""
    sc = _paper(**{"simulation.duration": 58.0, "faults": []})
    runs = {c: simulate(sc, c, record_scenario=False).dataset for c in ("aofc", "pefc-fa")}
    blind = _paper(**{"simulation.duration": 58.0, "faults": [], "controller.pefc_fa.reference_preview": 0.0})
    runs["pefc-fa without preview"] = simulate(blind, "pefc-fa", record_scenario=False).dataset
    return sc, runs


def test_the_paper_reference_steps_its_heading_at_the_arc_line_joins():
    ds = simulate(_paper(**{"simulation.duration": 130.0}), "baseline", record_scenario=False).dataset
    steps = reference_heading_steps(ds)
    np.testing.assert_allclose(steps, [53.0, 62.0, 118.0, 127.0], atol=1e-9)
    t = ds["time"].values
    for tk in steps:
        k = int(np.searchsorted(t, tk))
        assert abs(ds["psi_d"].values[k + 1] - ds["psi_d"].values[k]) == pytest.approx(JUMP, abs=2e-3)


def test_the_bound_is_below_every_run_and_falls_with_more_moment(turn):
    sc, runs = turn
    for ds in runs.values():
        b = heading_step_bound(sc, ds, 53.0)
        assert 0.0 < b.ise_bound < b.ise_run
        assert b.e3_bound[0] == pytest.approx(ds["e3"].values[int(np.searchsorted(ds["time"].values, 53.0 + 1e-9))])
        loose = heading_step_bound(sc, ds, 53.0, margin=1e4)
        assert loose.ise_bound < b.ise_bound
        # with an unbounded moment the step is undone in one sample: only the first one counts
        e0, ts = b.e3_bound[0], float(ds["time"].values[1] - ds["time"].values[0])
        assert heading_step_bound(sc, ds, 53.0, margin=1e12).ise_bound == pytest.approx(e0 ** 2 * ts, rel=0.05)


def test_aofc_recovers_the_step_within_a_few_times_the_bound(turn):
    sc, runs = turn
    bounds = {c: heading_step_bound(sc, ds, 53.0) for c, ds in runs.items()}
    ratio = {c: b.ise_run / b.ise_bound for c, b in bounds.items()}
    assert 1.0 < ratio["aofc"] < 2.0
    assert ratio["pefc-fa without preview"] > ratio["aofc"]  # the gap of docs/pefc_fa.md, "Heading"
    # with its 1.2 s preview pefc-fa reaches the step already turning: its error over the 3 s
    # after the step is a fraction of AOFC's (0.05 here), though further above its own bound,
    # which starts from that smaller error
    assert bounds["pefc-fa"].ise_run < 0.25 * bounds["aofc"].ise_run


def test_transient_stiffness_speeds_the_recovery_and_is_nothing_inside_its_band():
    slow = {"simulation.duration": 58.0, "faults": [], "controller.pefc_fa.delta": [3000.0, 2500.0, 4000.0],
            "controller.pefc_fa.fault_aware.saturation": "priority",  # the yaw loop before the change
            "controller.pefc_fa.reference_preview": 0.0}
    sc = _paper(**slow)
    base = heading_step_bound(sc, simulate(sc, "pefc-fa", record_scenario=False).dataset, 53.0).ise_run
    stiff = _paper(**slow, **{"controller.pefc_fa.transient_delta": [0.0, 0.0, 50000.0]})
    ds = simulate(stiff, "pefc-fa", record_scenario=False).dataset
    assert heading_step_bound(stiff, ds, 53.0).ise_run < 0.8 * base
    short = {"simulation.duration": 5.0, "simulation.transient": 1.0, "faults": []}
    wide = _paper(**short, **{"controller.pefc_fa.transient_delta": [5e4, 5e4, 5e4],
                              "controller.pefc_fa.transient_band": [1e3, 1e3, 1e3]})
    a = simulate(wide, "pefc-fa", record_scenario=False).dataset
    b = simulate(_paper(**short), "pefc-fa", record_scenario=False).dataset
    np.testing.assert_array_equal(a["command"].values, b["command"].values)


def _lp_largest_multiple(B, tau, lim):
    """Reference: max s s.t. B theta = s tau, |theta| <= lim (variables theta, s)."""
    n = B.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = np.hstack([B, -tau[:, None]])
    res = linprog(c, A_eq=A_eq, b_eq=np.zeros(3), bounds=[(-lim[i], lim[i]) for i in range(n)] + [(0, 1)],
                  method="highs")
    return res.x[-1]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.2, 1.0), min_size=4, max_size=4),
       st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.1),
       st.floats(1500.0, 6000.0))
def test_direction_saturation_keeps_the_direction_at_the_largest_feasible_scale(zeta, direction, size):
    zeta = np.array(zeta)
    tau = np.array(direction) / np.linalg.norm(direction) * size
    B = PAPER_G * zeta
    s_ref = _lp_largest_multiple(B, tau, LIM)
    out = np.zeros(4)
    status = allocate_fault_aware(PAPER_G, zeta, tau, LIM, np.array([0, 2, 1]), 0.05, out, 0.01, True)
    got = B @ out
    assert np.all(np.abs(out) <= LIM + 1e-6)
    if s_ref >= 1.0 - 1e-9:
        assert status == 0
        np.testing.assert_allclose(got, tau, atol=1e-6)
        return
    assert status == 1
    s = float(got @ tau / (tau @ tau))
    np.testing.assert_allclose(got, s * tau, atol=1e-6 * size)  # the demanded direction
    assert s == pytest.approx(s_ref, rel=1e-4, abs=1e-5)  # as large as the thrusters allow


def test_priority_saturation_drops_the_lowest_axis_first():
    tau = np.array([1500.0, 1500.0, 1500.0])  # more than the paper's thrusters give
    out = np.zeros(4)
    allocate_fault_aware(PAPER_G, np.ones(4), tau, LIM, np.array([0, 2, 1]), 0.05, out, 0.01)
    got = PAPER_G @ out
    assert got[0] == pytest.approx(1500.0, abs=1e-6)  # surge kept
    assert abs(got[1]) < 1500.0 - 1.0  # sway (last) scaled


@pytest.mark.parametrize(("key", "value", "line"), [
    ("transient_delta", [0.0, 0.0, -1.0], "controller.pefc_fa.transient_delta[2]"),
    ("transient_band", [0.05, 0.0, 0.01], "controller.pefc_fa.transient_band[1]"),
])
def test_bad_transient_settings_are_refused_by_check_and_run_alike(tmp_path, key, value, line):
    d = tomlkit.parse(to_toml(builtin_scenario("calm"))).unwrap()
    d["simulation"].update(duration=2.0, transient=0.0)
    d["controller"]["pefc_fa"][key] = value
    d["controller"]["name"] = "pefc-fa"
    assert_check_and_run_refuse(tmp_path, d, line)


def test_far_outside_the_attainable_set_the_priority_order_takes_over():
    prio = np.array([0, 2, 1])
    near = np.array([1500.0, 300.0, 300.0])  # just outside: direction kept at s > 0.5
    far = np.array([8000.0, 3000.0, 3000.0])  # s < 0.5: surge first again
    for tau, expect_direction in ((near, True), (far, False)):
        by_dir, by_prio = np.zeros(4), np.zeros(4)
        allocate_fault_aware(PAPER_G, np.ones(4), tau, LIM, prio, 0.05, by_dir, 0.01, True, 0.5)
        allocate_fault_aware(PAPER_G, np.ones(4), tau, LIM, prio, 0.05, by_prio, 0.01)
        got = PAPER_G @ by_dir
        s = float(got @ tau / (tau @ tau))
        if expect_direction:
            assert s > 0.5
            np.testing.assert_allclose(got, s * tau, atol=1e-3)
        else:
            np.testing.assert_array_equal(by_dir, by_prio)


def test_direction_time_hands_a_lasting_shortfall_to_the_priority_order():
    """The allocation stage keeps the demand's direction for direction_time s of infeasible
    samples in a row, then meets it by priority (surge kept) until a feasible sample resets it."""
    from marine_ftc.config.controllers import pefc_fa_defaults
    from marine_ftc.controllers.pefc import build_pefc_fa
    from marine_ftc.controllers.pefc.fault_aware_stages import fault_aware_allocation
    from marine_ftc.controllers.pefc.layout import PEFC_STATE
    from marine_ftc.controllers.projection import log_projection
    from marine_ftc.scenario import control_context

    ctx = control_context(builtin_scenario("paper"))
    base = pefc_fa_defaults()
    cfg = base.model_copy(update={"fault_aware": base.fault_aware.model_copy(update={"direction_time": 0.03})})
    ctrl = build_pefc_fa(cfg, ctx)
    p, s = ctrl.params, ctrl.initial_state()
    zeta = np.ones(4)
    big = np.array([1500.0, 1500.0, 1500.0])  # outside what the four thrusters give
    law = np.zeros(4)

    def force(law):
        return PAPER_G @ np.array([log_projection(v, 1000.0) for v in law])

    kept = []
    for _ in range(5):
        assert fault_aware_allocation(p, s, zeta, big, law) == 1
        f = force(law)
        kept.append(bool(np.allclose(f / (f @ big / (big @ big)), big, rtol=1e-6)))
    assert kept == [True, True, True, False, False]  # 3 samples = 0.03 s, then priority
    assert force(law)[0] == pytest.approx(1500.0, abs=1e-6)  # surge kept first
    assert PEFC_STATE.unpack(s)["sat_run"][0] == 5.0
    assert fault_aware_allocation(p, s, zeta, np.array([100.0, 0.0, 0.0]), law) == 0
    assert PEFC_STATE.unpack(s)["sat_run"][0] == 0.0  # a feasible sample resets it
