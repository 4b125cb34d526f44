"""The physical lower bound on thrust: an oracle that knows the faults and the current exactly.

Along a scenario's reference, on the controller sample grid ``t_j = j * sample_time``:

1. **Inverse dynamics** (Eq. 1 / Eq. 14).  The vehicle sits exactly on the reference pose, its
   body velocities come from the reference pose derivatives
   (``u = c x' + s y'``, ``v = -s x' + c y'``, ``r = psi'`` with ``c, s`` of ``psi_d``), and so do
   its body accelerations (``u' = c x'' + s y'' + r v``, ``v' = -s x'' + c y'' - r u``,
   ``r' = psi''``), all from the analytic columns of the reference table -- never from
   differences of samples, so a velocity jump of the reference (a curvature or heading jump at
   the trapezoid's arc joins) adds no derivative spike.  The required generalized force is
   ``tau_req = M Y' + f(Y) - d(t)`` with the run's own disturbance tables and seed.  In a
   water current (``[water_current]``, the run's own samples of it) the plant's forces are
   those of the relative velocity (:func:`marine_ftc.vehicle.plant_derivative_relative`):
   ``tau_req = M (Y' - nu_c') + f(Y - nu_c) - d(t)``, ``nu_c = R(psi_d)^T V(t_j)``,
   ``nu_c' = [r v_c, -r u_c, 0]``.
2. **Allocation** (Eq. 13 with the true fault state of the run, same tables and seeds): at each
   sample, the thrust that produces ``tau_req`` at least cost,
   ``min sum_i cost_i(U_i)  s.t.  G U = tau_req,  U_i in [chi_i theta_s_i - zeta_i rev_i,
   chi_i theta_s_i + zeta_i theta_max_i]`` (every ``U = zeta theta + chi theta_s`` with
   ``-rev_i <= theta_i <= theta_max_i``; ``rev = [thrusters] reverse_limit``, theta_max when
   unset).  Thruster dynamics (``[thrusters.dynamics]``) only restrict how the delivered
   thrust may vary, never the box, so the bound ignores them and stays a lower bound.  Two
   readings, each optimised on its own:
   *applied* ``cost_i = |U_i|``; *command* ``cost_i = |theta_i| = |U_i - chi_i theta_s_i| /
   zeta_i`` (a dead thruster, ``zeta_i = 0``, is commanded 0).
   For a vehicle whose ``G`` has a one-dimensional null space (the paper's four thrusters),
   ``U = G^+ tau + z n`` and the cost is convex piecewise linear in ``z``: the exact minimum is
   at a breakpoint or an end of the feasible ``z`` interval (:func:`min_l1_on_line`, a loop over
   the samples of PEFC-FA's own kernel,
   :func:`marine_ftc.controllers.allocation.min_l1_line`).  Other
   vehicles go to a batched linear program (scipy's HiGHS, :func:`min_l1_lp`), which the tests
   also use as the oracle of the exact solvers.
3. **Infeasible samples** (no allocation produces ``tau_req``: the box is too small, or the
   working thrusters have rank < 3): the least-violation allocation, lexicographically
   ``min |tau_req - G U|_1`` (N and N m added as numbers), then least cost; exact by vertex
   enumeration for four thrusters (:func:`least_violation_4`), by two LPs otherwise.

Two bounds (N s, totals and per thruster, both readings):

- **strict**: ``sum_j cost(U_j) * Ts``; the force an infeasible sample cannot produce is simply
  dropped, and the reference's velocity jumps are free velocity steps.  No allocation that
  produces ``tau_req`` wherever it can is cheaper.
- **consistent**: the strict bound plus what a vehicle starting from the scenario's initial
  state must also pay: the impulse ``M (Y_ref(0) - Y(0))`` to reach the reference velocity, the
  impulse ``M dY`` of every velocity jump of the reference, and the impulse each infeasible
  interval left unproduced (``int (tau_req - G U) dt``).  Each is paid at the cheapest
  feasible sample within ``payback_window`` after it is needed (and before the next infeasible
  interval) as a pulse ``min sum_i cost_i |w_i|`` s.t. ``G w = J`` with the working thrusters
  unbounded (an impulse can be spread over time).  Simplifications that keep it low: a
  position error left behind costs nothing (it can be removed arbitrarily slowly), the change
  of drag and Coriolis forces while off the reference is ignored, the thrust limits do not
  bind the pulses, linear impulses are carried between frames as world-frame vectors.  One
  simplification can go the other way: a pulse is costed on its own, not merged with the force
  the reference needs at that sample (merged, a pulse that opposes that force costs less).

Neither bound says what a tracking controller *must* spend (one that tracks worse can spend
less); they are what exact tracking costs, which is the yardstick for a controller that tracks.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np
from numba import njit

from marine_ftc.controllers.allocation import det3, min_l1_line
from marine_ftc.disturbance import current_at_samples, water_at_samples
from marine_ftc.faults import fault_state
from marine_ftc.sim.inputs import compile_tables
from marine_ftc.vehicle import hydrodynamic_forces_vec, water_in_body

#: relative tolerance on force (N) below which a residual counts as produced
FORCE_TOL = 1e-6
#: velocity change per sample (m/s, rad/s) beyond the integrated acceleration that counts as a jump
JUMP_TOL = 1e-4
#: allocation problems per HiGHS call
LP_CHUNK = 1000
#: thrusters of :func:`least_violation_4` (a compile-time constant of its kernels)
LV_N = 4


@dataclass(frozen=True)
class Impulse:
    """An impulse the consistent bound pays on top of the strict one.

    Impulses are body-frame vectors at ``time`` (N s, N s, N m s).  For a deficit the two
    readings may leave different force unproduced, hence one vector per reading.
    """

    kind: str  # "initial", "jump" or "deficit"
    time: float  # s, when the need arises (for a deficit: the end of its infeasible interval)
    impulse_applied: np.ndarray  # (3,)
    impulse_command: np.ndarray  # (3,)
    cost_applied: float  # N s
    cost_command: float  # N s
    paid_at_applied: float  # s, the sample it is paid at (nan: not payable within the run)
    paid_at_command: float


@dataclass
class LowerBound:
    """Result of :func:`lower_bound`. Totals in N s; arrays per thruster (n,) or per sample."""

    scenario_name: str
    sample_time: float
    strict_applied: float
    strict_command: float
    consistent_applied: float
    consistent_command: float
    strict_applied_per_thruster: np.ndarray
    strict_command_per_thruster: np.ndarray
    consistent_applied_per_thruster: np.ndarray
    consistent_command_per_thruster: np.ndarray
    infeasible_intervals: list[tuple[float, float]]
    impulses: list[Impulse]
    # time series on the sample grid
    time: np.ndarray  # (N,)
    tau_required: np.ndarray  # (N, 3)
    feasible: np.ndarray  # (N,) bool
    thrust_applied: np.ndarray  # (N, n) U of the applied-optimal allocation
    thrust_command: np.ndarray  # (N, n) theta of the command-optimal allocation
    cost_applied: np.ndarray  # (N,) sum |U| of the applied-optimal allocation, N
    cost_command: np.ndarray  # (N,) sum |theta| of the command-optimal allocation, N
    residual_applied: np.ndarray  # (N, 3) tau_req - G U of the applied-optimal allocation
    residual_command: np.ndarray  # (N, 3)
    zeta: np.ndarray
    chi: np.ndarray
    theta_s: np.ndarray
    disturbance: np.ndarray  # (N, 3)
    body_velocity: np.ndarray  # (N, 3) reference u, v, r
    solver: str = "1d"
    wall_time_s: float = 0.0

    @property
    def infeasible_duration(self) -> float:
        """Total length of the infeasible intervals, s."""
        return float(sum(t1 - t0 for t0, t1 in self.infeasible_intervals))

    def totals(self) -> dict:
        """The headline figures as a JSON-ready dict."""
        return {
            "strict_applied": self.strict_applied,
            "strict_command": self.strict_command,
            "consistent_applied": self.consistent_applied,
            "consistent_command": self.consistent_command,
            "strict_applied_per_thruster": self.strict_applied_per_thruster.tolist(),
            "strict_command_per_thruster": self.strict_command_per_thruster.tolist(),
            "consistent_applied_per_thruster": self.consistent_applied_per_thruster.tolist(),
            "consistent_command_per_thruster": self.consistent_command_per_thruster.tolist(),
            "infeasible_duration": self.infeasible_duration,
            "infeasible_share": self.infeasible_duration / (self.time.size * self.sample_time),
            "n_infeasible_intervals": len(self.infeasible_intervals),
            "impulse_costs_applied": {k: sum(e.cost_applied for e in self.impulses if e.kind == k)
                                      for k in ("initial", "jump", "deficit")},
            "impulse_costs_command": {k: sum(e.cost_command for e in self.impulses if e.kind == k)
                                      for k in ("initial", "jump", "deficit")},
        }


# ----------------------------------------------------------------------------- solvers

def null_space(G: np.ndarray, rtol: float = 1e-10) -> np.ndarray:
    """Orthonormal basis (n, k) of the null space of ``G`` (3 x n)."""
    _, sv, vt = np.linalg.svd(np.asarray(G, float))
    rank = int((sv > rtol * sv[0]).sum())
    return vt[rank:].T.copy()


@njit(cache=True)
def _min_l1_rows(Up, nvec, lo, hi, w, o, tol, U, cost, feas):
    """:func:`~marine_ftc.controllers.allocation.min_l1_line` for every row (no l2 term)."""
    nmax = 0.0
    for i in range(nvec.shape[0]):
        nmax = max(nmax, abs(nvec[i]))
    for b in range(Up.shape[0]):
        umax = 0.0
        for i in range(Up.shape[1]):
            umax = max(umax, abs(Up[b, i]))
        ok, c = min_l1_line(Up[b], nvec, lo[b], hi[b], w[b], o[b], U[b], 0.0,
                            tol * (1.0 + umax) / nmax)
        feas[b] = ok
        cost[b] = c if ok else np.inf


def min_l1_on_line(Up, nvec, lo, hi, w, o, tol: float = 1e-9):
    """Exact ``min_z sum_i w_i |Up_i + z n_i - o_i|`` s.t. ``lo <= Up + z n <= hi``, batched.

    ``Up, lo, hi, w, o``: (B, n) (``lo``/``hi`` may be infinite); ``nvec``: (n,).  A thin
    wrapper: each row is solved by the allocation kernel PEFC-FA uses,
    :func:`~marine_ftc.controllers.allocation.min_l1_line` (convex piecewise linear cost: the
    minimum over the feasible interval is at a breakpoint ``(o_i - Up_i) / n_i`` clipped into
    it, or at an end).  A row counts as feasible when its ``z`` interval is non-empty up to
    ``tol (1 + max_i |Up_i|) / max_i |n_i|``.
    Returns ``(U (B, n), cost (B,), feasible (B,))``; infeasible rows have cost ``inf`` (and
    ``U`` a best attempt outside the box).
    """
    Up = np.ascontiguousarray(Up, dtype=float)
    Bn = Up.shape

    def rows(x):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(x, float), Bn))

    U = np.empty(Bn)
    cost = np.empty(Bn[0])
    feas = np.empty(Bn[0], dtype=np.bool_)
    _min_l1_rows(Up, np.ascontiguousarray(nvec, dtype=float), rows(lo), rows(hi), rows(w), rows(o),
                 float(tol), U, cost, feas)
    return U, cost, feas


def _lp_blocks(G, tau, lo, hi, w, o, rmax=None):
    """One HiGHS call for B independent allocation problems; returns (U, residual, status).

    Without ``rmax``: minimise ``|tau - G U|_1`` over the box (stage 1).  With ``rmax`` (B,):
    minimise ``sum_i w_i |U_i - o_i|`` subject to ``|tau - G U|_1 <= rmax`` (stage 2).
    """
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    G = np.asarray(G, float)
    B = tau.shape[0]
    n = G.shape[1]
    stage2 = rmax is not None
    nv = n + 6 + (n if stage2 else 0)
    off = np.arange(B) * nv
    # equality rows: G U + rp - rm = tau
    gi, ga = np.meshgrid(np.arange(n), np.arange(3))  # (3, n)
    r_eq = (3 * np.arange(B))[:, None, None] + ga[None]
    c_eq = off[:, None, None] + gi[None]
    v_eq = np.broadcast_to(G, (B, 3, n))
    rows = [r_eq.ravel(), np.repeat(3 * np.arange(B), 3) + np.tile(np.arange(3), B),
            np.repeat(3 * np.arange(B), 3) + np.tile(np.arange(3), B)]
    cols = [c_eq.ravel(), (off[:, None] + n + np.arange(3)).ravel(),
            (off[:, None] + n + 3 + np.arange(3)).ravel()]
    vals = [v_eq.ravel(), np.ones(3 * B), -np.ones(3 * B)]
    A_eq = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(3 * B, B * nv)).tocsr()
    b_eq = tau.ravel()
    lb = np.zeros((B, nv))
    ub = np.full((B, nv), np.inf)
    lb[:, :n] = lo
    ub[:, :n] = hi
    c = np.zeros((B, nv))
    A_ub = b_ub = None
    if not stage2:
        c[:, n:n + 6] = 1.0
    else:
        c[:, n + 6:] = w
        # t_i >= U_i - o_i, t_i >= o_i - U_i, sum(rp + rm) <= rmax
        nr = 2 * n + 1
        bi = np.repeat(np.arange(B), n)
        ii = np.tile(np.arange(n), B)
        r1 = bi * nr + ii
        r2 = bi * nr + n + ii
        cu = off[bi] + ii
        ct = off[bi] + n + 6 + ii
        r3 = np.repeat(np.arange(B) * nr + 2 * n, 6)
        c3 = (off[:, None] + n + np.arange(6)).ravel()
        rows = np.concatenate([r1, r1, r2, r2, r3])
        cols = np.concatenate([cu, ct, cu, ct, c3])
        vals = np.concatenate([np.ones(B * n), -np.ones(B * n), -np.ones(B * n),
                               -np.ones(B * n), np.ones(6 * B)])
        A_ub = coo_matrix((vals, (rows, cols)), shape=(B * nr, B * nv)).tocsr()
        b_ub = np.concatenate([o, -o, rmax[:, None]], axis=1).ravel()
    bounds = np.stack([lb.ravel(), ub.ravel()], axis=1)  # +-inf: unbounded (scipy >= 1.11)
    res = linprog(c.ravel(), A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds,
                  method="highs")
    if res.status != 0:
        raise RuntimeError(f"HiGHS failed on the allocation LP: {res.message}")
    x = res.x.reshape(B, nv)
    U = x[:, :n]
    residual = tau - U @ G.T
    return U, residual, res


def min_l1_lp(G, tau, lo, hi, w, o):
    """Least-violation, then least-cost allocation by linear programming (HiGHS), batched.

    ``tau``: (B, 3); ``lo, hi, w, o``: (B, n).  Minimises ``|tau - G U|_1`` over the box, then
    ``sum_i w_i |U_i - o_i|`` among the minimisers.  Returns ``(U, cost, residual)``.
    """
    tau = np.atleast_2d(np.asarray(tau, float))
    lo, hi, w, o = (np.atleast_2d(np.asarray(a, float)) for a in (lo, hi, w, o))
    U = np.zeros((tau.shape[0], np.shape(G)[1]))
    r2 = np.zeros_like(tau)
    for a in range(0, tau.shape[0], LP_CHUNK):  # HiGHS time grows faster than the block count
        sl = slice(a, a + LP_CHUNK)
        _, r1, _ = _lp_blocks(G, tau[sl], lo[sl], hi[sl], w[sl], o[sl])
        scale = 1.0 + np.abs(tau[sl]).sum(axis=1)
        for slack in (1e-9, FORCE_TOL):  # as tight as HiGHS allows: slack buys cost
            try:
                U[sl], r2[sl], _ = _lp_blocks(G, tau[sl], lo[sl], hi[sl], w[sl], o[sl],
                                              rmax=np.abs(r1).sum(axis=1) + slack * scale + 1e-7)
                break
            except RuntimeError:
                if slack == FORCE_TOL:
                    raise
    cost = np.sum(w * np.abs(U - o), axis=1)
    return U, cost, r2


@njit(cache=True)
def _lv_pick(st, lo, hi, o):
    """The value digit ``st`` (1, 2, 3) fixes a thruster at: ``lo``, ``hi`` or the kink ``o``."""
    if st == 1:
        return lo
    if st == 2:
        return hi
    return o


@njit(cache=True)
def _lv_fix_thrusters(code, lo, hi, o, b, val, free):
    """Decode vertex ``code`` (base 4, one digit per thruster): which thrusters are free.

    Digit 0: thruster ``i`` is free (its index goes to ``free``); 1, 2, 3: it is fixed at
    ``lo[b, i]``, ``hi[b, i]`` or its cost kink ``o[b, i]`` (written to ``val[i]``).  Returns
    the number of free thrusters, or -1 when a kink lies outside the box (that vertex does not
    exist).  Bit operations and :func:`_lv_pick` keep this small enough that numba elides the
    reference counting of its array arguments (it is called 256 times per row).
    """
    nf = 0
    ok = True
    for i in range(LV_N):
        st = (code >> (2 * i)) & 3  # digit i
        if st == 0:
            free[nf] = i
            nf += 1
        else:
            x = _lv_pick(st, lo[b, i], hi[b, i], o[b, i])
            if st == 3 and (x < lo[b, i] or x > hi[b, i]):
                ok = False
            val[i] = x
    return nf if ok else -1


@njit(cache=True)
def _lv_free_bits(code):
    """Bit ``i`` set where digit ``i`` of vertex ``code`` is 0 (thruster ``i`` free)."""
    bits = 0
    for i in range(LV_N):
        if (code >> (2 * i)) & 3 == 0:
            bits |= 1 << i
    return bits


@njit(cache=True)
def _lv_n_rows(mask):
    """How many of the three residual rows the bits of ``mask`` select (scalar: cheap to call)."""
    return (mask & 1) + ((mask >> 1) & 1) + ((mask >> 2) & 1)


@njit(cache=True)
def _lv_zero_rows(mask, rows):
    """The residual rows (surge, sway, yaw) selected by the bits of ``mask``; returns their count."""
    nr = 0
    for a in range(3):
        if (mask >> a) & 1:
            rows[nr] = a
            nr += 1
    return nr


@njit(cache=True)
def _lv_fixed_residual(G, tau, b, val, free_bits, res):
    """``res_a = tau[b, a] - sum_{i fixed} G[a, i] val_i`` (fixed thrusters in index order).

    What the free thrusters must produce; ``free_bits``: bit ``i`` set for a free thruster.
    Once per vertex code: row ``a`` of every reduced system of that code is this value.
    """
    for a in range(3):
        acc = tau[b, a]
        for i in range(LV_N):
            if not (free_bits >> i) & 1:
                acc -= G[a, i] * val[i]
        res[a] = acc


@njit(cache=True)
def _lv_reduced_system(G, res, free, nf, rows, M, rhs):
    """The ``nf x nf`` system ``M sol = rhs`` that zeroes residual ``rows`` with the free thrusters.

    ``rhs_p = res[rows_p]`` (:func:`_lv_fixed_residual`), ``M[p, q] = G[rows_p, free_q]``.
    """
    for p in range(nf):
        rhs[p] = res[rows[p]]
        for q in range(nf):
            M[p, q] = G[rows[p], free[q]]


@njit(cache=True, error_model="numpy")
def _lv_cramer3(m00, m01, m02, m10, m11, m12, m20, m21, m22, r0, r1, r2):
    """Cramer's rule for ``m x = r``, 3 x 3 (column q replaced by ``r``), as :func:`_lv_cramer12`."""
    det = det3(m00, m01, m02, m10, m11, m12, m20, m21, m22)
    if abs(det) < 1e-12:
        return False, 0.0, 0.0, 0.0
    return (True, det3(r0, m01, m02, r1, m11, m12, r2, m21, m22) / det,
            det3(m00, r0, m02, m10, r1, m12, m20, r2, m22) / det,
            det3(m00, m01, r0, m10, m11, r1, m20, m21, r2) / det)


@njit(cache=True, error_model="numpy")
def _lv_cramer12(nf, m00, m01, m10, m11, r0, r1):
    """Cramer's rule on the leading ``nf x nf`` block of ``m x = r``, nf <= 2.

    Returns ``(solvable, x0, x1, 0.0)``: False if the block is (nearly) singular; unused
    components are 0.  Scalars only: numba has no reference counting to do here (an array
    helper that calls a kernel keeps the increfs of its arrays), and it is small enough to
    inline.  ``error_model="numpy"`` drops the zero-division checks, which cannot trigger behind
    the singularity tests (the quotients are the same instructions either way).
    """
    if nf == 1:
        if abs(m00) < 1e-12:
            return False, 0.0, 0.0, 0.0
        return True, r0 / m00, 0.0, 0.0
    if nf == 2:
        det = m00 * m11 - m01 * m10
        if abs(det) < 1e-12:
            return False, 0.0, 0.0, 0.0
        return True, (r0 * m11 - m01 * r1) / det, (m00 * r1 - r0 * m10) / det, 0.0
    return True, 0.0, 0.0, 0.0


@njit(cache=True)
def _lv_vertex_in_box(lo, hi, b, val, free, nf, sol, U):
    """The vertex ``U``: fixed thrusters at ``val``, free ones at ``sol`` clipped into the box.

    Returns False when a free thruster's solution lies outside its box by more than
    ``1e-9 (1 + |lo_i| + |hi_i|)`` (then the vertex is not admissible).
    """
    for i in range(LV_N):
        U[i] = val[i]
    inside = True
    for q in range(nf):
        i = free[q]
        x = sol[q]
        btol = 1e-9 * (1.0 + abs(lo[b, i]) + abs(hi[b, i]))
        if x < lo[b, i] - btol or x > hi[b, i] + btol:
            inside = False
        U[i] = min(max(x, lo[b, i]), hi[b, i])
    return inside


@njit(cache=True)
def _lv_residual_l1(G, tau, b, U):
    """``|tau[b] - G U|_1`` (N and N m added as numbers)."""
    l1 = 0.0
    for a in range(3):
        acc = tau[b, a]
        for i in range(LV_N):
            acc -= G[a, i] * U[i]
        l1 += abs(acc)
    return l1


@njit(cache=True)
def _lv_cost(w, o, b, U):
    """``sum_i w[b, i] |U_i - o[b, i]|``."""
    cost = 0.0
    for i in range(LV_N):
        cost += w[b, i] * abs(U[i] - o[b, i])
    return cost


@njit(cache=True)
def _lv_best_vertex(G, tau, lo, hi, w, o, b, val, U, free, res, rows, M, rhs, sol, bestU):
    """Row ``b``: enumerate the vertices, keep the lexicographically best in ``bestU``.

    Every choice of fixed thrusters (``4 ** 4`` codes) and of as many zero residual rows as
    there are free thrusters, in that order; lexicographic: least ``|tau - G U|_1`` (ties within
    ``1e-9 (1 + |tau|_1)``), then least cost.  ``bestU`` is left alone when no vertex is
    admissible.  The per-vertex helpers take arrays only where numba elides their reference
    counting (checked: no ``NRT_incref`` left in this loop); the Cramer solves
    (:func:`_lv_cramer12`, :func:`_lv_cramer3`) take scalars.
    """
    scale = 1.0 + abs(tau[b, 0]) + abs(tau[b, 1]) + abs(tau[b, 2])
    tol = 1e-9 * scale
    best_l1 = np.inf
    best_c = np.inf
    for code in range(4 ** LV_N):
        nf = _lv_fix_thrusters(code, lo, hi, o, b, val, free)
        if nf < 0 or nf > 3:
            continue
        _lv_fixed_residual(G, tau, b, val, _lv_free_bits(code), res)
        for mask in range(8):
            if _lv_n_rows(mask) != nf:
                continue
            _lv_zero_rows(mask, rows)
            _lv_reduced_system(G, res, free, nf, rows, M, rhs)
            if nf == 3:
                ok, sol[0], sol[1], sol[2] = _lv_cramer3(M[0, 0], M[0, 1], M[0, 2], M[1, 0],
                                                        M[1, 1], M[1, 2], M[2, 0], M[2, 1],
                                                        M[2, 2], rhs[0], rhs[1], rhs[2])
            else:
                ok, sol[0], sol[1], sol[2] = _lv_cramer12(nf, M[0, 0], M[0, 1], M[1, 0], M[1, 1],
                                                         rhs[0], rhs[1])
            if not ok or not _lv_vertex_in_box(lo, hi, b, val, free, nf, sol, U):
                continue
            l1 = _lv_residual_l1(G, tau, b, U)
            cost = _lv_cost(w, o, b, U)
            take = l1 < best_l1 - tol
            if not take and l1 <= best_l1 + tol and cost < best_c:
                take = True
                l1 = min(l1, best_l1)
            if take:
                best_l1 = l1
                best_c = cost
                for i in range(LV_N):
                    bestU[i] = U[i]


@njit(cache=True)
def least_violation_4(G, tau, lo, hi, w, o, U_out, r_out):
    """Exact lexicographic ``min |tau - G U|_1``, then ``min sum_i w_i |U_i - o_i|``, n = 4.

    For each row ``b`` of ``tau`` (B, 3) over the box ``lo[b] <= U <= hi[b]``.  Both objectives
    are piecewise linear, so the optimum is at a vertex of the arrangement of the hyperplanes
    ``U_i in {lo_i, hi_i, o_i}`` and ``(tau - G U)_a = 0``: every choice of fixed thrusters and
    as many zero residual rows as there are free thrusters is solved (at most 256 x 3 tiny
    Cramer systems, :func:`_lv_best_vertex`) and the lexicographically best point inside the
    box is kept.  The work arrays are allocated once per call, outside the row loop.
    """
    n = LV_N
    val = np.empty(n)
    U = np.empty(n)
    free = np.empty(n, np.int64)
    res = np.empty(3)
    rows = np.empty(3, np.int64)
    M = np.zeros((3, 3))  # zeros: the Cramer calls read more of M and rhs than nf needs
    rhs = np.zeros(3)
    sol = np.empty(3)
    bestU = np.empty(n)
    for b in range(tau.shape[0]):
        _lv_best_vertex(G, tau, lo, hi, w, o, b, val, U, free, res, rows, M, rhs, sol, bestU)
        for i in range(n):
            U_out[b, i] = bestU[i]
        for a in range(3):
            acc = tau[b, a]
            for i in range(n):
                acc -= G[a, i] * bestU[i]
            r_out[b, a] = acc


def allocate(G, tau, lo, hi, w, o, method: str = "auto"):
    """Min-cost allocation for each row of ``tau``, least violation where none is exact.

    ``method``: ``"auto"`` (for a 1-D null space of ``G``: :func:`min_l1_on_line`, and
    :func:`least_violation_4` for the rows it finds infeasible; otherwise LP), ``"lp"`` (HiGHS
    for every row).  Returns ``(U, cost, residual, feasible)``.
    """
    G = np.ascontiguousarray(G, dtype=float)
    tau = np.atleast_2d(np.asarray(tau, float))
    N = null_space(G)
    if method == "auto" and N.shape[1] == 1:
        Up = tau @ np.linalg.pinv(G).T
        U, cost, feas = min_l1_on_line(Up, N[:, 0], lo, hi, w, o)
        residual = np.zeros_like(tau)
        bad = np.flatnonzero(~feas)
        if bad.size:
            Ub = np.zeros((bad.size, G.shape[1]))
            rb = np.zeros((bad.size, 3))
            least_violation_4(G, np.ascontiguousarray(tau[bad]), np.ascontiguousarray(lo[bad]),
                              np.ascontiguousarray(hi[bad]), np.ascontiguousarray(w[bad]),
                              np.ascontiguousarray(o[bad]), Ub, rb)
            U[bad], residual[bad] = Ub, rb
            cost[bad] = np.sum(w[bad] * np.abs(Ub - o[bad]), axis=1)
            # rows the line solver rejected by a hair are produced after all
            feas[bad] = np.abs(rb).sum(axis=1) <= FORCE_TOL * (1.0 + np.abs(tau[bad]).sum(axis=1))
        return U, cost, residual, feas
    elif method not in ("auto", "lp"):
        raise ValueError(f"unknown method '{method}' (auto | lp)")
    U, cost, residual = min_l1_lp(G, tau, lo, hi, w, o)
    feas = np.abs(residual).sum(axis=1) <= 10 * FORCE_TOL * (1.0 + np.abs(tau).sum(axis=1))
    return U, cost, residual, feas


# ----------------------------------------------------------------------------- inputs

@njit(cache=True)
def _sample_faults(n_ticks, n_sub, dt, faults, zeta, chi, ths):
    """zeta, chi, theta_s at the first plant step of every control sample (as the run)."""
    for j in range(n_ticks):
        fault_state(j * n_sub, dt, faults, zeta[j], chi[j], ths[j])


def reference_body_motion(ref: np.ndarray):
    """Body velocities Y = [u, v, r] and accelerations dY/dt of a vehicle exactly on ``ref``."""
    psi = ref[:, 2]
    c, s = np.cos(psi), np.sin(psi)
    dx, dy, r = ref[:, 3], ref[:, 4], ref[:, 5]
    ddx, ddy, ddpsi = ref[:, 6], ref[:, 7], ref[:, 8]
    u = c * dx + s * dy
    v = -s * dx + c * dy
    du = c * ddx + s * ddy + r * v
    dv = -s * ddx + c * ddy - r * u
    return np.stack([u, v, r], axis=1), np.stack([du, dv, ddpsi], axis=1)


def _runs(mask: np.ndarray):
    """(start, stop) index pairs of the True runs of a boolean array."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _rot_to_world(psi, J):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * J[0] - s * J[1], s * J[0] + c * J[1], J[2]])


def _rot_to_body(psi, Jw):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * Jw[0] + s * Jw[1], -s * Jw[0] + c * Jw[1], Jw[2]])


# ----------------------------------------------------------------------------- the bound

def lower_bound(scenario, *, method: str = "auto", payback_window: float = 1.0) -> LowerBound:
    """Strict and consistent thrust lower bounds of a :class:`~marine_ftc.scenario.Scenario`.

    Uses the fault tables, disturbance tables and seeds that a run of ``scenario`` uses
    (:func:`~marine_ftc.sim.inputs.compile_tables`).  ``method``: ``"auto"`` or ``"lp"``
    (see :func:`allocate`).  ``payback_window`` (s): an impulse of the consistent bound is
    paid at the cheapest feasible sample within this time after it is needed (and before the
    next infeasible interval).
    """
    if payback_window < 0:
        raise ValueError("payback_window must be >= 0")
    t_start = _time.perf_counter()
    inp = compile_tables(scenario)
    N = inp.n_ticks
    ts = inp.n_sub * inp.dt
    G = np.ascontiguousarray(inp.G, dtype=float)
    n = G.shape[1]
    plant = inp.plant
    zeta, chi, ths = np.ones((N, n)), np.zeros((N, n)), np.zeros((N, n))
    dist = np.zeros((N, 3))
    _sample_faults(N, inp.n_sub, inp.dt, inp.faults, zeta, chi, ths)
    current_at_samples(N, inp.n_sub, inp.dt, inp.current, dist)  # the run's own kernel
    ref = inp.ref_tab
    Y, dY = reference_body_motion(ref)
    if inp.water is not None and inp.water.enabled:
        tau = _relative_inverse_dynamics(Y, dY, ref[:, 2], water_at_samples(N, inp.n_sub, inp.water),
                                         plant) - dist
    else:
        tau = plant[:3] * dY + hydrodynamic_forces_vec(Y[:, 0], Y[:, 1], Y[:, 2], plant) - dist

    # the allocation box in U-space (Eq. 13 with -rev <= theta <= theta_max) and the two readings
    offset = chi * ths
    lo = offset - zeta * inp.reverse_limit_array
    hi = offset + zeta * inp.theta_max
    alive = zeta > 0
    w_app = np.ones((N, n))
    w_cmd = np.where(alive, 1.0 / np.where(alive, zeta, 1.0), 0.0)
    U_a, cost_a, res_a, feas_a = allocate(G, tau, lo, hi, w_app, np.zeros((N, n)), method)
    U_c, cost_c, res_c, feas_c = allocate(G, tau, lo, hi, w_cmd, offset, method)
    feasible = feas_a & feas_c
    theta_c = np.where(alive, (U_c - offset) / np.where(alive, zeta, 1.0), 0.0)
    strict_app_pt = np.abs(U_a).sum(axis=0) * ts
    strict_cmd_pt = np.abs(theta_c).sum(axis=0) * ts
    runs = _runs(~feasible)

    # impulses of the consistent bound: (kind, sample where the need arises, J_app, J_cmd),
    # body frame at that sample
    psi = ref[:, 2]
    x0 = np.asarray(inp.x0, float)
    J0 = plant[:3] * _rot_to_body(psi[0], ref[0, 3:6] - _rot_to_world(x0[2], x0[3:6]))
    events = [("initial", 0, J0, J0)]
    Vw, Aw = ref[:, 3:6], ref[:, 6:9]
    # velocity change between samples that the accelerations do not explain; a kink of the
    # acceleration inside a sample leaves up to |delta a| Ts / 2, which is not a jump
    jump = Vw[1:] - Vw[:-1] - 0.5 * (Aw[1:] + Aw[:-1]) * ts
    jump = np.where(np.abs(jump) > JUMP_TOL + np.abs(Aw[1:] - Aw[:-1]) * ts, jump, 0.0)
    for j in np.flatnonzero(np.any(jump != 0.0, axis=1)):
        Jj = plant[:3] * _rot_to_body(psi[j + 1], jump[j])
        events.append(("jump", int(j + 1), Jj, Jj))
    cum_a, cum_c = (np.concatenate([np.zeros((1, 3)), np.cumsum(_to_world(psi, r), axis=0)])
                    for r in (res_a, res_c))
    for a, b in runs:  # the impulse each infeasible interval leaves unproduced
        at = psi[min(b, N - 1)]
        events.append(("deficit", int(b), _rot_to_body(at, (cum_a[b] - cum_a[a]) * ts),
                       _rot_to_body(at, (cum_c[b] - cum_c[a]) * ts)))
    pay_a, pay_c = _pay_impulses(events, G, psi, feasible, alive, w_cmd, zeta, ts,
                                 payback_window, method)
    impulses = [Impulse(kind, j * ts, Ja, Jc, pa[0], pc[0], pa[1], pc[1])
                for (kind, j, Ja, Jc), pa, pc in zip(events, pay_a, pay_c, strict=True)]
    cons_app_pt = strict_app_pt + sum((pa[2] for pa in pay_a), np.zeros(n))
    cons_cmd_pt = strict_cmd_pt + sum((pc[2] for pc in pay_c), np.zeros(n))

    lb = LowerBound(
        scenario_name=getattr(scenario, "name", ""), sample_time=ts,
        strict_applied=float(strict_app_pt.sum()), strict_command=float(strict_cmd_pt.sum()),
        consistent_applied=float(cons_app_pt.sum()), consistent_command=float(cons_cmd_pt.sum()),
        strict_applied_per_thruster=strict_app_pt, strict_command_per_thruster=strict_cmd_pt,
        consistent_applied_per_thruster=cons_app_pt, consistent_command_per_thruster=cons_cmd_pt,
        infeasible_intervals=[(round(a * ts, 9), round(b * ts, 9)) for a, b in runs],
        impulses=impulses, time=np.arange(N) * ts, tau_required=tau, feasible=feasible,
        thrust_applied=U_a, thrust_command=theta_c, cost_applied=cost_a, cost_command=cost_c,
        residual_applied=res_a, residual_command=res_c, zeta=zeta, chi=chi, theta_s=ths,
        disturbance=dist, body_velocity=Y,
        solver="1d" if (method == "auto" and null_space(G).shape[1] == 1) else "lp",
    )
    lb.wall_time_s = _time.perf_counter() - t_start
    return lb


def _relative_inverse_dynamics(Y, dY, psi, water, plant):
    """``M (Y' - nu_c') + f(Y - nu_c)`` (N, 3): the force that holds the motion ``Y, Y'`` in
    water of earth-frame velocity ``water`` (N, 2) (the model of
    :func:`~marine_ftc.vehicle.plant_derivative_relative`)."""
    nu_c = water_in_body(psi, water[:, 0], water[:, 1])
    r = Y[:, 2]
    dnu_c = np.stack([r * nu_c[:, 1], -r * nu_c[:, 0], np.zeros_like(r)], axis=1)
    f = hydrodynamic_forces_vec(Y[:, 0] - nu_c[:, 0], Y[:, 1] - nu_c[:, 1], r, plant)
    return plant[:3] * (dY - dnu_c) + f


def _to_world(psi, res):
    """Body-frame force rows (N, 3) rotated into the world frame (yaw as is)."""
    c, s = np.cos(psi), np.sin(psi)
    return np.stack([c * res[:, 0] - s * res[:, 1], s * res[:, 0] + c * res[:, 1], res[:, 2]],
                    axis=1)


def _pay_impulses(events, G, psi, feasible, alive, w_cmd, zeta, ts, window, method):
    """Cost of each event's impulse, delivered at its cheapest admissible sample.

    Admissible: feasible samples from the first feasible one at or after the need, within
    ``window`` s of it and before the next infeasible interval.  At sample k the impulse
    (carried as a world-frame vector) is needed in the body frame at ``psi[k]``; working
    thrusters are unbounded (an impulse can be spread over time), dead ones give nothing.
    Returns, per reading, a list of ``(cost, time paid or nan, per-thruster (n,))``.
    """
    N, n = alive.shape
    nxt = np.full(N + 1, N, dtype=np.int64)  # first feasible sample at or after k
    nxt_bad = np.full(N + 1, N, dtype=np.int64)  # first infeasible sample at or after k
    for k in range(N - 1, -1, -1):
        nxt[k] = k if feasible[k] else nxt[k + 1]
        nxt_bad[k] = k if not feasible[k] else nxt_bad[k + 1]
    wn = max(1, round(window / ts) + 1)
    seg, cand, Jw = [], [], []
    for e, (_, j, Ja, Jc) in enumerate(events):
        k0 = nxt[min(j, N)]
        if k0 >= N:
            continue
        k1 = min(nxt_bad[k0], k0 + wn, N)
        idx = np.arange(k0, k1)
        at = psi[min(j, N - 1)]
        seg.append(np.full(idx.size, e))
        cand.append(idx)
        Jw.append(np.repeat([[*_rot_to_world(at, Ja), *_rot_to_world(at, Jc)]], idx.size, axis=0))
    out_a = [(0.0, math.nan, np.zeros(n)) for _ in events]
    out_c = [(0.0, math.nan, np.zeros(n)) for _ in events]
    if not seg:
        return out_a, out_c
    seg, cand, Jw = np.concatenate(seg), np.concatenate(cand), np.concatenate(Jw)
    c, s = np.cos(psi[cand]), np.sin(psi[cand])
    lo = np.where(alive[cand], -np.inf, 0.0)
    hi = np.where(alive[cand], np.inf, 0.0)
    zeros = np.zeros((cand.size, n))
    for col, w, out, per_scale in ((0, np.where(alive[cand], 1.0, 0.0), out_a, None),
                                   (3, w_cmd[cand], out_c, w_cmd[cand])):
        J = np.stack([c * Jw[:, col] + s * Jw[:, col + 1], -s * Jw[:, col] + c * Jw[:, col + 1],
                      Jw[:, col + 2]], axis=1)
        U, cost, feas = _impulse_allocation(G, J, lo, hi, w, zeros, method)
        cost = np.where(feas, cost, np.inf)
        order = np.lexsort((cost, seg))
        first = order[np.unique(seg[order], return_index=True)[1]]
        for r in first:
            if not np.isfinite(cost[r]):  # no working set can produce it: not payable
                continue
            per = np.abs(U[r]) if per_scale is None else np.abs(U[r]) * per_scale[r]
            out[seg[r]] = (float(cost[r]), float(cand[r] * ts), per)
    return out_a, out_c


def _impulse_allocation(G, J, lo, hi, w, o, method):
    """``min sum w_i |U_i|`` s.t. ``G U = J`` per row, dead thrusters pinned at 0."""
    Nsp = null_space(G)
    if method == "auto" and Nsp.shape[1] == 1:
        return min_l1_on_line(J @ np.linalg.pinv(G).T, Nsp[:, 0], lo, hi, w, o)
    big = 1e9 * (1.0 + np.abs(J).sum(axis=1, keepdims=True))
    # the LP path: one solve per distinct (fault pattern, impulse) row
    key = np.concatenate([np.round(w, 12), np.round(J, 9)], axis=1)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    U, cost, r = min_l1_lp(G, J[first], np.maximum(lo, -big)[first], np.minimum(hi, big)[first],
                           w[first], o[first])
    feas = np.abs(r).sum(axis=1) <= 10 * FORCE_TOL * (1.0 + np.abs(J[first]).sum(axis=1))
    inv = inv.ravel()
    return U[inv], cost[inv], feas[inv]


# ----------------------------------------------------------------------------- heading steps


@dataclass(frozen=True)
class HeadingStepBound:
    """:func:`heading_step_bound`: the least ``integral e3^2 dt`` any controller can reach over
    ``window`` s after a step of the reference heading, and the run's own."""

    t_step: float
    window: float
    moment_limit: float  # N m, the yaw moment the bound allows
    ise_bound: float  # rad^2 s
    ise_run: float  # rad^2 s
    e3_bound: np.ndarray  # the bound's e3 on the samples of the window


def reference_heading_steps(dataset, tol: float = 1e-3) -> np.ndarray:
    """Times (of a run's ``dataset``) after which the reference heading jumps: samples where
    ``psi_d`` moves by more than ``tol`` rad beyond what ``dpsi_d`` explains (the trapezoid's
    non-tangent arc joins, Eq. 58: ``atan(3/4) - atan(2/3) = 0.0555`` rad at 53, 62, 118 and
    127 s)."""
    t = dataset["time"].values
    psi, dpsi = dataset["psi_d"].values, dataset["dpsi_d"].values
    jump = np.diff(psi) - 0.5 * (dpsi[1:] + dpsi[:-1]) * np.diff(t)
    jump = (jump + np.pi) % (2.0 * np.pi) - np.pi
    return t[:-1][np.abs(jump) > tol]


def heading_step_bound(scenario, dataset, t_step: float, window: float = 3.0,
                       margin: float = 200.0) -> HeadingStepBound:
    """Lower bound on the heading error after a reference heading step, for this run's state.

    From the run's own ``e3`` and ``r`` at the first sample after ``t_step`` (the step is in),
    the yaw axis alone, ``m33 r' = tau_r + N_r r``, ``e3' = r - dpsi_d(t)``, with
    ``|tau_r| <= sum_i |G_3i| theta_max_i + margin`` (``margin``, N m, covers what the relaxation
    leaves out: the quadratic damping, the Coriolis moment and the current, each small at these
    rates), held over each sample: ``min sum e3_k^2 Ts`` is a bounded linear least-squares problem
    (exact ZOH discretisation, scipy's ``lsq_linear``).  It ignores that surge and sway need
    thrust at the same time, so no controller with these thrusters can do better from that
    state (one with a reference preview, :mod:`marine_ftc.preview`, reaches the step already
    turning: a different state, so a lower bound).
    """
    from scipy.optimize import lsq_linear
    from scipy.signal import cont2discrete

    v = scenario.vehicle
    G = np.asarray(scenario.thrusters.G, float)
    tm = scenario.thrusters.theta_max
    tm = np.full(G.shape[1], float(tm)) if not isinstance(tm, list) else np.asarray(tm, float)
    umax = float(np.sum(np.abs(G[2]) * tm) + margin)
    t = dataset["time"].values
    ts = float(t[1] - t[0])
    k0 = int(np.searchsorted(t, t_step + 1e-9))
    n = min(round(window / ts), len(t) - k0)
    w = dataset["dpsi_d"].values[k0:k0 + n]
    a = np.array([[0.0, 1.0], [0.0, v.N_r / v.m33]])
    b = np.array([[0.0, -1.0], [1.0 / v.m33, 0.0]])
    ad, bd, *_ = cont2discrete((a, b, np.eye(2), np.zeros((2, 2))), ts, method="zoh")
    powers = [np.eye(2)]
    for _ in range(n):
        powers.append(ad @ powers[-1])
    hu = np.zeros((n, n))
    hw = np.zeros((n, n))
    free = np.zeros(n)
    x0 = np.array([dataset["e3"].values[k0], dataset["r"].values[k0]])
    for k in range(n):
        free[k] = (powers[k] @ x0)[0]
        for j in range(k):
            hu[k, j] = (powers[k - 1 - j] @ bd[:, 0])[0]
            hw[k, j] = (powers[k - 1 - j] @ bd[:, 1])[0]
    c = free + hw @ w
    sol = lsq_linear(hu, -c, bounds=(-umax, umax), method="bvls")
    e_opt = c + hu @ sol.x
    e_run = dataset["e3"].values[k0:k0 + n]
    return HeadingStepBound(float(t_step), n * ts, umax, float(np.sum(e_opt ** 2) * ts),
                            float(np.sum(e_run ** 2) * ts), e_opt)
