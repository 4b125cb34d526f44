"""The physical lower bound (marine_ftc.lower_bound): analytic cases, infeasibility, solvers.

For the paper's G the minimum of sum |U_i| subject to G U = tau (no binding limits) has a
closed form: the dual feasible set {lambda : |g_i . lambda| <= 1} is the octahedron
|a l_u| + |a l_v| + |b l_r| <= 1, so min sum |U| = max(|tau_u| / a, |tau_v| / a, |tau_r| / b).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from support import PLANT, A, B, make_scenario

from marine_ftc.faults import Interruption, LossOfEffectiveness, Stuck
from marine_ftc.lower_bound import (
    allocate,
    least_violation_4,
    lower_bound,
    min_l1_lp,
    reference_body_motion,
)
from marine_ftc.reference import Circle, Line, Trapezoid
from marine_ftc.scenario import DisturbanceConfig, builtin_scenario
from marine_ftc.thrusters import PAPER_G

X_U, X_UU, N_R, N_RR = PLANT[3], PLANT[4], PLANT[7], PLANT[8]


def surge_drag(V):
    """Force to hold surge speed V (Eq. 1 with v = r = 0), N."""
    return -(X_U + X_UU * abs(V)) * V


def l1_min(tau):
    """Closed-form min sum |U| for the paper's G, no binding limits."""
    return max(abs(tau[0]) / A, abs(tau[1]) / A, abs(tau[2]) / B)


def line_scenario(duration=20.0, speed=1.0, heading=0.0, faults=(), disturbance=None, u0=0.0,
                  **over):
    return make_scenario(duration, reference=Line(start=(0.0, 0.0), heading=heading, speed=speed),
                         faults=faults, disturbance=disturbance,
                         x0=(0.0, 0.0, heading, u0, 0.0, 0.0), **over)


@pytest.mark.parametrize("speed, heading", [(1.0, 0.0), (1.5, 0.0), (0.7, 0.6)])
def test_straight_line_equals_analytic_minimum(speed, heading):
    T = 20.0
    lb = lower_bound(line_scenario(T, speed, heading))
    F = surge_drag(speed)
    strict = T * F / A  # tau = (F, 0, 0): all four thrusters at F / (4a) in magnitude
    assert lb.strict_applied == pytest.approx(strict, rel=1e-9)
    assert lb.strict_command == pytest.approx(strict, rel=1e-9)  # healthy: U = theta
    assert lb.strict_applied_per_thruster.sum() == pytest.approx(strict, rel=1e-9)
    assert lb.infeasible_intervals == []
    # consistent: plus the impulse m11 V from rest, delivered by all four thrusters
    assert lb.consistent_applied == pytest.approx(strict + PLANT[0] * speed / A, rel=1e-9)
    assert [e.kind for e in lb.impulses] == ["initial"]
    np.testing.assert_allclose(lb.tau_required, np.tile([F, 0.0, 0.0], (lb.time.size, 1)),
                               atol=1e-9)


def test_starting_at_speed_costs_no_impulse():
    lb = lower_bound(line_scenario(u0=1.0))
    assert lb.consistent_applied == pytest.approx(lb.strict_applied, rel=1e-12)


def test_constant_current_and_circle_match_closed_form():
    bias = (40.0, -30.0, 25.0)
    dist = DisturbanceConfig(enabled=True, amplitude=(0.0, 0.0, 0.0), bias=bias, noise_power=0.0)
    lb = lower_bound(line_scenario(10.0, 1.0, disturbance=dist))
    tau = np.array([surge_drag(1.0) - bias[0], -bias[1], -bias[2]])
    assert lb.strict_applied == pytest.approx(10.0 * l1_min(tau), rel=1e-9)

    R, V = 20.0, 1.0
    sc = make_scenario(10.0, reference=Circle(radius=R, speed=V), x0=(0.0, -R, 0.0, V, 0.0, V / R))
    lb = lower_bound(sc)
    r = V / R
    tau = np.array([surge_drag(V), PLANT[0] * V * r, -(N_R + N_RR * r) * r])
    np.testing.assert_allclose(lb.tau_required, np.tile(tau, (lb.time.size, 1)), atol=1e-9)
    assert lb.strict_applied == pytest.approx(10.0 * l1_min(tau), rel=1e-9)


def test_loss_of_effectiveness_changes_only_the_command_reading():
    # T2 at 50 % from t = 0 on a straight line: applied-optimal thrust is unchanged (T2 can
    # still give F/(4a) applied), the command reading avoids T2 where it can
    lb0 = lower_bound(line_scenario(10.0))
    lb = lower_bound(line_scenario(10.0, faults=[LossOfEffectiveness(thruster=2, zeta=0.5)]))
    assert lb.strict_applied == pytest.approx(lb0.strict_applied, rel=1e-9)
    # |theta_i| = |U_i| / zeta_i >= |U_i|, so the command reading is never the cheaper one; but
    # it is not dearer here: pure surge has a flat set of L1-optimal splits, one of them leaves
    # T2 idle, and the command-optimal allocation takes it at exactly the applied-optimal cost.
    # "strict_command > strict_applied" would be an equality up to rounding: assert >= with a
    # relative tolerance, the equality, and that T2 is not commanded.
    assert lb.strict_command >= lb.strict_applied * (1.0 - 1e-12)
    assert lb.strict_command == pytest.approx(lb.strict_applied, rel=1e-9)
    theta = lb.thrust_command
    assert np.abs(theta[:, 1]).max() <= 1e-9 * np.abs(theta).max()
    assert lb.strict_command_per_thruster[1] <= 1e-9 * lb.strict_command
    assert lb.infeasible_intervals == []
    U = lb.thrust_command[0]  # command theta, (U = zeta theta)
    np.testing.assert_allclose(PAPER_G @ (U * [1, 0.5, 1, 1]), lb.tau_required[0], atol=1e-8)


def test_two_interrupted_thrusters_are_flagged_infeasible():
    # T2 and T4 alone give surge only together with yaw (g2 - g4 = (2a, 0, -2b)): pure
    # surge is out of their span.  (T1 + T2 would still do: g1 + g2 = (2a, 0, 0).)
    faults = [Interruption(thruster=1, start=5.0), Interruption(thruster=3, start=5.0)]
    lb = lower_bound(line_scenario(20.0, faults=faults))
    assert lb.infeasible_intervals == [(5.0, 20.0)]
    assert lb.infeasible_duration == pytest.approx(15.0)
    bad = lb.time >= 5.0
    assert not lb.feasible[bad].any() and lb.feasible[~bad].all()
    # the least-violation allocation uses only T2 and T4 and leaves a residual
    assert np.all(lb.thrust_applied[bad][:, [0, 2]] == 0.0)
    assert np.all(np.abs(lb.residual_applied[bad]).sum(axis=1) > 1.0)
    # it ends with the run, so the deficit is never made up within it
    assert lb.consistent_applied == pytest.approx(
        lb.strict_applied + PLANT[0] * 1.0 / A, rel=1e-9)


def test_saturation_makes_an_interval_infeasible_and_its_deficit_is_paid_later():
    # a stuck thruster pushing 900 N backwards for 2 s: the other three cannot hold the line
    faults = [Stuck(thruster=1, start=2.0, end=4.0, bias=-900.0)]
    lb = lower_bound(line_scenario(10.0, faults=faults, u0=1.0))
    assert lb.infeasible_intervals == [(2.0, 4.0)]
    deficits = [e for e in lb.impulses if e.kind == "deficit"]
    assert len(deficits) == 1 and deficits[0].time == pytest.approx(4.0)
    # paid at or after the need: both are sample index x Ts (monotone in the index), whereas
    # "paid_at >= 4.0" would compare k Ts with a decimal that k Ts may miss by rounding
    assert deficits[0].cost_applied > 0.0
    assert deficits[0].paid_at_applied >= deficits[0].time
    assert lb.consistent_applied == pytest.approx(lb.strict_applied + deficits[0].cost_applied)


def test_trapezoid_has_eight_velocity_jumps_and_no_acceleration_spike():
    ref = Trapezoid().evaluate(np.arange(20000) * 0.01)
    _, dY = reference_body_motion(ref)
    assert np.abs(dY).max() < 1.0  # analytic accelerations: no 1/Ts spike at the joins
    lb = lower_bound(builtin_scenario("paper-fault-free"))
    jumps = [e.time for e in lb.impulses if e.kind == "jump"]
    np.testing.assert_allclose(jumps, np.array([47, 53, 62, 68, 112, 118, 127, 133]) + 0.01)
    assert lb.infeasible_intervals == []
    assert lb.strict_applied < lb.consistent_applied


def test_paper_scenario_is_partly_infeasible():
    # its speed is a benchmark (benchmarks/bench_core.py, "lower bound of paper"), not a test
    lb = lower_bound(builtin_scenario("paper"))
    share = lb.infeasible_duration / 200.0
    assert 0.05 < share < 0.4  # only after T3 sticks, when T1's effectiveness is low
    assert all(t0 >= 40.0 for t0, _ in lb.infeasible_intervals)
    assert lb.strict_applied <= lb.consistent_applied
    assert lb.strict_command <= lb.consistent_command
    assert lb.strict_applied_per_thruster.sum() == pytest.approx(lb.strict_applied)
    assert lb.consistent_command_per_thruster.sum() == pytest.approx(lb.consistent_command)
    # T3 stuck at 50 N from 40 s is applied thrust no allocation can avoid
    assert lb.strict_applied_per_thruster[2] >= 50.0 * 160.0 - 1e-6


# ----------------------------------------------------------------------------- solvers

def random_cases(rng, m, G_random):
    G = PAPER_G.copy()
    if G_random:
        while True:
            G = rng.normal(size=(3, 4))
            if np.linalg.cond(G) < 10 and np.all(np.abs(np.linalg.svd(G)[2][-1]) > 0.05):
                break
    zeta = rng.choice([0.0, 0.05, 0.3, 0.5, 1.0], size=(m, 4)) * rng.uniform(0.5, 1.0, (m, 4))
    zeta = np.where(zeta > 0, np.maximum(zeta, 0.05), 0.0)
    chi = (zeta == 0) & (rng.uniform(size=(m, 4)) < 0.5)
    ths = np.where(chi, rng.uniform(-300, 300, (m, 4)), 0.0)
    tmax = rng.uniform(200, 1000, 4)
    lo, hi = ths - zeta * tmax, ths + zeta * tmax
    tau = rng.normal(0, 1, (m, 3)) * rng.choice([50.0, 400.0, 1500.0], size=(m, 1))
    return G, tau, lo, hi, zeta, ths


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), G_random=st.booleans(), command=st.booleans())
@example(seed=1287, G_random=True, command=True)  # HiGHS buys cost with violation (found on CI)
def test_exact_solvers_agree_with_linprog(seed, G_random, command):
    rng = np.random.default_rng(seed)
    G, tau, lo, hi, zeta, ths = random_cases(rng, 12, G_random)
    if command:
        w = np.where(zeta > 0, 1.0 / np.where(zeta > 0, zeta, 1.0), 0.0)
        o = ths
    else:
        w, o = np.ones_like(zeta), np.zeros_like(zeta)
    U, cost, res, feas = allocate(G, tau, lo, hi, w, o, "auto")
    _, cost2, res2 = min_l1_lp(G, tau, lo, hi, w, o)
    scale = 1.0 + np.abs(tau).sum(axis=1)
    r1, r2 = np.abs(res).sum(axis=1), np.abs(res2).sum(axis=1)
    # same least violation (the exact one never worse), then the same least cost, up to
    # HiGHS' tolerances: its stage 2 may exceed the least violation by ~1e-9 relative, which a
    # random G turns into up to ~1e3 times as much cost
    assert np.all(r1 <= r2 + 1e-7 * scale)
    np.testing.assert_allclose(r1, r2, atol=1e-6 * scale.max())
    assert np.all(feas == (r2 <= 1e-5 * scale))
    tol = 1e-4 * w.max()
    np.testing.assert_allclose(cost[feas], cost2[feas], rtol=1e-4, atol=tol)
    # an infeasible row is lexicographic: least violation, then least cost at that violation.
    # HiGHS' stage 2 may exceed the least violation by its tolerance (~1e-9 relative) and buy
    # cost with it (seed 1287: 7.8e-6 N more violation, 0.55 N s less cost with weights 1/0.05):
    # the exact cost is never below the LP's, and close to it
    inf = ~feas
    assert np.all(cost[inf] >= cost2[inf] - 1e-6 * np.abs(cost2[inf]) - tol)
    np.testing.assert_allclose(cost[inf], cost2[inf], rtol=1e-2, atol=tol)
    assert np.all(U >= lo - 1e-7) and np.all(U <= hi + 1e-7)


def test_least_violation_with_a_single_working_thruster():
    # T2-T4 dead: |tau - g1 U1|_1 = |100 - a U1| + |100 + a U1| + b |U1| is least at U1 = 0
    G = np.ascontiguousarray(PAPER_G)
    tau = np.array([[100.0, -100.0, 0.0]])  # orthogonal to g1 = (a, a, b) in the first two axes
    lo = np.array([[-1000.0, 0.0, 0.0, 0.0]])
    hi = np.array([[1000.0, 0.0, 0.0, 0.0]])
    U = np.zeros((1, 4))
    r = np.zeros((1, 3))
    least_violation_4(G, tau, lo, hi, np.ones((1, 4)), np.zeros((1, 4)), U, r)
    assert U[0, 0] == pytest.approx(0.0, abs=1e-9)
    assert np.abs(r).sum() == pytest.approx(200.0)
    assert math.isfinite(r.sum())


# ----------------------------------------------------------------------------- asymmetric limits, water current

#: surge through thruster 1 (efficient) or thruster 2 (half as effective); sway, yaw apart
G_TWO_ROUTES = [[1.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]


def _held_surge(force, reverse_limit, method):
    """Station keeping against a constant surge force: tau_req = [-force, 0, 0] for 10 s."""
    from marine_ftc.config import ThrusterConfig

    dist = DisturbanceConfig(enabled=True, amplitude=(0.0, 0.0, 0.0), bias=(force, 0.0, 0.0),
                             noise_power=0.0)
    sc = make_scenario(duration=10.0, disturbance=dist, x0=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                       thrusters=ThrusterConfig(G=G_TWO_ROUTES, theta_max=1000.0, reverse_limit=reverse_limit))
    return lower_bound(sc, method=method)


@pytest.mark.parametrize("method", ["auto", "lp"])
def test_a_binding_reverse_limit_moves_thrust_to_the_less_efficient_thruster(method):
    """Demand -800 N in surge: thruster 1 alone costs 800 N; reversing at most 300 N, it gives
    300 N and thruster 2 the remaining 500 N at half effectiveness (1000 N): 1300 N."""
    free = _held_surge(800.0, None, method)
    bound = _held_surge(800.0, [300.0, 1000.0, 1000.0, 1000.0], method)
    rel = 1e-9 if method == "auto" else 1e-7  # HiGHS' feasibility tolerance
    assert free.feasible.all() and bound.feasible.all()
    for lb, per_second in ((free, 800.0), (bound, 1300.0)):
        assert lb.strict_applied == pytest.approx(10.0 * per_second, rel=rel)
        assert lb.strict_command == pytest.approx(10.0 * per_second, rel=rel)
        assert lb.consistent_applied == pytest.approx(10.0 * per_second, rel=rel)
    np.testing.assert_allclose(bound.thrust_applied, np.tile([-300.0, -1000.0, 0.0, 0.0], (1000, 1)),
                               atol=1e-6)
    # forward demand: the reverse limit does not bind
    fwd = _held_surge(-800.0, [300.0, 1000.0, 1000.0, 1000.0], method)
    assert fwd.strict_applied == pytest.approx(8000.0, rel=rel)


def test_a_reverse_limit_too_small_for_the_demand_is_infeasible():
    lb = _held_surge(800.0, [300.0, 200.0, 1000.0, 1000.0], "auto")  # 300 + 100 < 800
    assert not lb.feasible.any()


def test_station_keeping_in_a_water_current_costs_the_relative_drag():
    """Holding station (heading 0) in water moving at 0.5 m/s along x: the vehicle's velocity
    relative to the water is -0.5 m/s, the drag to balance F_u = 0.5 (X_u + 0.5 X_uu)."""
    from marine_ftc.config import WaterCurrentConfig

    sc = make_scenario(duration=10.0, x0=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                       water_current=WaterCurrentConfig(enabled=True, velocity=(0.5, 0.0)))
    lb = lower_bound(sc)
    tau_u = 0.5 * (X_U + 0.5 * X_UU)
    np.testing.assert_allclose(lb.tau_required, np.tile([tau_u, 0.0, 0.0], (1000, 1)), rtol=1e-12, atol=1e-12)
    assert lb.strict_applied == pytest.approx(10.0 * abs(tau_u) / A, rel=1e-9)
    still = lower_bound(make_scenario(duration=10.0, x0=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
    assert still.strict_applied == pytest.approx(0.0, abs=1e-9)
