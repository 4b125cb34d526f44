"""PEFC-FA's lateral lead: the AOFC fallback gives the heading, not the position, when only the
thrusters ahead of the centre are left (docs/pefc_fa.md, "The lateral lead")."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from support import assert_fault_aware_key_refused, field_start, packed_pefc_fa, reference_lead

from marine_ftc.campaign import set_path
from marine_ftc.controllers.pefc.fault_aware_stages import lateral_lead, lead_yaw_scale
from marine_ftc.controllers.pefc.layout import PEFC_PARAMS, PEFC_STATE
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

P = PEFC_PARAMS.Index
S = PEFC_STATE.Index


def _with(s, zeta, latched=(0.0, 0.0, 0.0, 0.0)):
    s = s.copy()
    s[field_start(s, S.rls_theta):field_start(s, S.rls_theta) + 4] = zeta
    s[field_start(s, S.latched):field_start(s, S.latched) + 4] = latched
    return s


def _instant():
    """pefc-fa's packed parameters and state with the lead read from the sample's identification
    (no memory: docs/pefc_fa.md, "The lead's memory", is tested in test_lead_memory.py)."""
    return packed_pefc_fa(fallback_aofc_lead_memory=0.0)


def test_paper_gs_front_thrusters_lead_and_its_rear_ones_trail():
    p, s = _instant()
    assert p[field_start(p, P.fa_aofc_lead_yaw)] == 0.25  # on in pefc-fa by default
    lead = lambda zeta, u=1.0, latched=(0.0,) * 4: lateral_lead(p, _with(s, zeta, latched), u)  # noqa: E731
    assert lead([1.0, 1.0, 1.0, 1.0]) == pytest.approx(0.0, abs=1e-12)  # healthy: balanced
    assert lead([1.0, 1.0, 0.0, 0.0]) == pytest.approx(1.0)  # T1, T2 (the front) only
    assert lead([0.0, 0.0, 1.0, 1.0]) == pytest.approx(-1.0)  # T3, T4 (the rear) only
    assert lead([0.0, 1.0, 0.0, 1.0]) == pytest.approx(0.0, abs=1e-12)  # one of each: balanced
    assert lead([1.0, 1.0, 0.0, 0.0], u=-1.0) == pytest.approx(-1.0)  # going astern, the front trails
    assert lead([1.0, 1.0, 0.0, 0.0], u=0.05) == 0.0  # below lead_speed: no direction of travel
    # a latched thruster counts as none, whatever its estimate
    assert lead([1.0, 1.0, 1.0, 1.0], latched=(0.0, 0.0, 1.0, 1.0)) == pytest.approx(1.0)
    # three healthy and one rear thruster dead: below the 0.35 from which the yaw gain softens
    assert lead([1.0, 1.0, 1.0, 0.0]) == pytest.approx(1.0 / 3.0)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4).filter(lambda z: sum(z) > 1e-3),
       st.lists(st.sampled_from([0.0, 1.0]), min_size=4, max_size=4),
       st.floats(0.2, 2.0), st.booleans())
def test_the_lead_is_its_definition_and_a_mirror_of_the_thrusters_negates_it(zeta, latched, u, astern):
    p, s = _instant()
    zeta = np.array(zeta)
    latched = np.array(latched)
    u = -u if astern else u
    identified = (np.clip(zeta, 0, 1) * (latched == 0)).sum()
    if identified == 0.0:
        assert lateral_lead(p, _with(s, zeta, latched), u) == 0.0  # no lateral thrust identified
        return
    # a few subnormal weights (e.g. 2e-308) still give a lead, but not the identity to 1e-12
    assume(identified > 1e-3)
    lead = lateral_lead(p, _with(s, zeta, latched), u)
    assert lead == pytest.approx(reference_lead(zeta, latched, u), abs=1e-12)
    assert -1.0 - 1e-12 <= lead <= 1.0 + 1e-12
    # front and rear swapped (T1 <-> T3, T2 <-> T4: the same lateral forces at -x): minus the lead
    swap = [2, 3, 0, 1]
    assert lateral_lead(p, _with(s, zeta[swap], latched[swap]), u) == pytest.approx(-lead, abs=1e-12)


def test_the_yaw_factor_falls_to_the_share_with_the_lead_and_comes_back_with_the_heading_error():
    p, s = _instant()
    front = _with(s, [1.0, 1.0, 0.0, 0.0])
    rear = _with(s, [0.0, 0.0, 1.0, 1.0])
    assert lead_yaw_scale(p, front, 1.0, 0.0) == pytest.approx(0.25)  # lead 1 >= 0.6: the share
    assert lead_yaw_scale(p, rear, 1.0, 0.0) == 1.0  # behind the centre: stiff
    assert lead_yaw_scale(p, _with(s, [1.0, 1.0, 1.0, 0.0]), 1.0, 0.0) == 1.0  # lead 1/3 < 0.35
    # the lead half-way between 0.35 and 0.6 (zeta_3 = zeta_4 = z): (2 - 2z) / (2 + 2z) = 0.475
    z = (1.0 - 0.475) / (1.0 + 0.475)
    assert lead_yaw_scale(p, _with(s, [1.0, 1.0, z, z]), 1.0, 0.0) == pytest.approx(1.0 - 0.75 * 0.5)
    # the heading guard: soft up to half of 0.4 rad, the full gain back from 0.4 rad
    assert lead_yaw_scale(p, front, 1.0, 0.2) == pytest.approx(0.25)
    assert lead_yaw_scale(p, front, 1.0, -0.3) == pytest.approx(0.25 + 0.75 * 0.5)
    assert lead_yaw_scale(p, front, 1.0, 0.4) == 1.0
    p_off, s_off = packed_pefc_fa(fallback_aofc_lead_yaw=1.0, fallback_aofc_lead_memory=0.0)
    assert lead_yaw_scale(p_off, _with(s_off, [1.0, 1.0, 0.0, 0.0]), 1.0, 0.0) == 1.0


def _pair_stuck(first: int, duration: float = 100.0, **fa):
    """paper with thruster ``first`` stuck at -135 N from 48 s and ``first + 1`` at -237 N over
    48-60 s (the shape of random-fault draw 237 of campaign seed 12): for 12 s only the other
    pair pushes sideways."""
    faults = [{"kind": "stuck", "thruster": first, "start": 48.0, "bias": -135.0},
              {"kind": "stuck", "thruster": first + 1, "start": 48.0, "end": 60.0, "bias": -237.0}]
    d = builtin_scenario("paper").model_dump(mode="json")
    set_path(d, "simulation.duration", duration)
    set_path(d, "faults", faults)
    for k, v in fa.items():
        set_path(d, f"controller.pefc_fa.fault_aware.{k}", v)
    return simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False)


def test_with_only_the_front_thrusters_left_the_fallback_gives_heading_to_keep_the_position():
    # the rear pair stuck: T1 and T2 give sway and yaw through u1 - u2 alone. With the stiff yaw
    # gain (the switch off) AOFC's law holds the heading to ~0.1 rad and drifts ~3.7 m; the soft
    # one gives ~0.2 rad of heading, within the 0.4 rad guard, and drifts ~2.4 m
    on, off = _pair_stuck(3), _pair_stuck(3, fallback_aofc_lead_yaw=1.0)
    status = on.dataset["diag_allocation_status"].values
    t = on.dataset["time"].values
    assert (status[(t > 50.0) & (t < 60.0)] == 3).all()  # an AOFC-law fallback runs over the fault
    assert on.metrics["max_position_error_steady"] < 0.75 * off.metrics["max_position_error_steady"]
    assert on.metrics["rms_position_error_steady"] < 0.8 * off.metrics["rms_position_error_steady"]
    head_on = np.abs(on.dataset["e3"].values).max()
    head_off = np.abs(off.dataset["e3"].values).max()
    assert head_off < head_on < 0.4


def test_with_only_the_rear_thrusters_left_the_heading_loop_stays_stiff_bit_for_bit():
    # the mirror: the front pair stuck, T3 and T4 left behind the centre. The lead is negative,
    # so the yaw gain is AOFC's own: the commands are those of the switch off, bit for bit
    on, off = _pair_stuck(1), _pair_stuck(1, fallback_aofc_lead_yaw=1.0)
    assert (on.dataset["diag_allocation_status"].values == 3).any()
    np.testing.assert_array_equal(on.dataset["command_raw"].values, off.dataset["command_raw"].values)


@pytest.mark.parametrize(("key", "bad"), [("fallback_aofc_lead_yaw", 0.0), ("fallback_aofc_lead_yaw", 1.5),
                                          ("fallback_aofc_lead", [0.6, 0.35]), ("fallback_aofc_lead", [0.2, 1.5]),
                                          ("fallback_aofc_lead_heading", 0.0), ("fallback_aofc_lead_speed", -0.1)])
def test_bad_lead_keys_are_refused_by_check_and_run_alike(tmp_path, key, bad):
    assert_fault_aware_key_refused(tmp_path, key, bad)
