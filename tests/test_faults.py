"""Fault model (Eq. 13, Table 1), observed through ``simulate(...).dataset``.

``thrust_applied`` is U of the first plant step of each controller tick and
``thrust_applied_abs_integral`` integrates |U| at plant rate, so onsets inside a tick are
visible through the integral.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import ConstantController, FunctionController, make_scenario, step_index

from marine_ftc.faults import (
    Interruption,
    LossOfEffectiveness,
    Normal,
    PoorContact,
    Stuck,
    compile_faults,
)
from marine_ftc.simulate import simulate

CMD = np.array([100.0, 200.0, -300.0, 400.0])
DT, TS = 0.001, 0.01


def run(faults, command=CMD, duration=1.0, dt=DT, ts=TS, seed=0):
    ctrl = ConstantController(command) if not callable(command) else FunctionController(command)
    res = simulate(make_scenario(duration, dt, ts, faults=faults, seed=seed), ctrl)
    assert not res.diverged
    return res.dataset


def wild_command(t):
    """A command that changes every tick and often exceeds the 1000 N saturation."""
    return 3000.0 * np.array(
        [math.sin(7.1 * t), math.cos(3.3 * t + 1), math.sin(11 * t + 2), math.cos(5 * t)]
    )


def healthy(ds, i):
    """Thruster i (0-based) is healthy at each tick: zeta 1, chi 0, theta_s 0."""
    return (
        (ds["zeta"].values[:, i] == 1.0)
        & (ds["chi"].values[:, i] == 0.0)
        & (ds["theta_s"].values[:, i] == 0.0)
    )


# ----------------------------------------------------------------------------- Table 1 rows


@pytest.mark.parametrize(
    "faults", [[], [Normal(thruster=2, start=0.0)]], ids=["no-fault", "normal"]
)
def test_normal_thruster_delivers_the_saturated_command(faults):
    ds = run(faults, command=wild_command)
    raw = ds["command_raw"].values
    assert np.abs(raw).max() > 1000.0  # the test exercises saturation
    sat = np.clip(raw, -1000.0, 1000.0)
    np.testing.assert_array_equal(ds["command"].values, sat)
    np.testing.assert_array_equal(ds["thrust_applied"].values, sat)
    assert all(healthy(ds, i).all() for i in range(4))


@settings(max_examples=15, deadline=None)
@given(zeta=st.floats(0.01, 0.99), start_tick=st.integers(0, 90), thr=st.integers(1, 4))
def test_loss_of_effectiveness_scales_the_command(zeta, start_tick, thr):
    start = start_tick * TS
    ds = run([LossOfEffectiveness(thruster=thr, start=start, zeta=zeta)])
    i = thr - 1
    t = ds["time"].values
    on = t >= start - 1e-12
    U = ds["thrust_applied"].values
    np.testing.assert_allclose(U[on, i], zeta * CMD[i], rtol=1e-15)
    np.testing.assert_array_equal(U[~on, i], CMD[i])
    np.testing.assert_array_equal(ds["zeta"].values[on, i], zeta)
    assert np.all(ds["chi"].values[:, i] == 0.0)
    assert healthy(ds, i)[~on].all()
    others = [j for j in range(4) if j != i]
    np.testing.assert_array_equal(U[:, others], np.broadcast_to(CMD[others], (t.size, 3)))


@settings(max_examples=15, deadline=None)
@given(bias=st.floats(-1000, 1000), start_tick=st.integers(0, 50))
def test_stuck_thruster_pushes_its_bias_whatever_it_is_commanded(bias, start_tick):
    start = start_tick * TS
    ds = run([Stuck(thruster=3, start=start, bias=bias)], command=wild_command)
    on = ds["time"].values >= start - 1e-12
    U = ds["thrust_applied"].values
    assert np.all(U[on, 2] == bias)
    assert np.all(ds["zeta"].values[on, 2] == 0.0)
    assert np.all(ds["chi"].values[on, 2] == 1.0)
    assert np.all(ds["theta_s"].values[on, 2] == bias)
    np.testing.assert_array_equal(U[~on, 2], ds["command"].values[~on, 2])
    # the command keeps changing; the stuck thruster ignores it
    assert np.unique(ds["command"].values[on, 2]).size > 10 or on.sum() < 11


def test_stuck_thruster_moves_the_vehicle_like_a_commanded_one():
    """Stuck at 500 N and commanded 0 == healthy and commanded 500 N: same trajectory."""
    stuck = run([Stuck(thruster=1, start=0.0, bias=500.0)], command=np.zeros(4), duration=2.0)
    cmd = np.array([500.0, 0.0, 0.0, 0.0])
    free = run([], command=cmd, duration=2.0)
    for name in ("x", "y", "psi", "u", "v", "r"):
        np.testing.assert_array_equal(stuck[name].values, free[name].values)
    assert stuck["u"].values[-1] > 0.2  # it really moved: ~ G[0,0] * 500 / m11 * 2 s


@pytest.mark.parametrize("dt", [TS, DT], ids=["dt=sample_time", "dt<sample_time"])
def test_stuck_sinusoidal_bias_is_applied(dt):
    bias, amp, w, ph = 50.0, 30.0, 4.0, 0.7
    ds = run(
        [Stuck(thruster=2, start=0.2, bias=bias, amplitude=amp, frequency=w, phase=ph)],
        command=wild_command,
        dt=dt,
    )
    t = ds["time"].values
    on = t >= 0.2 - 1e-12
    expected = bias + amp * np.sin(w * t[on] + ph)
    np.testing.assert_allclose(ds["thrust_applied"].values[on, 1], expected, rtol=0, atol=1e-10)
    assert np.ptp(expected) > 30.0
    if dt == TS:  # one plant step per tick: the logged theta_s is that of the applied thrust
        np.testing.assert_allclose(ds["theta_s"].values[on, 1], expected, rtol=0, atol=1e-10)


def test_logged_theta_s_is_sampled_at_the_tick_time():
    bias, amp, w, ph = 50.0, 30.0, 4.0, 0.7
    ds = run([Stuck(thruster=2, start=0.0, bias=bias, amplitude=amp, frequency=w, phase=ph)])
    t = ds["time"].values
    np.testing.assert_allclose(
        ds["theta_s"].values[:, 1], bias + amp * np.sin(w * t + ph), rtol=0, atol=1e-10
    )


def test_logged_fault_state_explains_logged_thrust():
    """Eq. 13 holds row by row in the dataset: U = zeta * sat(command) + chi * theta_s."""
    ds = run(
        [
            Interruption(thruster=1, start=0.0055, end=0.0125),
            LossOfEffectiveness(thruster=2, start=0.2035, zeta=0.3),
            Stuck(thruster=3, start=0.0, bias=20.0, amplitude=10.0, frequency=3.0),
        ],
        command=wild_command,
    )
    rebuilt = ds["zeta"] * ds["command"] + ds["chi"] * ds["theta_s"]
    np.testing.assert_allclose(ds["thrust_applied"].values, rebuilt.values, rtol=0, atol=1e-9)


def test_interruption_delivers_nothing():
    ds = run([Interruption(thruster=4, start=0.3)], command=wild_command)
    on = ds["time"].values >= 0.3 - 1e-12
    assert np.all(ds["thrust_applied"].values[on, 3] == 0.0)
    assert np.all(ds["zeta"].values[on, 3] == 0.0) and np.all(ds["chi"].values[on, 3] == 0.0)
    assert np.all(ds["thrust_applied_abs_integral"].values[on, 3] == 0.0)
    assert np.all(ds["thrust_applied"].values[~on, 3] == ds["command"].values[~on, 3])


def test_all_thrusters_interrupted_means_free_decay():
    faults = [Interruption(thruster=i, start=0.0) for i in range(1, 5)]
    res = simulate(make_scenario(2.0, DT, TS, faults=faults), ConstantController([1000.0] * 4))
    assert np.all(res.final_state == make_scenario().vehicle.initial_state.array())


@settings(max_examples=12, deadline=None)
@given(
    lo=st.floats(0.0, 1.0),
    width=st.floats(0.05, 1.0),
    hold_ticks=st.integers(1, 30),
    start_tick=st.integers(0, 40),
    seed=st.integers(0, 2**31),
)
def test_poor_contact_draws_zeta_in_range_held_and_redrawn(lo, width, hold_ticks, start_tick, seed):
    hi = min(1.0, lo + width)
    hold, start = hold_ticks * TS, start_tick * TS
    ds = run(
        [PoorContact(thruster=1, start=start, lo=lo, hi=hi, hold=hold)], duration=1.5, seed=seed
    )
    t = ds["time"].values
    z = ds["zeta"].values[:, 0]
    k0 = start_tick
    assert np.all(z[:k0] == 1.0)
    zf = z[k0:]
    assert np.all((zf >= lo) & (zf <= hi))
    blocks = [zf[b : b + hold_ticks] for b in range(0, zf.size, hold_ticks)]
    for blk in blocks:
        assert np.all(blk == blk[0])  # held for `hold` seconds
    firsts = np.array([blk[0] for blk in blocks])
    if hi - lo > 1e-6:
        assert np.all(np.diff(firsts) != 0.0)  # redrawn at every block boundary
    np.testing.assert_allclose(ds["thrust_applied"].values[:, 0], z * CMD[0], rtol=1e-15)
    assert np.all(ds["chi"].values[:, 0] == 0.0)
    assert t.size == 150


def test_poor_contact_draws_are_uniform_on_lo_hi():
    lo, hi = 0.2, 0.7
    ds = run([PoorContact(thruster=2, lo=lo, hi=hi, hold=TS)], duration=20.0, dt=TS, ts=TS)
    z = ds["zeta"].values[:, 1]
    assert z.size == 2000
    assert z.mean() == pytest.approx(0.45, abs=0.02)  # sd of the mean ~ 0.0032
    assert z.std() == pytest.approx((hi - lo) / math.sqrt(12), rel=0.06)
    assert z.min() < lo + 0.01 and z.max() > hi - 0.01
    assert np.unique(z).size == z.size


# ----------------------------------------------------------------------------- timing


@settings(max_examples=30, deadline=None)
@given(
    k0=st.integers(0, 45),
    length=st.integers(1, 40),
    f0=st.floats(0.0, 0.95),
    f1=st.floats(0.0, 0.95),
    bounded=st.booleans(),
)
def test_fault_acts_from_the_step_containing_start_until_end(k0, length, f0, f1, bounded):
    """An interruption on [start, end) zeroes exactly the plant steps floor(start/dt) ..
    floor(end/dt) - 1; the per-tick |U| integral counts the healthy steps."""
    start = (k0 + f0) * DT
    end = (k0 + length + f1) * DT if bounded else None
    c = 250.0
    ds = run([Interruption(thruster=1, start=start, end=end)], command=[c, 0, 0, 0], duration=0.1)
    ks, ke = step_index(start, DT), (step_index(end, DT) if bounded else 10**9)
    assert ks == k0
    steps = np.arange(100).reshape(10, 10)  # 10 ticks of 10 plant steps
    healthy_steps = ((steps < ks) | (steps >= ke)).sum(axis=1)
    np.testing.assert_allclose(
        ds["thrust_applied_abs_integral"].values[:, 0], healthy_steps * c * DT, rtol=1e-12
    )
    np.testing.assert_allclose(
        ds["thrust_applied_sq_integral"].values[:, 0], healthy_steps * c * c * DT, rtol=1e-12
    )
    # the first-step sample of each tick tells the same story
    first = steps[:, 0]
    np.testing.assert_array_equal(
        ds["thrust_applied"].values[:, 0], np.where((first < ks) | (first >= ke), c, 0.0)
    )


def test_fault_on_a_missing_thruster_is_refused_by_the_compiler():
    with pytest.raises(ValueError, match="thruster 7"):
        compile_faults([Interruption(thruster=7)], 4, DT, 1.0, np.random.default_rng(0))


def test_several_faults_on_one_thruster_compose_in_time_order():
    """Later start overrides while active; the earlier fault shows again when it ends.
    The list order is deliberately not the time order."""
    faults = [
        Normal(thruster=1, start=0.6, end=0.7),
        Stuck(thruster=1, start=0.3, end=0.5, bias=-40.0),
        Interruption(thruster=1, start=0.2, end=0.4),
        LossOfEffectiveness(thruster=1, start=0.1, zeta=0.5),
    ]
    ds = run(faults)
    t = ds["time"].values
    c = CMD[0]
    expected = np.select(
        [
            t < 0.1 - 1e-9,
            t < 0.2 - 1e-9,
            t < 0.3 - 1e-9,
            t < 0.5 - 1e-9,
            t < 0.6 - 1e-9,
            t < 0.7 - 1e-9,
        ],
        [c, 0.5 * c, 0.0, -40.0, 0.5 * c, c],
        default=0.5 * c,
    )
    np.testing.assert_array_equal(ds["thrust_applied"].values[:, 0], expected)
    expected_chi = np.where((t >= 0.3 - 1e-9) & (t < 0.5 - 1e-9), 1.0, 0.0)
    np.testing.assert_array_equal(ds["chi"].values[:, 0], expected_chi)
    # the other thrusters are untouched
    np.testing.assert_array_equal(
        ds["thrust_applied"].values[:, 1:], np.broadcast_to(CMD[1:], (t.size, 3))
    )


def test_faults_with_equal_start_the_later_listed_wins():
    ds = run(
        [
            LossOfEffectiveness(thruster=2, start=0.1, zeta=0.25),
            LossOfEffectiveness(thruster=2, start=0.1, zeta=0.75),
        ]
    )
    on = ds["time"].values >= 0.1 - 1e-9
    assert np.all(ds["zeta"].values[on, 1] == 0.75)


def test_paper_fault_scenario_figure5():
    """Section 5: T1 poor contact from 0, T2 50 % from 2 s, T3 stuck at 50 N from 40 s, T4 ok."""
    from marine_ftc.faults import paper_faults

    ds = run(paper_faults(), duration=42.0, dt=0.01, ts=0.01)
    t = ds["time"].values
    z, U = ds["zeta"].values, ds["thrust_applied"].values
    assert np.all((z[:, 0] >= 0) & (z[:, 0] <= 1)) and np.unique(z[:, 0]).size >= 40
    assert np.all(z[t < 2 - 1e-9, 1] == 1.0) and np.all(z[t >= 2 - 1e-9, 1] == 0.5)
    assert np.all(U[t >= 40 - 1e-9, 2] == 50.0) and np.all(U[t < 40 - 1e-9, 2] == CMD[2])
    assert np.all(U[:, 3] == CMD[3])
