"""The tutorial (examples/tutorial.py, a jupytext script) runs end to end, so it never rots."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

TUTORIAL = Path(__file__).resolve().parents[1] / "examples" / "tutorial.py"


def test_the_tutorial_runs_and_writes_what_it_says(tmp_path):
    env = dict(os.environ, TUTORIAL_QUICK="1", TUTORIAL_OUT=str(tmp_path), MPLBACKEND="Agg")
    done = subprocess.run([sys.executable, str(TUTORIAL)], capture_output=True, text=True, env=env,
                          timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    out = done.stdout
    assert "refused: thrusters.theta_max: has 2 entries for 4 thrusters" in out
    for name in ("pefc", "aofc", "body-pd"):
        assert f"{name}" in out and "x the bound" in out
    assert (tmp_path / "trajectory_and_thrust.png").stat().st_size > 0
    assert (tmp_path / "campaign" / "runs.parquet").exists()
    # its own controller ran to the end and tracked (a PD without the faults' knowledge)
    line = next(ln for ln in out.splitlines() if ln.startswith("body-pd"))
    assert "diverged: False" in line
    assert float(line.split("RMS position ")[1].split(" m")[0]) < 1.0
    # and the benchmark card of the example package's PID, beside the references
    assert all(f"{k:5s} random-fault survival" in out for k in ("pefc", "aofc", "pid"))
    assert (tmp_path / "benchmark" / "report.html").exists()
