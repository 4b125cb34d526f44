"""A run's logs as an :class:`xarray.Dataset`: every signal with units and a long name, the
scenario (TOML) and the run's settings in the attributes."""

from __future__ import annotations

import numpy as np
import xarray as xr

from marine_ftc.config.references import REF_NAMES
from marine_ftc.sim.inputs import SimulationInputs
from marine_ftc.sim.kernels import RunLogs
from marine_ftc.vehicle import STATE_NAMES, STATE_UNITS, wrap_angle_array


def build_dataset(inp: SimulationInputs, logs: RunLogs, done: int):
    """Pack the logs of the first ``done`` ticks into an :class:`xarray.Dataset`."""
    ts = inp.n_sub * inp.dt
    t = np.arange(done) * ts
    thr = np.arange(1, inp.theta_max.shape[0] + 1)
    X = logs.x[:done]
    R = inp.ref_tab[:done]
    e = np.stack([X[:, 0] - R[:, 0], X[:, 1] - R[:, 1],
                  wrap_angle_array(X[:, 2] - R[:, 2])], axis=1)
    raw = logs.command_raw[:done]
    sat = np.clip(raw, -inp.theta_max, inp.theta_max)
    tt = ("time", "thruster")
    dv = {}
    for a, (nm, unit) in enumerate(zip(STATE_NAMES, STATE_UNITS, strict=True)):
        dv[nm] = ("time", X[:, a], {"units": unit, "long_name": f"measured {nm}"})
    for a, nm in enumerate(REF_NAMES):
        dv[nm] = ("time", R[:, a], {"long_name": f"reference {nm}"})
    for a in range(3):
        dv[f"e{a + 1}"] = ("time", e[:, a],
                           {"units": "rad" if a == 2 else "m", "long_name": f"pose error e{a + 1} (Eq. 2)"})
    dv["command"] = (tt, sat, {"units": "N", "long_name": "thrust command after saturation"})
    dv["command_raw"] = (tt, raw, {"units": "N", "long_name": "controller output before saturation"})
    dv["thrust_applied"] = (tt, logs.U[:done],
                            {"units": "N", "long_name": "applied thrust U (Eq. 13), first step of the tick"})
    dv["thrust_applied_abs_integral"] = (tt, logs.abs_integral[:done],
                                         {"units": "N s", "long_name": "integral of |U| dt over the tick"})
    dv["thrust_applied_sq_integral"] = (tt, logs.sq_integral[:done],
                                        {"units": "N^2 s", "long_name": "integral of U^2 dt over the tick"})
    dv["zeta"] = (tt, logs.zeta[:done], {"long_name": "effectiveness factor (Eq. 13)"})
    dv["chi"] = (tt, logs.chi[:done], {"long_name": "stuck indicator (Eq. 13)"})
    dv["theta_s"] = (tt, logs.theta_s[:done], {"units": "N", "long_name": "stuck thrust (Eq. 13)"})
    for a, ax in enumerate("uvr"):
        dv[f"disturbance_{ax}"] = ("time", logs.d[:done, a],
                                   {"units": "N m" if ax == "r" else "N", "long_name": f"tau_w{ax}"})
    for q, nm in enumerate(inp.controller.diagnostic_names):
        dv[f"diag_{nm}"] = ("time", logs.diag[:done, q], {"long_name": f"controller diagnostic {nm}"})
    ds = xr.Dataset(dv, coords={"time": ("time", t, {"units": "s"}), "thruster": thr})
    ds.attrs.update(inp.meta)
    ds.attrs.update(dt=inp.dt, sample_time=ts, controller=inp.controller.name,
                    theta_max=inp.theta_max.tolist(), transient=inp.transient)
    return ds
