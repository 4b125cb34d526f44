"""The allocators (marine_ftc.controllers.allocation): the 1-D null-space kernel against HiGHS.

``min_l1_line`` is the one kernel behind PEFC-FA's four-thruster allocation (symmetric box
``|theta| <= lim``, unit weights, no offsets, a small quadratic term) and the lower bound's
(asymmetric boxes ``[chi theta_s - zeta theta_max, chi theta_s + zeta theta_max]``, weights
``1`` or ``1 / zeta``, offsets ``chi theta_s``).  The oracle is ``scipy.optimize.linprog``
(HiGHS).  Feasibility is compared only away from the boundary: a second LP gives the margin
``s*`` (the least enlargement of the box that makes the demand feasible; negative: strictly
inside), and demands with ``|s*|`` within HiGHS' tolerances are not classified.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st
from numba import njit
from scipy.optimize import linprog, minimize_scalar

from marine_ftc.controllers.allocation import min_l1_line, solve_min_l1
from marine_ftc.lower_bound import allocate, lower_bound, min_l1_on_line, null_space
from marine_ftc.scenario import builtin_scenario, compile_scenario, validate_scenario
from marine_ftc.thrusters import PAPER_G

ZETAS = (0.0, 0.05, 0.3, 0.5, 1.0)


def lp_min_cost(G, tau, lo, hi, w, o):
    """HiGHS: min sum w_i t_i, t_i >= |U_i - o_i|, G U = tau, lo <= U <= hi. Variables (U, t)."""
    n = G.shape[1]
    eye = np.eye(n)
    res = linprog(np.r_[np.zeros(n), w],
                  A_ub=np.block([[eye, -eye], [-eye, -eye]]), b_ub=np.r_[o, -o],
                  A_eq=np.hstack([G, np.zeros((3, n))]), b_eq=tau,
                  bounds=[(lo[i], hi[i]) for i in range(n)] + [(0, None)] * n, method="highs")
    return res


def lp_margin(G, tau, lo, hi):
    """HiGHS: least s with G U = tau, lo - s <= U <= hi + s on the non-pinned thrusters (pinned,
    lo = hi, stay pinned); None if no s makes it feasible. Variables (U, s)."""
    n = G.shape[1]
    free = np.flatnonzero(hi > lo)
    A_ub = np.zeros((2 * free.size, n + 1))
    b_ub = np.zeros(2 * free.size)
    for r, i in enumerate(free):
        A_ub[2 * r, i], A_ub[2 * r, n], b_ub[2 * r] = 1.0, -1.0, hi[i]
        A_ub[2 * r + 1, i], A_ub[2 * r + 1, n], b_ub[2 * r + 1] = -1.0, -1.0, -lo[i]
    bounds = [(lo[i], hi[i]) if hi[i] == lo[i] else (None, None) for i in range(n)]
    res = linprog(np.r_[np.zeros(n), 1.0], A_ub=A_ub, b_ub=b_ub,
                  A_eq=np.hstack([G, np.zeros((3, 1))]), b_eq=tau,
                  bounds=[*bounds, (-1e9, None)], method="highs")  # bounded when all pinned
    if res.status == 2:
        return None
    assert res.status == 0, res.message
    return float(res.fun)


def classify(margin, box_scale):
    """True feasible, False infeasible, None too close to the boundary to say."""
    if margin is None:
        return False
    if abs(margin) <= 1e-6 * box_scale:
        return None
    return margin < 0.0


def random_G(seed):
    rng = np.random.default_rng(seed)
    while True:
        G = rng.normal(size=(3, 4))
        if np.linalg.cond(G) < 10 and np.all(np.abs(null_space(G)[:, 0]) > 0.05):
            return G


def check_against_lp(G, tau, lo, hi, w, o, x, feasible, cost):
    """The kernel's answer (x, feasible, cost) against HiGHS on one problem."""
    box_scale = 1.0 + np.abs(np.r_[lo, hi]).max()
    truth = classify(lp_margin(G, tau, lo, hi), box_scale)
    event(f"feasible: {truth}")
    if truth is not None:
        assert feasible == truth
    if not feasible:
        return
    ref = lp_min_cost(G, tau, lo, hi, w, o)
    assert ref.status == 0  # the kernel's point is feasible, so HiGHS finds one
    scale = 1.0 + np.abs(tau).sum() + np.abs(o).sum()
    np.testing.assert_allclose(G @ x, tau, atol=1e-9 * scale)
    assert np.all(x >= lo - 1e-7 * box_scale) and np.all(x <= hi + 1e-7 * box_scale)
    assert cost == pytest.approx(np.sum(w * np.abs(x - o)), rel=1e-12, abs=1e-9)
    # the exact optimum: equal to HiGHS' up to its tolerances, never worse than them
    assert cost == pytest.approx(ref.fun, rel=1e-6, abs=1e-6 * scale * max(1.0, w.max()))


# ----------------------------------------------------------------- PEFC-FA's symmetric case

@settings(max_examples=150, deadline=None)
@given(zeta=st.lists(st.floats(0.05, 1.0), min_size=4, max_size=4),
       lim=st.lists(st.floats(50.0, 1000.0), min_size=4, max_size=4),
       tau=st.lists(st.floats(-3000.0, 3000.0), min_size=3, max_size=3),
       g_seed=st.one_of(st.none(), st.integers(0, 2**32 - 1)))
def test_symmetric_case_matches_linprog(zeta, lim, tau, g_seed):
    # PEFC-FA: theta = tp + z n through B = G diag(zeta), |theta| <= lim, cost sum |theta|
    G = PAPER_G if g_seed is None else random_G(g_seed)
    B = G * np.array(zeta)
    lim, tau = np.array(lim), np.array(tau)
    out = np.zeros(4)
    ok = solve_min_l1(B, np.arange(4), 4, tau, lim, out, 0.0)
    check_against_lp(B, tau, -lim, lim, np.ones(4), np.zeros(4), out, ok, np.abs(out).sum())


@settings(max_examples=60, deadline=None)
@given(zeta=st.lists(st.floats(0.2, 1.0), min_size=4, max_size=4),
       tau=st.lists(st.floats(-600.0, 600.0), min_size=3, max_size=3),
       l2=st.sampled_from([1e-4, 1e-3, 0.01]))
def test_quadratic_term_is_minimised_exactly(zeta, tau, l2):
    # with l2 > 0 the cost is convex piecewise quadratic in z: compare with a bounded scalar
    # minimiser, and bracket the L1 part between HiGHS' optimum and that plus the l2 term
    B = PAPER_G * np.array(zeta)
    tau = np.array(tau)
    lim = np.full(4, 1000.0)
    out = np.zeros(4)
    if not solve_min_l1(B, np.arange(4), 4, tau, lim, out, l2):
        return
    ref = lp_min_cost(B, tau, -lim, lim, np.ones(4), np.zeros(4))
    assert ref.status == 0
    nv = null_space(B)[:, 0]
    with np.errstate(divide="ignore"):
        a, b = (-lim - out) / nv, (lim - out) / nv
    lo_z, hi_z = np.minimum(a, b).max(), np.maximum(a, b).min()

    def f(z):
        th = out + z * nv
        return np.abs(th).sum() + 0.5 * l2 * (th * th).sum()

    best = minimize_scalar(f, bounds=(lo_z, hi_z), method="bounded",
                           options={"xatol": 1e-10 * (1 + hi_z - lo_z)})
    assert f(0.0) <= best.fun + 1e-9 * (1.0 + best.fun)  # the kernel's point is the minimum
    l1 = np.abs(out).sum()
    assert ref.fun - 1e-6 * (1 + ref.fun) <= l1
    assert f(0.0) <= ref.fun + 0.5 * l2 * (ref.x[:4] ** 2).sum() + 1e-6 * (1 + ref.fun)


@pytest.mark.parametrize("tau", [[5000.0, 0.0, 0.0], [0.0, 0.0, 4000.0], [3000.0, 3000.0, 0.0]])
def test_demand_beyond_the_box_is_reported_infeasible(tau):
    out = np.zeros(4)
    lim = np.full(4, 1000.0)
    assert not solve_min_l1(PAPER_G.copy(), np.arange(4), 4, np.array(tau), lim, out, 0.01)
    # the lower bound's reading of the same demand: no feasible row, cost inf
    Up = np.array([tau]) @ np.linalg.pinv(PAPER_G).T
    _, cost, feas = min_l1_on_line(Up, null_space(PAPER_G)[:, 0], -lim[None], lim[None],
                                   np.ones((1, 4)), np.zeros((1, 4)))
    assert not feas[0] and cost[0] == np.inf
    assert lp_min_cost(PAPER_G, np.array(tau), -lim, lim, np.ones(4), np.zeros(4)).status == 2


# ----------------------------------------------------------------- the lower bound's case

@st.composite
def faulty_boxes(draw):
    """zeta, theta_s (0 unless stuck), theta_max per thruster: the lower bound's boxes."""
    zeta = np.array([draw(st.sampled_from(ZETAS)) * draw(st.floats(0.5, 1.0)) for _ in range(4)])
    zeta = np.where(zeta > 0, np.maximum(zeta, 0.05), 0.0)
    stuck = np.array([draw(st.booleans()) for _ in range(4)]) & (zeta == 0)
    ths = np.where(stuck, [draw(st.floats(-300.0, 300.0)) for _ in range(4)], 0.0)
    tmax = np.array([draw(st.floats(200.0, 1000.0)) for _ in range(4)])
    return zeta, ths, tmax


@settings(max_examples=150, deadline=None)
@given(box=faulty_boxes(), tau=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
       size=st.sampled_from([50.0, 400.0, 1500.0, 4000.0]),
       g_seed=st.one_of(st.none(), st.integers(0, 2**32 - 1)), command=st.booleans())
def test_lower_bound_case_matches_linprog(box, tau, size, g_seed, command):
    zeta, ths, tmax = box
    G = PAPER_G if g_seed is None else random_G(g_seed)
    tau = np.array(tau) * size
    lo, hi = ths - zeta * tmax, ths + zeta * tmax
    if command:  # cost |theta_i| = |U_i - theta_s_i| / zeta_i, a dead thruster costs nothing
        w, o = np.where(zeta > 0, 1.0 / np.where(zeta > 0, zeta, 1.0), 0.0), ths
    else:
        w, o = np.ones(4), np.zeros(4)
    up = np.linalg.pinv(G) @ tau
    nv = null_space(G)[:, 0]
    x = np.zeros(4)
    ztol = 1e-9 * (1.0 + np.abs(up).max()) / np.abs(nv).max()
    feasible, cost = min_l1_line(up, nv, lo, hi, w, o, x, 0.0, ztol)
    check_against_lp(G, tau, lo, hi, w, o, x, feasible, cost)


@settings(max_examples=200, deadline=None)
@given(lo=st.lists(st.floats(-1000.0, 500.0), min_size=4, max_size=4),
       width=st.lists(st.floats(1.0, 1500.0), min_size=4, max_size=4),
       pinned=st.sampled_from([None, None, None, 0, 1, 2, 3]),
       w=st.lists(st.floats(0.0, 5.0), min_size=4, max_size=4),
       ofrac=st.lists(st.floats(-0.5, 1.5), min_size=4, max_size=4),
       frac=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4),
       push=st.sampled_from([1.0, 1.0, 1.0, 1.3, 3.0]),
       g_seed=st.one_of(st.none(), st.integers(0, 2**32 - 1)))
def test_general_boxes_weights_offsets_match_linprog(lo, width, pinned, w, ofrac, frac, push,
                                                     g_seed):
    # beyond both users: any box (one of zero width pins its thruster), any weights, offsets
    # inside or outside the box; the demand is that of a point of the box (push = 1), or
    # pushed out of reach
    G = PAPER_G if g_seed is None else random_G(g_seed)
    lo, w = np.array(lo), np.array(w)
    hi = lo + np.array(width)
    if pinned is not None:  # a dead thruster: zero width
        hi[pinned] = lo[pinned]
    o = lo + np.array(ofrac) * (1.0 + hi - lo)
    tau = push * (G @ (lo + np.array(frac) * (hi - lo)))
    up = np.linalg.pinv(G) @ tau
    nv = null_space(G)[:, 0]
    x = np.zeros(4)
    feasible, cost = min_l1_line(up, nv, lo, hi, w, o, x, 0.0,
                                 1e-9 * (1.0 + np.abs(up).max()) / np.abs(nv).max())
    if push == 1.0:  # a point of the box
        assert feasible
    check_against_lp(G, tau, lo, hi, w, o, x, feasible, cost)


def test_unbounded_box_with_a_dead_thruster():
    # the consistent bound's impulse pulses: working thrusters unbounded, dead ones pinned at 0
    lo = np.array([-np.inf, 0.0, -np.inf, -np.inf])
    hi = np.array([np.inf, 0.0, np.inf, np.inf])
    w = np.array([1.0, 0.0, 2.0, 1.0])
    J = np.array([30.0, -10.0, 5.0])
    up = np.linalg.pinv(PAPER_G) @ J
    x = np.zeros(4)
    feasible, cost = min_l1_line(up, null_space(PAPER_G)[:, 0], lo, hi, w, np.zeros(4), x)
    big = np.array([-1e6, 0.0, -1e6, -1e6])
    ref = lp_min_cost(PAPER_G, J, big, -big, w, np.zeros(4))
    assert feasible and x[1] == pytest.approx(0.0, abs=1e-12)
    assert cost == pytest.approx(ref.fun, rel=1e-9)


def test_lower_bound_allocation_is_the_kernel_sample_for_sample():
    d = builtin_scenario("paper").model_dump(mode="json")
    d["simulation"]["duration"] = 60.0  # T3 sticks at 40 s: infeasible samples too
    sc = validate_scenario(d)
    lb = lower_bound(sc)
    G = np.ascontiguousarray(PAPER_G, dtype=float)
    tmax = compile_scenario(sc, controller="baseline").theta_max
    offset = lb.chi * lb.theta_s
    lo, hi = offset - lb.zeta * tmax, offset + lb.zeta * tmax
    alive = lb.zeta > 0
    w_cmd = np.where(alive, 1.0 / np.where(alive, lb.zeta, 1.0), 0.0)
    Up = lb.tau_required @ np.linalg.pinv(G).T  # as allocate() computes it, in one product
    nv = np.ascontiguousarray(null_space(G)[:, 0])
    x = np.zeros(4)
    n_line = 0
    for j in range(lb.time.size):
        ztol = 1e-9 * (1.0 + np.abs(Up[j]).max()) / np.abs(nv).max()
        for w, o, U_lb, cost_lb in ((np.ones(4), np.zeros(4), lb.thrust_applied[j],
                                     lb.cost_applied[j]),
                                    (w_cmd[j], offset[j], None, lb.cost_command[j])):
            feasible, cost = min_l1_line(Up[j], nv, lo[j], hi[j], w, o, x, 0.0, ztol)
            if not feasible:  # the lower bound's least-violation solver takes these
                continue
            n_line += 1
            assert cost == cost_lb  # bit for bit
            if U_lb is not None:
                np.testing.assert_array_equal(x, U_lb)
            else:
                theta = np.where(alive[j], (x - offset[j]) / np.where(alive[j], lb.zeta[j], 1.0),
                                 0.0)
                np.testing.assert_array_equal(theta, lb.thrust_command[j])
    assert n_line > 1.8 * lb.time.size  # nearly every sample, both readings, is the kernel's
    assert not lb.feasible.all()


def test_min_l1_on_line_is_the_kernel_row_by_row():
    rng = np.random.default_rng(7)
    G = random_G(3)
    tau = rng.normal(0, 400, (200, 3))
    zeta = rng.choice(ZETAS, (200, 4))
    ths = np.where(zeta == 0, rng.uniform(-300, 300, (200, 4)), 0.0)
    lo, hi = ths - zeta * 800.0, ths + zeta * 800.0
    w = rng.uniform(0.0, 3.0, (200, 4))
    Up = tau @ np.linalg.pinv(G).T
    nv = null_space(G)[:, 0]
    U, cost, feas = min_l1_on_line(Up, nv, lo, hi, w, ths)
    x = np.zeros(4)
    for b in range(200):
        ok, c = min_l1_line(Up[b], nv, lo[b], hi[b], w[b], ths[b], x, 0.0,
                            1e-9 * (1.0 + np.abs(Up[b]).max()) / np.abs(nv).max())
        assert ok == feas[b]
        assert (c if ok else np.inf) == cost[b]
        np.testing.assert_array_equal(x, U[b])
    assert 0 < feas.sum() < 200
    # and allocate() keeps the kernel's answer on its feasible rows
    U2, cost2, _, _ = allocate(G, tau, lo, hi, w, ths)
    np.testing.assert_array_equal(U2[feas], U[feas])
    np.testing.assert_array_equal(cost2[feas], cost[feas])


def test_deprecated_import_path_is_the_same_objects():
    from marine_ftc.controllers import allocation, fault_aware

    for name in ("det3", "solve_min_l1", "allocate_fault_aware", "_solve_square", "_in_box",
                 "_least_squares_few"):
        assert getattr(fault_aware, name) is getattr(allocation, name)
    assert callable(fault_aware.rls_update)


# ----------------------------------------------------------------- PEFC-FA's arithmetic, frozen

@njit(cache=False)
def _frozen_k4(tp, nv, c, lim, l2, out):
    """The k == 4 branch of ``solve_min_l1`` before it called ``min_l1_line`` (after the null
    vector and ``tp``), verbatim: PEFC-FA's runs depend on these operations bit for bit.  Delete
    this test when PEFC-FA's allocation is changed on purpose."""
    zlo, zhi = -np.inf, np.inf
    for j in range(4):
        i = c[j]
        if abs(nv[j]) < 1e-15:
            if abs(tp[i]) > lim[i] * (1.0 + 1e-9):
                zlo, zhi = 1.0, -1.0
            continue
        a = (-lim[i] - tp[i]) / nv[j]
        b = (lim[i] - tp[i]) / nv[j]
        if a > b:
            a, b = b, a
        zlo = max(zlo, a)
        zhi = min(zhi, b)
    feasible = zlo <= zhi
    bps = np.empty(4)
    nb = 0
    for j in range(4):
        if abs(nv[j]) > 1e-15:
            bps[nb] = -tp[c[j]] / nv[j]
            nb += 1
    bps = np.sort(bps[:nb])
    cand = np.empty(2 * nb + 3)
    nc_ = 0
    for j in range(nb):
        cand[nc_] = bps[j]
        nc_ += 1
    cand[nc_] = zlo
    cand[nc_ + 1] = zhi
    nc_ += 2
    if l2 > 0.0:
        qa = 0.0
        qb = 0.0
        for jj in range(4):
            qa += nv[jj] * nv[jj]
            qb += tp[c[jj]] * nv[jj]
        for piece in range(nb + 1):
            left = bps[piece - 1] if piece > 0 else -1e300
            right = bps[piece] if piece < nb else 1e300
            mid = 0.5 * (max(left, -1e6) + min(right, 1e6))
            slope = 0.0
            for jj in range(4):
                v_ = tp[c[jj]] + mid * nv[jj]
                slope += nv[jj] if v_ > 0.0 else -nv[jj]
            zs = -(slope + l2 * qb) / (l2 * qa)
            cand[nc_] = min(max(zs, left), right)
            nc_ += 1
    best_z = 0.0
    best_cost = np.inf
    for j in range(nc_):
        zc = cand[j]
        if not np.isfinite(zc):
            continue
        if feasible:
            zc = min(max(zc, zlo), zhi)
        cost = 0.0
        for jj in range(4):
            v_ = tp[c[jj]] + zc * nv[jj]
            cost += abs(v_) + 0.5 * l2 * v_ * v_
        if not feasible:
            viol = 0.0
            for jj in range(4):
                i = c[jj]
                viol += max(0.0, abs(tp[i] + zc * nv[jj]) - lim[i])
            cost += 1e6 * viol
        if cost < best_cost:
            best_cost = cost
            best_z = zc
    for j in range(4):
        out[c[j]] = tp[c[j]] + best_z * nv[j]
    return feasible


def test_symmetric_case_performs_pefc_fas_original_operations():
    rng = np.random.default_rng(11)
    x, ref = np.zeros(4), np.zeros(4)
    for k in range(4000):
        nv = rng.normal(size=4) * rng.choice([1.0, 1e-3])
        if k % 7 == 0:
            nv[rng.integers(4)] = 0.0  # a component the line does not move
        tp = rng.normal(size=4) * rng.choice([10.0, 500.0, 3000.0])
        tp[rng.integers(4)] = 0.0  # tp is zero at the pivot column, as solve_min_l1 builds it
        lim = rng.uniform(50.0, 1000.0, 4)
        l2 = (0.0, 1e-3, 0.01)[k % 3]
        ok_ref = _frozen_k4(tp, nv, np.arange(4), lim, l2, ref)
        ok, _ = min_l1_line(tp.copy(), nv, -lim, lim.copy(), np.ones(4), np.zeros(4), x, l2, 0.0)
        assert ok == ok_ref
        assert x.tobytes() == ref.tobytes()  # bit for bit, signed zeros included
