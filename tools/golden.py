"""Golden hashes: prove a refactor changes no result, bit for bit, on this machine.

    python tools/golden.py record tools/golden.json   # before the change
    python tools/golden.py check tools/golden.json    # after each step: exit 1 on any change

What is hashed (only through the public API, so the file survives internal moves):

- every built-in scenario x controller (baseline, pefc repaired and printed, pfc, aofc,
  pefc-fa), shortened to at most 45 s (the paper's T3 sticks at 40 s): every variable of the
  run's dataset, its attributes (wall time excluded), the metrics (wall time excluded);
- the Python loop (a compiled controller wrapped as a plain protocol object);
- a small campaign (Monte Carlo fault draws, 2 controllers, in this process): the run table
  without its timing columns;
- the lower bound of two built-ins: totals, compared to 1e-9 relative (recorded exactly);
- a few steps of the Gymnasium environment.

Hashes are machine-specific (numba compiles for the host CPU, so a fused multiply-add on one
machine is two roundings on another): this is a developer's tool, not a CI test.
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np

CONTROLLERS = (("baseline", None), ("pefc", "repaired"), ("pefc", "printed"), ("pfc", None),
               ("aofc", None), ("pefc-fa", None))
MAX_DURATION = 45.0
TIMING = ("wall_time_s", "worker_time_s", "worker_cpu_s")


def _h(*chunks: bytes) -> str:
    m = hashlib.sha256()
    for c in chunks:
        m.update(c)
    return m.hexdigest()[:20]


def _json_bytes(obj) -> bytes:
    def default(o):
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        raise TypeError(type(o))

    return json.dumps(obj, sort_keys=True, default=default).encode()


def hash_result(res) -> dict:
    ds = res.dataset
    parts = []
    for name in sorted(ds.variables):
        arr = np.ascontiguousarray(ds[name].values)
        parts += [name.encode(), str(arr.dtype).encode(), str(arr.shape).encode(), arr.tobytes()]
    attrs = {k: v for k, v in ds.attrs.items() if k not in ("marine_ftc_version",)}
    metrics = {k: v for k, v in res.metrics.items() if k not in TIMING}
    return {"data": _h(*parts), "attrs": _h(_json_bytes(attrs)), "metrics": _h(_json_bytes(metrics)),
            "diverged": bool(res.diverged)}


def _short(sc):
    s = sc.simulation
    d = min(s.duration, MAX_DURATION)
    faults = [f for f in sc.faults if f.start < d]
    return sc.model_copy(update={"simulation": s.model_copy(update={"duration": d}),
                                 "faults": faults})


class _PlainWrapper:
    """A compiled controller seen only through the protocol (forces the Python loop)."""

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.n_thrusters = inner.n_thrusters
        self.diagnostic_names = inner.diagnostic_names

    def reset(self):
        self.inner.reset()

    def step(self, t, state, reference):
        return self.inner.step(t, state, reference)


CAMPAIGN = """
name = "golden"
base = "paper"
seed = 7
runs = 3
controllers = ["pefc", "aofc"]
survival_threshold = 1.0
[fixed]
"simulation.duration" = 20.0
[faults]
kinds = ["normal", "loss_of_effectiveness", "stuck", "interruption", "poor_contact"]
onset = [0.0, 15.0]
"""


def compute() -> dict:
    from marine_ftc.scenario import BUILTINS, builtin_scenario
    from marine_ftc.simulate import simulate

    out: dict = {"runs": {}, "python_loop": {}, "campaign": None, "lower_bound": {}, "gym": None}
    for name in BUILTINS:
        sc = _short(builtin_scenario(name))
        for ctrl, variant in CONTROLLERS:
            key = f"{name}/{ctrl}" + (f":{variant}" if variant else "")
            res = simulate(sc, controller=ctrl, variant=variant)
            out["runs"][key] = hash_result(res)
            print(key, out["runs"][key]["data"], file=sys.stderr)

    # the Python loop over the same compiled plant
    from marine_ftc.scenario import compile_scenario

    for ctrl in ("pefc", "aofc"):
        sc = _short(builtin_scenario("paper"))
        inner = compile_scenario(sc, controller=ctrl).controller
        res = simulate(sc, controller=_PlainWrapper(inner))
        out["python_loop"][ctrl] = hash_result(res)

    # a small campaign, in this process
    from marine_ftc.campaign import validate_campaign
    from marine_ftc.campaign_exec import run_campaign
    import tomllib

    camp = validate_campaign(tomllib.loads(CAMPAIGN))
    with tempfile.TemporaryDirectory() as tmp:
        res = run_campaign(camp, Path(tmp) / "c", workers=0, progress=False, report=False)
        df = res.table.drop(columns=[c for c in TIMING if c in res.table.columns])
        df = df.sort_values(["run", "controller"]).reset_index(drop=True)
        out["campaign"] = {"columns": list(df.columns),
                           "hash": _h(df.to_json(orient="split", double_precision=15).encode())}

    from marine_ftc.lower_bound import lower_bound

    for name in ("paper", "line"):
        lb = lower_bound(_short(builtin_scenario(name)))
        t = lb.totals()
        out["lower_bound"][name] = {k: v for k, v in t.items() if isinstance(v, float)}

    from marine_ftc.gym_env import SalvageEnv

    env = SalvageEnv("paper")
    obs, _ = env.reset(seed=3)
    parts = [np.asarray(obs).tobytes()]
    for k in range(50):
        obs, rew, term, trunc, _ = env.step(np.full(env.action_space.shape, 10.0 * (k % 5 - 2)))
        parts += [np.asarray(obs).tobytes(), np.float64(rew).tobytes()]
    out["gym"] = _h(*parts)
    out["machine"] = {"python": platform.python_version(), "cpu": platform.processor() or platform.machine(),
                      "numpy": np.__version__}
    return out


def compare(old: dict, new: dict) -> list[str]:
    bad = []
    for section in ("runs", "python_loop"):
        for k, v in old[section].items():
            if new[section].get(k) != v:
                bad.append(f"{section}/{k}: {v} -> {new[section].get(k)}")
        for k in new[section]:
            if k not in old[section]:
                bad.append(f"{section}/{k}: new entry")
    if old["campaign"] != new["campaign"]:
        bad.append(f"campaign: {old['campaign']} -> {new['campaign']}")
    if old["gym"] != new["gym"]:
        bad.append("gym: hash changed")
    for name, tot in old["lower_bound"].items():
        for k, v in tot.items():
            w = new["lower_bound"][name][k]
            if abs(w - v) > 1e-9 * max(1.0, abs(v)):
                bad.append(f"lower_bound/{name}/{k}: {v!r} -> {w!r}")
    return bad


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("record", "check"):
        print(__doc__)
        return 2
    path = Path(argv[1])
    new = compute()
    if argv[0] == "record":
        path.write_text(json.dumps(new, indent=1, sort_keys=True) + "\n")
        print(f"recorded {len(new['runs'])} runs, campaign, lower bound, gym -> {path}")
        return 0
    bad = compare(json.loads(path.read_text()), new)
    for line in bad:
        print("CHANGED", line)
    n = len(new["runs"]) + len(new["python_loop"])
    print(f"{n} runs + campaign + lower bound + gym: " + ("identical" if not bad else f"{len(bad)} changed"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
