"""Baseline controller: backstepping on the kinematic laws plus pseudo-inverse allocation.

Not from the paper; it exists so that the whole chain runs and as a plain reference point::

    tau = M (dY_d/dt - K_v Y_e - K_i int Y_e dt) - u_p + f_hat(Y)   (f_hat: nominal model)
    U   = sat(G^+ tau)

The integral of the velocity error (clamped to ``integral_limit`` m/s * s per axis, and frozen
while any thruster saturates: conditional-integration anti-windup) absorbs constant
disturbances and the mean effect of faults.

With ``V = V_kin + 1/2 Y_e^T M Y_e`` and no faults or disturbance this gives
``dV/dt = -k1 e1^2 - k3 e2^2 - k5 e3^2 - Y_e^T M K_v Y_e``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from marine_ftc.config.controllers import BaselineConfig
from marine_ftc.controllers.base import CompiledController
from marine_ftc.controllers.common import ControlContext, gpinv, header_size, pack_header
from marine_ftc.controllers.kinematic import KIN_SIZE, kinematic_step
from marine_ftc.vehicle import hydrodynamic_forces

KIND = 0
DIAGNOSTICS = ("tau_u", "tau_v", "tau_r", "u_d", "v_d", "r_d")


class BaselineController(CompiledController):
    kind = KIND

    def __init__(self, cfg: BaselineConfig, ctx: ControlContext):
        p = np.concatenate(
            [pack_header(ctx), np.asarray(cfg.velocity_gain, float),
             [1.0 if cfg.model_compensation else 0.0], np.asarray(cfg.integral_gain, float),
             [cfg.integral_limit, 1.0 if cfg.freeze_when_saturated else 0.0]])
        # state: previous velocity (3), initialised flag, integral of Y_e (3), saturated flag
        super().__init__("baseline", p, np.zeros(8), ctx.n_thrusters, DIAGNOSTICS, cfg)


@njit(cache=True)
def baseline_step(p, s, t, x, ref, cmd, diag):
    n = int(p[0])
    ts = p[1]
    H = header_size(n)
    plant = p[6:15]
    acc = np.zeros(3)
    kin = np.zeros(KIN_SIZE)
    kinematic_step(p, s, x, ref, acc, kin)
    f = np.zeros(3)
    if p[H + 3] > 0.0:
        hydrodynamic_forces(x[3], x[4], x[5], plant, f)
    tau = np.zeros(3)
    lim_i = p[H + 7]
    for a in range(3):
        if s[7] == 0.0:  # conditional integration: hold the integral while saturated
            z = s[4 + a] + kin[12 + a] * ts
            s[4 + a] = min(max(z, -lim_i), lim_i)
        tau[a] = plant[a] * (kin[6 + a] - p[H + a] * kin[12 + a] - p[H + 4 + a] * s[4 + a]) \
            - kin[9 + a] + f[a]
    s[7] = 0.0
    for i in range(n):
        c = gpinv(p, n, i, 0) * tau[0] + gpinv(p, n, i, 1) * tau[1] + gpinv(p, n, i, 2) * tau[2]
        lim = p[15 + i]
        if abs(c) >= lim and p[H + 8] > 0.0:
            s[7] = 1.0
        cmd[i] = min(max(c, -lim), lim)
    for a in range(3):
        diag[a] = tau[a]
        diag[3 + a] = kin[3 + a]


def build(cfg: BaselineConfig, ctx: ControlContext, variant: str | None = None) -> BaselineController:
    """The baseline from ``[controller.baseline]`` (one variant; checked by the config layer)."""
    return BaselineController(cfg, ctx)
