"""PEFC-FA on the hard tuning draws, each run as perturbed copies (issue 10).

    python benchmarks/bench_hard_draws.py [--copies 8] [--workers 2] [--controller pefc-fa]
        [--set KEY=VALUE ...]

On a draw at the edge of what the thrusters allow, whether a controller holds the vehicle can
turn on an event-trigger decision one sample earlier: one run says little (run 99 of seed 11 is
held at 0.238 m as drawn and lost, ~39 m, with the start moved by 1 mm). This benchmark counts,
over :data:`HARD` -- the random-fault tuning draws (campaign seeds 2024, 11, 12) where pefc or
aofc holds the vehicle and pefc-fa, with the defaults of the fourth session or one of the
variants measured in the fifth, ended above 0.15 m or lost it -- how many of ``--copies`` copies
of each the controller holds. A copy is the run with the vehicle's initial pose moved by 1 mm
and 0.1 mrad (:func:`marine_ftc.campaign.recheck.perturbed_scenario`, the copies of ``campaign
compare --recheck``); survival as in a campaign (bounded, steady RMS position < 0.5 m).

``--set fault_aware.forgetting=0.99`` (repeatable; dotted key under the controller's section,
JSON value) measures a variant, on top of today's defaults. The twentieth and twenty-first
sessions' defaults are ``--set fault_aware.retest_probe=0`` (docs/pefc_fa.md, "The probing
re-test"); the nineteenth session's add
``--set fault_aware.fallback_aofc_lag_lookahead=5 --set fault_aware.fallback_aofc_lag_turn_max=0``
(docs/pefc_fa.md, "A shorter line of sight with a turn limit"); the sixteenth to eighteenth sessions'
add ``--set fault_aware.fallback_aofc_without_preview=true`` (docs/pefc_fa.md, "The AOFC
fallback on the preview again"); the fifteenth session's add ``--set
fault_aware.fallback_aofc_lag_lookahead=0`` (docs/pefc_fa.md, "The lag's line of
sight"); the fourteenth session's add ``--set fault_aware.fallback_aofc_lead_memory=0``
(docs/pefc_fa.md, "The lead's memory");
the thirteenth session's add ``--set fault_aware.fallback_aofc_escape_transient=true`` and
drop ``fallback_aofc_without_preview=true`` (their fallback ran on the preview, as today's;
docs/pefc_fa.md, "The start transient's law", "The AOFC fallback's reference"); the twelfth
session's add ``--set fault_aware.fallback_infeasible=1`` ("The infeasibility start");
the tenth and eleventh sessions' add ``--set fault_aware.fallback_aofc_lead_yaw=1`` ("The
lateral lead"); the ninth session's
(docs/pefc_fa.md, "The capability fallback's end level") are ``--set
fault_aware.fallback_capability_end=0 --set fault_aware.latch_excitation_window=0`` on top; the
eighth session's (docs/pefc_fa.md, "Reference preview") add ``--set reference_preview=0.0
--set 'fault_aware.fallback_aofc.surface_gain=[2.0,2.0,20.0]'``; the defaults before the
eighth session ("The escape") add ``--set fault_aware.fallback_capability=0 --set
'fault_aware.fallback_law="pefc"' --set fault_aware.fallback_aofc_escape_rate=0``. Prints the
held copies in all, per draw, and the draws never held. Tuning draws only: the held-out seeds
(2, 3, 5, 7, 9, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89, 97, 101,
103, 107, 109, 113, 127, 131, 137, 139, 149, 151, 157, 163, 167, 173, 179, 181, 191, 193, 197,
199, 211, 223, 227, 229, 233, 239, 241, 251, 257, 263, 269, 271, 277, 281, 283, 293, 307, 311, 313,
317, 331, 337, 347, 349, 353, 359, 367, 373, 379, 383) are not among them;
the next held-out report needs a seed not yet run (docs/pefc_fa.md, "Yaw first").

``--set-path controller.kinematic.law=\"rotation\"`` sets a key outside the controller's section
(by its full path; in the copies of ``--controller`` only).

``--draws families`` runs :data:`FAMILIES`, the draws of the eleventh session's table of the two
families of loss (docs/pefc_fa.md, "What stands in the way", eleventh session; several are
held-out draws, so it is a diagnosis, not a tuning set).

``--draws 7:121,7:373`` replaces the list (campaign seed:run): the held-out copies of
``docs/pefc_fa.md`` ("Robust survival") are

    python benchmarks/bench_hard_draws.py --draws 3:35,3:81,5:5,5:230,7:121,7:126,7:215,7:373,7:83,7:322
"""

from __future__ import annotations

import argparse
import json
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor

from marine_ftc.campaign import EXAMPLES, set_path
from marine_ftc.campaign.load import validate_campaign
from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.campaign.recheck import copy_held, perturbed_scenario
from marine_ftc.config.controllers import controller_entry

#: (campaign seed, run) of the hard tuning draws (module docstring)
HARD = (
    (2024, 11), (2024, 46), (2024, 75), (2024, 99),
    (11, 12), (11, 15), (11, 16), (11, 89), (11, 99), (11, 141), (11, 146), (11, 172),
    (12, 110), (12, 147), (12, 188), (12, 237), (12, 240), (12, 245), (12, 279), (12, 284),
    (12, 291), (12, 306), (12, 327), (12, 336), (12, 359), (12, 388),
)

#: the draws of docs/pefc_fa.md's table of the two families of loss (eleventh session): the
#: losses pefc holds, the ones aofc holds, and four that the eleventh session's defaults held
FAMILIES = (
    (12, 237), (12, 386), (53, 283), (11, 260), (103, 256), (109, 185), (109, 329),
    (53, 366), (2024, 173),
    (12, 358), (12, 4), (2024, 46), (11, 146),
)


def _plan(seed: int) -> CampaignPlan:
    data = tomllib.loads(EXAMPLES["random-faults"])
    data.update(seed=seed, runs=400, controllers=["pefc", "aofc", "pefc-fa"])
    return CampaignPlan(validate_campaign(data))


def tasks(controller: str, copies: int, sets: dict[str, object], draws=HARD,
          paths: dict[str, object] | None = None) -> list:
    plans = {seed: _plan(seed) for seed in {s for s, _ in draws}}
    out = []
    for seed, run in draws:
        for k in range(copies):
            d = perturbed_scenario(plans[seed], run, controller, k)
            for key, value in sets.items():
                set_path(d, f"controller.{controller_entry(controller).section}.{key}", value)
            for path, value in (paths or {}).items():
                set_path(d, path, value)
            out.append((d, controller, None, plans[seed].campaign.survival_threshold))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--copies", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controller", default="pefc-fa")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--set-path", action="append", default=[], metavar="PATH=VALUE",
                    help="a scenario key by its full dotted path, e.g. controller.kinematic.law=\"rotation\"")
    ap.add_argument("--draws", default="", metavar="SEED:RUN,...",
                    help="other draws than the hard tuning ones; `families`: the eleventh session's table")
    args = ap.parse_args()
    sets = {k: json.loads(v) for k, v in (s.split("=", 1) for s in args.set)}
    if args.draws == "families":
        draws = FAMILIES
    elif args.draws:
        draws = tuple(tuple(int(x) for x in d.split(":")) for d in args.draws.split(","))
    else:
        draws = HARD
    paths = {k: json.loads(v) for k, v in (s.split("=", 1) for s in args.set_path)}
    work = tasks(args.controller, args.copies, sets, draws, paths)
    t0 = time.perf_counter()
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            held = list(pool.map(copy_held, work, chunksize=args.copies))
    else:
        held = [copy_held(t) for t in work]
    per = [sum(held[i * args.copies:(i + 1) * args.copies]) for i in range(len(draws))]
    label = " ".join(args.set + args.set_path) or "defaults"
    which = "hard tuning draws" if draws == HARD else "draws"
    print(f"{args.controller} ({label}): held {sum(per)}/{len(held)} copies of {len(draws)} {which} "
          f"({time.perf_counter() - t0:.0f} s)")
    print("  per draw (seed:run=held):", " ".join(f"{s}:{r}={n}" for (s, r), n in zip(draws, per, strict=True)))
    print("  never held:", ", ".join(f"{s}:{r}" for (s, r), n in zip(draws, per, strict=True) if n == 0) or "none")


if __name__ == "__main__":
    main()
