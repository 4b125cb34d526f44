"""The physical lower bound on thrust: an oracle that knows the faults and the current exactly.

Along a scenario's reference, on the controller sample grid ``t_j = j * sample_time``:

1. **Inverse dynamics** (Eq. 1 / Eq. 14).  The vehicle sits exactly on the reference pose, its
   body velocities come from the reference pose derivatives
   (``u = c x' + s y'``, ``v = -s x' + c y'``, ``r = psi'`` with ``c, s`` of ``psi_d``), and so do
   its body accelerations (``u' = c x'' + s y'' + r v``, ``v' = -s x'' + c y'' - r u``,
   ``r' = psi''``), all from the analytic columns of the reference table -- never from
   differences of samples, so a velocity jump of the reference (a curvature or heading jump at
   the trapezoid's arc joins) adds no derivative spike.  The required generalized force is
   ``tau_req = M Y' + f(Y) - d(t)`` with the run's own disturbance tables and seed.
2. **Allocation** (Eq. 13 with the true fault state of the run, same tables and seeds): at each
   sample, the thrust that produces ``tau_req`` at least cost,
   ``min sum_i cost_i(U_i)  s.t.  G U = tau_req,  U_i in [chi_i theta_s_i - zeta_i theta_max_i,
   chi_i theta_s_i + zeta_i theta_max_i]`` (every ``U = zeta theta + chi theta_s`` with
   ``|theta_i| <= theta_max_i``).  Two readings, each optimised on its own:
   *applied* ``cost_i = |U_i|``; *command* ``cost_i = |theta_i| = |U_i - chi_i theta_s_i| /
   zeta_i`` (a dead thruster, ``zeta_i = 0``, is commanded 0).
   For a vehicle whose ``G`` has a one-dimensional null space (the paper's four thrusters),
   ``U = G^+ tau + z n`` and the cost is convex piecewise linear in ``z``: the exact minimum is
   at a breakpoint or an end of the feasible ``z`` interval (:func:`min_l1_on_line`).  Other
   vehicles, and the samples where no allocation reaches ``tau_req``, go to a batched linear
   program (scipy's HiGHS, :func:`min_l1_lp`).
3. **Infeasible samples** (no allocation produces ``tau_req``: the box is too small, or the
   working thrusters have rank < 3): the least-violation allocation, lexicographically
   ``min |tau_req - G U|_1`` (N and N m added as numbers) then least cost.

Two bounds (N s, totals and per thruster, both readings):

- **strict**: ``sum_j cost(U_j) * Ts``; the force an infeasible sample cannot produce is simply
  dropped, and the reference's velocity jumps are free velocity steps.
- **consistent**: what a vehicle starting from the scenario's initial state must pay on top:
  the impulse ``M (Y_ref(0) - Y(0))`` to reach the reference velocity, the impulse
  ``M dY`` of every velocity jump of the reference, and the impulse each infeasible interval
  left unpaid (``int (tau_req - G U) dt``), each delivered at the cheapest sample of the next
  feasible stretch as ``min sum_i cost_i |w_i|`` s.t. ``G w = J`` (no box: an impulse can be
  spread over time).  Simplifications, all of which keep it below what a real vehicle pays:
  the extra impulses are costed as separate pulses (never cancelled against the force the
  reference needs at that moment); a position error left behind costs nothing (it can be
  removed arbitrarily slowly); the drag and Coriolis change while off the reference is ignored;
  linear impulses are carried between frames as world-frame vectors.

Neither bound says what a tracking controller *must* spend (one that tracks worse can spend
less); they are what exact tracking costs, which is the yardstick for a controller that tracks.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from marine_ftc.disturbance import disturbance_at
from marine_ftc.faults import fault_state
from marine_ftc.vehicle import hydrodynamic_forces_vec

#: relative tolerance on force (N) below which a residual counts as produced
FORCE_TOL = 1e-6
#: velocity change per sample (m/s, rad/s) beyond the integrated acceleration that counts as a jump
JUMP_TOL = 1e-4


@dataclass(frozen=True)
class Impulse:
    """An impulse the consistent bound pays on top of the strict one."""

    kind: str  # "initial", "jump" or "deficit"
    time: float  # s, when the need arises (for a deficit: the end of its infeasible interval)
    impulse: np.ndarray  # (3,) N s, N s, N m s, body frame at time ``time``
    cost_applied: float  # N s
    cost_command: float  # N s
    paid_at_applied: float  # s, the sample whose fault state was cheapest (nan: not payable)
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
    residual_applied: np.ndarray  # (N, 3) tau_req - G U of the applied-optimal allocation
    residual_command: np.ndarray  # (N, 3)
    zeta: np.ndarray
    chi: np.ndarray
    theta_s: np.ndarray
    disturbance: np.ndarray  # (N, 3)
    body_velocity: np.ndarray  # (N, 3) reference u, v, r
    solver: str = "1d"
    wall_time_s: float = 0.0
    extra: dict = field(default_factory=dict)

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


def min_l1_on_line(Up, nvec, lo, hi, w, o, tol: float = 1e-9):
    """Exact ``min_z sum_i w_i |Up_i + z n_i - o_i|`` s.t. ``lo <= Up + z n <= hi``, batched.

    ``Up, lo, hi, w, o``: (B, n) (``lo``/``hi`` may be infinite); ``nvec``: (n,).  The cost is
    convex and piecewise linear in ``z``, so its minimum over the interval is at a breakpoint
    ``(o_i - Up_i) / n_i`` clipped into the interval, or at an end.
    Returns ``(U (B, n), cost (B,), feasible (B,))``; infeasible rows have cost ``inf``.
    """
    Up = np.asarray(Up, float)
    B, n = Up.shape
    nz = np.abs(nvec) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (lo - Up) / np.where(nz, nvec, 1.0)
        b = (hi - Up) / np.where(nz, nvec, 1.0)
        zl = np.where(nvec > 0, a, b)
        zh = np.where(nvec > 0, b, a)
        bp = (o - Up) / np.where(nz, nvec, 1.0)
    # a component the line does not move must already be inside its box
    scale = 1.0 + np.abs(Up)
    fixed_ok = np.all(~nz | ((Up >= lo - tol * scale) & (Up <= hi + tol * scale)), axis=1)
    zl = np.where(nz, zl, -np.inf)
    zh = np.where(nz, zh, np.inf)
    zlo = zl.max(axis=1)
    zhi = zh.min(axis=1)
    ztol = tol * (1.0 + np.abs(Up).max(axis=1)) / np.abs(nvec).max()
    feasible = fixed_ok & (zlo <= zhi + ztol)
    top = np.maximum(zlo, zhi)
    bp = np.where(nz, bp, np.nan)
    cand = np.concatenate([bp, zlo[:, None], zhi[:, None]], axis=1)
    # non-finite candidates (unbounded ends, unused breakpoints) fall back to a finite one
    ref = np.where(np.isfinite(zlo), zlo, np.where(np.isfinite(zhi), zhi, 0.0))
    cand = np.where(np.isfinite(cand), cand, ref[:, None])
    cand = np.clip(cand, zlo[:, None], top[:, None])
    cand = np.where(np.isfinite(cand), cand, ref[:, None])
    U = Up[:, None, :] + cand[:, :, None] * nvec[None, None, :]
    cost = np.sum(w[:, None, :] * np.abs(U - o[:, None, :]), axis=2)
    k = np.argmin(cost, axis=1)
    rows = np.arange(B)
    U = U[rows, k]
    c = cost[rows, k]
    c = np.where(feasible, c, np.inf)
    return U, c, feasible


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
    bounds = np.stack([lb.ravel(), ub.ravel()], axis=1)
    bounds = [(lo_, None if not math.isfinite(hi_) else hi_) if math.isfinite(lo_)
              else (None, None if not math.isfinite(hi_) else hi_) for lo_, hi_ in bounds]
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
    _, r1, _ = _lp_blocks(G, tau, lo, hi, w, o)
    rstar = np.abs(r1).sum(axis=1)
    rmax = rstar + FORCE_TOL * (1.0 + np.abs(tau).sum(axis=1))
    U, r2, _ = _lp_blocks(G, tau, lo, hi, w, o, rmax=rmax)
    cost = np.sum(w * np.abs(U - o), axis=1)
    return U, cost, r2


def allocate(G, tau, lo, hi, w, o, method: str = "auto"):
    """Min-cost allocation for each row of ``tau``, least violation where none is exact.

    ``method``: ``"auto"`` (exact 1-D null-space solver when ``G`` has a 1-D null space, LP for
    the infeasible rows and otherwise), ``"lp"`` (LP for every row).
    Returns ``(U, cost, residual, feasible)``.
    """
    G = np.asarray(G, float)
    tau = np.atleast_2d(np.asarray(tau, float))
    B = tau.shape[0]
    N = null_space(G)
    if method == "auto" and N.shape[1] == 1:
        nvec = N[:, 0]
        Up = tau @ np.linalg.pinv(G).T
        U, cost, feas = min_l1_on_line(Up, nvec, lo, hi, w, o)
        residual = np.zeros_like(tau)
        bad = np.flatnonzero(~feas)
        if bad.size:
            Ub, cb, rb = min_l1_lp(G, tau[bad], lo[bad], hi[bad], w[bad], o[bad])
            U[bad], cost[bad], residual[bad] = Ub, cb, rb
        return U, cost, residual, feas
    U, cost, residual = min_l1_lp(G, tau, lo, hi, w, o)
    feas = np.abs(residual).sum(axis=1) <= FORCE_TOL * (1.0 + np.abs(tau).sum(axis=1)) * 10
    return U, cost, residual, feas


# ----------------------------------------------------------------------------- inputs

@njit(cache=True)
def _sample_faults_and_current(n_ticks, n_sub, dt, f_ints, f_reals, f_draws, d_coef, d_noise,
                               d_hold, d_on, zeta, chi, ths, dist):
    """zeta, chi, theta_s and d at the first plant step of every control sample (as the run)."""
    for j in range(n_ticks):
        k = j * n_sub
        fault_state(k, dt, f_ints, f_reals, f_draws, zeta[j], chi[j], ths[j])
        disturbance_at(k * dt, k, d_coef, d_noise, d_hold, d_on, dist[j])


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

def lower_bound(scenario, *, method: str = "auto") -> LowerBound:
    """Strict and consistent thrust lower bounds of a :class:`~marine_ftc.scenario.Scenario`.

    Uses the fault tables, disturbance tables and seeds that a run of ``scenario`` uses
    (:func:`~marine_ftc.scenario.compile_scenario`).  ``method``: ``"auto"`` or ``"lp"``
    (see :func:`allocate`).
    """
    from marine_ftc.scenario import compile_scenario

    t_start = _time.perf_counter()
    inp = compile_scenario(scenario)
    N = inp.n_ticks
    ts = inp.n_sub * inp.dt
    G = inp.G
    n = G.shape[1]
    tmax = inp.theta_max
    plant = inp.plant
    zeta = np.ones((N, n))
    chi = np.zeros((N, n))
    ths = np.zeros((N, n))
    dist = np.zeros((N, 3))
    f, d = inp.faults, inp.dist
    _sample_faults_and_current(N, inp.n_sub, inp.dt, f.ints, f.reals, f.draws, d.coef, d.noise,
                               d.hold_steps, d.enabled, zeta, chi, ths, dist)
    ref = inp.ref_tab
    Y, dY = reference_body_motion(ref)
    tau = plant[:3] * dY + hydrodynamic_forces_vec(Y[:, 0], Y[:, 1], Y[:, 2], plant) - dist

    # the allocation box in U-space and the two cost readings
    offset = chi * ths
    lo = offset - zeta * tmax
    hi = offset + zeta * tmax
    alive = zeta > 0
    w_app, o_app = np.ones((N, n)), np.zeros((N, n))
    w_cmd = np.where(alive, 1.0 / np.where(alive, zeta, 1.0), 0.0)
    o_cmd = offset
    U_a, _, res_a, feas_a = allocate(G, tau, lo, hi, w_app, o_app, method)
    U_c, _, res_c, feas_c = allocate(G, tau, lo, hi, w_cmd, o_cmd, method)
    feasible = feas_a & feas_c
    theta_c = np.where(alive, (U_c - offset) / np.where(alive, zeta, 1.0), 0.0)

    strict_app_pt = np.abs(U_a).sum(axis=0) * ts
    strict_cmd_pt = np.abs(theta_c).sum(axis=0) * ts
    runs = _runs(~feasible)
    intervals = [(float(a * ts), float(b * ts)) for a, b in runs]

    # impulses of the consistent bound
    events = []  # (kind, index where the need arises, J body-frame at that index)
    Y0 = np.asarray(inp.x0, float)
    v0w = _rot_to_world(Y0[2], np.array([Y0[3], Y0[4], Y0[5]]))
    vrw = np.array([ref[0, 3], ref[0, 4], ref[0, 5]])
    J0 = plant[:3] * _rot_to_body(ref[0, 2], vrw - v0w)
    events.append(("initial", 0, J0))
    Vw = ref[:, 3:6]
    Aw = ref[:, 6:9]
    jump = Vw[1:] - Vw[:-1] - 0.5 * (Aw[1:] + Aw[:-1]) * ts
    for j in np.flatnonzero(np.abs(jump).max(axis=1) > JUMP_TOL):
        events.append(("jump", int(j + 1), plant[:3] * _rot_to_body(ref[j + 1, 2], jump[j])))
    psi = ref[:, 2]
    for kind_res, res in (("a", res_a), ("c", res_c)):
        for a, b in runs:
            c_, s_ = np.cos(psi[a:b]), np.sin(psi[a:b])
            r = res[a:b]
            Jw = np.array([np.sum(c_ * r[:, 0] - s_ * r[:, 1]), np.sum(s_ * r[:, 0] + c_ * r[:, 1]),
                           np.sum(r[:, 2])]) * ts
            events.append(("deficit_" + kind_res, int(b), _rot_to_body(psi[min(b, N - 1)], Jw)
                           if b < N else Jw))

    # each impulse: cheapest sample of the feasible stretch at or after it
    starts = np.array([a for a, _ in runs] + [N])
    impulses = []
    cons_app_pt = strict_app_pt.copy()
    cons_cmd_pt = strict_cmd_pt.copy()
    inf = np.full((1, n), np.inf)
    for kind, j, J in events:
        if j >= N:
            continue
        k0 = j
        while k0 < N and not feasible[k0]:
            k0 += 1
        if k0 >= N:
            continue
        k1 = int(starts[starts > k0].min())
        idx = np.arange(k0, k1)
        Jw = _rot_to_world(psi[j], J)
        Jb = np.stack([_rot_to_body(psi[k], Jw) for k in idx]) if kind != "initial" or True \
            else None
        lo_i = np.where(alive[idx], -inf, 0.0)
        hi_i = np.where(alive[idx], inf, 0.0)
        zeros = np.zeros((idx.size, n))
        readings = {}
        for name, wts in (("applied", np.where(alive[idx], 1.0, 0.0)), ("command", w_cmd[idx])):
            if kind.startswith("deficit_") and kind[-1] != name[0]:
                continue
            Wi, ci, _, fi = _impulse_cost(G, Jb, lo_i, hi_i, wts, zeros, method)
            if not np.any(fi):
                readings[name] = (0.0, math.nan, np.zeros(n), 1.0)
                continue
            best = int(np.argmin(np.where(fi, ci, np.inf)))
            zrow = zeta[idx[best]]
            per = np.abs(Wi[best]) if name == "applied" else \
                np.where(zrow > 0, np.abs(Wi[best]) / np.where(zrow > 0, zrow, 1.0), 0.0)
            readings[name] = (float(ci[best]), float(idx[best] * ts), per, 1.0)
        base_kind = "deficit" if kind.startswith("deficit") else kind
        ca = readings.get("applied", (0.0, math.nan, np.zeros(n), 0.0))
        cc = readings.get("command", (0.0, math.nan, np.zeros(n), 0.0))
        cons_app_pt += ca[2]
        cons_cmd_pt += cc[2]
        impulses.append(Impulse(base_kind, float(j * ts), J, ca[0], cc[0], ca[1], cc[1]))

    lb = LowerBound(
        scenario_name=getattr(scenario, "name", ""), sample_time=ts,
        strict_applied=float(strict_app_pt.sum()), strict_command=float(strict_cmd_pt.sum()),
        consistent_applied=float(cons_app_pt.sum()), consistent_command=float(cons_cmd_pt.sum()),
        strict_applied_per_thruster=strict_app_pt, strict_command_per_thruster=strict_cmd_pt,
        consistent_applied_per_thruster=cons_app_pt, consistent_command_per_thruster=cons_cmd_pt,
        infeasible_intervals=intervals, impulses=impulses,
        time=np.arange(N) * ts, tau_required=tau, feasible=feasible, thrust_applied=U_a,
        thrust_command=theta_c, residual_applied=res_a, residual_command=res_c, zeta=zeta,
        chi=chi, theta_s=ths, disturbance=dist, body_velocity=Y,
        solver="1d" if (method == "auto" and null_space(G).shape[1] == 1) else "lp",
    )
    lb.wall_time_s = _time.perf_counter() - t_start
    return lb


def _impulse_cost(G, J, lo, hi, w, o, method):
    """Cost of delivering impulses ``J`` (B, 3) with unbounded (alive) or pinned (dead) thrusters."""
    N = null_space(G)
    if method == "auto" and N.shape[1] == 1:
        Up = J @ np.linalg.pinv(G).T
        U, c, feas = min_l1_on_line(Up, N[:, 0], lo, hi, w, o)
        return U, c, None, feas
    big = 1e9 * (1.0 + np.abs(J).sum(axis=1, keepdims=True))
    U, c, r = min_l1_lp(G, J, np.where(np.isfinite(lo), lo, -big), np.where(np.isfinite(hi), hi, big),
                        w, o)
    feas = np.abs(r).sum(axis=1) <= FORCE_TOL * (1.0 + np.abs(J).sum(axis=1)) * 10
    return U, c, r, feas
