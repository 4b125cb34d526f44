"""Where the steady heading error comes from, and what physics allows (issue 10).

    python benchmarks/bench_heading_steps.py [--draws 20] [--seed 2024] [--controllers aofc,pefc,pefc-fa]
        [--set pefc-fa:KEY=VALUE ...]

The paper's trajectory (Eq. 58) joins its arcs and lines without a common tangent: the reference
heading steps by 0.0555 rad at 53, 62, 118 and 127 s.  For the `paper` built-in and the first
``--draws`` feasible draws of the random-fault campaign (``--seed``), per controller (medians
over draws):

- the share of the steady (t >= transient) integral of e3^2 that falls in the 3 s after those
  steps;
- the run's integral over those windows against the yaw-only lower bound
  (:func:`marine_ftc.lower_bound.heading_step_bound`: the least any allocation of these
  thrusters can reach from the run's own state at each step, surge and sway ignored);
- the steady RMS heading error, and the RMS it would have with exactly the bound in the step
  windows and no error elsewhere (a floor no controller goes below).

``--set pefc-fa:fault_aware.saturation=direction`` (repeatable; dotted key under the
controller's section, JSON value) measures a variant.
"""

from __future__ import annotations

import argparse
import json
import tomllib

import numpy as np

from marine_ftc.campaign import EXAMPLES
from marine_ftc.campaign.feasibility import feasibility_class
from marine_ftc.campaign.load import validate_campaign
from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.lower_bound import heading_step_bound, reference_heading_steps
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

_EXAMPLE = "random-faults"
_SECTION = {"pefc-fa": "pefc_fa", "pefc": "pefc", "pfc": "pefc", "aofc": "aofc", "baseline": "baseline"}


def _with(scenario, controller: str, sets: dict[str, object]):
    if not sets:
        return scenario
    d = scenario.model_dump(mode="json")
    for key, value in sets.items():
        node = d["controller"][_SECTION[controller]]
        *parents, leaf = key.split(".")
        for k in parents:
            node = node[k]
        node[leaf] = value
    return validate_scenario(d)


def step_figures(scenario, controller: str, sets: dict[str, object]) -> list[float]:
    ds = simulate(_with(scenario, controller, sets), controller, record_scenario=False).dataset
    t = ds["time"].values
    ts = float(t[1] - t[0])
    steady = t >= scenario.simulation.transient
    total = float(np.sum(ds["e3"].values[steady] ** 2) * ts)
    span = float(t[steady][-1] - t[steady][0])
    rows = [heading_step_bound(scenario, ds, tk) for tk in reference_heading_steps(ds)
            if tk >= scenario.simulation.transient]
    run = sum(r.ise_run for r in rows)
    bound = sum(r.ise_bound for r in rows)
    return [run / total, run / bound, np.sqrt(total / span), np.sqrt(bound / span)]


def feasible_draws(seed: int, draws: int):
    """The first ``draws`` feasible draws of the built-in random-fault campaign with ``seed``."""
    data = tomllib.loads(EXAMPLES[_EXAMPLE])
    data.update(seed=seed, runs=max(4 * draws, 40))
    plan = CampaignPlan(validate_campaign(data))
    out = []
    for run in range(plan.n_runs):
        sc = validate_scenario(plan.scenario_dict(run, plan.campaign.controllers[0].key)[0])
        if feasibility_class(sc) == "feasible":
            out.append((run, sc))
        if len(out) == draws:
            break
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--controllers", default="aofc,pefc,pefc-fa")
    ap.add_argument("--set", action="append", default=[], metavar="CONTROLLER:KEY=VALUE")
    a = ap.parse_args()
    ctrls = a.controllers.split(",")
    sets: dict[str, dict[str, object]] = {c: {} for c in ctrls}
    for item in a.set:
        c, _, kv = item.partition(":")
        k, _, v = kv.partition("=")
        sets.setdefault(c, {})[k] = json.loads(v)
    print("| case | controller | share of steady e3^2 in the 3 s after the steps | step windows: run / bound "
          "| steady RMS heading (rad) | floor from the bound (rad) |")
    print("|---|---|---|---|---|---|")
    cases = [("paper", [builtin_scenario("paper")])]
    if a.draws > 0:
        cases.append((f"random faults, seed {a.seed}, {a.draws} feasible draws (medians)",
                      [sc for _, sc in feasible_draws(a.seed, a.draws)]))
    for label, scenarios in cases:
        for c in ctrls:
            f = np.median(np.array([step_figures(sc, c, sets.get(c, {})) for sc in scenarios]), axis=0)
            name = c + (" " + ", ".join(f"{k}={v}" for k, v in sets[c].items()) if sets.get(c) else "")
            print(f"| {label} | {name} | {f[0]:.3f} | {f[1]:.2f} | {f[2]:.5f} | {f[3]:.5f} |")


if __name__ == "__main__":
    main()
