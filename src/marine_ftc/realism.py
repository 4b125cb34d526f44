"""The realism study (``marine-ftc realism``, ``docs/realism.md``): how much of each
controller's performance survives imperfect information.

One scenario (default ``paper``) is run over ``seeds`` noise seeds per controller under five
conditions, each a campaign of its own (``DIR/<condition>/``, resumable, one Parquet row per
run):

- ``perfect``: the controller knows the plant, sees the exact state, thrusters are instant;
- ``model``: its model is off -- masses x U(0.9, 1.1), damping x U(0.5, 1.5), each coefficient
  drawn on its own, per seed;
- ``sensors``: the navigation sensors of ``paper-sensors`` and its estimator (the
  bias-augmented, latency-compensated EKF on the controller's model, issue 11);
- ``thrusters``: a first-order thruster lag of 0.2 s and a rate limit of twice the thrust
  limit per second (full range in one second);
- ``all``: the three at once;
- ``thrusters-repaired``, ``all-repaired``: ``thrusters`` and ``all`` with the lag retune on
  (``[controller.kinematic] thruster_lag``/``thruster_rate_limit`` set to the condition's
  thrusters: the kinematic gains capped at ``1 / (lag_separation T_eq)``; docs/realism.md,
  "Thruster lag: why controllers fail and the repair"). Not run unless named.

Not run unless asked (``--conditions``): ``sensors-ekf``, the same sensors with the plain EKF
(no bias states, latency not compensated: the estimator before issue 11), for comparison.

Every condition of a seed shares the seed's current noise and fault draws (paired). The table
(``DIR/realism.md``, ``DIR/realism.json``) gives survival (bounded and steady RMS position
error below the threshold) and the medians over bounded runs of steady RMS position and
heading error and applied thrust, each beside the perfect-information figure.
"""

from __future__ import annotations

import copy
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from marine_ftc._version import __version__
from marine_ftc.campaign import run_campaign, validate_campaigns, wilson_interval, write_report
from marine_ftc.campaign.store import _atomic_text
from marine_ftc.config.builtins import builtin_scenario
from marine_ftc.config.loading import load_scenario
from marine_ftc.config.scenario import Scenario
from marine_ftc.errors import ConfigError
from marine_ftc.formatting import fmt_number

STUDY_VERSION = "2"
CONTROLLERS = ("pefc", "pfc", "aofc", "pefc-fa", "baseline")
CONDITIONS = ("perfect", "model", "sensors", "thrusters", "all")
#: conditions run only when asked for (``--conditions``): the plain EKF, and the lag retune's
#: before/after
REPAIRED = ("thrusters-repaired", "all-repaired")
EXTRA_CONDITIONS = ("sensors-ekf", *REPAIRED)
DEFAULT_SEEDS = 20
SURVIVAL_THRESHOLD = 0.5  # m, as the benchmark
THRUSTER_LAG = 0.2  # s
RATE_LIMIT_PER_S = 2.0  # x theta_max per second
MASS_RANGE = (0.9, 1.1)
DAMPING_RANGE = (0.5, 1.5)
SENSORS_FROM = "paper-sensors"

#: the table's figures: campaign column, label, unit
FIGURES = (("rms_position_error_steady", "RMS position", "m"),
           ("rms_heading_error_steady", "RMS heading", "rad"),
           ("thrust_applied_total", "applied thrust", "N s"))


def _flat(prefix: str, d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(f"{prefix}{k}.", v))
        elif v is not None:
            out[f"{prefix}{k}"] = list(v) if isinstance(v, tuple) else v
    return out


def _ideal() -> dict:
    """What every condition starts from: exact state, instant thrusters, the true model."""
    return {"sensors.enabled": False, "estimator.kind": "none",
            "thrusters.dynamics.time_constant": 0.0, "thrusters.dynamics.rate_limit": 0.0}


def condition_overlay(condition: str, base: Scenario) -> tuple[dict, list[dict]]:
    """The ``[fixed]`` keys and ``[[draws]]`` of one condition on ``base``."""
    if condition not in CONDITIONS + EXTRA_CONDITIONS:
        raise ConfigError("--conditions", f"unknown condition '{condition}' "
                          f"(known: {', '.join(CONDITIONS + EXTRA_CONDITIONS)})")
    repaired = condition in REPAIRED
    condition = condition.removesuffix("-repaired")
    fixed, draws = _ideal(), []
    if condition in ("model", "all"):
        draws += [{"path": f"controller.model.mass_scale[{k}]", "dist": "uniform",
                   "low": MASS_RANGE[0], "high": MASS_RANGE[1]} for k in range(3)]
        draws += [{"path": f"controller.model.damping_scale[{k}]", "dist": "uniform",
                   "low": DAMPING_RANGE[0], "high": DAMPING_RANGE[1]} for k in range(6)]
    if condition in ("sensors", "all"):
        ref = builtin_scenario(SENSORS_FROM)
        fixed.update(_flat("sensors.", ref.sensors.model_dump(mode="json")))
        fixed.update(_flat("estimator.", ref.estimator.model_dump(mode="json")))
    if condition == "sensors-ekf":
        ref = builtin_scenario(SENSORS_FROM)
        fixed.update(_flat("sensors.", ref.sensors.model_dump(mode="json")))
        plain = ref.estimator.model_copy(update={"kind": "ekf", "latency_compensation": False})
        fixed.update(_flat("estimator.", plain.model_dump(mode="json")))
    if condition in ("thrusters", "all"):
        fixed["thrusters.dynamics.time_constant"] = THRUSTER_LAG
        fixed["thrusters.dynamics.rate_limit"] = float(
            RATE_LIMIT_PER_S * np.max(base.thrusters.theta_max_array()))
    if repaired:  # the controllers are told the thrusters' lag and slew rate (the retune)
        fixed["controller.kinematic.thruster_lag"] = fixed["thrusters.dynamics.time_constant"]
        fixed["controller.kinematic.thruster_rate_limit"] = fixed["thrusters.dynamics.rate_limit"]
    return fixed, draws


def _base(base: str | Path) -> tuple[Scenario, str | dict]:
    """The study's scenario and how a campaign names it (built-in name or full table)."""
    p = Path(base)
    if p.suffix == ".toml" or p.exists():
        sc = load_scenario(p)
        return sc, sc.model_dump(mode="json")
    return load_scenario(str(base)), str(base)


def study_campaigns(controllers: list[str] | None = None, base: str | Path = "paper",
                    seeds: int = DEFAULT_SEEDS, conditions: list[str] | None = None,
                    duration: float | None = None) -> dict[str, dict]:
    """The campaign dict of every condition. ``duration`` (s) shortens the runs (tests)."""
    if seeds < 1:
        raise ConfigError("--seeds", f"must be >= 1, got {seeds}")
    sc, base_ref = _base(base)
    ctrls = list(dict.fromkeys(controllers or CONTROLLERS))
    out = {}
    for cond in conditions or CONDITIONS:
        fixed, draws = condition_overlay(cond, sc)
        if duration is not None:
            fixed["simulation.duration"] = max(duration, max((f.start for f in sc.faults),
                                                             default=0.0) + 1.0)
            fixed["simulation.transient"] = min(sc.simulation.transient, duration / 4)
        out[cond] = {"name": f"realism-{cond}",
                     "description": f"marine-ftc realism study {STUDY_VERSION}: {cond} on {sc.name}",
                     "base": copy.deepcopy(base_ref), "seed": 0, "runs": seeds,
                     "controllers": ctrls, "survival_threshold": SURVIVAL_THRESHOLD,
                     "vary_noise_seed": True, "fixed": fixed, "draws": draws}
    return out


@dataclass
class RealismOutcome:
    out: Path
    table: dict = field(default_factory=dict)
    computed: int = 0
    skipped: int = 0
    interrupted: bool = False
    notes: list = field(default_factory=list)


def run_study(controllers: list[str] | None = None, out: str | Path = "out/realism", *,
              base: str | Path = "paper", seeds: int = DEFAULT_SEEDS,
              conditions: list[str] | None = None, workers: int | None = None,
              progress: bool = True, duration: float | None = None) -> RealismOutcome:
    """Run (or resume) the study into ``out``; write ``realism.json`` and ``realism.md``."""
    if workers is not None and workers < 0:
        raise ConfigError("--workers", "must be >= 0")
    conds = list(dict.fromkeys(conditions or CONDITIONS))
    if "perfect" not in conds:
        conds.insert(0, "perfect")  # every figure is shown beside it
    t0 = time.perf_counter()
    camps = validate_campaigns(study_campaigns(controllers, base, seeds, conds, duration))
    base_name = _base(base)[0].name
    out = Path(out)
    res = RealismOutcome(out=out)
    tables = {}
    for cond, camp in camps.items():
        r = run_campaign(camp, out / cond, workers=workers, resume=True, progress=progress,
                         report=False)
        res.computed += r.computed
        res.skipped += r.skipped
        res.notes += [f"{cond}: {n}" for n in r.notes]
        if r.interrupted:
            res.interrupted = True
            return res
        tables[cond] = r.table
        # the campaign's own summary (no fault-kind figures: the study draws no faults)
        write_report(out / cond, r.table, camp, complete=True, plots=False)
    res.table = study_table(tables, camps, base_name=base_name)
    res.table.update(elapsed_s=time.perf_counter() - t0, duration_override=duration,
                     marine_ftc_version=__version__)
    _atomic_text(json.dumps(res.table, indent=1, allow_nan=False, default=_json_default),
                 out / "realism.json")
    _atomic_text(study_markdown(res.table), out / "realism.md")
    return res


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o).__name__)


def _num(v) -> float | None:
    return None if v is None or not np.isfinite(v) else float(v)


def study_table(tables: dict[str, pd.DataFrame], camps: dict, base_name: str) -> dict:
    """Per controller and condition: survival and the medians of :data:`FIGURES` over bounded
    runs, from the campaigns' run tables."""
    rows = []
    threshold = next(iter(camps.values())).survival_threshold
    for cond, table in tables.items():
        order = [c.key for c in camps[cond].controllers]  # the order asked for
        for ctrl in order:
            d = table[table["controller"] == ctrl]
            if d.empty:
                continue
            bounded = ~d["diverged"].astype(bool) & d["error"].fillna("").eq("")
            ok = bounded & (d["rms_position_error_steady"] < threshold)
            lo, hi = wilson_interval(int(ok.sum()), len(d))
            row = {"controller": ctrl, "condition": cond, "n": len(d),
                   "survived": int(ok.sum()), "survival": float(ok.mean()),
                   "survival_ci": [lo, hi], "bounded": int(bounded.sum())}
            for col, _, _ in FIGURES:
                row[col] = _num(d.loc[bounded, col].median()) if bounded.any() else None
            rows.append(row)
    return {"study_version": STUDY_VERSION, "base": base_name, "threshold_m": threshold,
            "conditions": list(tables), "rows": rows,
            "definitions": {"perfect": "true model, exact state, instant thrusters",
                            "model": f"masses x U{MASS_RANGE}, damping x U{DAMPING_RANGE} "
                                     "(each coefficient its own draw)",
                            "sensors": f"the sensors and estimator of '{SENSORS_FROM}' (EKF with "
                                       "bias states, latency compensated)",
                            "sensors-ekf": f"the sensors of '{SENSORS_FROM}', plain EKF (no bias "
                                           "states, latency not compensated)",
                            "thrusters": f"first-order lag {THRUSTER_LAG} s, rate limit "
                                         f"{RATE_LIMIT_PER_S:g} x theta_max per s",
                            "all": "model + sensors + thrusters",
                            "thrusters-repaired": "thrusters, with the lag retune on "
                                                  "([controller.kinematic] thruster_lag, "
                                                  "thruster_rate_limit = the thrusters')",
                            "all-repaired": "all, with the lag retune on"}}


def study_markdown(table: dict) -> str:
    rows = table["rows"]
    perfect = {r["controller"]: r for r in rows if r["condition"] == "perfect"}
    head = ["controller", "condition", "survival", *(f"{lab} ({unit})" for _, lab, unit in FIGURES)]
    lines = [f"# Realism study {table['study_version']}: `{table['base']}`", "",
             f"Survival: bounded and steady RMS position error < {table['threshold_m']:g} m, "
             "with its 95 % Wilson interval. Figures: medians over bounded runs; in brackets "
             "the same controller with perfect information.", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        p = perfect.get(r["controller"])
        lo, hi = r["survival_ci"]
        cells = [f"`{r['controller']}`", r["condition"],
                 f"{r['survived']}/{r['n']} [{100 * lo:.0f}, {100 * hi:.0f} %]"]
        for col, _, _ in FIGURES:
            v = r[col]
            s = "--" if v is None else fmt_number(v)
            if p is not None and r["condition"] != "perfect" and p[col] is not None:
                s += f" ({fmt_number(p[col])})"
            cells.append(s)
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Conditions:", ""]
    lines += [f"- **{k}**: {v}" for k, v in table["definitions"].items() if k in table["conditions"]]
    return "\n".join(lines) + "\n"
