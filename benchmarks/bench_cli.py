"""Whole-process wall time of everyday commands, against a bare Python start measured in the
same run (the floor no command can beat).

    python benchmarks/bench_cli.py [--repeat 5]            # warm caches
    python benchmarks/bench_cli.py --repeat 3 --cold 1     # also `reproduce` with empty caches
    python benchmarks/bench_cli.py --only run,reproduce    # a subset (names below)

Prints the median of ``--repeat`` runs of each command (after one warm-up run, so numba's
cache is warm) and its ratio to ``python -c pass``.  ``check-outside`` is ``check calm`` with
an outside Python controller (the example package ``examples/marine-ftc-pid``; skipped when
it is not installed), which loads no numba.  ``--cold N`` adds ``marine-ftc reproduce
--seeds 1`` with an empty cache, N times: each run points ``MARINE_FTC_CACHE`` at a fresh
directory, so numba compiles every kernel again (what a fresh install pays once); the OS file
cache stays warm.  Targets (issue "fast CLI"): run paper <= 1.5 s, check <= 0.5 s, reproduce
--seeds 1 <= 8 s warm and <= 40 s cold.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PY = [sys.executable]
CLI = [sys.executable, "-m", "marine_ftc.cli"]


def wall_time(cmd: list[str], env: dict | None = None) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, check=False, env=env)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr.decode()[-2000:]}")
    return elapsed


def median_time(cmd: list[str], repeat: int) -> float:
    wall_time(cmd)  # warm-up (caches)
    return statistics.median(wall_time(cmd) for _ in range(repeat))


def cold_time(cmd: list[str], repeat: int) -> float:
    """Median over ``repeat`` runs, each with an empty marine-ftc (numba) cache."""
    times = []
    for _ in range(repeat):
        cache = Path(tempfile.mkdtemp(prefix="bench-cli-cache-"))
        env = dict(os.environ, MARINE_FTC_CACHE=str(cache))
        env.pop("NUMBA_CACHE_DIR", None)
        try:
            times.append(wall_time(cmd, env))
        finally:
            shutil.rmtree(cache, ignore_errors=True)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cold", type=int, default=0, help="cold `reproduce --seeds 1` runs (0: none)")
    ap.add_argument("--only", default="", help="comma-separated subset: check, check-outside, "
                    "controllers, export, example, run, reproduce")
    args = ap.parse_args()
    out = Path(tempfile.mkdtemp())
    commands = {
        "python -c pass": ("", [*PY, "-c", "pass"]),
        "marine-ftc check paper": ("check", [*CLI, "check", "paper"]),
        "marine-ftc check calm (outside PID)": ("check-outside", [*CLI, "check", "calm", "--controller",
                                                                  "marine_ftc_pid.pid:PIDController"]),
        "marine-ftc controllers": ("controllers", [*CLI, "controllers"]),
        "marine-ftc scenario export paper": ("export", [*CLI, "scenario", "export", "paper"]),
        "marine-ftc campaign example": ("example", [*CLI, "campaign", "example"]),
        "marine-ftc run paper": ("run", [*CLI, "run", "paper", "--out", str(out / "run")]),
        "marine-ftc reproduce --seeds 1": ("reproduce", [*CLI, "reproduce", "--seeds", "1",
                                                          "--out", str(out / "reproduce")]),
    }
    only = {s.strip() for s in args.only.split(",") if s.strip()}
    if importlib.util.find_spec("marine_ftc_pid") is None:
        print("marine-ftc check calm (outside PID): skipped (pip install -e examples/marine-ftc-pid)")
        commands.pop("marine-ftc check calm (outside PID)")
    floor = None
    for name, (key, cmd) in commands.items():
        if key and only and key not in only:
            continue
        t = median_time(cmd, args.repeat)
        floor = floor or t
        print(f"{name:38s} {t:7.3f} s  ({t / floor:6.1f}x python -c pass)", flush=True)
    if args.cold:
        name = "marine-ftc reproduce --seeds 1 (cold)"
        t = cold_time(commands["marine-ftc reproduce --seeds 1"][1], args.cold)
        print(f"{name:38s} {t:7.3f} s  ({t / floor:6.1f}x python -c pass)")


if __name__ == "__main__":
    main()
