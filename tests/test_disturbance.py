"""Ocean-current disturbance: sinusoids + band-limited white noise (Section 5)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import ConstantController, make_scenario

from marine_ftc.disturbance import compile_disturbance, current_at_samples, current_start, current_step
from marine_ftc.scenario import DisturbanceConfig
from marine_ftc.sim.inputs import compile_tables
from marine_ftc.simulate import simulate
from marine_ftc.thrusters import PAPER_G, pseudo_inverse

AXES = ("u", "v", "r")


def dist_log(ds) -> np.ndarray:
    return np.stack([ds[f"disturbance_{a}"].values for a in AXES], axis=1)


def run(cfg, duration=1.0, dt=0.001, ts=0.01, seed=0, command=np.zeros(4)):
    res = simulate(
        make_scenario(duration, dt, ts, disturbance=cfg, seed=seed), ConstantController(command)
    )
    assert not res.diverged
    return res


def noise_only(power=100.0, interval=1.0):
    return DisturbanceConfig(
        enabled=True,
        amplitude=(0, 0, 0),
        bias=(0, 0, 0),
        noise_power=power,
        noise_interval=interval,
    )


# ----------------------------------------------------------------------------- noise


@pytest.mark.parametrize(
    "power, interval, dt",
    [
        (100.0, 1.0, 0.001),  # the paper's "intensity 100, interval 1"
        (100.0, 0.25, 0.01),
        (4.0, 0.02, 0.001),
        ((1.0, 50.0, 900.0), 0.5, 0.005),  # per-axis powers
    ],
)
def test_noise_sigma_is_sqrt_power_over_interval(power, interval, dt):
    """Large sample (200 000 held values per axis): sample sd within 1.5 % of sqrt(P/T)."""
    n_samples = 200_000
    # a plain namespace: DisturbanceConfig refuses a per-axis power (see the xfail below)
    cfg = SimpleNamespace(
        enabled=True,
        amplitude=(0, 0, 0),
        frequency=(0, 0, 0),
        phase=(0, 0, 0),
        bias=(0, 0, 0),
        noise_power=power,
        noise_interval=interval,
    )
    tabs = compile_disturbance(cfg, dt, n_samples * interval, np.random.default_rng(12345))
    assert tabs.hold_steps == round(interval / dt)
    noise = tabs.noise
    assert noise.shape[0] >= n_samples
    sigma = np.sqrt(np.broadcast_to(np.asarray(power, float), (3,)) / interval)
    np.testing.assert_allclose(noise.std(axis=0), sigma, rtol=0.015)
    assert np.all(np.abs(noise.mean(axis=0)) < 5 * sigma / math.sqrt(noise.shape[0]))
    # white: successive held values and the three axes are uncorrelated
    z = noise / sigma
    for a in range(3):
        assert abs(np.corrcoef(z[1:, a], z[:-1, a])[0, 1]) < 0.015
    c = np.corrcoef(z.T)
    assert np.all(np.abs(c[np.triu_indices(3, 1)]) < 0.015)


def test_per_axis_noise_power_is_accepted():
    cfg = DisturbanceConfig(enabled=True, noise_power=(1.0, 50.0, 900.0))
    assert cfg.noise_power == (1.0, 50.0, 900.0)


def test_noise_sigma_through_simulate():
    """2000 held samples of the logged disturbance: sd within 10 % of sqrt(P/T)."""
    P, T = 100.0, 0.05
    ds = run(noise_only(P, T), duration=100.0, dt=0.05, ts=0.05).dataset
    d = dist_log(ds)
    assert d.shape == (2000, 3)
    np.testing.assert_allclose(d.std(axis=0), math.sqrt(P / T), rtol=0.10)


@pytest.mark.parametrize(
    "interval, dt, ts", [(0.2, 0.005, 0.01), (0.05, 0.001, 0.01), (0.01, 0.001, 0.01)]
)
def test_noise_is_held_for_interval_seconds(interval, dt, ts):
    ds = run(noise_only(100.0, interval), duration=2.0, dt=dt, ts=ts).dataset
    d = dist_log(ds)
    per = round(interval / ts)
    blocks = d.reshape(-1, per, 3)
    assert np.all(blocks == blocks[:, :1, :])  # constant within an interval
    assert np.all(blocks[1:, 0, :] != blocks[:-1, 0, :])  # a fresh sample for each interval


def test_noise_is_held_at_plant_rate_in_the_kernel():
    """current_step at plant step k uses held sample k // hold_steps at all three RK4 times."""
    dt, interval = 0.001, 0.007
    tabs = compile_disturbance(noise_only(100.0, interval), dt, 1.0, np.random.default_rng(3))
    sn, cs, rc, rs = (np.empty(3) for _ in range(4))
    outs = [np.empty(3) for _ in range(3)]
    for k in range(0, 1000, 3):
        current_start(k * dt, dt, tabs, sn, cs, rc, rs)
        current_step(k, tabs, sn, cs, rc, rs, *outs)
        for out in outs:
            np.testing.assert_array_equal(out, tabs.noise[k // 7])


def test_the_lower_bound_sees_the_runs_current_sample_for_sample():
    """One current kernel: what the lower bound samples is what the run logged, bit for bit."""
    from marine_ftc.lower_bound import lower_bound
    from marine_ftc.scenario import builtin_scenario
    from marine_ftc.simulate import simulate

    sc = builtin_scenario("paper")
    sc = sc.model_copy(update={"simulation": sc.simulation.model_copy(update={"duration": 45.0})})
    ds = simulate(sc, "baseline").dataset
    logged = np.stack([ds[f"disturbance_{a}"].values for a in "uvr"], axis=1)
    np.testing.assert_array_equal(lower_bound(sc).disturbance, logged)
    samples = np.empty_like(logged)
    tabs = compile_tables(sc)
    current_at_samples(tabs.n_ticks, tabs.n_sub, tabs.dt, tabs.current, samples)
    np.testing.assert_array_equal(samples, logged)


# ----------------------------------------------------------------------------- sinusoids

_trip = st.tuples(st.floats(-100, 100), st.floats(-100, 100), st.floats(-100, 100))


@settings(max_examples=20, deadline=None)
@given(
    amp=_trip,
    freq=st.tuples(*[st.floats(0, 10)] * 3),
    phase=st.tuples(*[st.floats(-4, 4)] * 3),
    bias=_trip,
)
def test_sinusoids_match_configuration(amp, freq, phase, bias):
    cfg = DisturbanceConfig(
        enabled=True, amplitude=amp, frequency=freq, phase=phase, bias=bias, noise_power=0.0
    )
    ds = run(cfg, duration=0.5).dataset
    t = ds["time"].values[:, None]
    expected = np.asarray(bias) + np.asarray(amp) * np.sin(np.asarray(freq) * t + np.asarray(phase))
    np.testing.assert_allclose(dist_log(ds), expected, rtol=0, atol=1e-9)


def test_default_disturbance_is_the_papers_current():
    """[30 sin 2t, 30 cos 2t, 30 sin t] + noise of power 100 held 1 s (noise subtracted)."""
    cfg = DisturbanceConfig(enabled=True)
    ds = run(cfg, duration=3.0, dt=0.01, ts=0.01, seed=4).dataset
    t = ds["time"].values
    paper = np.stack([30 * np.sin(2 * t), 30 * np.cos(2 * t), 30 * np.sin(t)], axis=1)
    p = dist_log(ds) - paper
    blocks = p.reshape(3, 100, 3)  # the remainder is the held noise: constant for each 1 s
    np.testing.assert_allclose(blocks, np.broadcast_to(blocks[:, :1, :], blocks.shape), atol=1e-9)
    assert np.all(np.abs(blocks[:, 0, :]) > 0)


def test_disabled_disturbance_is_zero():
    cfg = DisturbanceConfig(
        enabled=False, amplitude=(500, 500, 500), bias=(7, 8, 9), noise_power=1e4
    )
    res = run(cfg, duration=1.0)
    assert np.all(dist_log(res.dataset) == 0.0)
    # and the vehicle feels nothing: it stays at rest where it started
    assert np.all(res.final_state == make_scenario().vehicle.initial_state.array())


def test_disturbance_enters_eq1_like_thrust():
    """A constant current d acts exactly like a generalized force tau = d (Eq. 1 / 14)."""
    b = np.array([120.0, -80.0, 40.0])
    cfg = DisturbanceConfig(enabled=True, amplitude=(0, 0, 0), bias=tuple(b), noise_power=0.0)
    pushed = run(cfg, duration=3.0).dataset
    cmd = pseudo_inverse(PAPER_G) @ b
    driven = run(DisturbanceConfig(enabled=False), duration=3.0, command=cmd).dataset
    for name in ("x", "y", "psi", "u", "v", "r"):
        np.testing.assert_allclose(pushed[name].values, driven[name].values, rtol=1e-9, atol=1e-11)
    assert pushed["u"].values[-1] > 0.1


def test_seed_fixes_the_noise_and_changing_it_changes_the_noise():
    cfg = noise_only(100.0, 0.1)
    a = dist_log(run(cfg, seed=1).dataset)
    b = dist_log(run(cfg, seed=1).dataset)
    c = dist_log(run(cfg, seed=2).dataset)
    np.testing.assert_array_equal(a, b)
    assert np.all(a[::10] != c[::10])
