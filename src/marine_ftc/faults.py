"""Thruster faults (paper Eq. 13 and Table 1): fault records compiled to flat tables, and the
kernels that evaluate the fault state and apply it.  The records themselves (one per mode) are
config, :mod:`marine_ftc.config.faults`.

Faults are applied in order of start time: while a later fault is active it overrides the
earlier ones on the same thruster; when it ends the earlier one (if still active) shows again.
A fault takes effect from the plant step that contains its start time.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from marine_ftc.config.faults import (
    FAULT_KINDS,
    Fault,
    Interruption,
    LossOfEffectiveness,
    Normal,
    PoorContact,
    Stuck,
    paper_faults,
)

#: kernel code of each Table 1 mode (the order of FAULT_KINDS)
KIND_CODES = {kind: code for code, kind in enumerate(FAULT_KINDS)}
NORMAL, LOSS_OF_EFFECTIVENESS, STUCK, INTERRUPTION, POOR_CONTACT = range(5)

__all__ = ["FAULT_KINDS", "KIND_CODES", "Fault", "FaultTables", "Interruption", "LossOfEffectiveness",
           "Normal", "PoorContact", "Stuck", "apply_faults", "compile_faults", "fault_state",
           "fault_states_on_grid",
           "paper_faults"]


# columns of FaultTables.ints and FaultTables.reals
I_THRUSTER, I_START, I_END, I_KIND, I_HOLD, I_DRAW_OFFSET, I_N_DRAWS = range(7)
R_ZETA, R_BIAS, R_AMPLITUDE, R_FREQUENCY, R_PHASE = range(5)
N_INTS, N_REALS = 7, 5


class FaultTables(NamedTuple):
    """Flat arrays the fault kernels read (a numba-friendly bundle): one row per fault, in
    order of start time.

    ``ints[j]``: columns ``I_THRUSTER`` (0-based), ``I_START`` and ``I_END`` (plant steps;
    -1: no end), ``I_KIND`` (a :data:`KIND_CODES` value), ``I_HOLD`` (plant steps per
    poor-contact draw), ``I_DRAW_OFFSET``, ``I_N_DRAWS``; ``reals[j]``: ``R_ZETA``,
    ``R_BIAS``, ``R_AMPLITUDE``, ``R_FREQUENCY``, ``R_PHASE``; ``draws`` holds the poor-contact effectiveness
    samples of every fault back to back.
    """

    ints: np.ndarray
    reals: np.ndarray
    draws: np.ndarray


def _step_index(t: float, dt: float) -> int:
    # the plant step [k dt, (k+1) dt) that contains t; the epsilon absorbs 0.1/0.001 = 99.999...
    return math.floor(t / dt + 1e-9)


def compile_faults(faults, n_thrusters: int, dt: float, duration: float, rng: np.random.Generator):
    """Turn fault records into :class:`FaultTables` for a run of ``duration`` s at step ``dt``.

    Poor-contact draws come from ``rng`` (one stream for the schedule), so a seed fixes them.
    """
    order = sorted(range(len(faults)), key=lambda j: (faults[j].start, j))
    n = len(faults)
    ints = np.zeros((max(n, 1), N_INTS), dtype=np.int64)
    reals = np.zeros((max(n, 1), N_REALS), dtype=np.float64)
    draws_list = []
    offset = 0
    for row, j in enumerate(order):
        f = faults[j]
        if f.thruster > n_thrusters:
            raise ValueError(f"fault on thruster {f.thruster}, but the vehicle has {n_thrusters}")
        k0 = _step_index(f.start, dt)
        k_end = -1 if f.end is None else _step_index(f.end, dt)
        hold_steps, n_draws = 1, 0
        if f.kind == "poor_contact":
            hold_steps = max(1, round(f.hold / dt))
            stop = duration if f.end is None else min(f.end, duration)
            n_draws = max(1, math.ceil((stop - f.start) / (hold_steps * dt)) + 1)
            draws_list.append(rng.uniform(f.lo, f.hi, size=n_draws))
        r = ints[row]
        r[I_THRUSTER], r[I_START], r[I_END], r[I_KIND] = f.thruster - 1, k0, k_end, KIND_CODES[f.kind]
        r[I_HOLD], r[I_DRAW_OFFSET], r[I_N_DRAWS] = hold_steps, offset, n_draws
        offset += n_draws
        q = reals[row]
        q[R_ZETA] = getattr(f, "zeta", 1.0)
        q[R_BIAS], q[R_AMPLITUDE] = getattr(f, "bias", 0.0), getattr(f, "amplitude", 0.0)
        q[R_FREQUENCY], q[R_PHASE] = getattr(f, "frequency", 0.0), getattr(f, "phase", 0.0)
    draws = np.concatenate(draws_list) if draws_list else np.zeros(1)
    if n == 0:
        ints = np.zeros((0, N_INTS), dtype=np.int64)
        reals = np.zeros((0, N_REALS), dtype=np.float64)
    return FaultTables(ints, reals, draws)


@njit(cache=True)
def fault_state(k: int, dt: float, faults: FaultTables, zeta: np.ndarray, chi: np.ndarray,
                theta_s: np.ndarray) -> None:
    """zeta, chi, theta_s of every thruster during plant step ``k`` (Table 1, Eq. 13)."""
    ints, reals, draws = faults.ints, faults.reals, faults.draws
    for i in range(zeta.shape[0]):
        zeta[i] = 1.0
        chi[i] = 0.0
        theta_s[i] = 0.0
    t = k * dt
    for j in range(ints.shape[0]):
        k0 = ints[j, I_START]
        k_end = ints[j, I_END]
        if k < k0 or (k_end >= 0 and k >= k_end):
            continue
        i = ints[j, I_THRUSTER]
        kind = ints[j, I_KIND]
        if kind == NORMAL:
            zeta[i] = 1.0
            chi[i] = 0.0
            theta_s[i] = 0.0
        elif kind == LOSS_OF_EFFECTIVENESS:
            zeta[i] = reals[j, R_ZETA]
            chi[i] = 0.0
            theta_s[i] = 0.0
        elif kind == STUCK:
            zeta[i] = 0.0
            chi[i] = 1.0
            theta_s[i] = reals[j, R_BIAS] + reals[j, R_AMPLITUDE] * np.sin(
                reals[j, R_FREQUENCY] * t + reals[j, R_PHASE])
        elif kind == INTERRUPTION:
            zeta[i] = 0.0
            chi[i] = 0.0
            theta_s[i] = 0.0
        else:  # POOR_CONTACT
            idx = (k - k0) // ints[j, I_HOLD]
            n_draws = ints[j, I_N_DRAWS]
            if idx >= n_draws:
                idx = n_draws - 1
            zeta[i] = draws[ints[j, I_DRAW_OFFSET] + idx]
            chi[i] = 0.0
            theta_s[i] = 0.0


@njit(cache=True)
def apply_faults(
    command: np.ndarray, zeta: np.ndarray, chi: np.ndarray, theta_s: np.ndarray, out: np.ndarray
) -> None:
    """U = zeta * theta + chi * theta_s (Eq. 13), element-wise."""
    for i in range(command.shape[0]):
        out[i] = zeta[i] * command[i] + chi[i] * theta_s[i]


@njit(cache=True)
def fault_states_on_grid(n_ticks: int, n_sub: int, dt: float, faults: FaultTables,
                         zeta: np.ndarray, chi: np.ndarray, theta_s: np.ndarray) -> None:
    """zeta, chi, theta_s (rows of ``(n_ticks, n)`` arrays) at the first plant step of every
    control sample ``j`` (plant step ``j * n_sub``), as the run sees them."""
    for j in range(n_ticks):
        fault_state(j * n_sub, dt, faults, zeta[j], chi[j], theta_s[j])
