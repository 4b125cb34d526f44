"""Fixed-step simulation: RK4 plant with a sampled, zero-order-hold controller.

Per control tick ``j`` (``t_j = j * sample_time``), in the order of ``DESIGN.md``::

    measurement x(t_j) -> controller (reference row j) -> command, held for the tick
    -> saturation -> fault model (Eq. 13) -> plant, ``sample_time / dt`` RK4 steps with the
    disturbance (Eq. 1/14)

Faults and the held noise sample are evaluated once per plant step (they change only on step
boundaries); the sinusoidal part of the disturbance is evaluated at each RK4 stage.  Logs are
preallocated per tick; integrals of |U| and U^2 are accumulated exactly at plant rate.
Compiled controllers run inside one numba loop; any other controller through a Python loop
over the same compiled plant kernel.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from marine_ftc import __version__
from marine_ftc.config.checks import check_scenario
from marine_ftc.config.references import REF_NAMES
from marine_ftc.config.scenario import Scenario
from marine_ftc.config.toml_io import to_toml
from marine_ftc.controllers.base import CompiledController, check_controller
from marine_ftc.controllers.common import ControlContext
from marine_ftc.controllers.dispatch import controller_step
from marine_ftc.controllers.registry import build_controller
from marine_ftc.disturbance import compile_disturbance
from marine_ftc.errors import DivergenceError
from marine_ftc.faults import apply_faults, compile_faults, fault_state
from marine_ftc.thrusters import generalized_force, saturate
from marine_ftc.vehicle import STATE_NAMES, STATE_UNITS, plant_derivative

# seed-stream indices: one child stream per random source, so adding one changes no other
_STREAM_DISTURBANCE, _STREAM_FAULTS = 0, 1

#: divergence codes returned by the kernels: 1..6 state components, 7 command, 8+ diagnostics
DIV_COMMAND = 7
DIV_DIAG0 = 8


@njit(cache=True)
def advance(x, cmd, k0, n_sub, dt, plant, G, theta_max, f_ints, f_reals, f_draws,
            d_coef, d_noise, d_hold, d_on, zeta, chi, ths, U, d, acc_abs, acc_sq, log_U, log_d,
            log_zeta, log_chi, log_ths):
    """Integrate ``n_sub`` RK4 steps from plant step ``k0`` with ``cmd`` held. Mutates ``x``.

    ``log_U``, ``log_d``, ``log_zeta``, ``log_chi``, ``log_ths`` receive the applied thrust,
    disturbance and fault state of the first step (the sample instant);
    ``acc_abs``/``acc_sq`` the integrals of |U| and U^2 over the interval (N*s, N^2*s).
    """
    n = cmd.shape[0]
    sat = np.empty(n)
    saturate(cmd, theta_max, sat)
    for i in range(n):
        acc_abs[i] = 0.0
        acc_sq[i] = 0.0
    tau = np.empty(3)
    f = np.empty(3)
    k1 = np.empty(6)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    xs = np.empty(6)
    d_mid = np.empty(3)
    d_end = np.empty(3)
    # the sinusoids at t, t + dt/2, t + dt by exact rotation (angle addition) from the values at
    # the interval's start: 3 sin/cos pairs per interval instead of 9 sines per step
    sn = np.empty(3)
    cs = np.empty(3)
    rc = np.empty(3)
    rs = np.empty(3)
    t0 = k0 * dt
    for a in range(3):
        ang = d_coef[a, 2] * t0 + d_coef[a, 3]
        sn[a] = np.sin(ang)
        cs[a] = np.cos(ang)
        rc[a] = np.cos(0.5 * d_coef[a, 2] * dt)
        rs[a] = np.sin(0.5 * d_coef[a, 2] * dt)
    for m in range(n_sub):
        k = k0 + m
        fault_state(k, dt, f_ints, f_reals, f_draws, zeta, chi, ths)
        apply_faults(sat, zeta, chi, ths, U)
        generalized_force(G, U, tau)
        for i in range(n):
            acc_abs[i] += abs(U[i]) * dt
            acc_sq[i] += U[i] * U[i] * dt
        j = k // d_hold
        if j >= d_noise.shape[0]:
            j = d_noise.shape[0] - 1
        for a in range(3):
            base = d_coef[a, 0] + d_noise[j, a]
            amp = d_coef[a, 1]
            d[a] = d_on * (base + amp * sn[a])
            s_h = sn[a] * rc[a] + cs[a] * rs[a]
            c_h = cs[a] * rc[a] - sn[a] * rs[a]
            d_mid[a] = d_on * (base + amp * s_h)
            s_f = s_h * rc[a] + c_h * rs[a]
            c_f = c_h * rc[a] - s_h * rs[a]
            d_end[a] = d_on * (base + amp * s_f)
            sn[a] = s_f
            cs[a] = c_f
        if m == 0:
            for i in range(n):
                log_U[i] = U[i]
                log_zeta[i] = zeta[i]
                log_chi[i] = chi[i]
                log_ths[i] = ths[i]
            for a in range(3):
                log_d[a] = d[a]
        plant_derivative(x, tau, d, plant, f, k1)
        for a in range(6):
            xs[a] = x[a] + 0.5 * dt * k1[a]
        plant_derivative(xs, tau, d_mid, plant, f, k2)
        for a in range(6):
            xs[a] = x[a] + 0.5 * dt * k2[a]
        plant_derivative(xs, tau, d_mid, plant, f, k3)
        for a in range(6):
            xs[a] = x[a] + dt * k3[a]
        plant_derivative(xs, tau, d_end, plant, f, k4)
        for a in range(6):
            x[a] += dt / 6.0 * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a])


@njit(cache=True)
def check_state(x, bounds):
    """0 if the state is finite and within ``bounds`` (6,), else 1 + index of the culprit."""
    for a in range(6):
        if not np.isfinite(x[a]) or abs(x[a]) > bounds[a]:
            return a + 1
    return 0


@njit(cache=True)
def run_loop(kind, cp, cs, x, dt, n_sub, n_ticks, ref_tab, plant, G, theta_max,
             f_ints, f_reals, f_draws, d_coef, d_noise, d_hold, d_on, bounds,
             log_x, log_cmd_raw, log_U, log_zeta, log_chi, log_ths, log_d, log_diag,
             log_abs, log_sq):
    """The compiled loop. Returns (ticks completed, divergence code or 0)."""
    n = theta_max.shape[0]
    ts = n_sub * dt
    cmd = np.zeros(n)
    diag = np.zeros(max(log_diag.shape[1], 1))
    zeta = np.ones(n)
    chi = np.zeros(n)
    ths = np.zeros(n)
    U = np.zeros(n)
    d = np.zeros(3)
    for j in range(n_ticks):
        t = j * ts
        for a in range(6):
            log_x[j, a] = x[a]
        controller_step(kind, cp, cs, t, x, ref_tab[j], cmd, diag)  # status != 0: cmd NaN, DIV_COMMAND
        for i in range(n):
            log_cmd_raw[j, i] = cmd[i]
        for q in range(log_diag.shape[1]):
            log_diag[j, q] = diag[q]
        for i in range(n):
            if not np.isfinite(cmd[i]):
                return j + 1, DIV_COMMAND
        for q in range(log_diag.shape[1]):
            if not np.isfinite(diag[q]):
                return j + 1, DIV_DIAG0 + q
        advance(x, cmd, j * n_sub, n_sub, dt, plant, G, theta_max, f_ints, f_reals, f_draws,
                d_coef, d_noise, d_hold, d_on, zeta, chi, ths, U, d, log_abs[j], log_sq[j],
                log_U[j], log_d[j], log_zeta[j], log_chi[j], log_ths[j])
        code = check_state(x, bounds)
        if code != 0:
            return j + 1, code
    return n_ticks, 0


@dataclass
class SimulationInputs:
    """Everything a run needs, compiled from a scenario to flat arrays."""

    scenario: object
    controller: object
    dt: float
    n_sub: int
    n_ticks: int
    x0: np.ndarray
    ref_tab: np.ndarray
    plant: np.ndarray
    G: np.ndarray
    theta_max: np.ndarray
    faults: object
    dist: object
    bounds: np.ndarray
    transient: float = 10.0
    meta: dict = field(default_factory=dict)


@dataclass
class SimulationResult:
    """A run's signals (``dataset``), its metrics and how it ended."""

    dataset: object
    diverged: bool
    divergence_time: float | None
    divergence_signal: str | None
    wall_time_s: float
    final_state: np.ndarray
    transient: float = 10.0
    _metrics: dict | None = None

    @property
    def metrics(self) -> dict:
        if self._metrics is None:
            from marine_ftc.metrics import compute_metrics

            self._metrics = compute_metrics(self.dataset, transient=self.transient)
            self._metrics["diverged"] = self.diverged
            self._metrics["divergence_time"] = self.divergence_time
            self._metrics["divergence_signal"] = self.divergence_signal
            self._metrics["wall_time_s"] = self.wall_time_s
        return self._metrics

    def to_netcdf(self, path) -> None:
        self.dataset.to_netcdf(path, engine="netcdf4")


def control_context(sc: Scenario) -> ControlContext:
    """What a controller may know of the vehicle: the scenario's model, thrusters, gains."""
    k = sc.controller.kinematic
    return ControlContext(plant=sc.vehicle.plant(), G=np.asarray(sc.thrusters.G, float),
                          theta_max=sc.thrusters.theta_max_array(),
                          sample_time=sc.simulation.sample_time, k1=k.k1, k3=k.k3, k5=k.k5,
                          cos_guard=k.cos_guard, error_limits=tuple(k.error_limits),
                          rotation_law=k.law == "rotation")


def compile_scenario(sc: Scenario, controller=None, variant: str | None = None,
                     record_scenario: bool = True):
    """Scenario -> :class:`~marine_ftc.simulate.SimulationInputs` (flat arrays, seeded draws).

    ``record_scenario`` stores the scenario as TOML in the dataset's attributes (about 5 ms;
    campaigns, which keep the varied parameters themselves, switch it off).
    """
    s = sc.simulation
    n_sub = round(s.sample_time / s.dt)
    n_ticks = round(s.duration / s.sample_time)
    ts = n_sub * s.dt
    G = np.ascontiguousarray(sc.thrusters.G, dtype=np.float64)
    theta_max = sc.thrusters.theta_max_array()
    streams = np.random.SeedSequence(s.seed).spawn(2)
    faults = compile_faults(sc.faults, G.shape[1], s.dt, s.duration,
                            np.random.default_rng(streams[_STREAM_FAULTS]))
    dist = compile_disturbance(sc.disturbance, s.dt, s.duration,
                               np.random.default_rng(streams[_STREAM_DISTURBANCE]))
    ref_tab = np.ascontiguousarray(sc.reference.evaluate(np.arange(n_ticks) * ts))
    name = variant_name = None
    if controller is None or isinstance(controller, str):
        name = controller or sc.controller.name
        variant_name = variant if variant is not None else sc.controller.variant
        check_scenario(sc, name, variant_name)
        ctrl = build_controller(name, sc.controller, control_context(sc), variant_name)
    else:
        ctrl = controller
    d = s.divergence
    bounds = np.array([d.max_position, d.max_position, d.max_heading, d.max_speed, d.max_speed,
                       d.max_yaw_rate])
    meta = {"scenario_name": sc.name, "scenario_toml": to_toml(sc) if record_scenario else "",
            "seed": s.seed,
            "controller_variant": variant_name or "", "marine_ftc_version": __version__}
    return SimulationInputs(
        scenario=sc, controller=ctrl, dt=s.dt, n_sub=n_sub, n_ticks=n_ticks,
        x0=sc.vehicle.initial_state.array(), ref_tab=ref_tab, plant=sc.vehicle.plant(), G=G,
        theta_max=theta_max, faults=faults, dist=dist, bounds=bounds, transient=s.transient,
        meta=meta)




def _signal_name(code: int, diag_names) -> str:
    if 1 <= code <= 6:
        return STATE_NAMES[code - 1]
    if code == DIV_COMMAND:
        return "command"
    q = code - DIV_DIAG0
    return f"controller.{diag_names[q]}" if 0 <= q < len(diag_names) else f"code {code}"


def run_inputs(inp: SimulationInputs, progress=None) -> SimulationResult:
    """Run compiled inputs; ``progress(done_fraction)`` is called by the Python loop only."""
    ctrl = inp.controller
    n = inp.theta_max.shape[0]
    N = inp.n_ticks
    nd = len(ctrl.diagnostic_names)
    logs = dict(
        log_x=np.zeros((N, 6)), log_cmd_raw=np.zeros((N, n)), log_U=np.zeros((N, n)),
        log_zeta=np.zeros((N, n)), log_chi=np.zeros((N, n)), log_ths=np.zeros((N, n)),
        log_d=np.zeros((N, 3)), log_diag=np.zeros((N, nd)), log_abs=np.zeros((N, n)),
        log_sq=np.zeros((N, n)),
    )
    x = inp.x0.astype(np.float64).copy()
    ctrl.reset()
    f, d = inp.faults, inp.dist
    t0 = _time.perf_counter()
    if isinstance(ctrl, CompiledController):
        done, code = run_loop(
            ctrl.kind, ctrl.params, ctrl.state, x, inp.dt, inp.n_sub, N, inp.ref_tab,
            inp.plant, inp.G, inp.theta_max, f.ints, f.reals, f.draws, d.coef, d.noise,
            d.hold_steps, d.enabled, inp.bounds, **logs)
    else:
        check_controller(ctrl, n)
        done, code = _python_loop(inp, ctrl, x, logs, progress)
    wall = _time.perf_counter() - t0
    ds = build_dataset(inp, logs, done)
    diverged = code != 0
    sig = _signal_name(code, ctrl.diagnostic_names) if diverged else None
    # a bad command or diagnostic is caught at its sample, before the plant moves; a bad state
    # at the end of the tick that produced it
    last = done - 1 if code >= DIV_COMMAND else done
    tdiv = last * inp.n_sub * inp.dt if diverged else None
    ds.attrs.update(diverged=int(diverged), divergence_time=tdiv if tdiv is not None else -1.0,
                    divergence_signal=sig or "")
    return SimulationResult(ds, diverged, tdiv, sig, wall, x.copy(), inp.transient)


def _python_loop(inp, ctrl, x, logs, progress):
    n = inp.theta_max.shape[0]
    f, d = inp.faults, inp.dist
    zeta, chi, ths, U, dd = np.ones(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(3)
    ts = inp.n_sub * inp.dt
    N = inp.n_ticks
    for j in range(N):
        logs["log_x"][j] = x
        cmd, diag = ctrl.step(j * ts, x.copy(), inp.ref_tab[j])
        cmd = np.asarray(cmd, dtype=np.float64)
        logs["log_cmd_raw"][j] = cmd
        logs["log_diag"][j] = diag
        if not np.all(np.isfinite(cmd)):
            return j + 1, DIV_COMMAND
        bad = np.flatnonzero(~np.isfinite(np.asarray(diag, dtype=float)))
        if bad.size:
            return j + 1, DIV_DIAG0 + int(bad[0])
        advance(x, cmd, j * inp.n_sub, inp.n_sub, inp.dt, inp.plant, inp.G, inp.theta_max,
                f.ints, f.reals, f.draws, d.coef, d.noise, d.hold_steps, d.enabled,
                zeta, chi, ths, U, dd, logs["log_abs"][j], logs["log_sq"][j],
                logs["log_U"][j], logs["log_d"][j], logs["log_zeta"][j], logs["log_chi"][j],
                logs["log_ths"][j])
        code = check_state(x, inp.bounds)
        if code:
            return j + 1, code
        if progress is not None and j % 500 == 0:
            progress(j / N)
    return N, 0


def build_dataset(inp: SimulationInputs, logs: dict, done: int):
    """Pack the logs of the first ``done`` ticks into an :class:`xarray.Dataset`."""
    import xarray as xr

    ts = inp.n_sub * inp.dt
    t = np.arange(done) * ts
    thr = np.arange(1, inp.theta_max.shape[0] + 1)
    X = logs["log_x"][:done]
    R = inp.ref_tab[:done]
    e = np.stack([X[:, 0] - R[:, 0], X[:, 1] - R[:, 1],
                  (X[:, 2] - R[:, 2] + np.pi) % (2 * np.pi) - np.pi], axis=1)
    raw = logs["log_cmd_raw"][:done]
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
    dv["thrust_applied"] = (tt, logs["log_U"][:done],
                            {"units": "N", "long_name": "applied thrust U (Eq. 13), first step of the tick"})
    dv["thrust_applied_abs_integral"] = (tt, logs["log_abs"][:done],
                                         {"units": "N s", "long_name": "integral of |U| dt over the tick"})
    dv["thrust_applied_sq_integral"] = (tt, logs["log_sq"][:done],
                                        {"units": "N^2 s", "long_name": "integral of U^2 dt over the tick"})
    dv["zeta"] = (tt, logs["log_zeta"][:done], {"long_name": "effectiveness factor (Eq. 13)"})
    dv["chi"] = (tt, logs["log_chi"][:done], {"long_name": "stuck indicator (Eq. 13)"})
    dv["theta_s"] = (tt, logs["log_ths"][:done], {"units": "N", "long_name": "stuck thrust (Eq. 13)"})
    for a, ax in enumerate("uvr"):
        dv[f"disturbance_{ax}"] = ("time", logs["log_d"][:done, a],
                                   {"units": "N m" if ax == "r" else "N", "long_name": f"tau_w{ax}"})
    for q, nm in enumerate(inp.controller.diagnostic_names):
        dv[f"diag_{nm}"] = ("time", logs["log_diag"][:done, q], {"long_name": f"controller diagnostic {nm}"})
    ds = xr.Dataset(dv, coords={"time": ("time", t, {"units": "s"}), "thruster": thr})
    ds.attrs.update(inp.meta)
    ds.attrs.update(dt=inp.dt, sample_time=ts, controller=inp.controller.name,
                    theta_max=inp.theta_max.tolist(), transient=inp.transient)
    return ds


def simulate(scenario, controller=None, *, variant: str | None = None, raise_on_divergence=False,
             progress=None, record_scenario: bool = True) -> SimulationResult:
    """Simulate a :class:`~marine_ftc.scenario.Scenario`.

    ``controller`` is a registered controller name (default: the scenario's), or any object
    satisfying the controller protocol.  ``variant`` selects a controller variant
    (e.g. ``"printed"`` or ``"repaired"`` for PEFC).  With ``raise_on_divergence`` a diverged
    run raises :class:`DivergenceError` carrying the partial result.  ``record_scenario=False``
    leaves the scenario TOML out of the dataset's attributes (it costs ~5 ms a run).
    """
    inp = compile_scenario(scenario, controller=controller, variant=variant,
                           record_scenario=record_scenario)
    res = run_inputs(inp, progress=progress)
    if res.diverged and raise_on_divergence:
        raise DivergenceError(res.divergence_time, res.divergence_signal, res)
    return res
