"""Redo the paper's simulation study (Section 5): Table 2, Figures 5-12, the lower bound.

:func:`reproduce` runs each controller on the paper scenario for ``seeds`` noise seeds, computes
the physical lower bound of :mod:`marine_ftc.lower_bound` for the same seeds, and writes

- ``metrics.json``: ``{"controllers": {name: {<run metrics>, share_of_aofc, lower_bound_ratio,
  ...}}, "lower_bound": {...}, "paper": {...}}``; with several seeds each metric is the mean
  and ``std`` holds the standard deviations;
- ``table2.md``: Table 2 as in the paper, our rows beside the published ones;
- ``fig05_faults.png`` ... ``fig12_velocities.png``;
- ``report.md``: the table, the figures and which of the paper's claims we reproduce;
- ``report.html``: the same report as one self-contained page (figures embedded, no external
  resource; :mod:`marine_ftc.report.html`).

The paper's numbers, claims and the Markdown are :mod:`marine_ftc.report.paper`, the figures
:mod:`marine_ftc.report.figures`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from marine_ftc.formatting import json_default
from marine_ftc.lower_bound import lower_bound
from marine_ftc.report.figures import FIGURES, make_figures
from marine_ftc.report.html import write_html
from marine_ftc.report.paper import (
    PAPER_TABLE2,
    report_intro,
    report_markdown,
    report_sections,
    report_title,
    table2_markdown,
)
from marine_ftc.report.readings import effective_thrust, has_pefc_diagnostics, pefc_mechanisms, scale_figures
from marine_ftc.scenario import builtin_scenario
from marine_ftc.simulate import simulate

DEFAULT_CONTROLLERS = ("pefc", "pfc", "aofc", "pefc-fa")


def _with_seed(sc, seed: int):
    return sc.model_copy(update={"simulation": sc.simulation.model_copy(update={"seed": seed})})


def _aggregate(per_seed: list[dict]) -> tuple[dict, dict]:
    """Mean (for numbers and per-thruster lists) and std over seeds; flags: any; others: first."""
    first = per_seed[0]
    mean, std = {}, {}
    for k, v in first.items():
        vals = [m[k] for m in per_seed]
        if isinstance(v, bool):
            mean[k] = any(vals)
        elif isinstance(v, int | float):
            arr = np.array([np.nan if x is None else x for x in vals], dtype=float)
            mean[k] = float(np.nanmean(arr)) if np.isfinite(arr).any() else None
            std[k] = float(np.nanstd(arr)) if np.isfinite(arr).any() else None
        elif isinstance(v, list):
            arr = np.array([[np.nan if x is None else x for x in m[k]] for m in per_seed], dtype=float)
            with np.errstate(all="ignore"):
                mean[k] = [None if not np.isfinite(x) else float(x) for x in np.nanmean(arr, axis=0)]
                std[k] = [None if not np.isfinite(x) else float(x) for x in np.nanstd(arr, axis=0)]
        else:
            mean[k] = v if len({json.dumps(x, default=str) for x in vals}) == 1 else vals
    return mean, std


def scenario_facts(sc, bound) -> dict:
    """The scenario's settings and scale figures the report quotes (so none is a constant)."""
    v = sc.vehicle
    m = np.array([v.m11, v.m22, v.m33])
    facts = scale_figures(sc, bound)
    facts.update(sample_time=sc.simulation.sample_time, dt=sc.simulation.dt,
                 initial_state=list(v.initial_state.model_dump().values()),
                 pefc_velocity_gain=[float(x) for x in np.asarray(sc.controller.pefc.delta) / m],
                 aofc_surface_gain=[float(x) for x in sc.controller.aofc.surface_gain])
    return facts


def reproduce(out: str | Path = "out/reproduce", seeds: int = 1, scenario=None,
              controllers=DEFAULT_CONTROLLERS, progress=None) -> dict:
    """Run the study and write everything into ``out``; returns the metrics.json content.

    ``progress(advance: int, description: str)`` is called as work proceeds (one unit per
    simulation and per lower-bound evaluation).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = scenario if scenario is not None else builtin_scenario("paper")
    controllers = list(controllers)
    t0 = time.perf_counter()
    runs: dict[str, list[dict]] = {c: [] for c in controllers}
    datasets: dict[str, object] = {}
    bounds = []
    for seed in range(seeds):
        sc = _with_seed(base, seed)
        for c in controllers:
            res = simulate(sc, controller=c)
            m = dict(res.metrics)
            m["thrust_effective"] = effective_thrust(res.dataset)
            m["thrust_effective_total"] = float(sum(m["thrust_effective"]))
            runs[c].append(m)
            if seed == 0:
                datasets[c] = res.dataset
            if progress:
                progress(1, f"seed {seed}: {c}")
        bounds.append(lower_bound(sc))
        if progress:
            progress(1, f"seed {seed}: lower bound")

    lb_totals = [b.totals() for b in bounds]
    lb_mean, lb_std = _aggregate(lb_totals)
    result = {"scenario": base.name, "seeds": seeds, "controllers": {}, "lower_bound": lb_mean,
              "lower_bound_std": lb_std, "paper": PAPER_TABLE2,
              "lower_bound_infeasible_intervals_seed0": bounds[0].infeasible_intervals,
              "scenario_facts": scenario_facts(_with_seed(base, 0), bounds[0]),
              "mechanisms": {c: pefc_mechanisms(ds, base) for c, ds in datasets.items()
                             if has_pefc_diagnostics(ds)}}
    for c in controllers:
        per_seed = runs[c]
        for m, b, aofc in zip(per_seed, lb_totals,
                              runs.get("aofc", [None] * seeds), strict=True):
            m["share_of_aofc"] = (m["thrust_applied_total"] / aofc["thrust_applied_total"]
                                  if aofc else None)
            m["share_of_aofc_command"] = (m["thrust_command_total"] / aofc["thrust_command_total"]
                                          if aofc else None)
            m["share_of_aofc_effective"] = (m["thrust_effective_total"] / aofc["thrust_effective_total"]
                                            if aofc else None)
            m["lower_bound_ratio"] = m["thrust_applied_total"] / b["strict_applied"]
            m["lower_bound_ratio_consistent"] = m["thrust_applied_total"] / b["consistent_applied"]
            m["lower_bound_ratio_command"] = m["thrust_command_total"] / b["strict_command"]
            m["update_frequency_share_of_aofc"] = (
                m["update_frequency"] / aofc["update_frequency"] if aofc else None)
        mean, std = _aggregate(per_seed)
        mean["std"] = std
        result["controllers"][c] = mean
    result["wall_time_s"] = time.perf_counter() - t0

    (out / "metrics.json").write_text(json.dumps(result, indent=2, default=json_default))
    (out / "table2.md").write_text(table2_markdown(result))
    make_figures(datasets, bounds[0], out)
    (out / "report.md").write_text(report_markdown(result))
    write_html(out / "report.html", report_title(result), report_sections(result, figures_dir=out),
               intro=report_intro(result))
    return result


__all__ = ["DEFAULT_CONTROLLERS", "FIGURES", "PAPER_TABLE2", "make_figures", "report_markdown", "reproduce",
           "scenario_facts", "table2_markdown"]
