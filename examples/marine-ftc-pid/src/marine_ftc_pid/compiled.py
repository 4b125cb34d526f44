"""The PID of :mod:`marine_ftc_pid.pid` (pseudo-inverse allocation) as a numba kernel.

marine-ftc's compiled loop dispatches on its built-in controllers' KIND constants, so an
outside kernel cannot join it; a :class:`~marine_ftc.controllers.base.KernelController` runs
in the Python loop, which calls :func:`pid_step` once per tick straight into its buffers.

The flat arrays (this package's own layout, offsets below):

- ``p``: kp (3), ki (3), kd (3), integral_limit, model_compensation (0/1), sample_time,
  plant (9, ``PLANT_FIELDS`` order), n, theta_max (n), G^+ (n x 3, row-major);
- ``s``: the integral of the pose error (3).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from marine_ftc.controllers.base import KernelController
from marine_ftc_pid.gains import PIDGains

KP, KI, KD, ILIM, MODEL, TS, PLANT, N, THETA_MAX = 0, 3, 6, 9, 10, 11, 12, 21, 22
DIAGNOSTICS = ("int_ex", "int_ey", "int_epsi")


@njit(cache=True)
def pid_step(p, s, t, x, ref, cmd, diag) -> int:
    """One sample: the PID force (body frame, with the nominal model), G^+ and the limits."""
    psi, u, v, r = x[2], x[3], x[4], x[5]
    c, sn = math.cos(psi), math.sin(psi)
    e = np.empty(3)
    e[0] = ref[0] - x[0]
    e[1] = ref[1] - x[1]
    d = ref[2] - psi
    e[2] = d - 2.0 * math.pi * round(d / (2.0 * math.pi))  # as math.remainder
    de = np.empty(3)
    de[0] = ref[3] - (u * c - v * sn)
    de[1] = ref[4] - (u * sn + v * c)
    de[2] = ref[5] - r
    acc = np.empty(3)
    lim = p[ILIM]
    model = p[MODEL] != 0.0
    for a in range(3):
        s[a] = min(max(s[a] + e[a] * p[TS], -lim), lim)
        acc[a] = p[KP + a] * e[a] + p[KI + a] * s[a] + p[KD + a] * de[a]
        if model:
            acc[a] += ref[6 + a]
        diag[a] = s[a]
    bu = c * acc[0] + sn * acc[1] + r * v
    bv = -sn * acc[0] + c * acc[1] - r * u
    q = PLANT
    tau0 = p[q] * bu
    tau1 = p[q + 1] * bv
    tau2 = p[q + 2] * acc[2]
    if model:
        tau0 += -p[q + 1] * v * r - (p[q + 3] + p[q + 4] * abs(u)) * u
        tau1 += p[q] * u * r - (p[q + 5] + p[q + 6] * abs(v)) * v
        tau2 += (p[q + 1] - p[q]) * u * v - (p[q + 7] + p[q + 8] * abs(r)) * r
    n = int(p[N])
    g = THETA_MAX + n
    for i in range(n):
        th = p[g + 3 * i] * tau0 + p[g + 3 * i + 1] * tau1 + p[g + 3 * i + 2] * tau2
        tm = p[THETA_MAX + i]
        cmd[i] = min(max(th, -tm), tm)
    return 0


class PIDNumba(KernelController):
    """PID + nominal model + pseudo-inverse allocation, as a numba kernel (KernelController)"""

    kernel = staticmethod(pid_step)


def pack(gains: PIDGains, ctx) -> np.ndarray:
    """The parameter array of :func:`pid_step`."""
    G = np.asarray(ctx.G, dtype=float)
    n = G.shape[1]
    tm = np.asarray(ctx.theta_max, dtype=float) * np.ones(n)
    return np.concatenate([gains.kp, gains.ki, gains.kd,
                           [gains.integral_limit, float(gains.model_compensation), ctx.sample_time],
                           np.asarray(ctx.plant, dtype=float), [float(n)], tm,
                           np.linalg.pinv(G).ravel()])


def build(params: PIDGains, ctx, variant: str = "default") -> PIDNumba:
    """PID + nominal model + pseudo-inverse allocation, as a numba kernel (KernelController)"""
    return PIDNumba("pid-numba", pack(params, ctx), np.zeros(3), ctx.G.shape[1], DIAGNOSTICS)


build.params_model = PIDGains
