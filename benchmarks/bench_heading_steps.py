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
  windows and no error elsewhere (a floor no controller goes below);
- the steady RMS heading outside those windows, and the share of the steady squared position
  error that falls inside them;
- with ``aofc`` among the controllers, each one's command paired against AOFC's total: over the
  run, in the step windows, and what it would be with AOFC's command in the windows and its
  own elsewhere (the price of recovering the steps as AOFC does).

``--set pefc-fa:fault_aware.saturation=direction`` (repeatable; dotted key under the
controller's section, JSON value) measures a variant.
"""

from __future__ import annotations

import argparse
import json
import tomllib

import numpy as np

from marine_ftc.campaign import EXAMPLES, set_path
from marine_ftc.campaign.feasibility import feasibility_class
from marine_ftc.campaign.load import validate_campaign
from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.config.controllers import controller_entry
from marine_ftc.lower_bound import heading_step_bound, reference_heading_steps
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

_EXAMPLE = "random-faults"
WINDOW = 3.0  # s after each step (heading_step_bound's default window)


def _with(scenario, controller: str, sets: dict[str, object]):
    if not sets:
        return scenario
    d = scenario.model_dump(mode="json")
    for key, value in sets.items():
        set_path(d, f"controller.{controller_entry(controller).section}.{key}", value)
    return validate_scenario(d)


def step_figures(scenario, controller: str, sets: dict[str, object]) -> list[float]:
    """Heading figures of one run, then its command (N s) in the step windows and outside."""
    ds = simulate(_with(scenario, controller, sets), controller, record_scenario=False).dataset
    t = ds["time"].values
    ts = float(t[1] - t[0])
    steady = t >= scenario.simulation.transient
    total = float(np.sum(ds["e3"].values[steady] ** 2) * ts)
    span = float(t[steady][-1] - t[steady][0])
    steps = [tk for tk in reference_heading_steps(ds) if tk >= scenario.simulation.transient]
    rows = [heading_step_bound(scenario, ds, tk) for tk in steps]
    run = sum(r.ise_run for r in rows)
    bound = sum(r.ise_bound for r in rows)
    near = np.zeros(t.shape, bool)
    for tk in steps:
        near |= (t > tk) & (t <= tk + WINDOW)
    cmd = np.abs(ds["command"].values).sum(axis=1) * ts
    e3 = ds["e3"].values
    pos2 = ds["e1"].values ** 2 + ds["e2"].values ** 2
    off = steady & ~near
    return [run / total, run / bound, np.sqrt(total / span), np.sqrt(bound / span),
            float(cmd[near].sum()), float(cmd[~near].sum()),
            float(np.sqrt(np.mean(e3[off] ** 2))), float(pos2[steady & near].sum() / pos2[steady].sum())]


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
    paired, outside = [], []
    for label, scenarios in cases:
        figs = {c: np.array([step_figures(sc, c, sets.get(c, {})) for sc in scenarios]) for c in ctrls}
        for c in ctrls:
            f = np.median(figs[c], axis=0)
            print(f"| {label} | {_label(c, sets)} | {f[0]:.3f} | {f[1]:.2f} | {f[2]:.5f} | {f[3]:.5f} |")
            outside.append((label, _label(c, sets), f[6], f[7]))
        if "aofc" in figs:
            ao = figs["aofc"]
            ao_total = ao[:, 4] + ao[:, 5]
            for c in ctrls:
                f = figs[c]
                paired.append((label, _label(c, sets), np.median((f[:, 4] + f[:, 5]) / ao_total),
                               np.median(f[:, 4] / ao_total), np.median((f[:, 5] + ao[:, 4]) / ao_total)))
    print("\nOutside the step windows, and the position error in them (medians):\n")
    print("| case | controller | steady RMS heading outside the windows (rad) "
          "| share of steady e1^2 + e2^2 in the windows |")
    print("|---|---|---|---|")
    for row in outside:
        print(f"| {row[0]} | {row[1]} | {row[2]:.5f} | {row[3]:.3f} |")
    if paired:
        print("\nCommand (integral of |saturated command|), paired medians over AOFC's total:\n")
        print("| case | controller | whole run | in the step windows | outside them + AOFC's in them |")
        print("|---|---|---|---|---|")
        for row in paired:
            print(f"| {row[0]} | {row[1]} | {row[2]:.3f} | {row[3]:.3f} | {row[4]:.3f} |")


def _label(c: str, sets: dict[str, dict[str, object]]) -> str:
    return c + (" " + ", ".join(f"{k}={v}" for k, v in sets[c].items()) if sets.get(c) else "")


if __name__ == "__main__":
    main()
