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
    HP,
    STATUS_BAD_LAYOUT,
    STATUS_OK,
    Field,
    at,
    controller_layouts,
    diag_at,
    flag,
    packed_for,
    put_array,
    value,
    view,
)
from marine_ftc.vehicle import hydrodynamic_forces

# the named layouts of the flat arrays (rules: marine_ftc.controllers.layout)
BASELINE_PARAMS, BASELINE_STATE, BASELINE_DIAG = controller_layouts(
    "Baseline",
    params=(Field("velocity_gain", 3, "K_v, 1/s"),
            Field("model_compensation", 1, "add the nominal f_hat(Y)"),
            Field("integral_gain", 3, "K_i, 1/s^2"),
            Field("integral_limit", 1, "clamp on |int Y_e dt|, m"),
            Field("freeze_when_saturated", 1, "conditional-integration anti-windup")),
    state=(Field("integral", 3, "int Y_e dt, m", default=0.0),
           Field("saturated", 1, "1 if a thruster saturated at the last sample", default=0.0)),
    diagnostics=(Field("tau", 3, labels=("tau_u", "tau_v", "tau_r")),
                 Field("y_d", 3, labels=("u_d", "v_d", "r_d"))),
)

KIND = 0
LAYOUTS = (BASELINE_PARAMS, BASELINE_STATE, BASELINE_DIAG)
DIAGNOSTICS = BASELINE_DIAG.names({})
P = BASELINE_PARAMS.Index
S = BASELINE_STATE.Index
D = BASELINE_DIAG.Index
_P_SIGNATURE = BASELINE_PARAMS.signature
_S_SIGNATURE = BASELINE_STATE.signature


@njit(cache=True)
def baseline_step(p, s, t, x, ref, cmd, diag):
    """One baseline sample: fill ``cmd`` (n, saturated) and ``diag``; update ``s``."""
    if not packed_for(p, s, _P_SIGNATURE, _S_SIGNATURE):
        return STATUS_BAD_LAYOUT
    n = int(value(p, HP.n))
    ts = value(p, HP.sample_time)
    i_plant = at(p, HP.plant)
    i_theta_max = at(p, HP.theta_max)
    i_g_pinv = at(p, HP.g_pinv)
    i_kv = at(p, P.velocity_gain)
    i_ki = at(p, P.integral_gain)
    i_integral = at(s, S.integral)
    i_saturated = at(s, S.saturated)
    acc = np.zeros(3)
    kin = np.zeros(KIN_SIZE)
    kinematic_step(p, s, x, ref, acc, kin)
    f = np.zeros(3)
    if flag(p, P.model_compensation):
        hydrodynamic_forces(x[3], x[4], x[5], view(p, HP.plant), f)
    tau = np.zeros(3)
    lim_i = value(p, P.integral_limit)
    for a in range(3):
        ye = kin[Kin.y_e + a]
        if s[i_saturated] == 0.0:  # conditional integration: hold the integral while saturated
            z = s[i_integral + a] + ye * ts
            s[i_integral + a] = min(max(z, -lim_i), lim_i)
        tau[a] = p[i_plant + a] * (kin[Kin.dy_d + a] - p[i_kv + a] * ye - p[i_ki + a] * s[i_integral + a]) \
            - kin[Kin.u_p + a] + f[a]
    s[i_saturated] = 0.0
    freeze = flag(p, P.freeze_when_saturated)
    for i in range(n):
        g = i_g_pinv + 3 * i  # row i of G^+
        c = p[g] * tau[0] + p[g + 1] * tau[1] + p[g + 2] * tau[2]
        lim = p[i_theta_max + i]
        if abs(c) >= lim and freeze:
            s[i_saturated] = 1.0
        cmd[i] = min(max(c, -lim), lim)
    put_array(diag, p, D.tau, tau)
    i_y_d = diag_at(p, D.y_d)
    for a in range(3):
        diag[i_y_d + a] = kin[Kin.y_d + a]
    return STATUS_OK


class BaselineController(CompiledController):
    kind = KIND
    kernel = staticmethod(baseline_step)

    def __init__(self, cfg: BaselineConfig, ctx: ControlContext):
        params = {"velocity_gain": cfg.velocity_gain,
                  "model_compensation": 1.0 if cfg.model_compensation else 0.0,
                  "integral_gain": cfg.integral_gain, "integral_limit": cfg.integral_limit,
                  "freeze_when_saturated": 1.0 if cfg.freeze_when_saturated else 0.0}
        p, s0, names = pack_controller(ctx, LAYOUTS, controller_dims(ctx, BASELINE_DIAG), params, {})
        super().__init__("baseline", p, s0, ctx.n_thrusters, names, cfg)


def build(cfg: BaselineConfig, ctx: ControlContext, variant: str | None = None) -> BaselineController:
    """The baseline from ``[controller.baseline]`` (one variant; checked by the config layer)."""
    return BaselineController(cfg, ctx)
