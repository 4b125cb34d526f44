"""Speed of the simulation core (issue 2/3 figures).

    python benchmarks/bench_core.py [--repeat 5]

Prints, after compilation: us per RK4 plant step (compiled, and a plain-NumPy RK4 of the same
model measured in this run as the baseline, with the ratio), us per controller step for each
compiled controller, the whole 200 s paper run in-process for each controller, and the strict
lower bound on thrust of ``paper`` (:func:`marine_ftc.lower_bound.lower_bound`) against the
pefc run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from marine_ftc.controllers.dispatch import controller_step
from marine_ftc.lower_bound import lower_bound
from marine_ftc.scenario import builtin_scenario, compile_scenario
from marine_ftc.sim.inputs import compile_tables
from marine_ftc.sim.kernels import TickLog, advance, plant_work
from marine_ftc.simulate import run_inputs


def numpy_rk4_step(x, tau, d, plant, dt):
    """Plain NumPy RK4 of Eq. 1 with matrices, the way a straightforward script writes it."""
    M = np.diag(plant[:3])

    def f(x):
        psi, u, v, r = x[2], x[3], x[4], x[5]
        R = np.array([[np.cos(psi), -np.sin(psi), 0], [np.sin(psi), np.cos(psi), 0], [0, 0, 1]])
        nu = np.array([u, v, r])
        fx = np.array([-plant[1] * v * r - (plant[3] + plant[4] * abs(u)) * u,
                       plant[0] * u * r - (plant[5] + plant[6] * abs(v)) * v,
                       (plant[1] - plant[0]) * u * v - (plant[7] + plant[8] * abs(r)) * r])
        return np.concatenate([R @ nu, np.linalg.solve(M, tau + d - fx)])

    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    sc = builtin_scenario("paper")
    inp = compile_tables(sc)
    n = inp.theta_max.shape[0]
    work = plant_work(n)
    log = TickLog(*(np.zeros(k) for k in (n, 3, n, n, n, n, n)))
    cmd = np.array([100.0, 100.0, -100.0, -100.0])
    x = inp.x0.copy()
    steps = 200_000

    def plant_compiled():
        advance(x, cmd, 0, steps, inp.dt, inp.plant_bundle, inp.faults, inp.dist, work, log)

    plant_compiled()
    t_plant = best(plant_compiled, args.repeat) / steps * 1e6
    xs = inp.x0.copy()
    tau = inp.G @ cmd
    dd = np.zeros(3)
    k = 2000
    t0 = time.perf_counter()
    for _ in range(k):
        xs = numpy_rk4_step(xs, tau, dd, inp.plant, inp.dt)
    t_np = (time.perf_counter() - t0) / k * 1e6
    print(f"plant RK4 step: compiled {t_plant:.3f} us, plain NumPy {t_np:.1f} us "
          f"(ratio {t_np / t_plant:.0f}x)")

    runs = {}
    for name in ("baseline", "pefc", "pfc", "aofc"):
        inp_c = compile_scenario(sc, controller=name)
        ctrl = inp_c.controller
        res = run_inputs(inp_c)  # compile / warm
        nd = len(ctrl.diagnostic_names)
        xm, ref = res.dataset, inp_c.ref_tab
        states = np.stack([xm[v].values for v in ("x", "y", "psi", "u", "v", "r")], axis=1)
        cmd_out = np.zeros(n)
        diag = np.zeros(max(nd, 1))
        m = states.shape[0]

        def ctrl_steps(ctrl=ctrl, m=m, states=states, ref=ref, cmd_out=cmd_out, diag=diag):
            ctrl.reset()
            for j in range(m):
                controller_step(ctrl.kind, ctrl.params, ctrl.state, j * 0.01, states[j], ref[j],
                                cmd_out, diag)

        # Python-side loop overhead measured with a no-op kernel call pattern is included; so
        # also report the in-loop figure: (run time - plant time) / ticks.
        t_run = best(lambda inp_c=inp_c: run_inputs(inp_c), args.repeat)
        per_ctrl = (t_run - t_plant * 1e-6 * inp_c.n_ticks * inp_c.n_sub) / inp_c.n_ticks * 1e6
        t_py = best(ctrl_steps, 1) / m * 1e6
        print(f"{name:9s} whole 200 s run {t_run:.3f} s in-process; controller step in the "
              f"compiled loop {per_ctrl:.2f} us (called from Python: {t_py:.2f} us)")
        runs[name] = t_run

    lower_bound(builtin_scenario("paper-fault-free"))  # numba caches warm
    t_lb = best(lambda: lower_bound(sc), args.repeat)
    print(f"lower bound of paper {t_lb:.3f} s ({t_lb / runs['pefc']:.1f}x the pefc run)")


if __name__ == "__main__":
    main()
