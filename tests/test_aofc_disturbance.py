"""PEFC-FA's AOFC fallback with the observer's disturbance compensation: AOFC's law builds its
force on the acceleration demand less the observer's lumped disturbance estimate, as PEFC's
Eq. 44 does (docs/pefc_fa.md, "The AOFC fallback's disturbance compensation")."""

import numpy as np
import pytest
from support import assert_fault_aware_key_refused, field_start, packed_pefc_fa

from marine_ftc.campaign import set_path
from marine_ftc.controllers.kinematic import KIN_SIZE, Kin
from marine_ftc.controllers.pefc.fault_aware_stages import aofc_disturbance
from marine_ftc.controllers.pefc.layout import PEFC_PARAMS, PEFC_STATE
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

P = PEFC_PARAMS.Index
S = PEFC_STATE.Index


def test_the_demand_loses_the_share_of_the_low_passed_estimate_and_nothing_else():
    p, s = packed_pefc_fa(fallback_aofc_disturbance=0.5)
    assert p[field_start(p, P.fa_aofc_disturbance)] == 0.5
    i, j = field_start(s, S.d_hat), field_start(s, S.d_filt)
    s[i:i + 3] = [9.0, 9.0, 9.0]  # the raw estimate: not what the law uses with the filter on
    s[j:j + 3] = [0.2, -0.4, 0.1]  # the low-passed one (pefc-fa's compensation filter, R14)
    kin = np.arange(KIN_SIZE, dtype=float)
    out = aofc_disturbance(p, s, kin)
    expected = kin.copy()
    expected[Kin.dy_d:Kin.dy_d + 3] -= 0.5 * np.array([0.2, -0.4, 0.1])
    np.testing.assert_array_equal(out, expected)
    np.testing.assert_array_equal(kin, np.arange(KIN_SIZE, dtype=float))  # a copy: kin untouched


def test_with_the_key_off_the_kinematic_outputs_are_returned_as_they_are():
    p, s = packed_pefc_fa(fallback_aofc_disturbance=0.0)
    s[field_start(s, S.d_filt):field_start(s, S.d_filt) + 3] = [1.0, 1.0, 1.0]
    kin = np.ones(KIN_SIZE)
    assert aofc_disturbance(p, s, kin) is kin


def _pushed(share: float, controller: str = "pefc-fa"):
    """paper without faults or current noise, a constant 300 N sway push, and a fallback that
    runs AOFC's law from the first sample (a threshold no error stays below)."""
    d = builtin_scenario("paper").model_dump(mode="json")
    fa = "controller.pefc_fa.fault_aware."
    for k, v in {"simulation.duration": 40.0, "faults": [], "disturbance.bias": [0.0, 300.0, 0.0],
                 "disturbance.amplitude": [0.0, 0.0, 0.0], "disturbance.noise_power": 0.0,
                 fa + "fallback_law": "aofc", fa + "fallback_position": 1e-9, fa + "fallback_hold": 100.0,
                 fa + "fallback_aofc_escape_rate": 0.0, fa + "fallback_aofc_disturbance": share}.items():
        set_path(d, k, v)
    ds = simulate(validate_scenario(d), controller=controller, record_scenario=False).dataset
    t = ds["time"].values
    return ds, (t > 20.0) & (t < 40.0)


def test_a_constant_push_leaves_aofcs_steady_offset_and_the_compensation_takes_it_off():
    # AOFC's law dominates the push with its robust term and keeps ~6 mm of sway offset (AOFC
    # itself the same); with the observer's estimate subtracted the offset falls ~300-fold
    off, window = _pushed(0.0)
    on, _ = _pushed(1.0)
    aofc, _ = _pushed(0.0, controller="aofc")
    assert (on["diag_allocation_status"].values == 3).all()  # AOFC's law runs the whole run
    offset = lambda ds: abs(ds["e2"].values[window].mean())  # noqa: E731
    assert offset(off) > 0.003
    assert offset(off) == pytest.approx(offset(aofc), rel=1e-3)
    assert offset(on) < 0.05 * offset(off)


def test_the_key_defaults_to_off():
    from marine_ftc.config.controllers import FaultAwareConfig

    p, _ = packed_pefc_fa()
    assert p[field_start(p, P.fa_aofc_disturbance)] == 0.0
    assert FaultAwareConfig().fallback_aofc_disturbance == 0.0


@pytest.mark.parametrize("bad", [-0.5, 1.5, "all"])
def test_a_bad_share_is_refused_by_check_and_run_alike(tmp_path, bad):
    assert_fault_aware_key_refused(tmp_path, "fallback_aofc_disturbance", bad)
