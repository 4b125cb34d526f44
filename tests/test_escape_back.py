"""PEFC-FA's escape back: a fallback that has handed the vehicle from AOFC's law to the pefc law
(an escape) hands it back to AOFC's law, for the rest of that fallback, once the errors pass
``fallback_aofc_escape_back`` x the fallback thresholds under the pefc law too (docs/pefc_fa.md,
"The escape back")."""

import tomllib

import numpy as np
import pytest
import tomlkit
from hypothesis import given, settings
from hypothesis import strategies as st
from support import assert_check_and_run_refuse, field_start, packed_pefc_fa

from marine_ftc.campaign import EXAMPLES, CampaignPlan, set_path
from marine_ftc.campaign.load import validate_campaign
from marine_ftc.config.toml_io import to_toml
from marine_ftc.controllers.pefc.fault_aware_stages import fallback_supervisor
from marine_ftc.controllers.pefc.layout import PEFC_STATE
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

S = PEFC_STATE.Index
POSITION, HEADING = 1.0, 0.2  # pefc-fa's fallback thresholds (m, rad)


def _supervise(e, escaped, rate_error=0.0, **fa):
    """``fb_escaped`` after one sample of a running fallback (settled) that had ``escaped``."""
    p, s = packed_pefc_fa(**fa)
    s[field_start(s, S.fb_active)] = 1.0
    s[field_start(s, S.fb_settled)] = 1.0
    s[field_start(s, S.fb_escaped)] = escaped
    assert fallback_supervisor(p, s, np.asarray(e, dtype=float), rate_error)
    return s[field_start(s, S.fb_escaped)]


@settings(max_examples=60, deadline=None)
@given(ep=st.floats(0.0, 6.0), eh=st.floats(0.0, 1.2), back=st.floats(1.6, 4.0),
       rate_error=st.floats(0.0, 3.0))
def test_the_pefc_law_hands_back_exactly_past_the_escape_back_and_never_escapes_again(ep, eh, back, rate_error):
    keys = {"fallback_aofc_escape": 1.5, "fallback_aofc_escape_back": back}
    e = (ep * 0.6, ep * 0.8, eh)  # hypot(e1, e2) = ep
    past_back = ep > back * POSITION or eh > back * HEADING
    # on the pefc law (an escape passed): back to AOFC's law exactly past back x the thresholds
    assert _supervise(e, 1.0, rate_error, **keys) == (2.0 if past_back else 1.0)
    # handed back: AOFC's law for the rest of the fallback, whatever the errors and the yaw rate
    assert _supervise(e, 2.0, rate_error, **keys) == 2.0
    # on AOFC's law: the escape as before (the errors past 1.5 x, or the rate past 1 rad/s),
    # and past the escape back too in the same sample: AOFC's law again at once
    escapes = ep > 1.5 * POSITION or eh > 1.5 * HEADING or rate_error > 1.0
    assert _supervise(e, 0.0, rate_error, **keys) == (0.0 if not escapes else 2.0 if past_back else 1.0)
    # off (the default): once escaped, the pefc law for the rest of the fallback
    assert _supervise(e, 1.0, rate_error, fallback_aofc_escape=1.5) == 1.0


def _draw(seed, run, **fa):
    """Steady RMS position of pefc-fa on run ``run`` of the random-fault campaign of ``seed``, as
    drawn, with ``fault_aware`` keys set."""
    data = tomllib.loads(EXAMPLES["random-faults"]) | {"seed": seed, "runs": 400, "controllers": ["pefc-fa"]}
    d, _ = CampaignPlan(validate_campaign(data)).scenario_dict(run, "pefc-fa")
    for k, v in fa.items():
        set_path(d, f"controller.pefc_fa.fault_aware.{k}", v)
    res = simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False)
    assert not res.diverged
    return res.metrics["rms_position_error_steady"]


def test_the_escape_back_returns_a_draw_to_the_aofc_law_that_recovers_it():
    # tuning draw 2024:46 (docs/pefc_fa.md, "The escape"): AOFC's law recovers it through a
    # 0.72 rad heading error. An escape at 1.5 x the thresholds hands it to the pefc law, which
    # loses it (0 of 8 copies, `bench_hard_draws.py`); handed back at 2.5 x, AOFC's law holds
    # it (8 of 8)
    assert _draw(2024, 46) < 0.3
    assert _draw(2024, 46, fallback_aofc_escape=1.5) > 0.5
    assert _draw(2024, 46, fallback_aofc_escape=1.5, fallback_aofc_escape_back=2.5) < 0.3


def test_the_escape_holds_a_draw_that_aofcs_law_loses_and_the_escape_back_keeps_it():
    # 389:378 (T1 in poor contact from 59 s, T3 stuck at -100 N from 76 s): the capability
    # fallback's AOFC law, as AOFC itself, loses the heading to -90 deg and the vehicle (> 10 m);
    # PEFC holds it. Handed to the pefc law at 1.5 x the thresholds it is held (8 of 8 copies),
    # and the escape back at 2.5 x does not take it away again
    assert _draw(389, 378) > 10.0
    assert _draw(389, 378, fallback_aofc_escape=1.5) < 0.5
    assert _draw(389, 378, fallback_aofc_escape=1.5, fallback_aofc_escape_back=2.5) < 0.5


def test_an_escape_back_no_error_reaches_changes_nothing_bit_for_bit():
    # the paper scenario never starts a fallback; two thrusters lost over 60-80 s start one,
    # handed over at once by an escape rate every yaw-rate error passes
    lost = [{"kind": "interruption", "thruster": 1, "start": 60.0, "end": 80.0},
            {"kind": "interruption", "thruster": 2, "start": 60.0, "end": 80.0}]

    def cmd(**fa):
        d = builtin_scenario("paper").model_dump(mode="json")
        set_path(d, "simulation.duration", 75.0)
        set_path(d, "faults", lost)
        for k, v in {"fallback_aofc_escape_rate": 1e-9, **fa}.items():
            set_path(d, f"controller.pefc_fa.fault_aware.{k}", v)
        ds = simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False).dataset
        assert (ds["diag_allocation_status"].values == 3).any()
        return ds["command_raw"].values

    np.testing.assert_array_equal(cmd(fallback_aofc_escape_back=1e3), cmd())


@pytest.mark.parametrize(("escape", "back"), [(0.0, 0.5), (0.0, -1.0), (2.0, 2.0), (3.0, 1.5)])
def test_bad_escape_back_values_are_refused_by_check_and_run_alike(tmp_path, escape, back):
    # below 1 x the thresholds, or at or below the escape: the pefc law would hand back the
    # vehicle it was just given
    d = tomlkit.parse(to_toml(builtin_scenario("calm"))).unwrap()
    d["simulation"].update(duration=2.0, transient=0.0)
    d["controller"]["name"] = "pefc-fa"
    d["controller"]["pefc_fa"]["fault_aware"].update(fallback_aofc_escape=escape, fallback_aofc_escape_back=back)
    assert_check_and_run_refuse(tmp_path, d, "controller.pefc_fa.fault_aware.fallback_aofc_escape_back")
