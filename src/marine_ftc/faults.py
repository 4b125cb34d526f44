"""Thruster faults (paper Eq. 13 and Table 1) as declarative records, compiled to flat tables.

Eq. 13: ``U = zeta * theta + chi * theta_s`` per thruster, with

=================  ===================  ====  =========================
mode               zeta                 chi   theta_s
=================  ===================  ====  =========================
normal             1                    0     --
loss_of_effect.    0 < zeta < 1         0     --
stuck              0                    1     bias (constant or sinusoidal)
interruption       0                    0     --
poor_contact       U(lo, hi), redrawn   0     --
                   every ``hold`` s
=================  ===================  ====  =========================

Each fault names a thruster (1-based, as in the paper), a start and an optional end time.
Faults are applied in order of start time: while a later fault is active it overrides the
earlier ones on the same thruster; when it ends the earlier one (if still active) shows again.
A fault takes effect from the plant step that contains its start time.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, model_validator

KIND_CODES = {"normal": 0, "loss_of_effectiveness": 1, "stuck": 2, "interruption": 3, "poor_contact": 4}
FAULT_KINDS = tuple(KIND_CODES)

_cfg = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class _FaultBase(BaseModel):
    model_config = _cfg
    thruster: int = Field(ge=1, description="thruster number, 1-based as in the paper")
    start: float = Field(default=0.0, ge=0.0, description="onset time, s")
    end: float | None = Field(default=None, description="end time, s (none: to the end of the run)")

    @model_validator(mode="after")
    def _end_after_start(self):
        if self.end is not None and self.end <= self.start:
            raise ValueError(f"end ({self.end}) must be after start ({self.start})")
        return self


class Normal(_FaultBase):
    """Healthy thruster (zeta = 1, chi = 0); useful to model a repair inside a window."""

    kind: Literal["normal"] = "normal"


class LossOfEffectiveness(_FaultBase):
    """'Invalid' fault of Table 1: a fixed fraction ``zeta`` of the command is delivered."""

    kind: Literal["loss_of_effectiveness"] = "loss_of_effectiveness"
    zeta: float = Field(gt=0.0, lt=1.0, description="remaining effectiveness, 0 < zeta < 1")


class Stuck(_FaultBase):
    """Stuck thruster: zeta = 0, chi = 1, theta_s(t) = bias + amplitude sin(omega t + phase)."""

    kind: Literal["stuck"] = "stuck"
    bias: float = Field(description="stuck thrust theta_s, N")
    amplitude: float = Field(default=0.0, description="time-varying part of theta_s, N")
    frequency: float = Field(default=0.0, ge=0.0, description="rad/s of the time-varying part")
    phase: float = Field(default=0.0, description="rad")


class Interruption(_FaultBase):
    """Thruster out of operation: zeta = chi = 0."""

    kind: Literal["interruption"] = "interruption"


class PoorContact(_FaultBase):
    """Intermittent contact: zeta ~ U(lo, hi), redrawn every ``hold`` seconds (seeded)."""

    kind: Literal["poor_contact"] = "poor_contact"
    lo: float = Field(default=0.0, ge=0.0, le=1.0)
    hi: float = Field(default=1.0, ge=0.0, le=1.0)
    hold: float = Field(default=1.0, gt=0.0, description="s between redraws of zeta")

    @model_validator(mode="after")
    def _range(self):
        if self.hi < self.lo:
            raise ValueError(f"hi ({self.hi}) must be >= lo ({self.lo})")
        return self


Fault = Annotated[
    Normal | LossOfEffectiveness | Stuck | Interruption | PoorContact, Field(discriminator="kind")
]


class FaultTables:
    """Flat arrays a numba kernel reads: one row per fault, in order of start time.

    ``ints[j] = [thruster (0-based), k_start, k_end (-1: none), kind, hold_steps, draw_offset,
    n_draws]``; ``reals[j] = [zeta, bias, amplitude, frequency, phase]``; ``draws`` holds the
    poor-contact effectiveness samples of every fault back to back.
    """

    def __init__(self, ints: np.ndarray, reals: np.ndarray, draws: np.ndarray):
        self.ints = ints
        self.reals = reals
        self.draws = draws


def _step_index(t: float, dt: float) -> int:
    # the plant step [k dt, (k+1) dt) that contains t; the epsilon absorbs 0.1/0.001 = 99.999...
    return math.floor(t / dt + 1e-9)


def compile_faults(faults, n_thrusters: int, dt: float, duration: float, rng: np.random.Generator):
    """Turn fault records into :class:`FaultTables` for a run of ``duration`` s at step ``dt``.

    Poor-contact draws come from ``rng`` (one stream for the schedule), so a seed fixes them.
    """
    order = sorted(range(len(faults)), key=lambda j: (faults[j].start, j))
    n = len(faults)
    ints = np.zeros((max(n, 1), 7), dtype=np.int64)
    reals = np.zeros((max(n, 1), 5), dtype=np.float64)
    draws_list = []
    offset = 0
    for row, j in enumerate(order):
        f = faults[j]
        if f.thruster > n_thrusters:
            raise ValueError(f"fault on thruster {f.thruster}, but the vehicle has {n_thrusters}")
        k0 = _step_index(f.start, dt)
        k1 = -1 if f.end is None else _step_index(f.end, dt)
        hold_steps, n_draws = 1, 0
        if f.kind == "poor_contact":
            hold_steps = max(1, round(f.hold / dt))
            stop = duration if f.end is None else min(f.end, duration)
            n_draws = max(1, math.ceil((stop - f.start) / (hold_steps * dt)) + 1)
            draws_list.append(rng.uniform(f.lo, f.hi, size=n_draws))
        ints[row] = [f.thruster - 1, k0, k1, KIND_CODES[f.kind], hold_steps, offset, n_draws]
        offset += n_draws
        zeta = getattr(f, "zeta", 1.0)
        reals[row] = [zeta, getattr(f, "bias", 0.0), getattr(f, "amplitude", 0.0),
                      getattr(f, "frequency", 0.0), getattr(f, "phase", 0.0)]
    draws = np.concatenate(draws_list) if draws_list else np.zeros(1)
    if n == 0:
        ints = np.zeros((0, 7), dtype=np.int64)
        reals = np.zeros((0, 5), dtype=np.float64)
    return FaultTables(ints, reals, draws)


@njit(cache=True)
def fault_state(
    k: int, dt: float, ints: np.ndarray, reals: np.ndarray, draws: np.ndarray,
    zeta: np.ndarray, chi: np.ndarray, theta_s: np.ndarray,
) -> None:
    """zeta, chi, theta_s of every thruster during plant step ``k`` (Table 1, Eq. 13)."""
    for i in range(zeta.shape[0]):
        zeta[i] = 1.0
        chi[i] = 0.0
        theta_s[i] = 0.0
    t = k * dt
    for j in range(ints.shape[0]):
        k0 = ints[j, 1]
        k1 = ints[j, 2]
        if k < k0 or (k1 >= 0 and k >= k1):
            continue
        i = ints[j, 0]
        kind = ints[j, 3]
        if kind == 0:
            zeta[i] = 1.0
            chi[i] = 0.0
            theta_s[i] = 0.0
        elif kind == 1:
            zeta[i] = reals[j, 0]
            chi[i] = 0.0
            theta_s[i] = 0.0
        elif kind == 2:
            zeta[i] = 0.0
            chi[i] = 1.0
            theta_s[i] = reals[j, 1] + reals[j, 2] * np.sin(reals[j, 3] * t + reals[j, 4])
        elif kind == 3:
            zeta[i] = 0.0
            chi[i] = 0.0
            theta_s[i] = 0.0
        else:
            idx = (k - k0) // ints[j, 4]
            n_draws = ints[j, 6]
            if idx >= n_draws:
                idx = n_draws - 1
            zeta[i] = draws[ints[j, 5] + idx]
            chi[i] = 0.0
            theta_s[i] = 0.0


@njit(cache=True)
def apply_faults(
    command: np.ndarray, zeta: np.ndarray, chi: np.ndarray, theta_s: np.ndarray, out: np.ndarray
) -> None:
    """U = zeta * theta + chi * theta_s (Eq. 13), element-wise."""
    for i in range(command.shape[0]):
        out[i] = zeta[i] * command[i] + chi[i] * theta_s[i]


def paper_faults(hold: float = 0.01):
    """The fault scenario of the paper's Section 5 (Figure 5).

    The paper does not say how often the poor-contact factor is redrawn; we redraw it every
    controller sample (``hold = 0.01`` s, a flickering contact), see docs/interpretation.md.
    """
    return [
        PoorContact(thruster=1, start=0.0, lo=0.0, hi=1.0, hold=hold),
        LossOfEffectiveness(thruster=2, start=2.0, zeta=0.5),
        Stuck(thruster=3, start=40.0, bias=50.0),
    ]
