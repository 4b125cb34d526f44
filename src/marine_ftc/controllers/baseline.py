"""Baseline controller: backstepping on the kinematic laws plus pseudo-inverse allocation.

Not from the paper; it exists so that the whole chain runs and as a plain reference point::

    tau = M (dY_d/dt - K_v Y_e - K_i int Y_e dt) - u_p + f_hat(Y)   (f_hat: nominal model)
    U   = sat(G^+ tau)

The integral of the velocity error (clamped to ``integral_limit`` m/s * s per axis, and frozen
while any thruster saturates: conditional-integration anti-windup) absorbs constant
disturbances and the mean effect of faults.

With ``V = V_kin + 1/2 Y_e^T M Y_e`` and no faults or disturbance this gives
``dV/dt = -k1 e1^2 - k3 e2^2 - k5 e3^2 - Y_e^T M K_v Y_e``.

Fields: :data:`.layout.BASELINE_PARAMS`, :data:`.layout.BASELINE_STATE`,
:data:`.layout.BASELINE_DIAG`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from marine_ftc.config.controllers import BaselineConfig
from marine_ftc.controllers.base import CompiledController
from marine_ftc.controllers.common import ControlContext, controller_dims, pack_controller
from marine_ftc.controllers.kinematic import KIN_SIZE, Kin, kinematic_step
from marine_ftc.controllers.layout import (
    BASELINE_DIAG,
    BASELINE_PARAMS,
    BASELINE_STATE,
    HP,
    STATUS_BAD_LAYOUT,
    STATUS_OK,
    flag,
    packed_for,
    put_all,
    value,
    view,
)
from marine_ftc.vehicle import hydrodynamic_forces

KIND = 0
LAYOUTS = (BASELINE_PARAMS, BASELINE_STATE, BASELINE_DIAG)
DIAGNOSTICS = BASELINE_DIAG.names({})
P = BASELINE_PARAMS.Index
S = BASELINE_STATE.Index
D = BASELINE_DIAG.Index
_P_SIGNATURE = BASELINE_PARAMS.signature
_S_SIGNATURE = BASELINE_STATE.signature


class BaselineController(CompiledController):
    kind = KIND

    def __init__(self, cfg: BaselineConfig, ctx: ControlContext):
        params = {"velocity_gain": cfg.velocity_gain,
                  "model_compensation": 1.0 if cfg.model_compensation else 0.0,
                  "integral_gain": cfg.integral_gain, "integral_limit": cfg.integral_limit,
                  "freeze_when_saturated": 1.0 if cfg.freeze_when_saturated else 0.0}
        p, s0, names = pack_controller(ctx, LAYOUTS, controller_dims(ctx, BASELINE_DIAG), params, {})
        super().__init__("baseline", p, s0, ctx.n_thrusters, names, cfg)


@njit(cache=True)
def baseline_step(p, s, t, x, ref, cmd, diag):
    """One baseline sample: fill ``cmd`` (n, saturated) and ``diag``; update ``s``."""
    if not packed_for(p, s, _P_SIGNATURE, _S_SIGNATURE):
        return STATUS_BAD_LAYOUT
    n = int(value(p, HP.n))
    ts = value(p, HP.sample_time)
    plant = view(p, HP.plant)
    theta_max = view(p, HP.theta_max)
    g_pinv = view(p, HP.g_pinv)
    kv = view(p, P.velocity_gain)
    ki = view(p, P.integral_gain)
    integral = view(s, S.integral)
    saturated = view(s, S.saturated)
    acc = np.zeros(3)
    kin = np.zeros(KIN_SIZE)
    kinematic_step(p, s, x, ref, acc, kin)
    f = np.zeros(3)
    if flag(p, P.model_compensation):
        hydrodynamic_forces(x[3], x[4], x[5], plant, f)
    tau = np.zeros(3)
    lim_i = value(p, P.integral_limit)
    for a in range(3):
        ye = kin[Kin.y_e + a]
        if saturated[0] == 0.0:  # conditional integration: hold the integral while saturated
            z = integral[a] + ye * ts
            integral[a] = min(max(z, -lim_i), lim_i)
        tau[a] = plant[a] * (kin[Kin.dy_d + a] - kv[a] * ye - ki[a] * integral[a]) \
            - kin[Kin.u_p + a] + f[a]
    saturated[0] = 0.0
    freeze = flag(p, P.freeze_when_saturated)
    for i in range(n):
        c = g_pinv[3 * i] * tau[0] + g_pinv[3 * i + 1] * tau[1] + g_pinv[3 * i + 2] * tau[2]
        lim = theta_max[i]
        if abs(c) >= lim and freeze:
            saturated[0] = 1.0
        cmd[i] = min(max(c, -lim), lim)
    d_off = view(p, HP.diag_offsets)
    put_all(diag, d_off, D.tau, tau)
    put_all(diag, d_off, D.y_d, kin[Kin.y_d:Kin.y_d + 3])
    return STATUS_OK


def build(cfg: BaselineConfig, ctx: ControlContext, variant: str | None = None) -> BaselineController:
    """The baseline from ``[controller.baseline]`` (one variant; checked by the config layer)."""
    return BaselineController(cfg, ctx)
