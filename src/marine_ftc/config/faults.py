"""Thruster faults (paper Eq. 13 and Table 1) as declarative records (the kernels that apply
them are in :mod:`marine_ftc.faults`).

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

from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from marine_ftc.config.base import FROZEN as _cfg

#: the modes of Table 1, in the order of their kernel codes (:mod:`marine_ftc.faults`)
FAULT_KINDS = ("normal", "loss_of_effectiveness", "stuck", "interruption", "poor_contact")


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
