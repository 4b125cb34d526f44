"""Whole-process wall time of everyday commands, against a bare Python start measured in the
same run (the floor no command can beat).

    python benchmarks/bench_cli.py [--repeat 5]

Prints the median of ``--repeat`` runs of each command (after one warm-up run, so numba's
cache is warm) and its ratio to ``python -c pass``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PY = [sys.executable]
CLI = [sys.executable, "-m", "marine_ftc.cli"]


def median_time(cmd: list[str], repeat: int) -> float:
    subprocess.run(cmd, capture_output=True, check=False)  # warm-up (caches)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    out = Path(tempfile.mkdtemp())
    commands = {
        "python -c pass": [*PY, "-c", "pass"],
        "marine-ftc check paper": [*CLI, "check", "paper"],
        "marine-ftc controllers": [*CLI, "controllers"],
        "marine-ftc scenario export paper": [*CLI, "scenario", "export", "paper"],
        "marine-ftc campaign example": [*CLI, "campaign", "example"],
        "marine-ftc run paper": [*CLI, "run", "paper", "--out", str(out / "run")],
    }
    floor = None
    for name, cmd in commands.items():
        t = median_time(cmd, args.repeat)
        floor = floor or t
        print(f"{name:34s} {t:6.3f} s  ({t / floor:5.1f}x python -c pass)")


if __name__ == "__main__":
    main()
