"""PEFC-FA's AOFC fallback on the reference itself: with ``fallback_aofc_without_preview`` the
fallback's AOFC law tracks the reference as AOFC does, not the controller's preview
(docs/pefc_fa.md, "The AOFC fallback's reference")."""

import tomllib

import numpy as np
from support import assert_fault_aware_key_refused

from marine_ftc.campaign import EXAMPLES, set_path
from marine_ftc.campaign.load import validate_campaign
from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.preview import preview_table
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.sim.inputs import compile_scenario
from marine_ftc.simulate import simulate

FA = "controller.pefc_fa.fault_aware."


def _paper(**over):
    d = builtin_scenario("paper").model_dump(mode="json")
    for k, v in over.items():
        set_path(d, k, v)
    return validate_scenario(d)


def test_the_simulation_hands_the_reference_itself_only_to_a_controller_that_asks():
    sc = _paper(**{FA + "fallback_aofc_without_preview": True})
    inp = compile_scenario(sc, "pefc-fa")
    ref = inp.controller_reference
    window = sc.controller.pefc_fa.reference_preview
    assert window > 0 and ref.shape == (inp.n_ticks, 18)
    np.testing.assert_array_equal(ref[:, :9], preview_table(sc.reference, inp.n_ticks, inp.sample_time, window))
    np.testing.assert_array_equal(ref[:, 9:], inp.ref_tab)
    off = compile_scenario(_paper(**{FA + "fallback_aofc_without_preview": False}), "pefc-fa")
    assert off.controller_reference.shape == (off.n_ticks, 9)  # the preview alone, as before
    assert compile_scenario(sc, "aofc").controller_reference.shape == (inp.n_ticks, 9)  # no preview


class _Recorder:
    """A plain-Python controller (the protocol) that commands nothing and keeps what it is handed."""

    name = "recorder"
    n_thrusters = 4
    diagnostic_names = ()
    reference_preview = 1.2

    def __init__(self, itself):
        self.reference_itself = itself
        self.seen = []

    def reset(self):
        self.seen = []

    def step(self, t, state, reference):
        self.seen.append(np.array(reference))
        return np.zeros(4), np.zeros(0)


def test_a_controller_object_of_ones_own_can_ask_for_the_reference_itself():
    sc = _paper(**{"simulation.duration": 2.0, "simulation.transient": 0.0, "faults": []})
    for itself, width in ((True, 18), (False, 9)):
        ctrl = _Recorder(itself)
        simulate(sc, controller=ctrl, record_scenario=False)
        assert ctrl.seen and all(r.shape == (width,) for r in ctrl.seen)
    ctrl = _Recorder(True)
    simulate(sc, controller=ctrl, record_scenario=False)
    inp = compile_scenario(sc, _Recorder(True))
    seen = np.array(ctrl.seen)
    np.testing.assert_array_equal(seen, inp.controller_reference[:len(seen)])
    np.testing.assert_array_equal(seen[:, 9:], inp.ref_tab[:len(seen)])  # the reference itself


def _always_aofc(duration, **over):
    """pefc-fa with a fallback from the first sample to the end, on AOFC's law with no hand-over:
    its command is AOFC's law's throughout."""
    keys = {"simulation.duration": duration, FA + "fallback_position": 1e-9, FA + "fallback_hold": 1e3,
            FA + "fallback_law": "aofc", FA + "fallback_aofc_escape_transient": False,
            FA + "fallback_aofc_escape_rate": 0.0, **over}
    ds = simulate(_paper(**keys), controller="pefc-fa", record_scenario=False).dataset
    assert np.all(ds["diag_allocation_status"].values == 3)
    return ds["command_raw"].values


def test_the_fallbacks_aofc_law_tracks_the_reference_itself():
    # with the key, the commands are bit for bit those of the same controller without a preview
    # (the law sees the same reference); without it, AOFC's law tracks the preview and differs
    # once the first corner of paper's reference comes within the window
    plain = _always_aofc(60.0, **{"controller.pefc_fa.reference_preview": 0.0})
    np.testing.assert_array_equal(_always_aofc(60.0, **{FA + "fallback_aofc_without_preview": True}), plain)
    assert not np.array_equal(_always_aofc(60.0, **{FA + "fallback_aofc_without_preview": False}), plain)


def test_a_draw_aofc_holds_is_held_once_the_fallback_tracks_the_reference_itself():
    # draw 195 of the random-fault campaign's seed 197 (held out, fourteenth session): T3 in poor
    # contact 0.05-0.26 from 3.5 s, T1 stuck at +128 N from 89 s, T2 in poor contact over
    # 98-121 s. The capability starts an AOFC-law fallback at ~90 s that lasts; on the preview
    # it loses the vehicle (~12 m steady RMS), on the reference itself it holds it as AOFC does
    # (~0.15 m; held in 8 of 8 perturbed copies either way, benchmarks/bench_hard_draws.py)
    data = tomllib.loads(EXAMPLES["random-faults"])
    data.update(seed=197, runs=400, controllers=["pefc-fa"])
    d, _ = CampaignPlan(validate_campaign(data)).scenario_dict(195, "pefc-fa")

    def steady(without_preview):
        set_path(d, FA + "fallback_aofc_without_preview", without_preview)
        return simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False).metrics[
            "rms_position_error_steady"]

    assert steady(True) < 0.3
    assert steady(False) > 3.0


def test_paper_is_bit_for_bit_the_run_with_the_key_either_way():
    # paper starts no fallback, so AOFC's law never drives: the key changes no command
    runs = [simulate(_paper(**{"simulation.duration": 60.0, FA + "fallback_aofc_without_preview": on}),
                     controller="pefc-fa", record_scenario=False).dataset for on in (False, True)]
    assert not (runs[0]["diag_allocation_status"].values == 3).any()
    np.testing.assert_array_equal(runs[0]["command_raw"].values, runs[1]["command_raw"].values)


def test_a_bad_reference_key_is_refused_by_check_and_run_alike(tmp_path):
    assert_fault_aware_key_refused(tmp_path, "fallback_aofc_without_preview", "sometimes")
