"""PEFC-FA's lead memory: the lateral lead weighs a thruster by the most it has shown lately, so
an alive thruster read as dead for a few seconds does not soften the AOFC fallback's yaw
(docs/pefc_fa.md, "The lead's memory")."""

import numpy as np
import pytest
from support import assert_fault_aware_key_refused, field_start, packed_pefc_fa, reference_lead

from marine_ftc.controllers.pefc.fault_aware_stages import lateral_lead, lead_memory, readmit
from marine_ftc.controllers.pefc.layout import PEFC_PARAMS, PEFC_STATE

P = PEFC_PARAMS.Index
S = PEFC_STATE.Index


def _field(a, k, n=4):
    i = field_start(a, k)
    return a[i:i + n]  # a view: writes reach the packed array


def _steps(p, s, k):
    for _ in range(k):
        lead_memory(p, s)


def test_an_alive_thruster_read_as_dead_keeps_its_weight_and_loses_it_at_one_over_the_memory():
    p, s = packed_pefc_fa(fallback_aofc_lead_memory=8.0)
    ts = 0.01  # paper's sample time: the peak falls by ts / 8 per sample
    assert p[field_start(p, P.fa_aofc_lead_decay)] == pytest.approx(ts / 8.0)
    theta, peak = _field(s, S.rls_theta), _field(s, S.lead_peak)
    theta[:] = [1.0, 1.0, 0.5, 1.0]
    _steps(p, s, 1)
    np.testing.assert_allclose(peak, [1.0, 1.0, 1.0 - ts / 8.0, 1.0])  # starts healthy; T3's peak falls, not jumps
    _steps(p, s, 399)  # 4 s of T3 at 0.5: down to 0.5 at 1/8 per second, then held there
    np.testing.assert_allclose(peak, [1.0, 1.0, 0.5, 1.0], atol=1e-9)
    theta[2] = 0.0  # T3 (rear) now read as dead: after 2 s it still counts with 0.25
    _steps(p, s, 200)
    assert peak[2] == pytest.approx(0.25, abs=1e-9)
    assert lateral_lead(p, s, 1.0) == pytest.approx(reference_lead([1.0, 1.0, 0.25, 1.0]), abs=1e-12)
    _steps(p, s, 300)  # and none once the memory has passed
    assert peak[2] == 0.0
    assert lateral_lead(p, s, 1.0) == pytest.approx(reference_lead([1.0, 1.0, 0.0, 1.0]), abs=1e-12)
    theta[2] = 0.6  # evidence of thrust counts at once
    _steps(p, s, 1)
    assert peak[2] == 0.6


def test_with_a_memory_a_latched_thruster_counts_by_its_peak():
    p, s = packed_pefc_fa(fallback_aofc_lead_memory=8.0)
    _field(s, S.latched)[:] = [0.0, 0.0, 1.0, 0.0]  # T3 latched while its peak is still 1: balanced
    assert lateral_lead(p, s, 1.0) == pytest.approx(0.0, abs=1e-12)
    _field(s, S.rls_theta)[2] = 0.0
    _steps(p, s, 801)  # its peak has fallen: as the instant lead, the rear one gone
    assert lateral_lead(p, s, 1.0) == pytest.approx(reference_lead([1.0, 1.0, 0.0, 1.0]), abs=1e-12)


def test_a_thruster_readmitted_on_trust_adds_nothing_to_the_lead_for_latch_time():
    p, s = packed_pefc_fa(fallback_aofc_lead_memory=8.0)
    theta, peak = _field(s, S.rls_theta), _field(s, S.lead_peak)
    theta[3] = 0.0
    _steps(p, s, 900)
    assert peak[3] == 0.0  # T4 read as dead for 9 s
    readmit(p, s, 3)  # the re-test: zeta_id = 1 on trust
    assert theta[3] == 1.0
    hold = int(p[field_start(p, P.fa_latch_samples)])  # latch_time (3 s)
    _steps(p, s, hold)
    assert peak[3] == 0.0
    _steps(p, s, 1)  # then what it shows counts (here still the optimistic 1)
    assert peak[3] == 1.0


def test_pefc_fa_remembers_4_s_and_the_key_defaults_to_no_memory_elsewhere():
    p, _ = packed_pefc_fa()
    assert p[field_start(p, P.fa_aofc_lead_decay)] == pytest.approx(0.01 / 4.0)
    from marine_ftc.config.controllers import FaultAwareConfig

    assert FaultAwareConfig().fallback_aofc_lead_memory == 0.0


def test_without_a_memory_the_lead_is_the_samples_identification_and_the_peaks_are_not_kept():
    p, s = packed_pefc_fa(fallback_aofc_lead_memory=0.0)
    assert p[field_start(p, P.fa_aofc_lead_decay)] == 0.0
    theta, peak = _field(s, S.rls_theta), _field(s, S.lead_peak)
    theta[:] = [1.0, 1.0, 0.2, 0.0]
    _field(s, S.latched)[:] = [0.0, 0.0, 0.0, 1.0]
    before = peak.copy()
    _steps(p, s, 100)
    np.testing.assert_array_equal(peak, before)
    assert lateral_lead(p, s, 1.0) == pytest.approx(
        reference_lead([1.0, 1.0, 0.2, 0.0], latched=(0.0, 0.0, 0.0, 1.0)), abs=1e-12)


@pytest.mark.parametrize("bad", [-1.0, "long"])
def test_a_bad_lead_memory_is_refused_by_check_and_run_alike(tmp_path, bad):
    assert_fault_aware_key_refused(tmp_path, "fallback_aofc_lead_memory", bad)
