"""Effectiveness identification of PEFC-FA (recursive least squares).

Identification (recursive least squares with exponential forgetting). Over the sample
``[t_{k-1}, t_k)`` the held commands ``u`` act on the vehicle, so per axis ``a``::

    y_a = m_a (Y_a(t_k) - Y_a(t_{k-1})) / Ts + f_a(Y(t_{k-1}))
        = sum_i G[a, i] u_i zeta_i + c_a * c_scale

with the nominal hydrodynamics ``f``. The unknowns are the effectiveness of each thruster and a
slowly varying bias ``c`` that carries the current, the stuck thrust and model error: a stuck
bias cannot be told from a constant current through the force balance (``G b`` is a constant
vector), so it stays in ``c`` (and in the observer), and a stuck or dead thruster shows as its
``zeta`` falling to zero. After each update ``zeta`` is projected onto [0, 1] and the
covariance is bounded (forgetting without excitation would blow it up).

The fault-aware allocation lives in :mod:`marine_ftc.controllers.allocation` (with the lower
bound's allocator, see ``docs/pefc_fa.md`` and ``docs/lower_bound.md``).  Importing
``det3``, ``solve_min_l1``, ``allocate_fault_aware`` and the private helpers from this module
is a **deprecated import path**, kept for one release: import them from
:mod:`marine_ftc.controllers.allocation`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# deprecated import path (one release): the allocators moved to controllers/allocation.py
from marine_ftc.controllers.allocation import (  # noqa: F401
    _in_box,
    _least_squares_few,
    _solve_square,
    allocate_fault_aware,
    det3,
    solve_min_l1,
)

__all__ = ["allocate_fault_aware", "det3", "rls_update", "solve_min_l1"]


@njit(cache=True)
def rls_update(theta: np.ndarray, P: np.ndarray, Phi: np.ndarray, y: np.ndarray, lam: float,
               p_max: float) -> None:
    """Sequential scalar RLS over the rows of ``Phi`` (rows x m), forgetting ``lam`` per call."""
    m = theta.shape[0]
    Pphi = np.empty(m)
    for r in range(Phi.shape[0]):
        denom = lam
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += P[i, j] * Phi[r, j]
            Pphi[i] = acc
            denom += Phi[r, i] * acc
        err = y[r]
        for i in range(m):
            err -= Phi[r, i] * theta[i]
        for i in range(m):
            theta[i] += Pphi[i] / denom * err
        for i in range(m):
            for j in range(m):
                P[i, j] -= Pphi[i] * Pphi[j] / denom
    for i in range(m):
        for j in range(m):
            P[i, j] /= lam
    for i in range(m):  # bound the covariance (no excitation + forgetting = wind-up)
        if P[i, i] > p_max:
            s = np.sqrt(p_max / P[i, i])
            for j in range(m):
                P[i, j] *= s
                P[j, i] *= s
