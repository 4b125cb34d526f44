"""PEFC-FA's fallback in the start transient runs AOFC's law, like a fallback after settling,
unless ``fallback_aofc_escape_transient`` hands it to the pefc law from its start
(docs/pefc_fa.md, "The start transient's law")."""

import tomllib

import numpy as np
import pytest
from support import assert_fault_aware_key_refused, field_start, packed_pefc_fa

from marine_ftc.campaign import EXAMPLES, set_path
from marine_ftc.campaign.load import validate_campaign
from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.controllers.pefc.fault_aware_stages import fallback_supervisor
from marine_ftc.controllers.pefc.layout import PEFC_STATE
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

S = PEFC_STATE.Index


@pytest.mark.parametrize("transient", [False, True])
def test_a_start_in_the_start_transient_is_escaped_only_with_the_key(transient):
    p, s = packed_pefc_fa(fallback_aofc_escape_transient=transient)
    s[field_start(s, S.fb_settled)] = 0.0  # the errors have not yet settled
    assert fallback_supervisor(p, s, np.array([1.5, 0.0, 0.0]), 0.0)  # above the 1 m threshold
    assert s[field_start(s, S.fb_escaped)] == (1.0 if transient else 0.0)
    # after settling, a start is never escaped (the rate escape is not reached: 0 rad/s)
    p, s = packed_pefc_fa(fallback_aofc_escape_transient=transient)
    s[field_start(s, S.fb_settled)] = 1.0
    assert fallback_supervisor(p, s, np.array([1.5, 0.0, 0.0]), 0.0)
    assert s[field_start(s, S.fb_escaped)] == 0.0


def _draw_193_236(**fa):
    """Draw 236 of the random-fault campaign's seed 193 (a held-out seed of the thirteenth
    session): T2 stuck at -292 N from 0.004 s, the first 40 s (T1 at 0.59 from 135 s dropped)."""
    data = tomllib.loads(EXAMPLES["random-faults"])
    data.update(seed=193, runs=400, controllers=["pefc-fa"])
    d, _ = CampaignPlan(validate_campaign(data)).scenario_dict(236, "pefc-fa")
    set_path(d, "simulation.duration", 40.0)
    d["faults"] = [f for f in d["faults"] if f["start"] < 40.0]
    assert [(f["thruster"], f["kind"]) for f in d["faults"]] == [(2, "stuck")]
    for k, v in fa.items():
        set_path(d, f"controller.pefc_fa.fault_aware.{k}", v)
    return simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False).dataset


def test_a_thruster_stuck_from_the_start_is_held_by_aofcs_law_and_lost_by_the_pefc_laws():
    aofc, pefc = _draw_193_236(), _draw_193_236(fallback_aofc_escape_transient=True)
    for ds in (aofc, pefc):
        t, on = ds["time"].values, ds["diag_allocation_status"].values == 3
        start = int(np.flatnonzero(on)[0])
        assert t[start] < 5.0  # the fallback starts in the start transient
        ep = np.hypot(ds["e1"].values, ds["e2"].values)
        assert not ((ep[:start] < 0.5) & (np.abs(ds["e3"].values[:start]) < 0.1)).any()  # not settled
    # AOFC's law keeps the vehicle within ~0.9 m and brings it back by ~10 s; the pefc law, which
    # has no term for the stuck thrust's -292 N, lets it drift ~5 m and needs ~25 s
    ep_aofc, ep_pefc = (np.hypot(ds["e1"].values, ds["e2"].values) for ds in (aofc, pefc))
    late = aofc["time"].values >= 15.0
    assert ep_aofc.max() < 2.0 and ep_aofc[late].max() < 0.05
    assert ep_pefc.max() > 3.0 and ep_pefc[late].max() > 1.0


def test_paper_is_bit_for_bit_the_run_with_the_key_either_way():
    # paper never starts a fallback (docs/pefc_fa.md, "The escape"): the key changes nothing
    runs = []
    for transient in (False, True):
        d = builtin_scenario("paper").model_dump(mode="json")
        set_path(d, "simulation.duration", 60.0)
        set_path(d, "controller.pefc_fa.fault_aware.fallback_aofc_escape_transient", transient)
        runs.append(simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False).dataset)
    assert not (runs[0]["diag_allocation_status"].values == 3).any()
    np.testing.assert_array_equal(runs[0]["command_raw"].values, runs[1]["command_raw"].values)


def test_a_bad_start_transient_key_is_refused_by_check_and_run_alike(tmp_path):
    assert_fault_aware_key_refused(tmp_path, "fallback_aofc_escape_transient", "sometimes")
