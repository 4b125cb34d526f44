"""AOFC reconstruction (marine_ftc.controllers.aofc): protocol, configuration, tracking, bounds."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from marine_ftc.config import check_scenario
from marine_ftc.controllers import REGISTRY, build_controller, check_controller, controller_names
from marine_ftc.controllers.aofc import DIAGNOSTICS, KIND, AOFCConfig, AOFCController
from marine_ftc.errors import ConfigError
from marine_ftc.scenario import builtin_scenario, control_context
from marine_ftc.simulate import simulate


@pytest.fixture(scope="module")
def fault_free():
    return simulate(builtin_scenario("paper-fault-free"), "aofc")


@pytest.fixture(scope="module")
def paper():
    return simulate(builtin_scenario("paper"), "aofc")


def k_hat(res):
    ds = res.dataset
    return np.stack([ds[f"diag_k_hat_{j}"].values for j in range(4)], axis=1)


def test_registered_and_satisfies_the_protocol():
    assert "aofc" in controller_names()
    assert REGISTRY["aofc"][0] == "aofc"
    sc = builtin_scenario("paper")
    ctrl = build_controller("aofc", sc.controller, control_context(sc))
    assert isinstance(ctrl, AOFCController) and ctrl.kind == KIND == 2
    assert ctrl.diagnostic_names == DIAGNOSTICS
    check_controller(ctrl, 4)
    assert build_controller("aofc", sc.controller, control_context(sc), "default").kind == 2
    with pytest.raises(ValueError, match="no variant"):
        build_controller("aofc", sc.controller, control_context(sc), "printed")


def test_configuration_is_validated():
    with pytest.raises(ValidationError):
        AOFCConfig(gain=1.0)  # extra keys are refused
    with pytest.raises(ValidationError):
        AOFCConfig(surface_gain=(0.0, 2.0, 40.0))
    with pytest.raises(ValidationError):
        AOFCConfig(leakage=(-0.1, 0.0, 0.0, 0.0))
    with pytest.raises(ValidationError):
        AOFCConfig(rho0=float("nan"))
    with pytest.raises(ValidationError):
        AOFCConfig().model_copy().__setattr__("rho0", 1.0)  # frozen
    for name, info in AOFCConfig.model_fields.items():
        assert info.description, f"{name} has no description"
    # gamma sigma Ts >= 1 would make the Euler leakage overshoot: refused by check and build
    sc = builtin_scenario("paper")
    bad = sc.controller.model_copy(update={"aofc": AOFCConfig(adaptation_rate=(1e4,) * 4, leakage=(0.02,) * 4)})
    with pytest.raises(ConfigError, match="overshoot") as info:
        build_controller("aofc", bad, control_context(sc))
    assert info.value.field == "controller.aofc.adaptation_rate[0]"
    with pytest.raises(ConfigError, match="overshoot"):
        check_scenario(sc.model_copy(update={"controller": bad}), "aofc")


def test_tracks_the_trapezoid_without_faults(fault_free):
    m = fault_free.metrics
    assert not fault_free.diverged
    assert m["rms_position_error_steady"] < 0.01
    assert m["max_position_error_steady"] < 0.05
    assert m["rms_heading_error_steady"] < 0.01
    assert m["saturated_share_steady"] < 0.05
    assert m["update_frequency"] > 0.9  # no event trigger: a new command at nearly every sample


def test_adaptive_gains_stay_bounded(fault_free, paper):
    sigma = AOFCConfig().leakage[0]
    for res in (fault_free, paper):
        kh = k_hat(res)
        s_norm = res.dataset["diag_s_norm"].values
        assert np.all(np.isfinite(kh)) and np.all(kh >= 0.0)
        # sigma-modification: k_hat_0 (regressor 1) never exceeds the running max of |s|/sigma
        assert np.all(kh[:, 0] <= np.maximum.accumulate(s_norm) / sigma + 1e-9)
        # the start-up transient sets the peak; afterwards the gains relax, they do not drift
        late = res.dataset["time"].values >= 100.0
        assert kh[late].max() < 0.8 * kh.max()
        assert kh[-1].max() < kh[late].max() + 1e-9


def test_paper_scenario_keeps_the_heading(paper):
    m = paper.metrics
    assert not paper.diverged
    assert m["max_errors_steady"][2] < 0.2  # rad
    assert m["rms_position_error_steady"] < 0.1


def test_reset_makes_runs_reproducible():
    sc = builtin_scenario("paper-fault-free")
    sc = sc.model_copy(update={"simulation": sc.simulation.model_copy(update={"duration": 5.0, "transient": 1.0})})
    a = simulate(sc, "aofc").dataset["command"].values
    b = simulate(sc, "aofc").dataset["command"].values
    np.testing.assert_array_equal(a, b)
