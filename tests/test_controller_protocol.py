"""The controller protocol (controllers/base.py) and its checker."""

from __future__ import annotations

import numpy as np
import pytest
from support import ConstantController, make_scenario

from marine_ftc.controllers.base import check_controller
from marine_ftc.reference import Line
from marine_ftc.scenario import compile_scenario
from marine_ftc.simulate import simulate


class Good:
    name = "good"
    n_thrusters = 4
    diagnostic_names = ("a", "b")

    def reset(self):
        pass

    def step(self, t, state, reference):
        return np.zeros(4), np.zeros(2)


def without(attr):
    cls = type(
        "Broken", (), {k: v for k, v in vars(Good).items() if k != attr and not k.startswith("__")}
    )
    return cls()


def returning(value, **attrs):
    obj = Good()
    obj.step = lambda t, x, ref: value
    for k, v in attrs.items():
        setattr(obj, k, v)
    return obj


def test_well_formed_controllers_pass():
    check_controller(Good(), 4)
    check_controller(ConstantController(np.ones(6)), 6)
    check_controller(compile_scenario(make_scenario()).controller, 4)  # the compiled baseline


@pytest.mark.parametrize("attr", ["name", "n_thrusters", "diagnostic_names", "reset", "step"])
def test_missing_attribute_is_rejected(attr):
    with pytest.raises(TypeError, match=f"'{attr}'"):
        check_controller(without(attr), 4)


@pytest.mark.parametrize(
    "bad, exc, match",
    [
        (np.zeros(4), TypeError, "must return"),
        ((np.zeros(4), np.zeros(2), None), TypeError, "must return"),
        ([np.zeros(4), np.zeros(2)], TypeError, "must return"),
        ((np.zeros(3), np.zeros(2)), ValueError, r"command has shape \(3,\)"),
        ((np.zeros((4, 1)), np.zeros(2)), ValueError, "command has shape"),
        ((np.zeros(4), np.zeros(3)), ValueError, "diagnostics have shape"),
        ((np.array([0.0, np.nan, 0.0, 0.0]), np.zeros(2)), ValueError, "not finite"),
        ((np.array([0.0, np.inf, 0.0, 0.0]), np.zeros(2)), ValueError, "not finite"),
    ],
    ids=[
        "not-a-tuple",
        "three-items",
        "a-list",
        "short-command",
        "2d-command",
        "diag-shape",
        "nan-at-rest",
        "inf-at-rest",
    ],
)
def test_malformed_step_is_rejected(bad, exc, match):
    with pytest.raises(exc, match=match):
        check_controller(returning(bad), 4)


def test_thruster_count_must_match_the_vehicle():
    with pytest.raises(ValueError, match="drives 4 thrusters, the vehicle has 6"):
        check_controller(Good(), 6)


def test_simulate_refuses_a_malformed_controller_before_running():
    steps = []
    bad = Good()
    bad.step = lambda t, x, ref: steps.append(t) or (np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="command has shape"):
        simulate(make_scenario(), bad)
    assert steps == [0.0]  # only the checker's probe: no tick of the run was simulated
    with pytest.raises(ValueError, match="drives 6 thrusters"):
        simulate(make_scenario(), ConstantController(np.zeros(6)))


class Recorder:
    """Records what the loop hands it; its 'learned state' is a tick counter, cleared by reset."""

    name = "recorder"
    n_thrusters = 4
    diagnostic_names = ("ticks",)

    def __init__(self):
        self.calls = []
        self.ticks = 0

    def reset(self):
        self.ticks = 0
        self.calls = []

    def step(self, t, state, reference):
        self.calls.append((t, np.array(state), np.array(reference)))
        self.ticks += 1
        return np.array([50.0, 50.0, -50.0, -50.0]) * (1 + 0.01 * self.ticks), np.array(
            [self.ticks]
        )


def test_loop_hands_the_controller_sample_time_measured_state_and_reference():
    sc = make_scenario(duration=0.5, dt=0.001, sample_time=0.01, reference=Line(speed=0.5))
    rec = Recorder()
    ds = simulate(sc, rec).dataset
    t = np.array([c[0] for c in rec.calls])
    np.testing.assert_allclose(t, np.arange(50) * 0.01, rtol=0, atol=1e-12)
    X = np.array([c[1] for c in rec.calls])
    np.testing.assert_array_equal(X, np.stack([ds[k].values for k in "x y psi u v r".split()], 1))
    R = np.array([c[2] for c in rec.calls])
    np.testing.assert_allclose(R[:, 0], 0.5 * t)  # the line reference at the sample instant
    np.testing.assert_array_equal(ds["diag_ticks"].values, np.arange(1, 51))


def test_reset_is_called_so_runs_do_not_leak_learned_state():
    sc = make_scenario(duration=0.5)
    rec = Recorder()
    a = simulate(sc, rec).dataset
    b = simulate(sc, rec).dataset
    np.testing.assert_array_equal(a["diag_ticks"].values, b["diag_ticks"].values)
    np.testing.assert_array_equal(a["x"].values, b["x"].values)
    assert a["u"].values[-1] > 0  # the command really moved the vehicle
