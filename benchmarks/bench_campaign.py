"""Campaign throughput: runs/s, compute per run, 1 -> N worker efficiency, overhead.

    python benchmarks/bench_campaign.py              # 1000 runs of the 200 s paper scenario
    python benchmarks/bench_campaign.py --runs 200 --controller pefc --workers 1,2

A Monte Carlo over the paper scenario's faults (the `campaign example` draws) with one
controller, run through the local process pool with each worker count.  Figures:

- runs/s: runs / wall time of the campaign loop after the workers are ready;
- compute per run: mean time a worker spends on one run (build + simulate + metrics), and the
  simulation loop alone (``wall_time_s``);
- efficiency: (runs/s with N workers) / (N x runs/s with 1 worker);
- overhead: (workers x steady wall time - sum of compute) / sum of compute -- scheduling,
  transfer, writing the rows and idle tails, as a share of the run time;
- CPU share: worker CPU time / worker wall time during runs; below ~100 % the cores are
  shared with other processes, which the efficiency figure then reflects.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
import tomllib
from pathlib import Path


def build(controller: str, runs: int, duration: float):
    from marine_ftc.campaign import EXAMPLE, validate_campaign

    data = tomllib.loads(EXAMPLE)
    data.update(controllers=[controller], runs=runs, name="bench")
    data["fixed"] = {
        "simulation.duration": duration,
        "simulation.transient": min(10.0, duration / 2),
    }
    data["faults"]["onset"] = [0.0, min(60.0, 0.5 * duration)]
    return validate_campaign(data)


def measure(camp, workers: int) -> dict:
    from marine_ftc.campaign import run_campaign

    out = Path(tempfile.mkdtemp(prefix="bench-campaign-"))
    try:
        t0 = time.perf_counter()
        res = run_campaign(camp, out, workers=workers, progress=False, report=False)
        total = time.perf_counter() - t0
        df = res.table
    finally:
        shutil.rmtree(out, ignore_errors=True)
    steady = res.loop_s - max(0.0, res.startup_s - (total - res.elapsed_s))
    n = res.computed
    return {
        "workers": workers,
        "runs": n,
        "total_s": total,
        "loop_s": res.loop_s,
        "startup_s": res.startup_s,
        "steady_s": steady,
        "rate": n / steady,
        "compute_per_run_s": res.compute_s / n,
        "loop_per_run_s": float(df["wall_time_s"].mean()),
        "write_s": res.write_s,
        "cpu_share": float(df["worker_cpu_s"].sum() / df["worker_time_s"].sum()),
        "overhead": (workers * steady - res.compute_s) / res.compute_s,
        "errors": res.errors,
        "diverged": int(df["diverged"].sum()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="baseline")
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=200.0, help="scenario length, s")
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    args = ap.parse_args()

    from marine_ftc.campaign import warm_up_kernels

    warm_up_kernels()  # compile once here so that no worker compiles
    camp = build(args.controller, args.runs, args.duration)
    print(
        f"campaign: {args.runs} runs of the {args.duration:g} s paper scenario, random Table 1 "
        f"faults, controller {args.controller}"
    )
    results = []
    for w in (int(x) for x in args.workers.split(",")):
        r = measure(camp, w)
        results.append(r)
        print(
            f"workers {w}: {r['runs']} runs in {r['total_s']:.1f} s total "
            f"(start-up {r['startup_s']:.1f} s, steady {r['steady_s']:.1f} s) "
            f"-> {r['rate']:.2f} runs/s; "
            f"compute {1e3 * r['compute_per_run_s']:.0f} ms/run "
            f"(simulation loop {1e3 * r['loop_per_run_s']:.0f} ms); "
            f"writing {1e3 * r['write_s'] / r['runs']:.2f} ms/run; "
            f"overhead {100 * r['overhead']:.1f} % of run time; "
            f"workers got {100 * r['cpu_share']:.0f} % of a core while running; "
            f"{r['diverged']} diverged, {r['errors']} errors"
        )
    base = results[0]
    for r in results[1:]:
        eff = r["rate"] / (base["rate"] * r["workers"] / base["workers"])
        print(f"efficiency {base['workers']} -> {r['workers']} workers: {100 * eff:.0f} %")


if __name__ == "__main__":
    main()
