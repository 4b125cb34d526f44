"""Thrust allocators: PEFC-FA's fault-aware allocation and the 1-D null-space L1 kernel.

:func:`min_l1_line` is the one implementation of the one-dimensional null-space problem
(``U = U_p + z n``, ``min_z sum_i w_i |U_i - o_i| + l2/2 sum_i (U_i - o_i)^2`` over the box
``lo <= U <= hi``; the cost is convex piecewise linear, or quadratic, in ``z``, so its minimum
over the feasible ``z`` interval is at a breakpoint, an end, or a piece's stationary point).
Two users: PEFC-FA's allocation below (four live thrusters, symmetric box, unit weights, no
offsets, a small l2 term) and the physical lower bound (:mod:`marine_ftc.lower_bound`:
asymmetric boxes of faulty thrusters, weights ``1`` or ``1 / zeta``, offsets, no l2 term);
see ``docs/pefc_fa.md`` and ``docs/lower_bound.md``.

PEFC-FA's fault-aware allocation: the demanded force ``tau`` is produced by the thrusters
believed to work, ``B = G diag(zeta_hat)`` restricted to live columns, with the least sum of
|command| (the command reading of "thrust output") subject to ``|theta_i| <= theta_max_i``:

- 3 live columns: the square system, unique solution;
- 4 live columns (the paper's vehicle: a one-dimensional null space): ``theta = theta_p + z n``
  (``n`` from the cofactors of ``B``) and :func:`min_l1_line` finds the exact minimum;
- more columns: the minimum-norm solution (then clipped), a documented simplification;
- fewer than 3, or no feasible ``theta``: least violation with priorities: the lowest-priority
  axis of ``tau`` is scaled down (bisection) until the box is met, then the next; default
  priority surge > yaw > sway (weighing all axes alike drops surge and the vehicle stops).

``marine_ftc.controllers.fault_aware`` re-exports these names (a deprecated import path).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def det3(a00, a01, a02, a10, a11, a12, a20, a21, a22) -> float:
    return (a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20)
            + a02 * (a10 * a21 - a11 * a20))


@njit(cache=True)
def _solve_square(B, cols, tau, out) -> bool:
    """Cramer's rule on the 3 columns ``cols`` of B; False if singular."""
    c0, c1, c2 = cols[0], cols[1], cols[2]
    d = det3(B[0, c0], B[0, c1], B[0, c2], B[1, c0], B[1, c1], B[1, c2], B[2, c0], B[2, c1], B[2, c2])
    if abs(d) < 1e-9:
        return False
    out[c0] = det3(tau[0], B[0, c1], B[0, c2], tau[1], B[1, c1], B[1, c2], tau[2], B[2, c1], B[2, c2]) / d
    out[c1] = det3(B[0, c0], tau[0], B[0, c2], B[1, c0], tau[1], B[1, c2], B[2, c0], tau[2], B[2, c2]) / d
    out[c2] = det3(B[0, c0], B[0, c1], tau[0], B[1, c0], B[1, c1], tau[1], B[2, c0], B[2, c1], tau[2]) / d
    return True


@njit(cache=True)
def _in_box(theta, lim, cols, k) -> bool:
    for j in range(k):
        i = cols[j]
        if abs(theta[i]) > lim[i] * (1.0 + 1e-9):
            return False
    return True


@njit(cache=True)
def _outside(x, lo, hi) -> bool:
    """``x`` outside ``[lo, hi]`` by more than 1e-9 of the half-width (of the bound if infinite)."""
    if np.isfinite(lo) and np.isfinite(hi):
        # centre and half-width: for lo = -hi exactly ``abs(x) > hi * (1 + 1e-9)``
        return abs(x - 0.5 * (lo + hi)) > 0.5 * (hi - lo) * (1.0 + 1e-9)
    return x < lo - 1e-9 * abs(lo) or x > hi + 1e-9 * abs(hi)


@njit(cache=True)
def _line_interval(up, nv, lo, hi):
    """The ``z`` interval where ``lo <= up + z nv <= hi``: ``(fixed_bad, zlo, zhi)``.

    A component with ``|nv_j| < 1e-15`` does not move: outside its box (:func:`_outside`) it
    makes the interval empty (``fixed_bad``, ``zlo, zhi = 1, -1``) whatever the others say.
    """
    zlo, zhi = -np.inf, np.inf
    fixed_bad = False
    for j in range(up.shape[0]):
        if abs(nv[j]) < 1e-15:
            if _outside(up[j], lo[j], hi[j]):
                fixed_bad = True
                zlo, zhi = 1.0, -1.0
            continue
        a = (lo[j] - up[j]) / nv[j]
        b = (hi[j] - up[j]) / nv[j]
        if a > b:
            a, b = b, a
        zlo = max(zlo, a)
        zhi = min(zhi, b)
    return fixed_bad, zlo, zhi


@njit(cache=True)
def _line_breakpoints(up, nv, o, bps):
    """The kinks ``z = -(up_j - o_j) / nv_j`` of the cost along the line, unsorted, into ``bps``.

    Components with ``|nv_j| <= 1e-15`` have none.  Returns how many were written.
    """
    nb = 0
    for j in range(up.shape[0]):
        if abs(nv[j]) > 1e-15:
            bps[nb] = -(up[j] - o[j]) / nv[j]
            nb += 1
    return nb


@njit(cache=True)
def _l1_slope(up, nv, w, o, z):
    """Slope in ``z`` of ``sum_j w_j |up_j + z nv_j - o_j|`` at ``z`` (``-w_j nv_j`` at a kink)."""
    slope = 0.0
    for jj in range(up.shape[0]):
        d = up[jj] + z * nv[jj] - o[jj]
        slope += w[jj] * nv[jj] if d > 0.0 else -(w[jj] * nv[jj])
    return slope


@njit(cache=True)
def _stationary_points(up, nv, w, o, l2, bps, nb, cand, nc_):
    """Append the stationary point of the quadratic on each piece between breakpoints to ``cand``.

    ``bps[:nb]`` sorted; on a piece the L1 part has the constant slope found at its midpoint
    (:func:`_l1_slope`; ends at +-1e300, the midpoint taken within +-1e6), so the piece's minimiser is
    ``-(slope + l2 qb) / (l2 qa)`` clipped into it.  Returns the new candidate count.
    """
    n = up.shape[0]
    qa = 0.0
    qb = 0.0
    for jj in range(n):
        qa += nv[jj] * nv[jj]
        qb += (up[jj] - o[jj]) * nv[jj]
    for piece in range(nb + 1):
        left = bps[piece - 1] if piece > 0 else -1e300
        right = bps[piece] if piece < nb else 1e300
        slope = _l1_slope(up, nv, w, o, 0.5 * (max(left, -1e6) + min(right, 1e6)))
        zs = -(slope + l2 * qb) / (l2 * qa)
        cand[nc_] = min(max(zs, left), right)
        nc_ += 1
    return nc_


@njit(cache=True)
def _line_objective(up, nv, w, o, l2, zc):
    """``sum_j w_j |d_j| + 0.5 l2 d_j^2`` with ``d = up + zc nv - o``."""
    obj = 0.0
    for jj in range(up.shape[0]):
        d = up[jj] + zc * nv[jj] - o[jj]
        obj += w[jj] * abs(d) + 0.5 * l2 * d * d
    return obj


@njit(cache=True)
def _box_violation(up, nv, lo, hi, zc):
    """``sum_j`` distance of ``up_j + zc nv_j`` outside ``[lo_j, hi_j]``."""
    viol = 0.0
    for jj in range(up.shape[0]):
        v_ = up[jj] + zc * nv[jj]
        viol += max(0.0, max(lo[jj] - v_, v_ - hi[jj]))
    return viol


@njit(cache=True)
def _best_candidate(up, nv, lo, hi, w, o, l2, cand, nc_, feasible, zlo, zhi):
    """The best of ``cand[:nc_]``: ``(z, objective)``; the first of equals wins.

    Non-finite candidates are skipped.  Feasible: each is clipped into ``[zlo, zhi]`` and
    ranked by the objective; infeasible: ranked by ``objective + 1e6 * box violation`` (least
    violation first).  No finite candidate: ``(0.0, inf)``.
    """
    best_z = 0.0
    best_cost = np.inf
    best_obj = np.inf
    for j in range(nc_):
        zc = cand[j]
        if not np.isfinite(zc):
            continue
        if feasible:
            zc = min(max(zc, zlo), zhi)
        obj = _line_objective(up, nv, w, o, l2, zc)
        cost = obj
        if not feasible:  # least box violation first
            cost += 1e6 * _box_violation(up, nv, lo, hi, zc)
        if cost < best_cost:
            best_cost = cost
            best_obj = obj
            best_z = zc
    return best_z, best_obj


@njit(cache=True)
def min_l1_line(up, nv, lo, hi, w, o, x, l2=0.0, ztol=0.0):
    """Exact ``min_z sum_i w_i |d_i| + l2/2 sum_i d_i^2``, ``d = up + z nv - o``, s.t.
    ``lo <= up + z nv <= hi``: the 1-D null-space allocation, one problem.

    ``up, nv, lo, hi, w, o, x``: (n,) arrays (``lo``/``hi`` may be infinite, ``w >= 0``,
    ``l2 >= 0``); the optimum ``up + z* nv`` is written to ``x``.  The cost is convex and
    piecewise quadratic (linear for ``l2 = 0``) in ``z``: the candidates are the breakpoints
    ``(o_i - up_i) / nv_i``, the ends of the feasible interval and, for ``l2 > 0``, the
    stationary point of each piece, each clipped into the interval; the best one is the exact
    minimum (ties: the first in that order).  Components with ``|nv_i| < 1e-15`` do not move
    and must lie in their box already.

    The interval counts as non-empty when ``zlo <= zhi + ztol``.  When it is empty the result
    minimises ``cost + 1e6 * sum_i (box violation)_i`` over the same candidates (a best attempt,
    outside the box).  Returns ``(feasible, cost)``, the cost without the violation term.

    With ``lo = -hi``, ``w = 1``, ``o = 0`` and ``ztol = 0`` every floating-point operation is
    that of PEFC-FA's original four-thruster allocation (``x - 0.0``, ``1.0 * x`` and
    ``max(lo - v, v - hi)`` are exact rewrites of its terms), so its runs are unchanged bit for bit.

    Steps: :func:`_line_interval`, :func:`_line_breakpoints` (sorted here),
    :func:`_stationary_points` (``l2 > 0``), :func:`_best_candidate`.
    """
    n = up.shape[0]
    fixed_bad, zlo, zhi = _line_interval(up, nv, lo, hi)
    feasible = (not fixed_bad) and zlo <= zhi + ztol
    # candidates: breakpoints, the ends of the feasible interval, and the stationary point
    # of the quadratic on each piece between breakpoints; the cost is convex, so the best
    # candidate is the exact minimum
    bps = np.empty(n)
    nb = _line_breakpoints(up, nv, o, bps)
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
        nc_ = _stationary_points(up, nv, w, o, l2, bps, nb, cand, nc_)
    best_z, best_obj = _best_candidate(up, nv, lo, hi, w, o, l2, cand, nc_, feasible, zlo, zhi)
    for j in range(n):
        x[j] = up[j] + best_z * nv[j]
    return feasible, best_obj


@njit(cache=True)
def solve_min_l1(B, cols, k, tau, lim, out, l2=0.0) -> bool:
    """Least sum |theta| + l2/2 sum theta^2 on live columns ``cols[:k]`` with B theta = tau,
    |theta| <= lim (the small quadratic term makes the optimum continuous in tau: pure L1
    hops between vertices of the feasible set, i.e. thrust jumps of hundreds of N).

    ``out`` is zeroed on the other columns. Returns whether a feasible exact solution exists
    (when it does not, ``out`` holds the best attempt, possibly outside the box).
    """
    for i in range(out.shape[0]):
        out[i] = 0.0
    if k == 3:
        if not _solve_square(B, cols, tau, out):
            return False
        return _in_box(out, lim, cols, k)
    if k == 4:
        c = cols
        nv = np.empty(4)
        nv[0] = det3(B[0, c[1]], B[0, c[2]], B[0, c[3]], B[1, c[1]], B[1, c[2]], B[1, c[3]],
                     B[2, c[1]], B[2, c[2]], B[2, c[3]])
        nv[1] = -det3(B[0, c[0]], B[0, c[2]], B[0, c[3]], B[1, c[0]], B[1, c[2]], B[1, c[3]],
                      B[2, c[0]], B[2, c[2]], B[2, c[3]])
        nv[2] = det3(B[0, c[0]], B[0, c[1]], B[0, c[3]], B[1, c[0]], B[1, c[1]], B[1, c[3]],
                     B[2, c[0]], B[2, c[1]], B[2, c[3]])
        nv[3] = -det3(B[0, c[0]], B[0, c[1]], B[0, c[2]], B[1, c[0]], B[1, c[1]], B[1, c[2]],
                      B[2, c[0]], B[2, c[1]], B[2, c[2]])
        jmax = 0
        for j in range(4):
            if abs(nv[j]) > abs(nv[jmax]):
                jmax = j
        if abs(nv[jmax]) < 1e-9:
            return False
        three = np.empty(3, dtype=np.int64)
        q = 0
        for j in range(4):
            if j != jmax:
                three[q] = c[j]
                q += 1
        tp = np.zeros(out.shape[0])
        if not _solve_square(B, three, tau, tp):
            return False
        # the line theta = tp + z nv through the live columns, in their order: one kernel with
        # the lower bound (symmetric box, unit weights, no offsets: the same operations)
        up = np.empty(4)
        lo_ = np.empty(4)
        hi_ = np.empty(4)
        for j in range(4):
            i = c[j]
            up[j] = tp[i]
            lo_[j] = -lim[i]
            hi_[j] = lim[i]
        x = np.empty(4)
        feasible, _ = min_l1_line(up, nv, lo_, hi_, np.ones(4), np.zeros(4), x, l2, 0.0)
        for j in range(4):
            out[c[j]] = x[j]
        return feasible
    if k > 4:  # minimum-norm solution B^T (B B^T)^-1 tau on the live columns
        A = np.zeros((3, 3))
        for r in range(3):
            for s_ in range(3):
                acc = 0.0
                for j in range(k):
                    acc += B[r, cols[j]] * B[s_, cols[j]]
                A[r, s_] = acc
        d = det3(A[0, 0], A[0, 1], A[0, 2], A[1, 0], A[1, 1], A[1, 2], A[2, 0], A[2, 1], A[2, 2])
        if abs(d) < 1e-9:
            return False
        lam_ = np.linalg.solve(A, tau)
        for j in range(k):
            i = cols[j]
            out[i] = B[0, i] * lam_[0] + B[1, i] * lam_[1] + B[2, i] * lam_[2]
        return _in_box(out, lim, cols, k)
    return False


@njit(cache=True)
def _least_squares_few(B, cols, k, tau, lim, weights, out) -> None:
    """Fewer than 3 live columns: priority-weighted least squares, then clipped."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    if k == 0:
        return
    A = np.zeros((k, k))
    rhs = np.zeros(k)
    for r in range(k):
        for s_ in range(k):
            acc = 0.0
            for a in range(3):
                acc += weights[a] * B[a, cols[r]] * B[a, cols[s_]]
            A[r, s_] = acc + (1e-9 if r == s_ else 0.0)
        acc = 0.0
        for a in range(3):
            acc += weights[a] * B[a, cols[r]] * tau[a]
        rhs[r] = acc
    sol = np.linalg.solve(A, rhs)
    for r in range(k):
        i = cols[r]
        out[i] = min(max(sol[r], -lim[i]), lim[i])


@njit(cache=True)
def allocate_fault_aware(G, zeta_eff, tau, lim, priority, zeta_dead, out, l2=0.0,
                         direction=False, direction_min=0.0) -> int:
    """Fault-aware allocation (module docstring). Returns 0 exact, 1 axes scaled, 2 rank < 3.

    ``priority`` lists the axes (0 surge, 1 sway, 2 yaw) from highest to lowest.  An
    infeasible demand (three or more live thrusters) is met by scaling the lowest-priority axis
    first or, with ``direction``, by the largest feasible multiple ``s tau`` (``0 <= s < 1``,
    by bisection): the generalized force keeps the demanded direction (Durham's direct
    allocation on the attainable set) -- as long as ``s >= direction_min``; below it, the
    priority order again (a demand far outside the attainable set, scaled whole, would give up
    surge with the rest).
    """
    n = zeta_eff.shape[0]
    B = np.empty((3, n))
    cols = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        for a in range(3):
            B[a, i] = G[a, i] * zeta_eff[i]
        if zeta_eff[i] > zeta_dead:
            cols[k] = i
            k += 1
    if k < 3:
        w = np.empty(3)
        for r in range(3):
            w[priority[r]] = 100.0 ** (2 - r)
        _least_squares_few(B, cols, k, tau, lim, w, out)
        return 2
    if solve_min_l1(B, cols, k, tau, lim, out, l2):
        return 0
    t2 = tau.copy()
    trial = np.zeros(n)
    if direction:  # s tau with the largest feasible s: tau's direction kept
        lo, hi = 0.0, 1.0
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            for a in range(3):
                t2[a] = mid * tau[a]
            if solve_min_l1(B, cols, k, t2, lim, trial, l2):
                lo = mid
            else:
                hi = mid
        if lo >= direction_min:
            for a in range(3):
                t2[a] = lo * tau[a]
            solve_min_l1(B, cols, k, t2, lim, out, l2)
            return 1
        for a in range(3):
            t2[a] = tau[a]
    for r in range(2, -1, -1):  # lowest priority first
        ax = priority[r]
        full = t2[ax]
        t2[ax] = 0.0
        if not solve_min_l1(B, cols, k, t2, lim, trial, l2):
            continue  # even without this axis: drop it and scale the next
        lo, hi = 0.0, 1.0
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            t2[ax] = mid * full
            if solve_min_l1(B, cols, k, t2, lim, trial, l2):
                lo = mid
            else:
                hi = mid
        t2[ax] = lo * full
        solve_min_l1(B, cols, k, t2, lim, out, l2)
        return 1
    _least_squares_few(B, cols, 0, tau, lim, np.ones(3), out)
    return 1
