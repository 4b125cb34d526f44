"""Issue-6 figures: PEFC-FA against AOFC and the strict lower bound, and the ablation.

    python benchmarks/bench_pefc_fa.py [--seeds 20] [--ablation-seeds 5]

Prints (Markdown) the per-controller means over seeds of the paper scenario, the targets
(update frequency <= 20 %, commanded thrust <= 60 % of AOFC's, applied thrust <= 1.2 x the strict
lower bound and <= AOFC's, steady RMS position/heading errors <= AOFC's, bounded), then the
ablation table: each PEFC-FA part switched off in turn.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from marine_ftc.lower_bound import lower_bound
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

KEYS = ("thrust_applied_total", "thrust_command_total", "update_frequency",
        "rms_position_error_steady", "rms_heading_error_steady", "saturated_share_steady")

#: the fifth session's candidate defaults B and C (docs/pefc_fa.md, "Robust survival"), not kept
_B = {"fault_aware.forgetting": 0.995, "fault_aware.fallback_heading": 0.1,
      "fault_aware.fallback_delta": [4690.0, 5800.0, 54960.0]}
_C = {**_B, "fault_aware.fallback_delta": [4690.0, 5800.0, 16000.0]}
#: the fallback of the defaults before the eighth session: on the errors only, the pefc law (G^+),
#: no escape (docs/pefc_fa.md, "The escape"); the variants of the sixth and seventh sessions
#: below are set on top of it, as they were measured
_PREVIOUS_FALLBACK = {"fault_aware.fallback_capability": 0.0, "fault_aware.fallback_law": "pefc",
                      "fault_aware.fallback_aofc_escape_rate": 0.0,
                      "fault_aware.fallback_aofc.surface_gain": [2.0, 2.0, 40.0]}
#: the sixth session's candidate: AOFC's law in a fallback from 0.5 m, armed once settled
_AOFC_FALLBACK = {**_PREVIOUS_FALLBACK, "fault_aware.fallback_law": "aofc",
                  "fault_aware.fallback_after_settling": True, "fault_aware.fallback_position": 0.5}
#: the seventh session's candidate K: the fallback also on the identified capability, on AOFC's law
_CAPABILITY = {**_PREVIOUS_FALLBACK, "fault_aware.fallback_capability": 0.2, "fault_aware.fallback_law": "aofc"}

ABLATION = (
    ("full PEFC-FA", {}),
    ("identification off", {"fault_aware.identification": False}),
    ("fault-aware allocation off (G+)", {"fault_aware.allocation": False}),
    ("dead-thruster latch off", {"fault_aware.dead_latch": False}),
    ("observer without identified zeta", {"fault_aware.observer_uses_identified": False}),
    ("quadratic allocation term off", {"fault_aware.l2_weight": 0.0}),
    ("event trigger off", {"trigger.enabled": False}),
    ("paper's delta (12000, 10000, 16000)", {"delta": [12000.0, 10000.0, 16000.0]}),
    ("latch re-test off (permanent latch)", {"fault_aware.latch_retest": False}),
    ("pseudo-inverse fallback off", {"fault_aware.fallback": False}),
    ("compensation filter 1 s (before issue 10)", {"observer.filter_time_constant": 1.0}),
    ("trigger m = 1 (before issue 10)", {"trigger.m": 1.0}),
    ("PEFC-FA before issue 10 (all eight off)", {"fault_aware.latch_retest": False, "fault_aware.fallback": False,
                                                 "observer.filter_time_constant": 1.0, "trigger.m": 1.0,
                                                 "delta": [3000.0, 2500.0, 4000.0],
                                                 "fault_aware.saturation": "priority", "reference_preview": 0.0,
                                                 "fault_aware.latch_excitation_window": 0.0}),
    # issue 11 (off by default): the filtered regression and its thruster-lag model switched on
    ("filtered regression 0.5 s (issue 11, on)", {"fault_aware.regression_filter": 0.5}),
    ("filtered regression 0.5 s + lag model 0.1 s (on)", {"fault_aware.regression_filter": 0.5,
                                                          "fault_aware.thruster_lag": 0.1}),
    ("compensation filter 0.5 s (holds the BlueROV2)", {"observer.filter_time_constant": 0.5}),
    # heading steps (docs/pefc_fa.md, "Heading"): the two defaults changed there, undone, and
    # the transient stiffness (off by default) on
    ("saturation by priority (before the heading change)", {"fault_aware.saturation": "priority"}),
    ("yaw delta 4000 (before the heading change)", {"delta": [3000.0, 2500.0, 4000.0]}),
    ("both, no preview (the defaults before the heading change)", {"fault_aware.saturation": "priority",
                                                                   "delta": [3000.0, 2500.0, 4000.0],
                                                                   "reference_preview": 0.0}),
    ("transient_delta_3 = 50000 (on)", {"transient_delta": [0.0, 0.0, 50000.0]}),
    ("delta_3 = 55000 + saturation = direction (on)", {"delta": [3000.0, 2500.0, 55000.0],
                                                       "fault_aware.saturation": "direction"}),
    # robust survival (docs/pefc_fa.md): the fifth session's candidates, one key at a time and
    # whole, and the fallback's rotation law (all off by default)
    ("forgetting 0.995 (on)", {"fault_aware.forgetting": 0.995}),
    ("fallback from 0.1 rad (on)", {"fault_aware.fallback_heading": 0.1}),
    ("fallback on AOFC's gains M K (on)", {"fault_aware.fallback_delta": [4690.0, 5800.0, 54960.0]}),
    ("candidate B: all three (on)", _B),
    ("candidate C: B with PEFC's yaw delta in the fallback (on)", _C),
    ("fallback_rotation (on)", {"fault_aware.fallback_rotation": True}),
    # today's fallback (docs/pefc_fa.md, "The escape", eighth session), one part off at a time,
    # the whole of it back to the fourth session's, and the position escape (off) on
    ("fallback on the errors only (fallback_capability 0)", {"fault_aware.fallback_capability": 0.0}),
    ("pefc law (G^+) in the fallback", {"fault_aware.fallback_law": "pefc"}),
    ("the eighth session's yaw gain 20 1/s in the fallback",
     {"fault_aware.fallback_aofc.surface_gain": [2.0, 2.0, 20.0]}),
    ("escape rate off", {"fault_aware.fallback_aofc_escape_rate": 0.0}),
    ("the fallback before the eighth session (all four back)", _PREVIOUS_FALLBACK),
    ("escape 3 x the thresholds (on)", {"fault_aware.fallback_aofc_escape": 3.0}),
    # the reference preview (docs/pefc_fa.md, "Reference preview", ninth session)
    ("reference preview off (before the ninth session)", {"reference_preview": 0.0}),
    ("reference preview 0.8 s (on)", {"reference_preview": 0.8}),
    ("reference preview 1.6 s (on)", {"reference_preview": 1.6}),
    # the fallback's end level and the latch's excitation window (docs/pefc_fa.md, tenth session)
    ("fallback ends at the start level (end level 0)", {"fault_aware.fallback_capability_end": 0.0}),
    ("every commanded sample counts toward the latch (window 0)", {"fault_aware.latch_excitation_window": 0.0}),
    ("both (the ninth session's defaults)", {"fault_aware.fallback_capability_end": 0.0,
                                             "fault_aware.latch_excitation_window": 0.0}),
    ("latch window 1 s (on)", {"fault_aware.latch_excitation_window": 1.0}),
    # the lateral lead (docs/pefc_fa.md, "The lateral lead", twelfth session)
    ("lateral lead off (yaw share 1: before the twelfth session)", {"fault_aware.fallback_aofc_lead_yaw": 1.0}),
    # the infeasibility start (docs/pefc_fa.md, "The infeasibility start", thirteenth session)
    ("infeasibility start off (share 1: before the thirteenth session)", {"fault_aware.fallback_infeasible": 1.0}),
    # the start transient's law (docs/pefc_fa.md, "The start transient's law", fourteenth session)
    ("start-transient fallback on the pefc law (before the fourteenth session)",
     {"fault_aware.fallback_aofc_escape_transient": True}),
    ("AOFC fallback on the reference itself (fourteenth to eighteenth sessions)",
     {"fault_aware.fallback_aofc_without_preview": True}),
    # the lead's memory (docs/pefc_fa.md, "The lead's memory", fifteenth session)
    ("lead without memory (before the fifteenth session)", {"fault_aware.fallback_aofc_lead_memory": 0.0}),
    # the lag's line of sight (docs/pefc_fa.md, "The lag's line of sight", sixteenth session)
    ("lag's line of sight off (before the sixteenth session)", {"fault_aware.fallback_aofc_lag_lookahead": 0.0}),
    # its lookahead and turn limit (docs/pefc_fa.md, "A shorter line of sight with a turn limit", twentieth)
    ("line of sight over 5 m, no turn limit (sixteenth to nineteenth sessions)",
     {"fault_aware.fallback_aofc_lag_lookahead": 5.0, "fault_aware.fallback_aofc_lag_turn_max": 0.0}),
    ("line of sight without its turn limit", {"fault_aware.fallback_aofc_lag_turn_max": 0.0}),
    # the probing re-test (docs/pefc_fa.md, "The probing re-test", twenty-second session)
    ("re-test on trust, no probe (before the twenty-second session)", {"fault_aware.retest_probe": 0.0}),
    ("AOFC fallback's disturbance compensation (on)", {"fault_aware.fallback_aofc_disturbance": 1.0}),
    # yaw first in the AOFC fallback's saturation (docs/pefc_fa.md, "Yaw first", eighteenth session)
    ("AOFC fallback's yaw first from 0.1-0.3 rad (on)", {"fault_aware.fallback_aofc_yaw_first": [0.1, 0.3]}),
    # on the fallback before the eighth session: the AOFC fallback (docs/pefc_fa.md, "The AOFC
    # fallback", sixth session) and the capability fallback ("The capability fallback", seventh)
    ("previous fallback + AOFC's law", {**_PREVIOUS_FALLBACK, "fault_aware.fallback_law": "aofc"}),
    ("previous fallback + AOFC's law from 0.5 m after settling", _AOFC_FALLBACK),
    ("previous fallback + the capability 0.2", {**_PREVIOUS_FALLBACK, "fault_aware.fallback_capability": 0.2}),
    ("previous fallback + capability 0.2 + AOFC's law (K)", _CAPABILITY),
    ("previous fallback + capability 0.2, AOFC's law only in the fallback it starts (H)",
     {**_PREVIOUS_FALLBACK, "fault_aware.fallback_capability": 0.2,
      "fault_aware.fallback_capability_law": "aofc"}),
)


def scenario(seed: int, over: dict | None = None):
    d = builtin_scenario("paper").model_dump(mode="json")
    d["simulation"]["seed"] = seed
    for k, v in (over or {}).items():
        node = d["controller"]["pefc_fa"]
        ks = k.split(".")
        for kk in ks[:-1]:
            node = node[kk]
        node[ks[-1]] = v
    return validate_scenario(d)


def mean_metrics(name, seeds, over=None):
    rows = [simulate(scenario(s, over), controller=name).metrics for s in range(seeds)]
    out = {k: float(np.mean([r[k] for r in rows])) for k in KEYS}
    out["diverged"] = int(sum(r["diverged"] for r in rows))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--ablation-seeds", type=int, default=5)
    args = ap.parse_args()
    t0 = time.perf_counter()
    bound = float(np.mean([lower_bound(scenario(s)).strict_applied for s in range(args.seeds)]))
    res = {c: mean_metrics(c, args.seeds) for c in ("aofc", "pefc", "pfc", "pefc-fa")}
    print(f"## Paper scenario, {args.seeds} seeds (means)\n")
    print("| controller | applied (N s) | command (N s) | command / AOFC | applied / strict bound | "
          "update freq. | RMS pos. steady (m) | RMS heading steady (rad) | saturated steady | diverged |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    ao = res["aofc"]
    for c, m in res.items():
        print(f"| {c} | {m['thrust_applied_total']:.0f} | {m['thrust_command_total']:.0f} | "
              f"{m['thrust_command_total'] / ao['thrust_command_total']:.3f} | "
              f"{m['thrust_applied_total'] / bound:.3f} | {m['update_frequency']:.3f} | "
              f"{m['rms_position_error_steady']:.4f} | {m['rms_heading_error_steady']:.4f} | "
              f"{m['saturated_share_steady']:.3f} | {m['diverged']} |")
    fa = res["pefc-fa"]
    print(f"\nstrict lower bound (applied), mean: {bound:.0f} N s\n")
    print("Targets for pefc-fa:")
    checks = [
        ("update frequency <= 0.20", fa["update_frequency"] <= 0.20),
        ("command <= 0.60 x AOFC", fa["thrust_command_total"] <= 0.60 * ao["thrust_command_total"]),
        ("applied <= 1.2 x strict bound", fa["thrust_applied_total"] <= 1.2 * bound),
        ("applied <= AOFC", fa["thrust_applied_total"] <= ao["thrust_applied_total"]),
        ("RMS position <= AOFC", fa["rms_position_error_steady"] <= ao["rms_position_error_steady"]),
        ("RMS heading <= AOFC", fa["rms_heading_error_steady"] <= ao["rms_heading_error_steady"]),
        ("bounded in every seed", fa["diverged"] == 0),
    ]
    for text, ok in checks:
        print(f"- {text}: {'met' if ok else 'NOT met'}")
    print(f"\n## Ablation ({args.ablation_seeds} seeds, means)\n")
    print("| variant | applied (N s) | command (N s) | update freq. | RMS pos. (m) | RMS heading (rad) | "
          "saturated | diverged |")
    print("|---|---|---|---|---|---|---|---|")
    for label, over in ABLATION:
        m = mean_metrics("pefc-fa", args.ablation_seeds, over)
        print(f"| {label} | {m['thrust_applied_total']:.0f} | {m['thrust_command_total']:.0f} | "
              f"{m['update_frequency']:.3f} | {m['rms_position_error_steady']:.4f} | "
              f"{m['rms_heading_error_steady']:.4f} | {m['saturated_share_steady']:.3f} | {m['diverged']} |")
    print(f"\n(wall time {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
