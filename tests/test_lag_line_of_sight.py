"""PEFC-FA's line of sight for a lagging lateral thrust: with only the thrusters behind the
centre left, the AOFC fallback turns its heading reference towards the path, and travel brings
the vehicle back sideways (docs/pefc_fa.md, "The lag's line of sight")."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import assert_fault_aware_key_refused, field_start, packed_pefc_fa

from marine_ftc.campaign import set_path
from marine_ftc.controllers.pefc.fault_aware_stages import lag_line_of_sight, lateral_lead
from marine_ftc.controllers.pefc.layout import PEFC_PARAMS, PEFC_STATE
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

P = PEFC_PARAMS.Index
S = PEFC_STATE.Index
REAR = [0.0, 0.0, 1.0, 1.0]  # paper's T3 and T4 act behind the centre (lead -1 going ahead)


def _packed(zeta, lookahead=5.0, **fa):
    """pefc-fa's packed arrays with the lead read from ``zeta`` (no memory), the lookahead and no
    turn limit unless ``fa`` gives one."""
    fa.setdefault("fallback_aofc_lag_turn_max", 0.0)
    p, s = packed_pefc_fa(fallback_aofc_lead_memory=0.0, fallback_aofc_lag_lookahead=lookahead, **fa)
    i = field_start(s, S.rls_theta)
    s[i:i + 4] = zeta
    return p, s


def _x(north, east, psi=0.0, u=1.0):
    return np.array([north, east, psi, u, 0.0, 0.0])


def _row(psi_d=0.0):
    return np.array([0.0, 0.0, psi_d, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def test_a_vehicle_beside_the_path_is_steered_back_by_atan_of_its_offset_over_the_lookahead():
    p, s = _packed(REAR)
    assert p[field_start(p, P.fa_aofc_lag_lookahead)] == 5.0
    ref = _row()
    assert lag_line_of_sight(p, s, _x(0.0, 1.0), ref)  # 1 m to starboard of a northward path
    assert ref[2] == pytest.approx(-math.atan(1.0 / 5.0))  # the bow turned to port, towards it
    np.testing.assert_array_equal(np.delete(ref, 2), np.delete(_row(), 2))  # nothing else moves
    ref = _row()
    lag_line_of_sight(p, s, _x(0.0, -2.0), ref)
    assert ref[2] == pytest.approx(math.atan(2.0 / 5.0))
    ref = _row()
    lag_line_of_sight(p, s, _x(3.0, 0.0), ref)  # only along the path: no turn
    assert ref[2] == pytest.approx(0.0, abs=1e-15)


@settings(max_examples=80, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0),
       st.floats(0.2, 2.0), st.booleans(), st.floats(1.0, 20.0))
def test_the_turned_heading_always_carries_the_vehicle_back_across_the_reference(psi_d, dn, de, speed, astern,
                                                                               lookahead):
    u = -speed if astern else speed
    zeta = [1.0, 1.0, 0.0, 0.0] if astern else REAR  # going astern, the front pair trails
    p, s = _packed(zeta, lookahead)
    ref = _row(psi_d)
    x = _x(dn, de, psi_d, u)
    lag_line_of_sight(p, s, x, ref)
    across = -math.sin(psi_d) * dn + math.cos(psi_d) * de
    turn = ref[2] - psi_d
    assert abs(turn) == pytest.approx(math.atan(abs(across) / lookahead), abs=1e-12)
    if abs(across) > 1e-9:  # surge at the turned heading: u sin(turn) across, against the offset
        assert u * math.sin(turn) * across < 0.0


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-30.0, 30.0), st.floats(-30.0, 30.0),
       st.booleans(), st.floats(1.0, 10.0), st.floats(0.05, 1.5))
def test_a_turn_limit_caps_the_turn_and_keeps_it_towards_the_path(psi_d, dn, de, astern, lookahead, limit):
    u = -1.0 if astern else 1.0
    p, s = _packed([1.0, 1.0, 0.0, 0.0] if astern else REAR, lookahead, fallback_aofc_lag_turn_max=limit)
    ref = _row(psi_d)
    lag_line_of_sight(p, s, _x(dn, de, psi_d, u), ref)
    across = -math.sin(psi_d) * dn + math.cos(psi_d) * de
    turn = ref[2] - psi_d
    assert abs(turn) == pytest.approx(min(math.atan(abs(across) / lookahead), limit), abs=1e-12)
    assert abs(turn) <= limit + 1e-15  # far off the heading reference stays this far from the path's
    if abs(across) > 1e-9:
        assert u * math.sin(turn) * across < 0.0


def test_without_a_turn_limit_a_far_offset_turns_the_reference_nearly_across_the_path():
    p, s = _packed(REAR, 3.0)  # the key at 0: no limit
    ref = _row()
    lag_line_of_sight(p, s, _x(0.0, 60.0), ref)
    assert ref[2] == pytest.approx(-math.atan(20.0))  # 87 deg: next to psi = -90 deg, Eqs. 5-6's singularity
    p, s = _packed(REAR, 3.0, fallback_aofc_lag_turn_max=0.3)
    ref = _row()
    lag_line_of_sight(p, s, _x(0.0, 60.0), ref)
    assert ref[2] == pytest.approx(-0.3)


def test_no_turn_without_a_lag_without_travel_or_without_the_key():
    cases = [(_packed([1.0, 1.0, 0.0, 0.0]), 1.0),  # the front pair: a lead, not a lag
             (_packed([1.0, 1.0, 1.0, 1.0]), 1.0),  # balanced
             (_packed(REAR), 0.05),  # below lead_speed: no direction of travel
             (_packed(REAR, lookahead=0.0), 1.0)]  # the key off
    for (p, s), u in cases:
        ref = _row()
        assert not lag_line_of_sight(p, s, _x(0.0, 1.0, u=u), ref)
        np.testing.assert_array_equal(ref, _row())


def test_the_turn_grows_with_the_lag_over_the_leads_ramp():
    # rear weight z on T1, T2 (the front): lead (2z - 2) / (2z + 2); -0.475 half-way from 0.35 to 0.6
    z = (1.0 - 0.475) / (1.0 + 0.475)
    p, s = _packed([z, z, 1.0, 1.0])
    assert lateral_lead(p, s, 1.0) == pytest.approx(-0.475)
    ref = _row()
    lag_line_of_sight(p, s, _x(0.0, 1.0), ref)
    assert ref[2] == pytest.approx(-0.5 * math.atan(1.0 / 5.0))


def _rear_left(**fa):
    """paper with T1 dead from 40 s and T2 stuck at +28 N from 60 s (the shape of random-fault draw
    355 of campaign seed 179): from 60 s only the rear pair acts, in an AOFC-law fallback."""
    faults = [{"kind": "interruption", "thruster": 1, "start": 40.0},
              {"kind": "stuck", "thruster": 2, "start": 60.0, "bias": 27.7}]
    d = builtin_scenario("paper").model_dump(mode="json")
    set_path(d, "simulation.duration", 100.0)
    set_path(d, "faults", faults)
    for k, v in fa.items():
        set_path(d, f"controller.pefc_fa.fault_aware.{k}", v)
    return simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False)


def test_with_only_the_rear_thrusters_left_the_line_of_sight_brings_the_vehicle_back():
    # without it the heading loop and the rear pair's sway push cancel, and the vehicle crabs back
    # at ~2 cm/s (steady RMS ~2.1 m, peak ~5.4 m); with a 5 m lookahead ~0.3 m, peak ~1.1 m
    on = _rear_left(fallback_aofc_lag_lookahead=5.0)
    off = _rear_left(fallback_aofc_lag_lookahead=0.0)
    status = on.dataset["diag_allocation_status"].values
    t = on.dataset["time"].values
    assert (status[(t > 65.0) & (t < 80.0)] == 3).all()  # the AOFC-law fallback runs
    assert not on.diverged and not off.diverged
    assert on.metrics["rms_position_error_steady"] < 0.4 * off.metrics["rms_position_error_steady"]
    assert on.metrics["max_position_error_steady"] < 0.5 * off.metrics["max_position_error_steady"]
    assert np.abs(on.dataset["e3"].values).max() < 0.5  # the heading given to it stays bounded


def test_todays_shorter_line_of_sight_brings_the_rear_left_vehicle_closer_than_5_m_did():
    # docs/pefc_fa.md, "A shorter line of sight with a turn limit": 3 m with the 0.3 rad limit
    # (pefc-fa's defaults) ~0.21 m steady RMS, peak ~0.84 m; the nineteenth session's 5 m without
    # a limit ~0.32 m, peak ~1.09 m; the heading error it gives stays bounded either way
    today = _rear_left()
    before = _rear_left(fallback_aofc_lag_lookahead=5.0, fallback_aofc_lag_turn_max=0.0)
    assert not today.diverged and not before.diverged
    assert today.metrics["rms_position_error_steady"] < 0.8 * before.metrics["rms_position_error_steady"]
    assert today.metrics["max_position_error_steady"] < 0.9 * before.metrics["max_position_error_steady"]
    assert np.abs(today.dataset["e3"].values).max() < 0.5


def test_a_healthy_run_never_turns_the_heading_reference_bit_for_bit():
    # no fallback in a healthy paper run: the key changes nothing
    d = builtin_scenario("paper").model_dump(mode="json")
    set_path(d, "simulation.duration", 30.0)
    set_path(d, "faults", [])
    runs = []
    for lookahead in (0.0, 5.0):
        set_path(d, "controller.pefc_fa.fault_aware.fallback_aofc_lag_lookahead", lookahead)
        runs.append(simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False))
    np.testing.assert_array_equal(runs[0].dataset["command_raw"].values, runs[1].dataset["command_raw"].values)


@pytest.mark.parametrize("bad", [-1.0, "far"])
def test_a_bad_lookahead_is_refused_by_check_and_run_alike(tmp_path, bad):
    assert_fault_aware_key_refused(tmp_path, "fallback_aofc_lag_lookahead", bad)


@pytest.mark.parametrize("bad", [-0.1, 1.6, "wide"])
def test_a_bad_turn_limit_is_refused_by_check_and_run_alike(tmp_path, bad):
    assert_fault_aware_key_refused(tmp_path, "fallback_aofc_lag_turn_max", bad)


def test_pefc_fa_looks_3_m_ahead_turns_at_most_0_3_rad_and_both_keys_default_to_off_elsewhere():
    from marine_ftc.config.controllers import FaultAwareConfig

    p, _ = packed_pefc_fa()
    assert p[field_start(p, P.fa_aofc_lag_lookahead)] == 3.0
    assert p[field_start(p, P.fa_aofc_lag_turn_max)] == 0.3
    assert FaultAwareConfig().fallback_aofc_lag_lookahead == 0.0
    assert FaultAwareConfig().fallback_aofc_lag_turn_max == 0.0
