"""Issue-3 figures over noise seeds: repaired PEFC vs PFC on the paper scenario.

    python benchmarks/bench_pefc_targets.py [--seeds 20] [--scenario paper]

Prints per-controller mean/max of the steady-state RMS position and heading errors, the
steady-state saturated share (any thruster, and without the stuck thruster), update
frequency, thrust (applied and command), divergences, and PEFC/PFC ratios.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from marine_ftc.scenario import builtin_scenario
from marine_ftc.simulate import simulate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--controllers", default="pefc,pfc")
    ap.add_argument("--differentiator-L", type=float, default=None,
                    help="override [controller.pefc.observer] differentiator_L")
    args = ap.parse_args()
    base = builtin_scenario(args.scenario)
    if args.differentiator_L is not None:
        obs = base.controller.pefc.observer.model_copy(update={"differentiator_L": args.differentiator_L})
        pefc = base.controller.pefc.model_copy(update={"observer": obs})
        base = base.model_copy(update={"controller": base.controller.model_copy(update={"pefc": pefc})})
    rows = {}
    t0 = time.perf_counter()
    for name in args.controllers.split(","):
        acc = []
        for seed in range(args.seeds):
            sc = base.model_copy(update={"simulation": base.simulation.model_copy(update={"seed": seed})})
            res = simulate(sc, controller=name)
            m = res.metrics
            sat_pt = np.array(m["saturated_share_per_thruster_steady"], dtype=float)
            ds = res.dataset
            raw = ds["command_raw"].values[ds["time"].values >= sc.simulation.transient]
            lim = np.asarray(ds.attrs["theta_max"], float)
            at_limit = np.sign(raw) * (np.abs(raw) >= lim * (1 - 1e-9))
            # bang-bang: a thruster jumping from one limit to the other between two samples
            reversals = float(((at_limit[1:] * at_limit[:-1]) < 0).any(axis=1).mean())
            acc.append(dict(
                diverged=m["diverged"], rms_pos=m["rms_position_error_steady"],
                rms_head=m["rms_heading_error_steady"], sat=m["saturated_share_steady"],
                sat_max_pt=float(np.max(sat_pt)), sat_pt=sat_pt, reversals=reversals,
                upd=m["update_frequency"],
                thr_app=m["thrust_applied_total"], thr_cmd=m["thrust_command_total"]))
        rows[name] = acc
    wall = time.perf_counter() - t0
    print(f"scenario {args.scenario}, {args.seeds} seeds, {wall:.1f} s")
    hdr = ("controller", "diverged", "rms_pos mean/max (m)", "rms_head mean/max (rad)",
           "sat any mean/max", "upd mean", "thrust applied", "thrust command")
    print(" | ".join(hdr))
    for name, acc in rows.items():
        a = {k: np.array([r[k] for r in acc], dtype=float) for k in acc[0] if k != "sat_pt"}
        print(f"{name} | {int(a['diverged'].sum())} | {a['rms_pos'].mean():.4f}/{a['rms_pos'].max():.4f} | "
              f"{a['rms_head'].mean():.4f}/{a['rms_head'].max():.4f} | "
              f"{a['sat'].mean():.3f}/{a['sat'].max():.3f} | {a['upd'].mean():.3f} | "
              f"{a['thr_app'].mean():.0f} | {a['thr_cmd'].mean():.0f}")
    for name, acc in rows.items():
        pt = np.mean([r["sat_pt"] for r in acc], axis=0)
        rev = np.mean([r["reversals"] for r in acc])
        print(f"{name}: steady saturated share per thruster {np.round(pt, 3).tolist()}, "
              f"limit-to-limit reversals per sample {rev:.4f}")
    if "pefc" in rows and "pfc" in rows:
        pe = {k: np.mean([r[k] for r in rows["pefc"]]) for k in ("upd", "rms_pos", "rms_head")}
        pf = {k: np.mean([r[k] for r in rows["pfc"]]) for k in ("upd", "rms_pos", "rms_head")}
        print(f"PEFC/PFC: update frequency {pe['upd'] / pf['upd']:.3f}, "
              f"rms position {pe['rms_pos'] / pf['rms_pos']:.3f}, rms heading {pe['rms_head'] / pf['rms_head']:.3f}")


if __name__ == "__main__":
    main()
