"""Running compiled inputs: the compiled loop for compiled controllers, a Python loop over the
same plant kernel for any other object satisfying the controller protocol; the result."""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np
import xarray as xr

from marine_ftc.config.scenario import Scenario
from marine_ftc.controllers.base import CompiledController, Controller, KernelController, check_controller
from marine_ftc.controllers.dispatch import KINDS
from marine_ftc.errors import DivergenceError
from marine_ftc.estimation import KIND_NONE
from marine_ftc.metrics import compute_metrics
from marine_ftc.sim.dataset import build_dataset, write_netcdf
from marine_ftc.sim.inputs import SimulationInputs, compile_scenario
from marine_ftc.sim.kernels import (
    DIV_COMMAND,
    DIV_DIAG0,
    DIV_UNKNOWN_CONTROLLER,
    RunLogs,
    python_loop_ticks,
    run_logs,
    run_loop,
)
from marine_ftc.vehicle import STATE_NAMES


@dataclass
class SimulationResult:
    """A run's signals (``dataset``), its metrics and how it ended."""

    dataset: xr.Dataset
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
            self._metrics = compute_metrics(self.dataset, transient=self.transient)
            self._metrics["diverged"] = self.diverged
            self._metrics["divergence_time"] = self.divergence_time
            self._metrics["divergence_signal"] = self.divergence_signal
            self._metrics["wall_time_s"] = self.wall_time_s
        return self._metrics

    def to_netcdf(self, path) -> None:
        write_netcdf(self.dataset, path)


def signal_name(code: int, diag_names) -> str:
    """The signal a divergence code of :func:`~marine_ftc.sim.kernels.run_loop` names."""
    if 1 <= code <= 6:
        return STATE_NAMES[code - 1]
    if code == DIV_COMMAND:
        return "command"
    if code == DIV_UNKNOWN_CONTROLLER:
        return "controller kind"
    q = code - DIV_DIAG0
    return f"controller.{diag_names[q]}" if 0 <= q < len(diag_names) else f"code {code}"


def run_inputs(inp: SimulationInputs, progress=None) -> SimulationResult:
    """Run compiled inputs; ``progress(done_fraction)`` is called by the Python loop only."""
    ctrl = inp.controller
    n = inp.theta_max.shape[0]
    sensing = inp.sensing
    logs = run_logs(inp.n_ticks, n, len(ctrl.diagnostic_names), measured=sensing.sensors.on != 0,
                    estimate=sensing.sensors.on != 0 and sensing.estimator.kind != KIND_NONE,
                    n_estimate=sensing.estimator.Q.shape[0])
    x = inp.x0.astype(np.float64).copy()
    ctrl.reset()
    t0 = _time.perf_counter()
    if isinstance(ctrl, CompiledController):
        if ctrl.kind not in KINDS:
            raise ValueError(f"{type(ctrl).__name__}: kind {ctrl.kind!r} has no kernel in "
                             f"marine_ftc.controllers.dispatch (known: {sorted(KINDS)})")
        done, code = run_loop(ctrl.kind, ctrl.params, ctrl.state, x, inp.dt, inp.n_sub, inp.n_ticks,
                              inp.controller_reference, inp.plant_bundle, inp.faults, inp.dist, inp.bounds, logs,
                              sensing)
    else:
        check_controller(ctrl, n)
        done, code = _python_loop(inp, ctrl, x, logs, progress)
    wall = _time.perf_counter() - t0
    ds = build_dataset(inp, logs, done)
    diverged = code != 0
    sig = signal_name(code, ctrl.diagnostic_names) if diverged else None
    # a bad command or diagnostic is caught at its sample, before the plant moves; a bad state
    # at the end of the tick that produced it
    last = done - 1 if code >= DIV_COMMAND else done
    tdiv = last * inp.n_sub * inp.dt if diverged else None
    ds.attrs.update(diverged=int(diverged), divergence_time=tdiv if tdiv is not None else -1.0,
                    divergence_signal=sig or "")
    return SimulationResult(ds, diverged, tdiv, sig, wall, x.copy(), inp.transient)


def _python_loop(inp: SimulationInputs, ctrl: Controller, x: np.ndarray, logs: RunLogs, progress):
    """Tick by tick: the controller's ``step`` in Python, the rest (logs, checks, the plant over
    the tick) in the compiled generator :func:`~marine_ftc.sim.kernels.python_loop_ticks`,
    resumed once per tick. A :class:`~marine_ftc.controllers.base.KernelController` is stepped
    through its numba kernel straight into the shared buffers."""
    n = inp.theta_max.shape[0]
    cmd = np.zeros(n)
    diag = np.zeros(logs.diag.shape[1])
    xc = np.zeros(6)  # what the controller sees (the true state when the sensors are off)
    ticks = python_loop_ticks(cmd, diag, x, xc, inp.dt, inp.n_sub, inp.n_ticks, inp.plant_bundle,
                              inp.faults, inp.dist, inp.bounds, logs, inp.sensing)
    ts = inp.n_sub * inp.dt
    ref_tab = inp.controller_reference
    N = inp.n_ticks
    kernel = ctrl.kernel if isinstance(ctrl, KernelController) else None
    step = ctrl.step
    next(ticks)  # logs x(t_0)
    for j in range(N):
        if kernel is not None:
            if kernel(ctrl.params, ctrl.state, j * ts, xc.copy(), ref_tab[j], cmd, diag) != 0:
                cmd[:] = np.nan
        else:
            c, d = step(j * ts, xc.copy(), ref_tab[j])
            cmd[:] = c
            diag[:] = d
        code = next(ticks, 0)
        if code:
            return j + 1, code
        if progress is not None and j % 500 == 0:
            progress(j / N)
    return N, 0


def simulate(scenario: Scenario, controller: str | Controller | None = None, *,
             variant: str | None = None, raise_on_divergence: bool = False, progress=None,
             record_scenario: bool = True) -> SimulationResult:
    """Simulate a :class:`~marine_ftc.config.Scenario`.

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
