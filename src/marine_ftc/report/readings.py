"""Numbers of the reproduction report that come from the runs and the scenario, not the registry.

- :func:`effective_thrust`: the third reading of the paper's "thrust output", the integral of
  |zeta sat(command)| dt (zeta the effectiveness of Eq. 13): what the thruster's own command
  makes of thrust, without a stuck thruster's bias;
- :func:`pefc_mechanisms`: which of the paper's mechanisms still act in a (repaired) PEFC run,
  measured from its diagnostics (``diag_zeta_hat_i``, ``diag_theta_virtual_i``, ``diag_law_i``,
  ``diag_event_i``, ``diag_D_hat_*``, ``diag_Theta_hat_*``);
- :func:`scale_figures`: the cruise force the scenario's vehicle needs at its reference's speed
  and the least summed thrust that produces it, to put the paper's absolute thrust in scale.

They live here, not in :mod:`marine_ftc.metrics`, because they serve the paper's study only.
"""

from __future__ import annotations

import numpy as np

from marine_ftc.controllers.projection import log_projection_vec
from marine_ftc.lower_bound import allocate


def _per_thruster(ds, prefix: str) -> np.ndarray:
    n = ds.sizes["thruster"]
    return np.stack([ds[f"{prefix}_{i}"].values for i in range(1, n + 1)], axis=1)


def effective_thrust(ds) -> list[float]:
    """Per thruster, integral of |zeta_i sat(command_i)| dt (N s), on the controller grid.

    zeta is the effectiveness the plant applied at the tick (the run's ``zeta`` variable); a
    stuck thruster has zeta = 0, so this reading counts nothing while it is stuck.
    """
    ts = float(ds.attrs["sample_time"])
    return [float(x) for x in np.abs(ds["zeta"].values * ds["command"].values).sum(axis=0) * ts]


def has_pefc_diagnostics(ds) -> bool:
    """True for a run of PEFC, PFC or PEFC-FA (it logs the fault factors zeta_hat)."""
    return "diag_zeta_hat_1" in ds and "diag_theta_virtual_1" in ds


def pefc_mechanisms(ds, scenario) -> dict:
    """What the paper's PEFC mechanisms do in one run, measured (see docs/interpretation.md, R12).

    - ``zeta_hat_min`` / ``zeta_hat_max``: range of the fault factors over the run and the
      thrusters; ``zeta_hat_spread_max``: largest difference between two thrusters' zeta_hat at
      one sample (since G 1 = 0 only differences act); ``fault_compensation_max_N``: the largest
      thrust the -G^+ G zeta_hat term of Eq. 44 adds to any thruster's demand (theta_max times
      (G^+ G zeta_hat)_i);
    - ``projection_gap_max_N``: max |command - P(theta_virtual)| (the command is the projection of
      the held virtual input) and ``projection_identity``: with R12 the demanded thrust u_dem
      gives theta = P^-1(u_dem), so the command is P(P^-1(u_dem)) = u_dem;
    - ``deadband_mean_N`` / ``deadband_max_N``: |command - P(law)| over the samples, the thrust
      the trigger leaves between what the law asks and what is held (the projection shapes this
      dead band: the trigger compares virtual inputs);
    - ``events``: trigger events per thruster (the first sample counts) and ``samples``;
    - ``d_hat_max`` / ``d_hat_rms``: |D_hat| per axis (m/s^2, rad/s^2) and ``d_hat_force_rms_N``:
      M D_hat's RMS per axis (N, N, N m) with M the scenario's vehicle (m11, m22, m33);
    - ``theta_hat_max``: largest MLP weight Theta_hat (Eq. 46).
    """
    theta_max = np.asarray(ds.attrs["theta_max"], float)
    zh = _per_thruster(ds, "diag_zeta_hat")
    tv = _per_thruster(ds, "diag_theta_virtual")
    law = _per_thruster(ds, "diag_law")
    ev = _per_thruster(ds, "diag_event")
    cmd_raw = ds["command_raw"].values
    cmd = ds["command"].values
    G = np.asarray(scenario.thrusters.G, float)
    comp = (zh @ (np.linalg.pinv(G) @ G).T) * theta_max
    P_law = np.clip(log_projection_vec(law, theta_max), -theta_max, theta_max)
    dead = np.abs(cmd - P_law)
    D = np.stack([ds[f"diag_D_hat_{a}"].values for a in "uvr"], axis=1)
    v = scenario.vehicle
    m = np.array([v.m11, v.m22, v.m33], float)
    th = np.stack([ds[f"diag_Theta_hat_{a}"].values for a in (1, 2, 3)], axis=1)
    return {
        "zeta_hat_min": float(zh.min()), "zeta_hat_max": float(zh.max()),
        "zeta_hat_spread_max": float((zh.max(axis=1) - zh.min(axis=1)).max()),
        "fault_compensation_max_N": float(np.abs(comp).max()),
        "projection_gap_max_N": float(np.abs(cmd_raw - log_projection_vec(tv, theta_max)).max()),
        "deadband_mean_N": float(dead[1:].mean()), "deadband_max_N": float(dead[1:].max()),
        "events": [int(x) for x in ev.sum(axis=0)], "events_total": int(ev.sum()),
        "samples": int(ev.shape[0]),
        "d_hat_max": [float(x) for x in np.abs(D).max(axis=0)],
        "d_hat_rms": [float(x) for x in np.sqrt((D ** 2).mean(axis=0))],
        "d_hat_force_rms_N": [float(x) for x in m * np.sqrt((D ** 2).mean(axis=0))],
        "theta_hat_max": float(np.abs(th).max()),
    }


def scale_figures(scenario, bound) -> dict:
    """The force and thrust the scenario needs just to cruise (Eq. 1 drag, Eq. 12 allocation).

    ``cruise_speed``: median reference surge speed (m/s, from the lower bound's reference body
    velocities); ``surge_drag_N``: -(X_u + X_|u|u |u|) u at that speed with the scenario's
    damping; ``cruise_thrust_N``: the least sum of |U_i| with G U = [drag, 0, 0] within theta_max;
    ``duration_s``: the scenario's duration.
    """
    v = scenario.vehicle
    u = float(np.median(bound.body_velocity[:, 0]))
    drag = float(-(v.X_u + v.X_uu * abs(u)) * u)
    G = np.asarray(scenario.thrusters.G, float)
    n = G.shape[1]
    tm = np.broadcast_to(np.asarray(scenario.thrusters.theta_max, float), (n,))
    _u, cost, _res, feas = allocate(G, np.array([[drag, 0.0, 0.0]]), -tm[None, :].copy(),
                                   tm[None, :].copy(), np.ones((1, n)), np.zeros((1, n)))
    return {"cruise_speed": u, "surge_drag_N": drag,
            "cruise_thrust_N": float(cost[0]) if feas[0] else None,
            "duration_s": float(scenario.simulation.duration)}
