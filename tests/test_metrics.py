"""The KPI registry (marine_ftc.metrics) on hand-made datasets with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st
from support import ConstantController, make_scenario

from marine_ftc.metrics import REGISTRY, compute_metrics, metrics_markdown
from marine_ftc.simulate import simulate


def make_ds(cmd, ts=0.1, e=None, raw=None, abs_int=None, sq_int=None, theta_max=1000.0):
    """A dataset with the variables the metrics read; the command is held for ``ts``."""
    cmd = np.asarray(cmd, dtype=float)
    if cmd.ndim == 1:
        cmd = cmd[:, None]
    N, n = cmd.shape
    t = np.arange(N) * ts
    e = np.zeros((N, 3)) if e is None else np.asarray(e, float)
    raw = cmd if raw is None else np.asarray(raw, float)
    abs_int = np.abs(cmd) * ts if abs_int is None else abs_int
    sq_int = cmd**2 * ts if sq_int is None else sq_int
    tt = ("time", "thruster")
    ds = xr.Dataset(
        {
            "command": (tt, cmd),
            "command_raw": (tt, raw),
            "thrust_applied_abs_integral": (tt, abs_int),
            "thrust_applied_sq_integral": (tt, sq_int),
            "e1": ("time", e[:, 0]),
            "e2": ("time", e[:, 1]),
            "e3": ("time", e[:, 2]),
        },
        coords={"time": t, "thruster": np.arange(1, n + 1)},
    )
    ds.attrs.update(sample_time=ts, theta_max=[theta_max] * n)
    return ds


# ----------------------------------------------------------------------------- update frequency


def test_update_frequency_of_a_command_changing_every_other_sample_is_half():
    N = 101  # 100 sample-to-sample transitions, 50 of them changes
    k = np.arange(N)
    pattern = np.where((k // 2) % 2 == 0, 10.0, -10.0)  # a a b b a a b b ...
    cmd = np.stack([pattern, pattern * 2, pattern + 1], axis=1)
    m = compute_metrics(make_ds(cmd), transient=0.0)
    assert m["update_frequency"] == 0.5
    assert m["update_frequency_per_thruster"] == [0.5, 0.5, 0.5]
    # the command changes every 2 samples: 0.2 s between maneuvers
    assert m["inter_event_min"] == pytest.approx([0.2] * 3)
    assert m["inter_event_mean"] == pytest.approx([0.2] * 3)


def test_update_frequency_extremes_and_pooling():
    N = 51
    const = np.full(N, 3.0)
    every = np.arange(N, dtype=float)
    m = compute_metrics(make_ds(np.stack([const, every], axis=1)), transient=0.0)
    assert m["update_frequency_per_thruster"] == [0.0, 1.0]
    assert m["update_frequency"] == 0.5  # pooled over (sample, thruster) pairs
    assert m["inter_event_min"][0] is None  # no change at all: undefined, JSON null
    assert m["inter_event_min"][1] == pytest.approx(0.1)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 12), st.integers(20, 200))
def test_update_frequency_of_a_command_held_p_samples(period, N):
    cmd = (np.arange(N) // period).astype(float)
    m = compute_metrics(make_ds(cmd), transient=0.0)
    changes = (N - 1) // period
    assert m["update_frequency"] == pytest.approx(changes / (N - 1))


# ----------------------------------------------------------------------------- thrust integrals


def test_thrust_integrals_of_a_constant_hand_made_command():
    ts, N = 0.05, 400  # 20 s
    c = np.array([100.0, -250.0, 0.0, 1000.0])
    m = compute_metrics(make_ds(np.broadcast_to(c, (N, 4)), ts=ts), transient=0.0)
    T = N * ts
    assert m["run_time_s"] == pytest.approx(T)
    assert m["thrust_command"] == pytest.approx(list(np.abs(c) * T))
    assert m["thrust_command_total"] == pytest.approx(np.abs(c).sum() * T)
    assert m["thrust_applied"] == pytest.approx(list(np.abs(c) * T))
    assert m["thrust_applied_total"] == pytest.approx(np.abs(c).sum() * T)
    assert m["thrust_squared"] == pytest.approx(list(c**2 * T))
    assert m["thrust_squared_total"] == pytest.approx((c**2).sum() * T)


def test_thrust_integrals_of_a_simulated_constant_thrust():
    """Through the plant-rate integrals of simulate: |U| T and U^2 T, exactly."""
    c = np.array([120.0, -80.0, 40.0, -300.0])
    res = simulate(make_scenario(duration=2.0, dt=0.001, sample_time=0.01), ConstantController(c))
    m = res.metrics
    assert m["thrust_applied"] == pytest.approx(list(np.abs(c) * 2.0), rel=1e-12)
    assert m["thrust_squared"] == pytest.approx(list(c**2 * 2.0), rel=1e-12)
    assert m["thrust_command_total"] == pytest.approx(np.abs(c).sum() * 2.0, rel=1e-12)
    assert m["update_frequency"] == 0.0 and m["saturated_share"] == 0.0
    assert m["diverged"] is False


def test_applied_thrust_integral_sees_a_loss_of_effectiveness():
    from marine_ftc.faults import LossOfEffectiveness

    c = np.array([100.0, 100.0, 100.0, 100.0])
    sc = make_scenario(duration=2.0, faults=[LossOfEffectiveness(thruster=2, start=1.0, zeta=0.25)])
    m = simulate(sc, ConstantController(c)).metrics
    assert m["thrust_applied"] == pytest.approx([200.0, 100.0 + 25.0, 200.0, 200.0], rel=1e-12)
    assert m["thrust_command"] == pytest.approx([200.0] * 4, rel=1e-12)


# ----------------------------------------------------------------------------- error metrics


def test_steady_window_excludes_t_before_transient():
    N, ts, transient = 200, 0.1, 5.0
    t = np.arange(N) * ts
    e = np.zeros((N, 3))
    early = t < transient
    e[early] = [30.0, 40.0, 2.0]  # large errors only before the transient ends
    e[~early] = [0.3, 0.4, 0.1]
    m = compute_metrics(make_ds(np.zeros(N), ts=ts, e=e), transient=transient)
    assert m["rms_position_error_steady"] == pytest.approx(0.5)
    assert m["max_position_error_steady"] == pytest.approx(0.5)
    assert m["rms_errors_steady"] == pytest.approx([0.3, 0.4, 0.1])
    assert m["max_errors_steady"] == pytest.approx([0.3, 0.4, 0.1])
    assert m["rms_heading_error_steady"] == pytest.approx(0.1)
    n_steady = (~early).sum()
    assert n_steady == 150  # t = 5.0 exactly is in the steady window
    assert m["iae_errors_steady"] == pytest.approx([0.3 * 15, 0.4 * 15, 0.1 * 15])
    # the whole-run versions see the transient
    assert m["max_errors"] == pytest.approx([30.0, 40.0, 2.0])
    assert m["rms_position_error"] == pytest.approx(np.sqrt((50 * 50**2 + 150 * 0.25) / 200))
    assert m["iae_errors"] == pytest.approx(
        [30 * 5 + 0.3 * 15, 40 * 5 + 0.4 * 15, 2 * 5 + 0.1 * 15]
    )


def test_saturated_share():
    N = 100
    raw = np.zeros((N, 2))
    raw[:10, 0] = 1000.0  # at the limit
    raw[5:30, 1] = -5000.0  # beyond it (saturated)
    raw[50, 1] = 999.0  # below the limit
    m = compute_metrics(make_ds(np.clip(raw, -1000, 1000), raw=raw), transient=2.0)
    assert m["saturated_share"] == pytest.approx(30 / 100)
    # steady: t >= 2.0 s is sample 20 on: only thruster 2's samples 20..29
    assert m["saturated_share_steady"] == pytest.approx(10 / 80)
    assert m["saturated_share_per_thruster_steady"] == pytest.approx([0.0, 10 / 80])


def test_metrics_are_json_ready_even_with_a_nan_command():
    cmd = np.ones((20, 2))
    cmd[-1] = np.nan  # a diverged run's last row
    m = compute_metrics(make_ds(cmd), transient=0.0)
    json.dumps(m, allow_nan=False)
    assert m["thrust_command_total"] is None


def test_registry_is_documented():
    md = metrics_markdown()
    for name, metric in REGISTRY.items():
        assert f"`{name}`" in md
        assert metric.unit and metric.definition
    m = compute_metrics(make_ds(np.zeros((5, 4))), transient=0.0)
    assert set(REGISTRY) <= set(m)
