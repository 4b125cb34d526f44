"""PEFC-FA's infeasibility start: while the fault-aware allocation cannot meet the demand with the
identified thrusters, the fallback starts at a share of its error thresholds
(docs/pefc_fa.md, "The infeasibility start")."""

import tomllib

import numpy as np
import pytest
from support import assert_fault_aware_key_refused, field_start, packed_pefc_fa

from marine_ftc.campaign import EXAMPLES, set_path
from marine_ftc.campaign.load import validate_campaign
from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.controllers.pefc.fault_aware_stages import fallback_supervisor
from marine_ftc.controllers.pefc.layout import PEFC_PARAMS, PEFC_STATE
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

P = PEFC_PARAMS.Index
S = PEFC_STATE.Index


def _starts(p, s, e, settled=1.0, infeasible_samples=0.0):
    """Whether one supervisor sample with errors ``e`` (e1, e2, e3) starts the fallback."""
    s = s.copy()
    s[field_start(s, S.fb_settled)] = settled
    s[field_start(s, S.sat_run)] = infeasible_samples
    return bool(fallback_supervisor(p, s, np.asarray(e, dtype=float), 0.0))


def test_the_thresholds_fall_to_the_share_only_after_the_time_and_the_settling():
    p, s = packed_pefc_fa(fallback_infeasible=0.5, fallback_infeasible_time=0.3)
    assert p[field_start(p, P.fa_fb_infeasible_samples)] == 30.0  # 0.3 s at paper's 0.01 s sample
    # 0.6 m and 0.12 rad: above half the thresholds (1 m, 0.2 rad), below the thresholds
    for e in ([0.6, 0.0, 0.0], [0.0, 0.0, 0.12]):
        assert not _starts(p, s, e, infeasible_samples=0.0)  # a feasible allocation: the full thresholds
        assert not _starts(p, s, e, infeasible_samples=29.0)  # not yet 0.3 s out of reach
        assert _starts(p, s, e, infeasible_samples=30.0)
        assert not _starts(p, s, e, settled=0.0, infeasible_samples=1000.0)  # the start transient
    assert not _starts(p, s, [0.45, 0.0, 0.09], infeasible_samples=1000.0)  # below half: no start
    assert _starts(p, s, [1.1, 0.0, 0.0], infeasible_samples=0.0)  # the full thresholds still apply
    assert packed_pefc_fa()[0][field_start(p, P.fa_fb_infeasible)] == 0.5  # on in pefc-fa by default
    p_off, s_off = packed_pefc_fa(fallback_infeasible=1.0)
    assert p_off[field_start(p_off, P.fa_fb_infeasible)] == 1.0  # the switch off
    assert not _starts(p_off, s_off, [0.6, 0.0, 0.12], infeasible_samples=1000.0)


def test_a_start_restarts_the_count_of_infeasible_samples():
    p, s = packed_pefc_fa(fallback_infeasible=0.5)
    s[field_start(s, S.fb_settled)] = 1.0
    s[field_start(s, S.sat_run)] = 100.0
    assert fallback_supervisor(p, s, np.array([0.6, 0.0, 0.0]), 0.0)
    assert s[field_start(s, S.sat_run)] == 0.0


def _draw_2024_173(duration: float = 120.0, **fa):
    """Draw 173 of the random-fault campaign's seed 2024 (a tuning draw): T1 stuck at -274 N from
    53 s, T3 in poor contact (0.17-1.0, redrawn every 1.9 s) from 12 s."""
    data = tomllib.loads(EXAMPLES["random-faults"])
    data.update(seed=2024, runs=400, controllers=["pefc-fa"])
    d, _ = CampaignPlan(validate_campaign(data)).scenario_dict(173, "pefc-fa")
    set_path(d, "simulation.duration", duration)
    for k, v in fa.items():
        set_path(d, f"controller.pefc_fa.fault_aware.{k}", v)
    return simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False)


def test_an_out_of_reach_demand_starts_the_fallback_before_the_errors_reach_the_thresholds():
    on, off = _draw_2024_173(fallback_infeasible=0.5), _draw_2024_173(fallback_infeasible=1.0)
    t = on.dataset["time"].values

    def first_fallback(r):
        return t[np.flatnonzero(r.dataset["diag_allocation_status"].values == 3)[0]]

    start_on, start_off = first_fallback(on), first_fallback(off)
    assert 53.0 < start_on < start_off  # after the stuck thruster, earlier than on the errors alone
    k = int(np.searchsorted(t, start_on))
    e = on.dataset[["e1", "e2", "e3"]].to_array().values[:, k]
    assert np.hypot(e[0], e[1]) < 1.0 and abs(e[2]) < 0.2  # below the full thresholds
    before = on.dataset["diag_allocation_status"].values[k - 30:k]
    assert (before == 1).all()  # the allocation had found the demand out of reach for 0.3 s
    # AOFC's law, taking over the vehicle before it is far off, holds it; started on the
    # errors alone it does not (2024:173: ~0.3 m against ~95 m over the full run)
    assert on.metrics["max_position_error_steady"] < 0.2 * off.metrics["max_position_error_steady"]


def test_paper_is_bit_for_bit_the_run_without_it():
    # paper's allocation is out of reach only in its heading steps, with errors below 0.07 m and
    # 0.04 rad: no fallback starts, and the run is that of the switch off
    runs = []
    for share in (0.5, 1.0):
        d = builtin_scenario("paper").model_dump(mode="json")
        set_path(d, "simulation.duration", 80.0)
        set_path(d, "controller.pefc_fa.fault_aware.fallback_infeasible", share)
        runs.append(simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False))
    assert (runs[0].dataset["diag_allocation_status"].values == 1).any()
    assert not (runs[0].dataset["diag_allocation_status"].values == 3).any()
    np.testing.assert_array_equal(runs[0].dataset["command_raw"].values, runs[1].dataset["command_raw"].values)


@pytest.mark.parametrize(("key", "bad"), [("fallback_infeasible", 0.0), ("fallback_infeasible", 1.5),
                                          ("fallback_infeasible_time", 0.0), ("fallback_infeasible_time", -1.0)])
def test_bad_infeasibility_keys_are_refused_by_check_and_run_alike(tmp_path, key, bad):
    assert_fault_aware_key_refused(tmp_path, key, bad)
