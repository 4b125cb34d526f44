"""Thrust allocators: PEFC-FA's fault-aware allocation and the 1-D null-space L1 kernel.

Allocation: the demanded force ``tau`` is produced by the thrusters believed to work,
``B = G diag(zeta_hat)`` restricted to live columns, with the least sum of |command| (the
command reading of "thrust output") subject to ``|theta_i| <= theta_max_i``:

- 3 live columns: the square system, unique solution;
- 4 live columns (the paper's vehicle: a one-dimensional null space): ``theta = theta_p + z n``
  and the cost is convex piecewise linear in ``z``; its minimum over the feasible ``z``
  interval is at a breakpoint or an end, found exactly;
- more columns: the minimum-norm solution (then clipped), a documented simplification;
- fewer than 3, or no feasible ``theta``: least violation with priorities: the lowest-priority
  axis of ``tau`` is scaled down (bisection) until the box is met, then the next; default
  priority surge > yaw > sway (weighing all axes alike drops surge and the vehicle stops).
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
        # candidates: breakpoints, the ends of the feasible interval, and the stationary point
        # of the quadratic on each piece between breakpoints; the cost is convex, so the best
        # candidate is the exact minimum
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
            if not feasible:  # least box violation first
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
def allocate_fault_aware(G, zeta_eff, tau, lim, priority, zeta_dead, out, l2=0.0) -> int:
    """Fault-aware allocation (module docstring). Returns 0 exact, 1 axes scaled, 2 rank < 3.

    ``priority`` lists the axes (0 surge, 1 sway, 2 yaw) from highest to lowest.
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
