# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # marine-ftc in twenty minutes
#
# A tour of the Python API: load and edit a scenario, run two controllers, plot from the
# xarray dataset, run a small campaign, then write a controller of your own and compare it.
# This file is a [jupytext](https://jupytext.readthedocs.io) script: run it as
# `python examples/tutorial.py`, or open it as a notebook with `jupytext --to notebook`.
# The test suite executes it (`tests/test_tutorial.py`), so every cell here works.
#
# Set `TUTORIAL_OUT` to choose where it writes (default `out/tutorial`), and
# `TUTORIAL_QUICK=1` for shorter runs (what the tests use).

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no screen needed
import matplotlib.pyplot as plt
import numpy as np

from marine_ftc.config import builtin_scenario, check_scenario, to_toml, validate_scenario

OUT = Path(os.environ.get("TUTORIAL_OUT", "out/tutorial"))
OUT.mkdir(parents=True, exist_ok=True)
QUICK = os.environ.get("TUTORIAL_QUICK") == "1"
DURATION = 60.0 if QUICK else 200.0

# %% [markdown]
# ## 1. A scenario
#
# A scenario is a validated, frozen description of a run: vehicle, thrusters, faults, current,
# reference and every controller's gains. The built-ins are the paper's study and variations;
# `to_toml` gives the complete, commented file that `marine-ftc check` and `marine-ftc run`
# read.

# %%
paper = builtin_scenario("paper")
print(paper.description)
print([f"{f.kind} on T{f.thruster} from {f.start:g} s" for f in paper.faults])
print(to_toml(paper).splitlines()[0])

# %% [markdown]
# Scenarios are frozen: edit a copy through its dict and validate it again. Validation is the
# same check `marine-ftc check` and `marine-ftc run` apply, so a bad edit is refused here with
# the field named.

# %%
data = paper.model_dump(mode="json")
data["simulation"]["duration"] = DURATION
data["faults"] = [f for f in data["faults"] if f["start"] < DURATION]
data["disturbance"]["amplitude"] = [45.0, 45.0, 45.0]  # a stronger current than the paper's 30 N
scenario = validate_scenario(data)

bad = dict(data, thrusters=dict(data["thrusters"], theta_max=[1000.0, 1000.0]))
try:
    validate_scenario(bad)
except ValueError as exc:  # a ConfigError is a ValueError with the field and one line per problem
    print("refused:", exc)

# %% [markdown]
# ## 2. Two controllers
#
# `simulate` returns the dataset of every signal and the metrics; the paper's PEFC and our
# reconstruction of its AOFC baseline, on the same scenario and seed.

# %%
from marine_ftc.simulate import simulate

results = {name: simulate(scenario, name) for name in ("pefc", "aofc")}
for name, res in results.items():
    m = res.metrics
    print(f"{name:5s} steady RMS position {m['rms_position_error_steady']:.3f} m, "
          f"applied thrust {m['thrust_applied_total']:.0f} N s, "
          f"updates {100 * m['update_frequency']:.0f} % of samples")

# %% [markdown]
# ## 3. Plot from the dataset
#
# Every signal is an `xarray` variable with units; the scenario's TOML is in the attributes.

# %%
fig, (ax_xy, ax_thrust) = plt.subplots(1, 2, figsize=(10, 4))
ds = results["pefc"].dataset
ax_xy.plot(ds["x_d"], ds["y_d"], "k--", label="reference")
for name, res in results.items():
    ax_xy.plot(res.dataset["x"], res.dataset["y"], label=name)
ax_xy.set_xlabel("x (m)")
ax_xy.set_ylabel("y (m)")
ax_xy.legend()
for name, res in results.items():
    applied = res.dataset["thrust_applied"]
    ax_thrust.plot(applied["time"], np.abs(applied).sum("thruster"), label=name, lw=0.8)
ax_thrust.set_xlabel("time (s)")
ax_thrust.set_ylabel("sum |U| (N)")
ax_thrust.legend()
fig.tight_layout()
fig.savefig(OUT / "trajectory_and_thrust.png", dpi=80)
print("attributes:", sorted(ds.attrs)[:6], "...")

# %% [markdown]
# ## 4. A small campaign
#
# A campaign varies a base scenario: random Table 1 faults, random parameters, grids. Every
# controller sees the same draws (a paired comparison); results go to Parquet as runs finish
# and a stopped campaign resumes. Here: 4 draws in this process.

# %%
from marine_ftc.campaign import run_campaign, validate_campaign

campaign = validate_campaign({
    "name": "tutorial", "base": "paper", "seed": 1, "runs": 4,
    "controllers": ["pefc", "aofc"], "survival_threshold": 0.5,
    "fixed": {"simulation.duration": 30.0 if QUICK else 120.0},
    "faults": {"kinds": ["normal", "loss_of_effectiveness", "stuck", "poor_contact"],
               "max_faulty": 2, "onset": [0.0, 20.0]},
})
outcome = run_campaign(campaign, OUT / "campaign", workers=0, progress=False)
table = outcome.table
print(table[["run", "controller", "rms_position_error_steady", "thrust_applied_total"]])

# %% [markdown]
# ## 5. Your own controller
#
# A controller is any object with `name`, `n_thrusters`, `diagnostic_names`, `reset()` and
# `step(t, state, reference) -> (thrust_command, diagnostics)`; `check_controller` verifies one.
# Here a PD law on the pose error in the body frame, allocated by the pseudo-inverse of the
# configuration matrix G. It knows nothing of the faults.

# %%
from marine_ftc.controllers import check_controller
from marine_ftc.thrusters import pseudo_inverse
from marine_ftc.vehicle import wrap_angle


class BodyPD:
    name = "body-pd"
    diagnostic_names = ("tau_u", "tau_v", "tau_r")

    def __init__(self, G, theta_max, kp=(1e4, 1e4, 1e4), kd=(8e3, 8e3, 6e3)):
        self.G_pinv = pseudo_inverse(G)
        self.theta_max = np.asarray(theta_max, float)
        self.n_thrusters = self.G_pinv.shape[0]
        self.kp, self.kd = np.asarray(kp), np.asarray(kd)

    def reset(self):
        pass

    def step(self, t, state, reference):
        x, y, psi, u, v, r = state
        c, s = np.cos(psi), np.sin(psi)
        ex, ey = reference[0] - x, reference[1] - y
        e = np.array([c * ex + s * ey, -s * ex + c * ey, wrap_angle(reference[2] - psi)])
        # reference velocity in the body frame
        dxd, dyd, dpsid = reference[3], reference[4], reference[5]
        nu_d = np.array([c * dxd + s * dyd, -s * dxd + c * dyd, dpsid])
        tau = self.kp * e + self.kd * (nu_d - np.array([u, v, r]))
        command = np.clip(self.G_pinv @ tau, -self.theta_max, self.theta_max)
        return command, tau


mine = BodyPD(np.asarray(scenario.thrusters.G), scenario.thrusters.theta_max_array())
check_controller(mine, n_thrusters=4)
check_scenario(scenario)
results["body-pd"] = simulate(scenario, mine)

# %% [markdown]
# ## 6. Compare it
#
# The same metrics for all three, and the physical lower bound on thrust: an oracle that knows
# the faults and the current and tracks the reference exactly (docs/lower_bound.md).

# %%
from marine_ftc.lower_bound import lower_bound

bound = lower_bound(scenario)
print(f"strict lower bound on applied thrust: {bound.strict_applied:.0f} N s")
for name, res in results.items():
    m = res.metrics
    print(f"{name:8s} RMS position {m['rms_position_error_steady']:.3f} m, heading "
          f"{m['rms_heading_error_steady']:.3f} rad, applied thrust "
          f"{m['thrust_applied_total'] / bound.strict_applied:.2f} x the bound, "
          f"diverged: {m['diverged']}")

# %% [markdown]
# ## 7. Benchmark it
#
# To put a controller through the versioned benchmark suite (the paper, slow poor contact and
# the random-fault campaign, with PEFC and AOFC beside it and every seed recorded), make it
# importable and name it as `module:builder` -- or install it with an entry point in the group
# `marine_ftc.controllers`, as `examples/marine-ftc-pid` does -- then:
#
#     marine-ftc benchmark mypackage.controllers:build --draws 50 --out out/bench
#
# which writes `scorecard.md`, `scorecard.json` and a self-contained `report.html`
# (README, "Bring your own controller"; docs/benchmark.md). Here, the card of the example PID
# package with a handful of short draws, in this process:

# %%
from marine_ftc.benchmark import run_benchmark

card = run_benchmark(["pid"], OUT / "benchmark", draws=2 if QUICK else 20, workers=0, progress=False,
                     duration=45.0 if QUICK else None).scorecard
for key, entry in card["controllers"].items():
    print(f"{key:5s} random-fault survival {entry['random-faults']['survival']['survived']}/"
          f"{entry['random-faults']['survival']['runs']}")
print("report:", OUT / "benchmark" / "report.html")
