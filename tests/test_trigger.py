"""Event trigger, Eqs. 47-48, as implemented (docs/interpretation.md): at a controller sample,
thruster i fires when |L_i - theta_held_i| >= d |ref_i| + m (ref = L or theta_held), or all
thrusters fire together when ||L - theta_held|| >= d ||ref|| + m (vector mode).  Between events
the held value, and hence the thruster command P(theta_held), does not change.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from marine_ftc.controllers.projection import log_projection
from marine_ftc.controllers.trigger import trigger_update
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

FAST = settings(deadline=None)
N = 4
value = st.floats(min_value=-2000.0, max_value=2000.0, allow_nan=False)
vec4 = st.lists(value, min_size=N, max_size=N).map(lambda v: np.array(v, dtype=float))
thresholds = st.tuples(st.floats(0.0, 2.0), st.floats(0.0, 50.0))
modes = st.tuples(st.booleans(), st.booleans())  # (vector, relative_to_held)


def reference_decision(L, held, d, m, vector, rel_held):
    ref = held if rel_held else L
    if vector:
        fire = np.linalg.norm(L - held) >= d * np.linalg.norm(ref) + m
        return np.full(L.shape, fire)
    return np.abs(L - held) >= d * np.abs(ref) + m


@FAST
@given(vec4, vec4, thresholds, modes)
def test_fires_at_most_once_and_holds_between_events(L, held0, dm, mode):
    d, m = dm
    held = held0.copy()
    events = np.full(N, 7.0)  # garbage: every entry must be overwritten
    count = trigger_update(L, held, events, d, m, mode[0], mode[1], False)
    assert set(np.unique(events)) <= {0.0, 1.0}  # one event or none per thruster and sample
    assert count == int(events.sum()) <= N
    fired = events == 1.0
    np.testing.assert_array_equal(held[fired], L[fired])  # updated to the law
    np.testing.assert_array_equal(held[~fired], held0[~fired])  # held, bit for bit


@FAST
@given(vec4, vec4, thresholds, modes)
def test_decision_matches_the_threshold(L, held0, dm, mode):
    d, m = dm
    held = held0.copy()
    events = np.zeros(N)
    trigger_update(L, held, events, d, m, mode[0], mode[1], False)
    expected = reference_decision(L, held0, d, m, *mode)
    # skip the measure-zero case of exact equality within rounding
    ref = held0 if mode[1] else L
    if mode[0]:
        margin = abs(np.linalg.norm(L - held0) - d * np.linalg.norm(ref) - m)
    else:
        margin = np.min(np.abs(np.abs(L - held0) - d * np.abs(ref) - m))
    if margin > 1e-9:
        np.testing.assert_array_equal(events == 1.0, expected)


@FAST
@given(vec4, vec4, thresholds, modes)
def test_first_call_always_fires(L, held0, dm, mode):
    held = held0.copy()
    events = np.zeros(N)
    count = trigger_update(L, held, events, dm[0], dm[1], mode[0], mode[1], True)
    assert count == N
    np.testing.assert_array_equal(events, np.ones(N))
    np.testing.assert_array_equal(held, L)


@FAST
@given(st.lists(vec4, min_size=2, max_size=30), modes)
def test_zero_thresholds_fire_at_every_sample(seq, mode):
    held = np.zeros(N)
    events = np.zeros(N)
    for k, L in enumerate(seq):
        count = trigger_update(L, held, events, 0.0, 0.0, mode[0], mode[1], k == 0)
        assert count == N
        np.testing.assert_array_equal(events, np.ones(N))
        np.testing.assert_array_equal(held, L)


@FAST
@given(vec4, vec4, thresholds, st.booleans())
def test_vector_mode_fires_all_or_none(L, held0, dm, rel_held):
    held = held0.copy()
    events = np.zeros(N)
    count = trigger_update(L, held, events, dm[0], dm[1], True, rel_held, False)
    assert count in (0, N)
    assert np.all(events == events[0])
    if count == 0:
        np.testing.assert_array_equal(held, held0)
    else:
        np.testing.assert_array_equal(held, L)


def test_relative_to_held_differs_from_relative_to_law():
    # |L - held| = 1; law-relative: 1 >= 0.6 * 2 is false; held-relative: 1 >= 0.6 * 1 is true
    L, held0 = np.array([2.0, 2.0, 2.0, 2.0]), np.array([1.0, 1.0, 1.0, 1.0])
    for vector in (False, True):
        h, e = held0.copy(), np.zeros(N)
        assert trigger_update(L, h, e, 0.6, 0.0, vector, False, False) == 0
        np.testing.assert_array_equal(h, held0)
        h, e = held0.copy(), np.zeros(N)
        assert trigger_update(L, h, e, 0.6, 0.0, vector, True, False) == N
        np.testing.assert_array_equal(h, L)
    # and the other way round when the law shrinks: L = 0.5, held = 2, |L - held| = 1.5
    L2, held2 = np.full(N, 0.5), np.full(N, 2.0)
    h, e = held2.copy(), np.zeros(N)
    assert trigger_update(L2, h, e, 0.8, 0.0, False, False, False) == N  # 1.5 >= 0.8 * 0.5
    h, e = held2.copy(), np.zeros(N)
    assert trigger_update(L2, h, e, 0.8, 0.0, False, True, False) == 0  # 1.5 < 0.8 * 2
    np.testing.assert_array_equal(h, held2)


def test_absolute_threshold_only():
    held0 = np.zeros(N)
    L = np.array([0.5, 1.0, 1.5, -1.0])
    h, e = held0.copy(), np.zeros(N)
    trigger_update(L, h, e, 0.0, 1.0, False, False, False)
    np.testing.assert_array_equal(e, [0.0, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(h, [0.0, 1.0, 1.5, -1.0])


# ------------------------------------------------------------------ in the closed loop

def _scenario(name, duration, trigger=None):
    d = builtin_scenario(name).model_dump(mode="json")
    d["simulation"]["duration"] = duration
    d["faults"] = [f for f in d["faults"] if f["start"] < duration]
    if trigger:
        d["controller"]["pefc"]["trigger"].update(trigger)
    return validate_scenario(d)


def test_closed_loop_holds_the_command_between_events():
    ds = simulate(_scenario("paper", 30.0), controller="pefc").dataset
    ev = np.stack([ds[f"diag_event_{i}"].values for i in range(1, N + 1)], axis=1)
    held = np.stack([ds[f"diag_theta_virtual_{i}"].values for i in range(1, N + 1)], axis=1)
    law = np.stack([ds[f"diag_law_{i}"].values for i in range(1, N + 1)], axis=1)
    raw = ds["command_raw"].values
    assert set(np.unique(ev)) <= {0.0, 1.0}  # never twice within one sample
    np.testing.assert_array_equal(ds["diag_n_events"].values, ev.sum(axis=1))
    assert np.all(ev[0] == 1.0)  # t_1 = 0
    quiet = ev[1:] == 0.0
    # between events the held virtual input and the thruster command are unchanged, bit for bit
    np.testing.assert_array_equal(held[1:][quiet], held[:-1][quiet])
    np.testing.assert_array_equal(raw[1:][quiet], raw[:-1][quiet])
    # at events the law is applied; the command is its projection (Eq. 15)
    fired = ev == 1.0
    np.testing.assert_array_equal(held[fired], law[fired])
    tm = float(ds.attrs["theta_max"][0])
    j, i = np.nonzero(fired)
    sel = slice(0, None, max(1, j.size // 500))
    for jj, ii in zip(j[sel], i[sel], strict=True):
        assert raw[jj, ii] == log_projection(held[jj, ii], tm)
    # it is an event trigger: most samples are quiet
    assert quiet.mean() > 0.5


def test_closed_loop_zero_thresholds_equal_pfc_bit_for_bit():
    """d = m = 0 fires at every sample: PEFC then is PFC."""
    pfc = simulate(_scenario("paper", 20.0), controller="pfc").dataset
    zero = simulate(_scenario("paper", 20.0, trigger={"d": 0.0, "m": 0.0}),
                    controller="pefc").dataset
    assert np.all(zero["diag_n_events"].values == N)
    for v in pfc.data_vars:
        assert pfc[v].values.tobytes() == zero[v].values.tobytes(), v


def test_closed_loop_vector_mode_fires_all_or_none():
    ds = simulate(_scenario("paper-fault-free", 20.0, trigger={"mode": "vector"}),
                  controller="pefc").dataset
    n_ev = ds["diag_n_events"].values
    assert set(np.unique(n_ev)) <= {0.0, float(N)}
    assert 0 < (n_ev == N).mean() < 0.5
