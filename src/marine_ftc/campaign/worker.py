"""What a worker process does: simulate (run, controller) pairs into flat rows.

:func:`run_pairs` is the task function every executor (process pool, Dask) calls.  Each pair's
scenario dict is validated as a :class:`~marine_ftc.scenario.Scenario` (an invalid draw is
caught and recorded as the run's ``error``) and run by :func:`marine_ftc.simulate.simulate`.
:func:`warm_up` loads every kernel of the campaign's controllers once per process;
:func:`warm_up_kernels` is what the process pool's forkserver preloads
(``marine_ftc.campaign._preload``).
"""

from __future__ import annotations

import os
import socket
import time

import numpy as np

from marine_ftc.campaign.feasibility import feasibility_class
from marine_ftc.campaign.plan import CampaignPlan, plan_from_spec
from marine_ftc.errors import ConfigError, MarineFTCError
from marine_ftc.metrics import REGISTRY
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate


def flatten_metrics(metrics: dict) -> dict:
    """Metric lists become columns: per-thruster ``name_T{i}``, other lists ``name_{k}``."""
    out = {}
    for name, v in metrics.items():
        if isinstance(v, list):
            per = name in REGISTRY and REGISTRY[name].per_thruster
            for k, x in enumerate(v):
                out[f"{name}_T{k + 1}" if per else f"{name}_{k + 1}"] = (
                    float("nan") if x is None else float(x)
                )
        elif name == "divergence_signal":
            out[name] = v or ""
        elif name == "divergence_time":
            out[name] = float("nan") if v is None else float(v)
        elif isinstance(v, bool | np.bool_):
            out[name] = bool(v)
        elif v is None:
            out[name] = float("nan")
        else:
            out[name] = v
    return out


def run_pair(plan: CampaignPlan, run: int, controller: str) -> dict:
    """Simulate one (run, controller) pair; never raises: a failure is the row's ``error``."""
    t0, c0 = time.perf_counter(), time.process_time()
    row: dict = {"run": run, "controller": controller}
    try:
        data, params = plan.scenario_dict(run, controller)
        row.update(params)
        if plan.campaign.feasibility_class:
            row["feasibility"] = "invalid"
        sc = validate_scenario(data)
        if plan.campaign.feasibility_class:
            row["feasibility"] = feasibility_class(sc)
        spec = plan.campaign.controller(controller)
        res = simulate(sc, controller=spec.name, variant=spec.variant, record_scenario=False)
        row.update(flatten_metrics(res.metrics))
        row["error"] = ""
    except MarineFTCError as exc:
        row.update(diverged=False, error=str(exc))
    except Exception as exc:  # a controller bug must not stop the campaign
        row.update(diverged=False, error=f"{type(exc).__name__}: {exc}")
    row["worker_time_s"] = time.perf_counter() - t0
    row["worker_cpu_s"] = time.process_time() - c0
    return row


def run_pairs(spec: str, pairs) -> tuple[list[dict], dict]:
    """Task function of every executor: rows of ``pairs`` and a little about the worker."""
    plan = plan_from_spec(spec)
    warm_up(spec)
    rows = [run_pair(plan, int(r), str(c)) for r, c in pairs]
    return rows, {
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "ready_at": _READY_AT.get(spec),
    }


_READY_AT: dict[str, float] = {}


def warm_up_kernels() -> None:
    """Load the compiled simulation loop (every controller kernel is behind one dispatch) and
    the modules a run imports lazily, with a 4-tick run of the fault-free built-in."""
    data = builtin_scenario("calm").model_dump(mode="json")
    data["simulation"].update(duration=4 * data["simulation"]["sample_time"], transient=0.0)
    data["controller"]["name"] = "baseline"
    simulate(validate_scenario(data), controller="baseline")


def warm_up(spec: str) -> float:
    """Compile/load every kernel of the campaign's controllers with a tiny run; returns the
    wall-clock time (``time.time()``) the process became ready."""
    if spec in _READY_AT:
        return _READY_AT[spec]
    plan = plan_from_spec(spec)
    for c in plan.campaign.controllers:
        try:
            data, _ = plan.scenario_dict(0, c.key)
            st = data["simulation"]["sample_time"]
            data["simulation"].update(duration=4 * st, transient=0.0)
            data["faults"] = [{"kind": "normal", "thruster": 1, "start": 0.0}]
            simulate(validate_scenario(data), controller=c.name, variant=c.variant)
        except ConfigError:
            # draw 0 of a valid campaign may still make an invalid scenario (a random draw out
            # of range): run 0's own row records that error.  Anything else is a bug: it
            # propagates.
            pass
    _READY_AT[spec] = time.time()
    return _READY_AT[spec]
