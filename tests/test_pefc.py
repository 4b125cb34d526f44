"""PEFC and PFC end to end: tracking, PFC = PEFC without the trigger (bit for bit), fewer
updates with the trigger, and a printed variant that never crashes the tool.

Runs are short (20-30 s of simulated time, ~0.1 s each once compiled).  Metrics are computed
here from the dataset (steady state: t >= 10 s, the metrics' default transient).
"""

from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from functools import cache

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from marine_ftc.scenario import BUILTINS, builtin_scenario, compile_scenario, validate_scenario
from marine_ftc.simulate import simulate

N_THR = 4
STEADY = 10.0


def scenario_dict(name: str, duration: float) -> dict:
    d = builtin_scenario(name).model_dump(mode="json")
    d["simulation"]["duration"] = duration
    d["simulation"]["transient"] = min(STEADY, duration / 2)
    d["faults"] = [f for f in d["faults"] if f["start"] < duration]
    return d


@cache
def run(name: str, duration: float, controller: str = "pefc", variant: str = "repaired",
        trigger_enabled: bool = True):
    d = scenario_dict(name, duration)
    d["controller"]["pefc"]["trigger"]["enabled"] = trigger_enabled
    return simulate(validate_scenario(d), controller=controller, variant=variant)


def steady(ds, t0=STEADY):
    return ds["time"].values >= t0


def rms_position(ds, t0=STEADY) -> float:
    m = steady(ds, t0)
    return float(np.sqrt(np.mean(ds["e1"].values[m] ** 2 + ds["e2"].values[m] ** 2)))


def rms_heading(ds, t0=STEADY) -> float:
    m = steady(ds, t0)
    return float(np.sqrt(np.mean(ds["e3"].values[m] ** 2)))


def update_share(ds) -> float:
    """Share of (sample, thruster) pairs at which the held command changes (metrics' reading)."""
    raw = ds["command_raw"].values
    return float(np.mean(raw[1:] != raw[:-1]))


# ------------------------------------------------------------------ tracking

@pytest.mark.parametrize("name", ["paper-fault-free", "calm"])
@pytest.mark.parametrize("controller", ["pefc", "pfc"])
def test_repaired_tracks(name, controller):
    res = run(name, 30.0, controller)
    ds = res.dataset
    assert not res.diverged
    assert rms_position(ds) < 0.05  # m; measured ~0.003 (pefc), ~0.001 (pfc)
    assert rms_heading(ds) < 0.05  # rad
    tm = np.asarray(ds.attrs["theta_max"])
    sat = (np.abs(ds["command_raw"].values[steady(ds)]) >= tm).any(axis=1).mean()
    assert sat <= 0.05  # no bang-bang in steady state
    for v in ds.data_vars:
        assert np.all(np.isfinite(ds[v].values)), v


def test_repaired_tracks_with_the_paper_faults():
    """The paper scenario up to 30 s (T1 poor contact, T2 at 50 % from 2 s)."""
    res = run("paper", 30.0)
    assert not res.diverged
    assert rms_position(res.dataset) < 0.05
    assert rms_heading(res.dataset) < 0.05


def test_default_variant_is_repaired():
    d = scenario_dict("calm", 20.0)
    a = simulate(validate_scenario(d), controller="pefc").dataset
    b = run("calm", 20.0, "pefc", "repaired").dataset
    for v in a.data_vars:
        assert a[v].values.tobytes() == b[v].values.tobytes(), v


# ------------------------------------------------------------------ PFC vs PEFC

@pytest.mark.parametrize("name", ["paper", "calm"])
@pytest.mark.parametrize("variant", ["repaired", "printed"])
def test_pfc_equals_pefc_without_trigger_bit_for_bit(name, variant):
    pfc = run(name, 30.0, "pfc", variant).dataset
    pefc_off = run(name, 30.0, "pefc", variant, trigger_enabled=False).dataset
    assert set(pfc.data_vars) == set(pefc_off.data_vars)
    for v in pfc.data_vars:
        a, b = pfc[v].values, pefc_off[v].values
        assert a.dtype == b.dtype and a.shape == b.shape, v
        assert a.tobytes() == b.tobytes(), f"{v} differs"
    assert pfc.attrs["controller"] == "pfc" and pefc_off.attrs["controller"] == "pefc"


@pytest.mark.parametrize("name", ["paper-fault-free", "paper"])
def test_pefc_updates_less_than_pfc(name):
    pefc = run(name, 30.0, "pefc").dataset
    pfc = run(name, 30.0, "pfc").dataset
    f_pefc, f_pfc = update_share(pefc), update_share(pfc)
    assert f_pfc > 0.5  # the law changes at (almost) every sample
    assert f_pefc < 0.5 * f_pfc  # measured: ~5-10 % vs ~90 %
    # the trigger diagnostic counts the same events
    ev = np.stack([pefc[f"diag_event_{i}"].values for i in range(1, N_THR + 1)], axis=1)
    assert ev.mean() < 0.5 * np.stack(
        [pfc[f"diag_event_{i}"].values for i in range(1, N_THR + 1)], axis=1).mean()


@pytest.mark.parametrize("name", list(BUILTINS))
def test_every_builtin_compiles_with_pefc_and_pfc(name):
    sc = builtin_scenario(name)
    for controller in ("pefc", "pfc"):
        for variant in ("repaired", "printed"):
            compile_scenario(sc, controller=controller, variant=variant)


def test_unknown_variant_is_refused():
    from marine_ftc.errors import ConfigError

    with pytest.raises(ConfigError, match="variant"):
        simulate(validate_scenario(scenario_dict("calm", 20.0)), controller="pefc",
                 variant="literal")


# ------------------------------------------------------------------ printed: never a crash

def assert_clean_outcome(res):
    """Ran to completion with finite logs, or stopped with a divergence report."""
    ds = res.dataset
    if res.diverged:
        assert isinstance(res.divergence_signal, str) and res.divergence_signal
        assert res.divergence_time is not None and res.divergence_time > 0.0
        assert ds.attrs["diverged"] == 1
        assert ds.attrs["divergence_signal"] == res.divergence_signal
        assert ds.sizes["time"] >= 1
        # reported at the sample that produced the bad value, or at the end of its tick
        t_last, ts = float(ds["time"].values[-1]), ds.attrs["sample_time"]
        assert t_last - 1e-9 <= res.divergence_time <= t_last + ts + 1e-9
    else:
        assert ds.attrs["diverged"] == 0
        for v in ("x", "y", "psi", "u", "v", "r", "command", "command_raw"):
            assert np.all(np.isfinite(ds[v].values)), v
    res.metrics  # noqa: B018  (computing the metrics must not raise either)


@pytest.mark.parametrize("name", ["paper", "paper-fault-free", "calm", "line",
                                  "paper-slow-contact", "station"])
@pytest.mark.parametrize("controller", ["pefc", "pfc"])
def test_printed_variant_runs_or_reports(name, controller):
    assert_clean_outcome(run(name, 30.0, controller, "printed"))


def test_printed_variant_divergence_is_reported():
    """A printed run that does blow up (zeta_hat leakage psi = 10 grows like e^(10 t))."""
    d = builtin_scenario("paper").model_dump(mode="json")
    d["simulation"]["duration"] = 120.0
    d["controller"]["pefc"]["fault_leakage"] = 10.0
    res = simulate(validate_scenario(d), controller="pefc", variant="printed")
    assert res.diverged
    assert res.divergence_signal.startswith("controller.") or res.divergence_signal in (
        "command", "x", "y", "psi", "u", "v", "r")
    assert_clean_outcome(res)


@settings(deadline=None, max_examples=12, suppress_health_check=[HealthCheck.too_slow])
@given(psi=st.floats(0.001, 20.0), chi=st.floats(0.001, 2.0), a_scale=st.floats(0.01, 100.0),
       eps_scale=st.floats(0.1, 100.0), seed=st.integers(0, 1000))
def test_printed_variant_never_raises_for_any_gains(psi, chi, a_scale, eps_scale, seed):
    d = copy.deepcopy(scenario_dict("paper", 20.0))
    p = d["controller"]["pefc"]
    p["fault_leakage"] = psi
    p["mlp_leakage"] = [chi] * 3
    p["a"] = [x * a_scale for x in p["a"]]
    p["observer"]["epsilon"] = [x * eps_scale for x in p["observer"]["epsilon"]]
    d["simulation"]["seed"] = seed
    assert_clean_outcome(simulate(validate_scenario(d), controller="pefc", variant="printed"))


# ------------------------------------------------------------------ command line

def _cli(*args, timeout=600):  # a cold cache compiles pefc's kernels first (~140 s idle, 2 cores)
    env = dict(os.environ, MPLBACKEND="Agg")
    exe = shutil.which("marine-ftc")  # the installed entry point, as a user runs it
    cmd = [exe] if exe else [sys.executable, "-m", "marine_ftc.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=timeout, env=env)


def test_cli_printed_run_exits_0_or_3_without_traceback(tmp_path):
    out = tmp_path / "printed"
    proc = _cli("run", "paper", "--controller", "pefc", "--variant", "printed", "--out", str(out))
    assert proc.returncode in (0, 3), proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    assert (out / "run.nc").exists() and (out / "metrics.json").exists()
    if proc.returncode == 3:
        assert "diverged" in proc.stderr


def test_cli_unknown_variant_exits_2(tmp_path):
    proc = _cli("run", "paper", "--controller", "pefc", "--variant", "bogus", "--out",
                str(tmp_path / "x"))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and "bogus" in lines[0]
    assert not (tmp_path / "x" / "run.nc").exists()
