"""The BlueROV2 Heavy: its published parameters, the configuration matrix from the thruster
positions, the built-ins ``bluerov2`` and ``bluerov2-station`` (their reference leaves thrust
margin, their gains are the scaling rule's) and every controller bounded on both."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marine_ftc.config import builtin_scenario, controller_problems
from marine_ftc.config.builtins import (
    BLUEROV2_CURRENT,
    BLUEROV2_PEFC_FA_FALLBACK_LAW,
    BLUEROV2_PEFC_FA_FILTER,
    BLUEROV2_PEFC_FA_INFEASIBLE,
    BLUEROV2_SPEED_SCALE,
    BLUEROV2_TIME_SCALE,
    _paper,
)
from marine_ftc.config.scaling import scale_controller
from marine_ftc.config.vehicles import (
    BLUEROV2,
    BLUEROV2_POSITIONS,
    PAPER,
    T200_FORWARD_16V,
    T200_REVERSE_16V,
    T200_TIME_CONSTANT,
    configuration_matrix,
)
from marine_ftc.simulate import simulate

CONTROLLERS = ("baseline", "pefc", "pfc", "aofc", "pefc-fa")


def test_published_inertia_and_damping():
    v = BLUEROV2.vehicle
    assert (v.m11, v.m22, v.m33) == pytest.approx((19.86, 20.62, 0.592), rel=1e-12)
    assert (v.X_u, v.Y_v, v.N_r, v.X_uu, v.Y_vv, v.N_rr) == (-13.7, 0.0, 0.0, -141.0, -217.0, -1.5)
    assert T200_FORWARD_16V == pytest.approx(51.5, abs=0.05)
    assert T200_REVERSE_16V == pytest.approx(40.2, abs=0.05)
    assert BLUEROV2.thrusters.theta_max == T200_FORWARD_16V
    assert BLUEROV2.thrusters.reverse_limit == T200_REVERSE_16V
    assert BLUEROV2.thrusters.dynamics.time_constant == T200_TIME_CONSTANT > 0.0


def test_configuration_matrix_is_arduSubs_vectored_frame_with_the_published_arms():
    G = BLUEROV2.G
    # ArduSub AP_Motors6DOF vectored frame, motors 1-4: forward, lateral and yaw factors
    assert np.array_equal(np.sign(G[0]), [-1, -1, 1, 1])
    assert np.array_equal(np.sign(G[1]), [1, -1, 1, -1])
    assert np.array_equal(np.sign(G[2]), [1, -1, -1, 1])
    assert np.allclose(np.hypot(G[0], G[1]), 1.0, rtol=1e-12)  # unit thrust directions
    x, y = BLUEROV2_POSITIONS[0]
    assert np.allclose(np.abs(G[2]), (x + y) * math.sqrt(0.5), rtol=1e-12)  # moment arm, m
    # the same layout as the paper's robot up to the sign of the surge row (its thrusters
    # count forward thrust the other way) and the arm
    assert np.allclose(-G[0], PAPER.G[0]) and np.allclose(G[1], PAPER.G[1])
    assert np.array_equal(np.sign(G[2]), np.sign(PAPER.G[2]))


def test_configuration_matrix_of_a_single_thruster():
    # a thruster 1 m ahead pushing to starboard turns the vehicle clockwise (yaw +)
    assert np.allclose(configuration_matrix([(1.0, 0.0)], [(0.0, 2.0)]).ravel(), [0.0, 1.0, 1.0])
    with pytest.raises(ValueError):
        configuration_matrix([(1.0, 0.0)], [(0.0, 1.0), (1.0, 0.0)])


@pytest.mark.parametrize("name", ["bluerov2", "bluerov2-station"])
def test_builtin_gains_are_the_scaling_rules(name):
    sc = builtin_scenario(name)
    expected = scale_controller(_paper().controller, PAPER, BLUEROV2, BLUEROV2_TIME_SCALE,
                                BLUEROV2_SPEED_SCALE)
    # every gain is the rule's but PEFC-FA's compensation filter, fallback law and infeasibility
    # start, set for the vehicle
    assert sc.controller.pefc_fa.observer.filter_time_constant == BLUEROV2_PEFC_FA_FILTER
    assert expected.pefc_fa.observer.filter_time_constant == pytest.approx(0.05)
    assert sc.controller.pefc_fa.fault_aware.fallback_law == BLUEROV2_PEFC_FA_FALLBACK_LAW == "pefc"
    assert expected.pefc_fa.fault_aware.fallback_law == "aofc"
    assert sc.controller.pefc_fa.fault_aware.fallback_infeasible == BLUEROV2_PEFC_FA_INFEASIBLE == 1.0
    assert expected.pefc_fa.fault_aware.fallback_infeasible == 0.5
    fa = sc.controller.pefc_fa
    ruled = fa.model_copy(update=dict(
        observer=fa.observer.model_copy(update=dict(
            filter_time_constant=expected.pefc_fa.observer.filter_time_constant)),
        fault_aware=fa.fault_aware.model_copy(update=dict(
            fallback_law=expected.pefc_fa.fault_aware.fallback_law,
            fallback_infeasible=expected.pefc_fa.fault_aware.fallback_infeasible))))
    assert sc.controller.model_copy(update=dict(pefc_fa=ruled)) == expected
    assert sc.vehicle.m11 == BLUEROV2.vehicle.m11 and sc.thrusters == BLUEROV2.thrusters
    for c in CONTROLLERS:
        assert controller_problems(sc.controller, c, None, 4, sc.simulation.sample_time) == []
    stuck = [f for f in sc.faults if f.kind == "stuck"]
    assert stuck and stuck[0].bias == pytest.approx(50.0 * T200_FORWARD_16V / 1000.0, rel=1e-12)


def _demanded_force(sc) -> np.ndarray:
    """tau(t) (N, N, N m) that holds the vehicle on its reference: M dnu/dt + damping."""
    t = np.arange(0.0, sc.simulation.duration, 0.05)
    ref = sc.reference.evaluate(t)
    psi, dpsi = ref[:, 2], ref[:, 5]
    c, s = np.cos(psi), np.sin(psi)
    u, v = c * ref[:, 3] + s * ref[:, 4], -s * ref[:, 3] + c * ref[:, 4]
    du = c * ref[:, 6] + s * ref[:, 7] + dpsi * v
    dv = -s * ref[:, 6] + c * ref[:, 7] - dpsi * u
    p = sc.vehicle
    r = dpsi
    return np.stack([p.m11 * du - p.m22 * v * r - p.X_u * u - p.X_uu * np.abs(u) * u,
                     p.m22 * dv + p.m11 * u * r - p.Y_v * v - p.Y_vv * np.abs(v) * v,
                     p.m33 * ref[:, 8] - p.N_r * r - p.N_rr * np.abs(r) * r], axis=1)


def test_the_search_leaves_thrust_margin_even_with_the_papers_faults():
    sc = builtin_scenario("bluerov2")
    tau = _demanded_force(sc)
    G = BLUEROV2.G
    healthy = np.linalg.pinv(G) @ tau.T
    assert np.abs(healthy).max() < 0.25 * T200_REVERSE_16V  # measured: 4.5 N, 0.11 of 40 N
    # with T1 at its mean contact (0.5), T2 at 50 % and T3 stuck at its bias, T4 healthy:
    # the least-squares command for the force still demanded stays inside the limits
    stuck = next(f for f in sc.faults if f.kind == "stuck").bias
    zeta = np.diag([0.5, 0.5, 0.0, 1.0])
    need = tau.T - G[:, [2]] * stuck
    cmd = np.linalg.pinv(G @ zeta) @ need
    assert np.abs(zeta @ cmd).max() < T200_REVERSE_16V


def test_station_holds_against_a_water_current():
    sc = builtin_scenario("bluerov2-station")
    wc = sc.water_current
    assert wc.enabled and math.hypot(*wc.velocity) == pytest.approx(BLUEROV2_CURRENT, rel=1e-12)
    assert builtin_scenario("bluerov2").water_current.enabled is False


def _ideal_thrusters(sc):
    """The scenario with the T200s made ideal: symmetric limits, no lag."""
    th = sc.thrusters.model_copy(update=dict(reverse_limit=None, dynamics=type(sc.thrusters.dynamics)()))
    return sc.model_copy(update=dict(thrusters=th))


@pytest.mark.parametrize("name", ["bluerov2", "bluerov2-station"])
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_with_ideal_thrusters_every_controller_is_bounded_and_tracks(name, controller):
    res = simulate(_ideal_thrusters(builtin_scenario(name)), controller, record_scenario=False)
    m = res.metrics
    assert not res.diverged
    # measured (20 seeds, docs/realism.md): medians 0.009-0.03 m on the search, 0.02-0.06 m
    # at the station; heading 0.005-0.07 rad
    assert m["rms_position_error_steady"] < 0.25
    assert m["rms_heading_error_steady"] < 0.25


@pytest.mark.parametrize("name", ["bluerov2", "bluerov2-station"])
@pytest.mark.parametrize("controller", ["baseline", "pefc", "pfc"])
def test_with_the_t200s_lag_and_reverse_limit_baseline_pefc_and_pfc_still_track(name, controller):
    # AOFC and PEFC-FA do not (docs/realism.md, "BlueROV2 Heavy": measured, not asserted)
    res = simulate(builtin_scenario(name), controller, record_scenario=False)
    assert not res.diverged
    assert res.metrics["rms_position_error_steady"] < 0.25
    assert res.metrics["rms_heading_error_steady"] < 0.25


def test_bluerov2_fault_campaign_example_is_the_random_fault_one_scaled():
    import tomllib

    from typer.testing import CliRunner

    from marine_ftc.campaign import EXAMPLES, CampaignPlan, validate_campaign
    from marine_ftc.cli import app

    r = CliRunner().invoke(app, ["campaign", "example", "bluerov2-faults"])
    assert r.exit_code == 0 and r.output == EXAMPLES["bluerov2-faults"]
    ours, paper = (tomllib.loads(EXAMPLES[n]) for n in ("bluerov2-faults", "random-faults"))
    camp = validate_campaign(ours)
    assert camp.base["name"] == "bluerov2" and camp.feasibility_class and camp.vary_noise_seed
    assert [c.name for c in camp.controllers] == list(CONTROLLERS)
    share = T200_FORWARD_16V / 1000.0  # the T200's share of the paper's thrust limit
    lo, hi = ours["faults"]["stuck_bias_magnitude"]
    plo, phi = paper["faults"]["stuck_bias_magnitude"]
    assert lo == pytest.approx(plo * share, rel=0.05) and hi == pytest.approx(phi * share, rel=0.05)
    assert ours["draws"][0]["high"] == pytest.approx(paper["draws"][0]["high"] * share, rel=0.05)
    plan = CampaignPlan(camp)
    for run in range(20):
        values, faults, _row = plan.parameters(run)
        assert 0.0 <= values["disturbance.amplitude"] <= 3.0
        for f in faults:
            if f["kind"] == "stuck":
                assert 1.0 <= abs(f["bias"]) <= 15.0
