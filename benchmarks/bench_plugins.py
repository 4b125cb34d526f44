"""Speed of controllers from outside the package (the Python loop) against the compiled loop.

    python benchmarks/bench_plugins.py [--repeat 5]

One 200 s ``paper`` run (20 000 control ticks, 200 000 RK4 steps) per line, in-process, after
compilation (median of ``--repeat``): the built-in compiled ``baseline`` (compiled loop) as the
reference measured in this run, then through the Python loop: a trivial Python controller
(zero thrust: the loop's own cost), the same controller through the previous Python loop
(kept here only to measure it), and the example package's PID as plain Python, as a numba
kernel (``KernelController``) and with the SciPy box-constrained allocation. Each line gives
the wall time of ``simulate`` and of the loop alone, and the ratio to the compiled baseline.
The split of a Python run (controller step vs. the rest) is printed last. Target: <= 0.5 s per
run for a trivial Python controller.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from marine_ftc.scenario import builtin_scenario, compile_scenario
from marine_ftc.sim.kernels import DIV_COMMAND, advance, check_state, plant_work, run_logs, tick_log
from marine_ftc.simulate import simulate

TARGET_S = 0.5


class Zero:
    """The trivial controller: zero thrust (the Python loop's own cost)."""

    name = "zero"
    diagnostic_names = ()

    def __init__(self, n: int = 4):
        self.n_thrusters = n
        self._cmd = np.zeros(n)
        self._diag = np.zeros(0)

    def reset(self) -> None:
        pass

    def step(self, t, state, reference):
        return self._cmd, self._diag


def previous_python_loop(inp, ctrl):
    """The Python loop before the compiled plant generator: one numba call per tick with the
    bundles unboxed each time (for the comparison only)."""
    x = inp.x0.astype(np.float64).copy()
    logs = run_logs(inp.n_ticks, inp.theta_max.shape[0], len(ctrl.diagnostic_names))
    work = plant_work(inp.theta_max.shape[0])
    ts = inp.n_sub * inp.dt
    for j in range(inp.n_ticks):
        logs.x[j] = x
        cmd, diag = ctrl.step(j * ts, x.copy(), inp.ref_tab[j])
        cmd = np.asarray(cmd, dtype=np.float64)
        logs.command_raw[j] = cmd
        logs.diag[j] = diag
        if not np.all(np.isfinite(cmd)):
            return DIV_COMMAND
        advance(x, cmd, j * inp.n_sub, inp.n_sub, inp.dt, inp.plant_bundle, inp.faults, inp.dist,
                work, tick_log(logs, j))
        if check_state(x, inp.bounds):
            return 1
    return 0


def timed(fn, repeat: int) -> tuple[float, float]:
    """(median wall of fn(), median of the loop's own time fn() returns, or nan)."""
    fn()  # compile / load and warm
    walls, loops = [], []
    for _ in range(repeat):
        t = time.perf_counter()
        loop = fn()
        walls.append(time.perf_counter() - t)
        loops.append(loop)
    return statistics.median(walls), statistics.median(loops)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    sc = builtin_scenario("paper")

    def sim(controller):
        return lambda: simulate(sc, controller).wall_time_s

    def previous():
        inp = compile_scenario(sc, Zero())
        t = time.perf_counter()
        previous_python_loop(inp, inp.controller)
        return time.perf_counter() - t

    rows = [("baseline (built-in, compiled loop)", sim("baseline")),
            ("zero thrust, plain Python", sim(Zero())),
            ("zero thrust, previous Python loop", previous)]
    try:
        import marine_ftc_pid  # noqa: F401
        rows += [("pid (example), plain Python", sim("pid")),
                 ("pid-numba (example), KernelController", sim("pid-numba")),
                 ("pid-qp (example), Python + scipy lsq_linear", sim("pid-qp"))]
    except ImportError:
        print("(examples/marine-ftc-pid is not installed: pip install -e examples/marine-ftc-pid)")
    print(f"200 s paper run, median of {args.repeat}, after compilation")
    print(f"{'controller':46s} {'simulate':>9s} {'loop':>8s} {'x baseline':>10s}")
    ref = None
    results = {}
    for label, fn in rows:
        wall, loop = timed(fn, args.repeat)
        ref = wall if ref is None else ref
        results[label] = wall
        print(f"{label:46s} {wall:8.3f}s {loop:7.3f}s {wall / ref:9.1f}x")
    zero = results["zero thrust, plain Python"]
    print(f"target <= {TARGET_S} s for a trivial Python controller: {zero:.3f} s "
          f"({'met' if zero <= TARGET_S else f'missed by {zero - TARGET_S:.3f} s'})")
    if "pid (example), plain Python" in results:
        inp = compile_scenario(sc, "pid")
        ctrl = inp.controller
        ctrl.reset()
        x = inp.x0.copy()
        t = time.perf_counter()
        for j in range(inp.n_ticks):
            ctrl.step(j * 0.01, x, inp.ref_tab[j])
        step = time.perf_counter() - t
        total = results["pid (example), plain Python"]
        print(f"pid split: controller steps {step:.3f} s ({step / inp.n_ticks * 1e6:.1f} us/tick), "
              f"the rest (plant generator, buffers, dataset, metrics) {total - step:.3f} s")


if __name__ == "__main__":
    main()
