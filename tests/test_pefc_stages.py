"""PEFC's stage kernels run alone (marine_ftc.controllers.pefc.stages), on hand-computed inputs."""

from __future__ import annotations

import numpy as np

from marine_ftc.config.controllers import PEFCConfig
from marine_ftc.controllers.kinematic import KIN_SIZE, Kin
from marine_ftc.controllers.pefc import build_pefc
from marine_ftc.controllers.pefc.layout import PEFC_PARAMS, PEFC_STATE
from marine_ftc.controllers.pefc.stages import (
    control_law,
    fault_factors,
    observer_propagate,
    observer_sample,
)
from marine_ftc.scenario import builtin_scenario, control_context

CTX = control_context(builtin_scenario("paper"))


def packed(cfg: PEFCConfig | None = None):
    ctrl = build_pefc(cfg or PEFCConfig(), CTX)
    p = ctrl.params
    s = ctrl.initial_state()
    return p, s, PEFC_PARAMS.unpack(p), PEFC_STATE.unpack(s)


def test_fault_factor_stage_eq45_by_hand():
    p, s, _, sf = packed()
    sf["zeta_hat"][:] = [1.0, 0.9, 0.5, 0.2]
    ye = np.array([0.3, -0.4, 0.0])  # ||Y_e|| = 0.5
    fault_factors(p, s, ye)
    ts = CTX.sample_time
    minv = 1.0 / min(CTX.plant[:3])
    gnorm = np.linalg.norm(CTX.G, axis=0)
    gamma = np.asarray(PEFCConfig().fault_rate)
    psi = PEFCConfig().fault_leakage
    expect = np.array([1.0, 0.9, 0.5, 0.2]) + ts * (gamma * 0.5 * minv * gnorm * CTX.theta_max
                                                    - psi * np.array([1.0, 0.9, 0.5, 0.2]))
    np.testing.assert_allclose(sf["zeta_hat"], np.clip(expect, 0.0, 1.0), rtol=1e-12)
    assert sf["zeta_hat"][0] == 1.0  # R5: projected onto [0, 1]
    # the stage touches nothing else
    np.testing.assert_array_equal(sf["theta_hat"], 0.0)


def test_control_law_stage_eq44_by_hand():
    cfg = PEFCConfig()
    p, s, _, sf = packed(cfg.model_copy(update={"repairs": cfg.repairs.model_copy(
        update={"compensation_filter": False})}))
    sf["d_hat"][:] = [0.1, -0.2, 0.05]
    sf["theta_hat"][:] = [2.0, 1.0, 0.5]
    kin = np.zeros(KIN_SIZE)
    kin[Kin.dy_d:Kin.dy_d + 3] = [0.01, 0.02, -0.03]
    kin[Kin.u_p:Kin.u_p + 3] = [0.4, -0.1, 0.2]
    kin[Kin.y_e:Kin.y_e + 3] = [0.2, -0.1, 0.05]
    phi = 1.5
    tau = np.zeros(3)
    control_law(p, s, kin, phi, tau)
    m = CTX.plant[:3]
    ye = kin[Kin.y_e:Kin.y_e + 3]
    robust = -np.asarray(cfg.a) * sf["theta_hat"] * phi**2 * ye
    expect = m * (kin[Kin.dy_d:Kin.dy_d + 3] - sf["d_hat"] + robust) - np.asarray(cfg.delta) * ye \
        - kin[Kin.u_p:Kin.u_p + 3]
    np.testing.assert_allclose(tau, expect, rtol=1e-13)


def test_observer_stages_converge_on_a_constant_disturbance():
    p, s, _, sf = packed()
    ts = CTX.sample_time
    D = np.array([0.3, -0.2, 0.1])
    x = np.zeros(6)
    x[3:6] = [0.5, 0.0, 0.0]
    a_model = np.zeros(3)  # no thrust, R8: the lumped model, so dY/dt = D
    delta = np.zeros(3)
    w = np.zeros(3)
    for k in range(int(30.0 / ts)):
        observer_sample(p, s, x, k == 0, delta, w)
        observer_propagate(p, s, delta, w, a_model)
        x[3:6] += ts * D
    np.testing.assert_allclose(sf["d_hat"], D, atol=0.02)
    np.testing.assert_allclose(sf["y_hat"], x[3:6], atol=0.02)
