"""Yaw first in PEFC-FA's AOFC-law fallback (``fault_aware.fallback_aofc_yaw_first``): when a
thruster saturates, the yaw part of AOFC's command is kept and the surge-sway part scaled down to
what fits beside it (docs/pefc_fa.md, "Yaw first")."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import linprog

from marine_ftc.campaign import set_path
from marine_ftc.config import check_scenario
from marine_ftc.controllers import build_controller
from marine_ftc.controllers.aofc import AOFC_PARAMS, AOFC_STATE, aofc_law, yaw_first_scale
from marine_ftc.controllers.kinematic import KIN_SIZE, Kin
from marine_ftc.controllers.layout import HP, at, flag, value, view
from marine_ftc.errors import ConfigError
from marine_ftc.scenario import builtin_scenario, control_context, validate_scenario
from marine_ftc.simulate import simulate

P, S = AOFC_PARAMS.Index, AOFC_STATE.Index
LIM = 1000.0


def _scale(cy, cf, lim):
    lam = 1.0
    for a, b in zip(cy, cf, strict=True):
        lam = yaw_first_scale(a, b, lim, lam)
    return lam


@given(st.lists(st.tuples(st.floats(-0.99, 0.99), st.floats(-5.0, 5.0)), min_size=1, max_size=8))
def test_the_scale_is_the_largest_share_that_fits_as_a_linear_program_finds(parts):
    # max lam s.t. |cy_i + lam cf_i| <= lim, 0 <= lam <= 1 (scipy's HiGHS on the same problem)
    cy = np.array([p[0] for p in parts]) * LIM
    cf = np.array([p[1] for p in parts]) * LIM
    lam = _scale(cy, cf, LIM)
    lp = linprog([-1.0], A_ub=np.concatenate([cf, -cf])[:, None],
                 b_ub=np.concatenate([LIM - cy, LIM + cy]), bounds=[(0.0, 1.0)], method="highs")
    assert lp.status == 0
    assert lam == pytest.approx(lp.x[0], abs=1e-7)  # HiGHS's feasibility tolerance
    assert np.all(np.abs(cy + lam * cf) <= LIM * (1 + 1e-12))


def test_a_yaw_part_that_saturates_on_its_own_leaves_no_share_for_surge_and_sway():
    assert _scale([1200.0, 10.0], [5.0, 5.0], LIM) == 0.0


K0 = 3000.0  # the adapted bound kappa (N): with the vehicle at rest, kappa = k_hat_0
Y_E = (0.5, 0.5, 0.02)  # the velocity errors (m/s, m/s, rad/s): the command saturates


def _law(yaw_first):
    """AOFC's law with the paper vehicle's packed gains, the vehicle at rest, on the errors Y_E."""
    sc = builtin_scenario("paper")
    ctrl = build_controller("aofc", sc.controller, control_context(sc))
    p, s = ctrl.params, ctrl.state.copy()
    s[at(s, S.k_hat)] = K0
    kin = np.zeros(KIN_SIZE)
    kin[Kin.y_e:Kin.y_e + 3] = Y_E
    cmd, f, tau = np.zeros(4), np.zeros(3), np.zeros(3)
    aofc_law(p, s, np.zeros(6), kin, at(p, P.surface_gain), value(p, P.rho0),
             value(p, P.boundary_layer), at(p, P.adaptation_rate), at(p, P.leakage),
             flag(p, P.model_compensation), at(s, S.k_hat), cmd, f, tau, 1.0, yaw_first)
    return cmd, tau, p


def test_yaw_first_keeps_the_yaw_moment_that_clipping_each_thruster_loses():
    clipped, tau, p = _law(0.0)
    first, _, _ = _law(1.0)
    g = view(p, HP.g).reshape(3, 4)
    g_pinv = view(p, HP.g_pinv).reshape(4, 3)
    # the split, written out: the yaw part (G^+ on tau_r, the robust term on s_r) and the rest
    y_e = np.array(Y_E)
    gain = K0 / (value(p, P.rho0) * (np.linalg.norm(y_e) + value(p, P.boundary_layer)))
    yaw = g_pinv[:, 2] * tau[2] - gain * g[2] * y_e[2]
    force = g_pinv[:, :2] @ tau[:2] - gain * g[:2].T @ y_e[:2]
    np.testing.assert_allclose(clipped, np.clip(yaw + force, -LIM, LIM), rtol=1e-12)  # AOFC's own
    assert np.max(np.abs(yaw + force)) > 1.5 * LIM and np.max(np.abs(yaw)) < LIM
    lam = _scale(yaw, force, LIM)
    assert 0.0 < lam < 1.0
    np.testing.assert_allclose(first, yaw + lam * force, rtol=1e-12, atol=1e-9)
    assert np.all(np.abs(first) <= LIM * (1 + 1e-12))
    # the yaw moment asked for is delivered; clipping one by one delivers under two thirds of it
    wanted = g[2] @ yaw
    assert g[2] @ first == pytest.approx(wanted, rel=1e-9)
    assert abs(g[2] @ clipped) < 0.67 * abs(wanted)
    # surge and sway keep their direction, scaled by lam
    np.testing.assert_allclose(g[:2] @ first, lam * (g[:2] @ force), rtol=1e-9)
    # a share below 1 keeps at least 1 - share of the surge-sway part (the rest clipped)
    for share in (0.25, 1.0 - lam / 2):
        part, _, _ = _law(share)
        np.testing.assert_allclose(part, np.clip(yaw + max(lam, 1.0 - share) * force, -LIM, LIM),
                                   rtol=1e-12, atol=1e-9)


def _run(yaw_first=None):
    d = builtin_scenario("paper").model_dump(mode="json")
    set_path(d, "simulation.duration", 40.0)
    set_path(d, "simulation.transient", 10.0)
    # T3 and T4 dead from 20 s: two capable thrusters, so the capability starts the AOFC-law fallback
    set_path(d, "faults", [{"kind": "interruption", "thruster": 3, "start": 20.0},
                           {"kind": "interruption", "thruster": 4, "start": 20.0}])
    if yaw_first is not None:
        set_path(d, "controller.pefc_fa.fault_aware.fallback_aofc_yaw_first", yaw_first)
    return simulate(validate_scenario(d), controller="pefc-fa", record_scenario=False)


def test_off_by_default_and_acting_only_in_the_aofc_law_fallback():
    base, off, on = _run(), _run([0.0, 0.0]), _run([0.0, 1e-3])
    ds0, ds1, ds2 = base.dataset, off.dataset, on.dataset
    np.testing.assert_array_equal(ds0.command.values, ds1.command.values)  # [0, 0]: the default
    status = ds2.diag_allocation_status.values
    fb = np.flatnonzero(status == 3)
    assert fb.size and fb[0] > 0
    # identical until the fallback's first sample; there the yaw goes first and the runs part
    np.testing.assert_array_equal(ds0.command.values[:fb[0]], ds2.command.values[:fb[0]])
    assert not np.array_equal(ds0.command.values, ds2.command.values)
    assert np.all(np.abs(ds2.command.values) <= LIM)


@pytest.mark.parametrize("bad", [[0.3, 0.1], [-0.1, 0.2], [0.2, 0.2]])
def test_a_bad_ramp_is_refused_naming_the_key(bad):
    d = builtin_scenario("paper").model_dump(mode="json")
    set_path(d, "controller.pefc_fa.fault_aware.fallback_aofc_yaw_first", bad)
    with pytest.raises(ConfigError) as exc:
        check_scenario(validate_scenario(d), "pefc-fa")
    assert "fault_aware.fallback_aofc_yaw_first" in str(exc.value)
