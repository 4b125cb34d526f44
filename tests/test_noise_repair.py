"""Issue 11, the repair of the EKF under navigation-grade sensors (docs/realism.md, "Sensors and
estimation"): the bias-augmented filter (``kind = "ekf-bias"``) learns a constant unknown force,
agrees with filterpy and SciPy; latency compensation equals a filter that received each late
measurement on time and removes the lag of a delayed position; the new keys are validated."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from support import assert_check_and_run_refuse
from typer.testing import CliRunner

from marine_ftc.config import builtin_scenario, to_toml, validate_scenario
from marine_ftc.config.sensing import EstimatorConfig, SensorConfig, SensorsConfig
from marine_ftc.errors import ConfigError
from marine_ftc.estimation import (
    ekf_input,
    ekf_step,
    estimator_state,
    make_estimator,
    model_step,
    transition_jacobian,
)
from marine_ftc.realism import condition_overlay
from marine_ftc.simulate import simulate
from marine_ftc.thrusters import PAPER_G

MODEL = builtin_scenario("paper").vehicle.plant()
TS = 0.01
THETA = np.full(4, 1000.0)
PN = (0.01, 0.01, 0.005, 0.05, 0.05, 0.02)
P0 = (0.1, 0.1, 0.02, 0.05, 0.05, 0.01)
SIG = (0.02, 0.02, 0.005, 0.01, 0.01, 0.002)


def biased(delay=None, compensate=False, kind="ekf-bias", substeps=2, bias_noise=50.0, pn=PN):
    return make_estimator(kind, MODEL, PAPER_G, THETA, pn, SIG, P0, TS, substeps, (bias_noise,) * 3,
                          (100.0, 100.0, 100.0), delay, compensate)


X9 = np.array([1.0, -2.0, 0.7, 0.8, -0.3, 0.1, 120.0, -60.0, 40.0])
TAU = np.array([400.0, -150.0, 80.0])


def test_the_bias_acts_as_a_force_in_the_model_step():
    """A 9-state step with bias b is the 6-state step with tau + b; the bias is carried."""
    out9, out6 = np.empty(9), np.empty(6)
    model_step(X9, TAU, MODEL, TS / 2, 2, out9, np.zeros((8, 6)))
    model_step(X9[:6].copy(), TAU + X9[6:], MODEL, TS / 2, 2, out6, np.zeros((8, 6)))
    assert np.allclose(out9[:6], out6, rtol=1e-12, atol=1e-14)
    assert np.array_equal(out9[6:], X9[6:])


def test_the_augmented_jacobian_agrees_with_scipy_differentiate():
    from scipy.differentiate import jacobian

    F = np.empty((9, 9))
    nxt = np.empty(9)
    transition_jacobian(X9, TAU, MODEL, TS / 3, 3, nxt, F, np.zeros((8, 6)))

    def vec(xs):
        flat = xs.reshape(9, -1)
        out = np.empty_like(flat)
        for k in range(flat.shape[1]):
            res = np.empty(9)
            model_step(np.ascontiguousarray(flat[:, k]), TAU, MODEL, TS / 3, 3, res, np.zeros((8, 6)))
            out[:, k] = res
        return out.reshape(xs.shape)

    ref = jacobian(vec, X9).df
    # atol 1e-8 against entries up to 1: scipy's finite differences leave ~1e-10 where the
    # exact entry is 0 with some BLAS kernels (a wrong Jacobian entry is off by far more)
    assert np.allclose(F, ref, rtol=1e-8, atol=1e-8)
    assert np.all(np.diag(F[3:6, 6:]) > 0.0)  # the bias reaches the velocities


def test_the_bias_filter_agrees_with_filterpy_on_the_same_sequence():
    from filterpy.kalman import ExtendedKalmanFilter

    est = biased()
    rng = np.random.default_rng(5)
    n = 50
    z = X9[:6] + 0.05 * rng.standard_normal((n, 6))
    fresh = (rng.random((n, 6)) < 0.5).astype(float)
    taus = rng.uniform(-300, 300, (n, 3))
    st = estimator_state(est)
    kf = ExtendedKalmanFilter(dim_x=9, dim_z=6)
    kf.Q = est.Q.copy()
    work = np.zeros((8, 6))
    tau = taus[0]

    def predict_x(u=0):
        out = np.empty(9)
        model_step(kf.x.copy(), tau, MODEL, est.h, est.substeps, out, work)
        kf.x = out

    kf.predict_x = predict_x
    for j in range(n):
        if j > 0:
            tau = taus[j - 1]
            st.tau[:] = tau
        ekf_step(j, est, st, z[j], fresh[j])
        if j == 0:
            kf.x = np.concatenate([z[0], np.zeros(3)])
            kf.P = est.P0.copy()
        else:
            kf.F = st.F.copy()
            kf.predict()
            idx = np.flatnonzero(fresh[j])
            if idx.size:
                H = np.eye(9)[idx]
                kf.update(z[j, idx], lambda x, H=H: H, lambda x, H=H: H @ x, R=np.diag(est.R[idx]))
        assert np.allclose(st.x, kf.x, rtol=1e-9, atol=1e-9), j
        assert np.allclose(st.P, kf.P, rtol=1e-9, atol=1e-12 * np.max(np.abs(kf.P))), j


def test_the_bias_filter_converges_to_a_constant_unknown_force():
    """The truth feels tau + b (b unknown to the filter, which gets only tau); after 20 s the
    bias estimate is within 5 % of b and the velocity error less than half the plain EKF's.
    The filters are tuned for this truth: a small velocity process noise (the truth has none)
    and a bias random walk of 5 N/sqrt(s) (a near-constant), else the bias is not separable
    from the velocity's own random walk."""
    b = np.array([150.0, -90.0, 60.0])
    rng = np.random.default_rng(2)
    n = 2000
    x = np.array([0.0, 0.0, 0.3, 0.5, 0.1, 0.02])
    work = np.zeros((8, 6))
    pn = (0.01, 0.01, 0.005, 0.002, 0.002, 0.001)
    filters = {kind: biased(kind=kind, bias_noise=5.0, pn=pn) for kind in ("ekf-bias", "ekf")}
    states = {k: estimator_state(e) for k, e in filters.items()}
    errs = {k: [] for k in filters}
    for j in range(n):
        z = x + np.asarray(SIG) * rng.standard_normal(6)
        fresh = np.ones(6) if j % 10 == 0 else np.zeros(6)  # every signal at 10 Hz
        for kind, est in filters.items():
            ekf_step(j, est, states[kind], z, fresh)
            if j > n // 2:
                errs[kind].append(states[kind].x[3:6] - x[3:6])
        cmd = np.array([300.0 * np.sin(0.2 * j * TS), 200.0, -250.0 * np.cos(0.1 * j * TS), 100.0])
        for kind, est in filters.items():
            ekf_input(est, states[kind], cmd, j)
        tau = states["ekf"].tau.copy()
        nxt = np.empty(6)
        model_step(x, tau + b, MODEL, TS / 5, 5, nxt, work)
        x = nxt
    assert np.allclose(states["ekf-bias"].x[6:], b, rtol=0.05), states["ekf-bias"].x[6:]
    rms = {k: np.sqrt(np.mean(np.square(v), axis=0)) for k, v in errs.items()}
    assert np.all(rms["ekf-bias"][:2] < 0.5 * rms["ekf"][:2]), rms


def _reference(est_plain, z, fresh, taus_cmd, delay, j):
    """A plain filter over ticks 0..j that fuses each measurement known at j at the tick it
    describes (tick 1 at the earliest; the latest arrival wins)."""
    st = estimator_state(est_plain)
    for k in range(j + 1):
        zk, mk = z[k].copy(), np.zeros(6)
        if k >= 1:
            for a in range(6):
                for t in range(k, j + 1):
                    if fresh[t, a] and max(t - delay[a], 1) == k:
                        zk[a], mk[a] = z[t, a], 1.0
        ekf_step(k, est_plain, st, zk, mk)
        ekf_input(est_plain, st, taus_cmd[k], k)
    return st


@pytest.mark.parametrize("kind", ["ekf", "ekf-bias"])
def test_latency_compensation_equals_a_filter_that_got_every_measurement_on_time(kind):
    delay = np.array([4, 4, 1, 0, 0, 2], np.int64)
    comp = biased(delay, True, kind)
    plain = biased(None, False, kind)
    rng = np.random.default_rng(9)
    n = 30
    z = X9[:6] + 0.05 * rng.standard_normal((n, 6))
    fresh = (rng.random((n, 6)) < 0.4).astype(float)
    cmds = rng.uniform(-800, 800, (n, 4))
    st = estimator_state(comp)
    assert st.bx.shape[0] == 5
    for j in range(n):
        ekf_step(j, comp, st, z[j], fresh[j])
        ref = _reference(plain, z, fresh, cmds, delay, j)
        assert np.allclose(st.x, ref.x, rtol=1e-9, atol=1e-12), j
        assert np.allclose(st.P, ref.P, rtol=1e-9, atol=1e-12 * np.max(np.abs(ref.P))), j
        ekf_input(comp, st, cmds[j], j)


def _calm(estimator: EstimatorConfig, duration=15.0):
    sc = builtin_scenario("calm")
    sensors = SensorsConfig(enabled=True, position=SensorConfig(rate=2.0, latency=0.2),
                            velocity=SensorConfig(rate=5.0))
    sim = sc.simulation.model_copy(update={"duration": duration, "transient": 0.0})
    return sc.model_copy(update={"simulation": sim, "sensors": sensors, "estimator": estimator})


def test_latency_compensation_recovers_a_delayed_position():
    """Exact sensors and model, position 0.2 s late: fused as if current the estimate trails
    the moving vehicle by about u * 0.2 s; compensated it is on the state."""
    err, lag = {}, {}
    for comp in (False, True):
        ds = simulate(_calm(EstimatorConfig(kind="ekf", latency_compensation=comp, substeps=10)),
                      "baseline", record_scenario=False).dataset
        late = ds["time"].values >= 2.0
        e = np.hypot(ds["estimated_x"].values - ds["x"].values, ds["estimated_y"].values - ds["y"].values)
        err[comp] = e[late]
        lag[comp] = np.median(np.hypot(ds["u"].values, ds["v"].values)[late]) * 0.2
    assert np.median(err[False]) == pytest.approx(lag[False], rel=0.1)  # trails by u * latency
    assert np.max(err[True]) < 1e-6, np.max(err[True])


def test_the_repair_lowers_the_velocity_error_on_paper_sensors():
    sc = builtin_scenario("paper-sensors")
    assert sc.estimator.kind == "ekf-bias" and sc.estimator.latency_compensation
    sim = sc.simulation.model_copy(update={"duration": 80.0, "transient": 0.0})
    sc = sc.model_copy(update={"simulation": sim})
    rms = {}
    for kind in ("ekf", "ekf-bias"):  # after T4 sticks at 50 N (t = 40 s), which the model ignores
        s = sc.model_copy(update={"estimator": sc.estimator.model_copy(update={"kind": kind})})
        ds = simulate(s, "pefc", record_scenario=False).dataset
        assert ("estimated_bias_u" in ds) == (kind == "ekf-bias")
        late = ds["time"].values >= 50.0
        rms[kind] = np.sqrt(np.mean((ds["estimated_u"].values - ds["u"].values)[late] ** 2))
    assert rms["ekf-bias"] < 0.6 * rms["ekf"], rms


def test_realism_sensors_ekf_is_the_plain_filter():
    fixed, draws = condition_overlay("sensors-ekf", builtin_scenario("paper"))
    assert fixed["estimator.kind"] == "ekf" and fixed["estimator.latency_compensation"] is False
    assert fixed["sensors.enabled"] is True and not draws
    fixed, _ = condition_overlay("sensors", builtin_scenario("paper"))
    assert fixed["estimator.kind"] == "ekf-bias" and fixed["estimator.latency_compensation"] is True
    with pytest.raises(ConfigError, match="sensors-ekf"):
        condition_overlay("sensors-ukf", builtin_scenario("paper"))


runner = CliRunner()


def _paper_dict():
    d = tomllib.loads(to_toml(builtin_scenario("paper-sensors")))
    d["simulation"]["duration"] = 1.0
    d["simulation"]["transient"] = 0.0
    d["faults"] = []
    return d


@pytest.mark.parametrize(("changes", "first"), [
    ({"kind": "none", "latency_compensation": True},
     "estimator.latency_compensation: needs kind = 'ekf' or 'ekf-bias' (the held measurements have "
     "no filter to re-run)"),
    ({"bias_noise": [50.0, -1.0, 50.0]}, "estimator.bias_noise[1]: Input should be greater than or equal to 0"),
    ({"bias_initial_std": [1.0, 1.0]}, "estimator.bias_initial_std[2]: required key is missing"),
    ({"latency_compensation": "sometimes"}, "estimator.latency_compensation: Input should be a valid boolean"),
])
def test_check_and_run_refuse_bad_repair_keys_alike(tmp_path, changes, first):
    d = _paper_dict()
    d["estimator"].update(changes)
    assert_check_and_run_refuse(tmp_path, d, first, one_line=False)


def test_ekf_bias_without_sensors_is_refused():
    with pytest.raises(ConfigError) as info:
        validate_scenario({"disturbance": {"enabled": False}, "estimator": {"kind": "ekf-bias"}})
    assert info.value.lines[0] == "estimator.kind: 'ekf-bias' needs [sensors] enabled = true"
