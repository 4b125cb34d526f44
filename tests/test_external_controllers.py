"""Controllers from outside the package: ``package.module:attr`` and the
``marine_ftc.controllers`` entry points, through the API, the CLI and campaigns, with the
example package ``examples/marine-ftc-pid`` (installed by the README's test command)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from marine_ftc.campaign import CampaignPlan, check_controllers, run_campaign, validate_campaign
from marine_ftc.cli import app
from marine_ftc.config import builtin_scenario, to_toml
from marine_ftc.config.controllers import installed_controllers
from marine_ftc.controllers.base import KernelController, check_controller
from marine_ftc.errors import ConfigError
from marine_ftc.simulate import compile_scenario, simulate

try:
    import marine_ftc_pid  # noqa: F401
except ImportError:  # the README's test command installs it; a skip would hide a broken install
    pytest.fail("the example plugin is not installed: pip install -e examples/marine-ftc-pid",
                pytrace=False)

PID = "marine_ftc_pid.pid:PIDController"
QP = "marine_ftc_pid.qp:QPController"
NUMBA = "marine_ftc_pid.compiled:build"


def _scenario(name="calm", duration=None, **params):
    sc = builtin_scenario(name)
    upd = {"controller": sc.controller.model_copy(update={"params": params})}
    if duration is not None:
        upd["simulation"] = sc.simulation.model_copy(update={"duration": duration,
                                                             "transient": min(10.0, duration / 2)})
    return sc.model_copy(update=upd)


@pytest.fixture(scope="module")
def calm_runs():
    sc = builtin_scenario("calm")
    return {c: simulate(sc, c) for c in (PID, QP, NUMBA)}


# ----------------------------------------------------------------------------- behaviour

@pytest.mark.parametrize("ref", [PID, QP, NUMBA])
def test_pid_tracks_the_calm_trapezoid_within_the_limits(calm_runs, ref):
    res = calm_runs[ref]
    m = res.metrics
    assert not res.diverged
    assert m["rms_position_error_steady"] < 0.05  # m, after the 10 s transient
    assert m["max_position_error_steady"] < 0.15
    assert m["rms_heading_error_steady"] < 0.05  # rad
    cmd = res.dataset["command_raw"].values
    assert np.all(np.abs(cmd) <= builtin_scenario("calm").thrusters.theta_max_array() + 1e-9)


def test_the_three_forms_agree(calm_runs):
    pid, qp, nb = (calm_runs[c].dataset["command_raw"].values for c in (PID, QP, NUMBA))
    np.testing.assert_allclose(nb, pid, rtol=0, atol=1e-6)  # the kernel is the same law
    # unsaturated, the weighted least squares with a tiny thrust penalty is G^+ tau
    assert np.max(np.abs(qp - pid)) < 2.0  # N


@pytest.fixture(scope="module")
def paper_runs():
    sc = builtin_scenario("paper")
    return {c: simulate(sc, c) for c in (PID, QP, NUMBA)}


def _rms_position_error(ds, t0, t1):
    t = ds["time"].values
    k = (t > t0) & (t < t1)
    e = np.hypot(ds["x"].values - ds["x_d"].values, ds["y"].values - ds["y_d"].values)
    return float(np.sqrt(np.mean(e[k] ** 2)))


@pytest.mark.parametrize("ref", [PID, QP, NUMBA])
def test_paper_runs_survive_and_respect_the_limits(paper_runs, ref):
    res = paper_runs[ref]
    assert not res.diverged
    assert np.all(np.abs(res.dataset["command_raw"].values) <= 1000.0 + 1e-9)
    # poor contact (T1) and the loss of effectiveness (T2) are absorbed until T3 sticks at 40 s
    assert _rms_position_error(res.dataset, 10.0, 40.0) < 0.2


def test_on_paper_the_box_constrained_allocation_beats_clipping(paper_runs):
    # a fault-blind PID drifts once T3 sticks; redistributing over the free thrusters halves it
    pid, qp = (paper_runs[c].metrics["rms_position_error_steady"] for c in (PID, QP))
    assert qp < 0.75 * pid


def test_qp_allocation_redistributes_what_clipping_loses():
    sc = builtin_scenario("paper")
    pid = compile_scenario(sc, PID).controller
    qp = compile_scenario(sc, QP).controller
    tau = np.array([2000.0, 0.0, 800.0])  # G^+ tau saturates a thruster
    clipped, _ = pid.allocate(tau)
    boxed, (residual,) = qp.allocate(tau)
    assert np.all(np.abs(boxed) <= 1000.0 + 1e-9)
    assert np.any(np.abs(pid.g_pinv @ tau) > 1000.0)
    G = np.asarray(sc.thrusters.G)
    assert residual == pytest.approx(np.linalg.norm(G @ boxed - tau))
    w = np.array(qp.gains.axis_weight)

    def cost(theta):  # what the allocator minimises over the box; clipped G^+ tau is in the box
        return float(w @ (G @ theta - tau) ** 2 + qp.gains.thrust_weight * theta @ theta)

    assert cost(boxed) < 0.9 * cost(clipped)
    assert abs((G @ boxed - tau)[2]) < abs((G @ clipped - tau)[2])  # the yaw moment first


@pytest.mark.parametrize("ref", [PID, QP, NUMBA, "pid", "pid-qp", "pid-numba"])
def test_built_controllers_pass_the_protocol_checker(ref):
    ctrl = compile_scenario(builtin_scenario("paper"), ref).controller
    check_controller(ctrl, 4)
    assert isinstance(ctrl, KernelController) == ref.endswith(("numba", "build"))


def test_gains_reach_the_builder_and_change_the_run():
    soft = simulate(_scenario(duration=40.0, kp=[0.05, 0.05, 0.1], kd=[0.4, 0.4, 0.6]), PID)
    stiff = simulate(_scenario(duration=40.0), PID)
    assert soft.metrics["rms_position_error_steady"] > 2 * stiff.metrics["rms_position_error_steady"]
    held = simulate(_scenario(duration=5.0, thrust=10.0), "outside_controllers:hold")
    assert np.all(held.dataset["command_raw"].values == 10.0)  # a free table, no params_model


# ----------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("ref, field, text", [
    ("no_such_package.mod:Thing", "controller", "cannot import module 'no_such_package.mod'"),
    ("broken_plugin:anything", "controller", "RuntimeError: this plugin is broken on purpose"),
    ("marine_ftc_pid.pid:Nothing", "controller", "has no attribute 'Nothing'"),
    ("outside_controllers:NOT_CALLABLE", "controller", "is not callable"),
    (":x", "controller", "not of the form"),
])
def test_unimportable_controllers_are_config_errors(ref, field, text):
    with pytest.raises(ConfigError) as exc:
        simulate(builtin_scenario("calm"), ref)
    assert exc.value.field == field and text in exc.value.problem


def test_a_builder_that_returns_no_controller_is_a_config_error():
    with pytest.raises(ConfigError) as exc:
        simulate(builtin_scenario("calm"), "outside_controllers:wrong_size")
    assert "is not a controller: controller drives 5 thrusters, the vehicle has 4" in exc.value.problem
    r = CliRunner().invoke(app, ["run", "calm", "--controller", "outside_controllers:wrong_size"])
    assert r.exit_code == 2 and r.output.startswith("error: --controller: 'outside_controllers:")


def _cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_cli_names_the_option_and_exits_2():
    for cmd in ("check", "run"):
        r = _cli(cmd, "calm", "--controller", "no_such_package.mod:Thing")
        assert r.exit_code == 2, r.output
        assert r.output.startswith("error: --controller: cannot import module 'no_such_package.mod'")
        assert "Traceback" not in r.output


BAD_GAINS = """
[controller.params]
kp = [-1.0, 0.25, 0.5]
"""


def test_check_refuses_bad_gains_exactly_as_run(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(to_toml(builtin_scenario("calm")) + BAD_GAINS)
    outs = [_cli(cmd, p, "--controller", PID) for cmd in ("check", "run")]
    for r in outs:
        assert r.exit_code == 2, r.output
    assert outs[0].output == outs[1].output
    assert outs[0].output.strip() == "error: controller.params: kp[0] must be > 0"
    p.write_text(to_toml(builtin_scenario("calm")) + "[controller.params]\nbogus = 1\nki = 'x'\n")
    outs = [_cli(cmd, p, "--controller", PID) for cmd in ("check", "run")]
    assert outs[0].exit_code == outs[1].exit_code == 2
    assert outs[0].output == outs[1].output
    assert outs[0].output.strip().splitlines() == [
        "error: controller.params.ki: Input should be a valid tuple",
        "error: controller.params.bogus: unknown key"]
    # a problem only the vehicle's sample time reveals (PIDGains.problems), once the rest is valid
    p.write_text(to_toml(builtin_scenario("calm")) + "[controller.params]\nkd = [1.0, 1.0, 250.0]\n")
    for cmd in ("check", "run"):
        r = _cli(cmd, p, "--controller", "pid")
        assert r.exit_code == 2
        assert r.output.strip() == ("error: controller.params.kd[2]: kd[2] * sample_time = 2.5 >= 2: "
                                    "the discretised derivative term is unstable")
    r = _cli("check", "calm", "--controller", "pid", "--variant", "fast")
    assert r.exit_code == 2 and "controller.variant: controller 'pid' has no variant 'fast'" in r.output


def test_cli_run_and_check_with_an_outside_controller(tmp_path):
    r = _cli("check", "calm", "--controller", PID)
    assert r.exit_code == 0 and f"controller {PID}" in r.output
    out = tmp_path / "run"
    r = _cli("run", "calm", "--controller", PID, "--out", out)
    assert r.exit_code == 0, r.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["rms_position_error_steady"] < 0.05 and not metrics["diverged"]


def test_scenario_file_names_the_controller_and_its_gains(tmp_path):
    p = tmp_path / "s.toml"
    text = to_toml(builtin_scenario("calm")).replace('name = "pefc"', 'name = "pid-qp"', 1)
    p.write_text(text + "[controller.params]\naxis_weight = [1.0, 1.0, 9.0]\n")
    r = _cli("check", p)
    assert r.exit_code == 0, r.output
    from marine_ftc.config import load_scenario

    sc = load_scenario(p)
    assert sc.controller.params == {"axis_weight": [1.0, 1.0, 9.0]}
    assert load_scenario_roundtrip(sc) == sc


def load_scenario_roundtrip(sc):
    from marine_ftc.config import validate_scenario

    return validate_scenario(tomllib.loads(to_toml(sc)))


def test_reproduce_refuses_an_unimportable_controller():
    r = _cli("reproduce", "--controllers", "pefc,no_such_package.mod:X")
    assert r.exit_code == 2
    assert r.output.startswith("error: --controllers: cannot import module 'no_such_package.mod'")


# ----------------------------------------------------------------------------- entry points

def test_installed_controllers_are_listed_and_named_like_built_ins():
    assert installed_controllers()["pid"] == PID
    assert installed_controllers()["pid-qp"] == QP
    r = _cli("controllers")
    assert r.exit_code == 0
    for name in ("pefc", "pid ", "pid-qp", "pid-numba"):
        assert any(ln.startswith(name) for ln in r.output.splitlines()), name
    a = simulate(_scenario(duration=20.0), "pid").dataset["command_raw"].values
    b = simulate(_scenario(duration=20.0), PID).dataset["command_raw"].values
    np.testing.assert_array_equal(a, b)
    r = _cli("check", "calm", "--controller", "magic")
    assert r.exit_code == 2 and "pid-qp" in r.output  # the known list includes installed ones


def test_check_of_an_outside_python_controller_loads_no_numba():
    # its speed is a benchmark (benchmarks/bench_cli.py, check-outside), not a timed test
    code = f"""
        import sys
        from typer.testing import CliRunner
        from marine_ftc.cli import app
        for args in (["check", "calm"], ["check", "calm", "--controller", "pid"],
                     ["check", "calm", "--controller", {PID!r}]):
            result = CliRunner().invoke(app, args)
            assert result.exit_code == 0, result.output
        print("numba" in sys.modules)
    """
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                         text=True, check=True, timeout=120).stdout.split()
    assert out == ["False"]


# ----------------------------------------------------------------------------- campaigns

CAMPAIGN = """
name = "outside"
base = "calm"
seed = 3
runs = 2
controllers = ["{pid}", "pid-qp", "baseline"]
survival_threshold = 0.5

[fixed]
"simulation.duration" = 60.0
"simulation.transient" = 20.0

[[draws]]
path = "vehicle.initial_state.y"
dist = "uniform"
low = -0.5
high = 0.5
"""


def test_a_campaign_compares_outside_controllers(tmp_path):
    camp = validate_campaign(tomllib.loads(CAMPAIGN.format(pid=PID)))
    check_controllers(camp)
    res = run_campaign(camp, tmp_path / "o", workers=0, progress=False, report=False)
    assert res.computed == 6 and res.errors == 0
    t = res.table
    assert set(t["controller"]) == {PID, "pid-qp", "baseline"}
    assert (t[t["controller"] == "pid-qp"]["rms_position_error_steady"] < 0.1).all()
    plan = CampaignPlan(camp)  # each row is the run of the plan's scenario, through simulate
    for _, row in t[t["controller"] != "baseline"].iterrows():
        direct = simulate(plan.scenario(int(row["run"]), row["controller"])).metrics
        assert row["rms_position_error_steady"] == pytest.approx(direct["rms_position_error_steady"],
                                                                 rel=1e-12)


def test_a_campaign_names_the_bad_controller():
    data = tomllib.loads(CAMPAIGN.format(pid="marine_ftc_pid.pid:Nope"))
    with pytest.raises(ConfigError) as exc:
        validate_campaign(data)
    assert exc.value.field == "controllers[0]" and "has no attribute 'Nope'" in exc.value.problem
    data["controllers"] = ["pid", "magic"]
    camp = validate_campaign(data)  # a plain name may still be registered before the run
    with pytest.raises(ConfigError) as exc:
        check_controllers(camp)
    assert exc.value.field == "controllers[1]"


def test_a_campaign_grid_over_plugin_gains_is_checked_per_point(tmp_path):
    data = {"name": "g", "seed": 1, "runs": 1, "controllers": ["pid"], "survival_threshold": 0.5,
            "base": {"name": "inline", "disturbance": {"enabled": False},
                     "controller": {"params": {"kp": [0.25, 0.25, 0.5]}}},
            "fixed": {"simulation.duration": 20.0, "simulation.transient": 5.0},
            "grid": {"controller.params.kp": [[0.25, 0.25, 0.5], [-1.0, 0.25, 0.5]]}}
    with pytest.raises(ConfigError) as exc:
        validate_campaign(data)
    assert exc.value.lines == ("grid.controller.params.kp: grid point 1 makes an invalid scenario: "
                               "controller.params: kp[0] must be > 0 (controller 'pid')",)
    data["grid"]["controller.params.kp"][1] = [0.05, 0.05, 0.1]
    res = run_campaign(validate_campaign(data), tmp_path / "o", workers=0, progress=False, report=False)
    soft, stiff = sorted(res.table["rms_position_error_steady"])[::-1]
    assert res.errors == 0 and soft > 2 * stiff
