"""Re-check a campaign's regressions: lost for a reason, or lost at the edge?

A regression (:mod:`marine_ftc.campaign.compare`: a run one controller loses while another
holds) can sit where the closed loop is at the edge of what the thrusters allow. There the
outcome turns on details no user controls: an event-trigger decision or a latch taken one sample
earlier, and with them the last bit of a floating-point result -- a fused multiply-add on one
CPU is two roundings on another, so the same campaign on another machine can list other runs
(``docs/campaigns.md``, "Re-checking regressions").

:func:`recheck_regressions` runs every regression's run again for each controller it names,
``copies`` times, with the vehicle's initial pose moved by :data:`POSITION_OFFSET` in a random
direction and :data:`HEADING_OFFSET` of either sign (drawn from ``SeedSequence([run, k])``, so
a re-check is reproducible). Nothing else of the draw changes: faults, current, noise seed. Each
entry gains ``recheck`` (controller -> copies held) and ``recheck_copies``, and ``robust``:
True when every losing controller loses every copy and every holding one holds every copy.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.campaign.spec import Campaign
from marine_ftc.errors import MarineFTCError
from marine_ftc.scenario import validate_scenario
from marine_ftc.simulate import simulate

#: m, how far each copy's initial position is moved (a thousandth of the paper's tolerance)
POSITION_OFFSET = 1e-3
#: rad, how far each copy's initial heading is turned
HEADING_OFFSET = 1e-4


def perturbed_scenario(plan: CampaignPlan, run: int, controller: str, k: int) -> dict:
    """The scenario dict of copy ``k`` of (``run``, ``controller``): the run's own, with the
    initial pose moved as the module says."""
    data, _ = plan.scenario_dict(run, controller)
    data = copy.deepcopy(data)
    rng = np.random.default_rng(np.random.SeedSequence([run, k]))
    angle = float(rng.uniform(0.0, 2.0 * math.pi))
    sign = 1.0 if rng.random() < 0.5 else -1.0
    init = data["vehicle"]["initial_state"]
    init["x"] = float(init["x"]) + POSITION_OFFSET * math.cos(angle)
    init["y"] = float(init["y"]) + POSITION_OFFSET * math.sin(angle)
    init["psi"] = float(init["psi"]) + sign * HEADING_OFFSET
    return data


def copy_held(task: tuple[dict, str, str | None, float]) -> bool:
    """Survival of one copy, as a campaign counts it: built, bounded, steady RMS position
    below the threshold."""
    data, name, variant, threshold = task
    try:
        res = simulate(validate_scenario(data), controller=name, variant=variant,
                       record_scenario=False)
    except MarineFTCError:
        return False
    rms = res.metrics.get("rms_position_error_steady")
    return (not res.diverged) and rms is not None and math.isfinite(rms) and rms < threshold


def recheck_regressions(camp: Campaign, regressions: list[dict], copies: int,
                        workers: int = 0) -> None:
    """Add ``recheck``, ``recheck_copies`` and ``robust`` to every regression entry (in place):
    ``copies`` perturbed copies of its run for each controller it names, on ``workers``
    processes (0 or 1: in this process)."""
    if copies <= 0 or not regressions:
        return
    plan = CampaignPlan(camp)
    tasks, keys = [], []
    for reg in regressions:
        for ctrl in (*reg["lost"], *reg["held"]):
            spec = camp.controller(ctrl)
            for k in range(copies):
                tasks.append((perturbed_scenario(plan, reg["run"], ctrl, k), spec.name,
                              spec.variant, camp.survival_threshold))
                keys.append((reg["run"], ctrl))
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as pool:
            held = list(pool.map(copy_held, tasks, chunksize=max(1, copies)))
    else:
        held = [copy_held(t) for t in tasks]
    counts: dict[tuple[int, str], int] = {}
    for key, ok in zip(keys, held, strict=True):
        counts[key] = counts.get(key, 0) + int(ok)
    for reg in regressions:
        reg["recheck"] = {c: counts[(reg["run"], c)] for c in (*reg["lost"], *reg["held"])}
        reg["recheck_copies"] = copies
        reg["robust"] = (all(reg["recheck"][c] == 0 for c in reg["lost"])
                         and all(reg["recheck"][c] == copies for c in reg["held"]))
