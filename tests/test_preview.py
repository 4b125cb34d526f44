"""Reference preview (marine_ftc.preview): the Hann-window weights are exact on polynomials of
degree <= 2, straight references pass unchanged, the paper's heading steps become bounded turns
that start half a window early, the controller (and only the controller) sees the smoothed
table, and bad windows are refused by check and run alike."""

from __future__ import annotations

import numpy as np
import pytest
import tomlkit
from hypothesis import given, settings
from hypothesis import strategies as st
from support import assert_check_and_run_refuse

from marine_ftc.config.references import Circle, Line, Trapezoid
from marine_ftc.config.scaling import scale_to
from marine_ftc.config.toml_io import to_toml
from marine_ftc.preview import hann_weights, preview_table
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

TS = 0.01


@settings(max_examples=40, deadline=None)
@given(st.floats(0.1, 4.0), st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5), st.floats(-50, 50))
def test_window_weights_are_exact_on_quadratics(window, a, b, c, t0):
    w0, w1, w2 = hann_weights(window, TS)
    n = (len(w0) - 1) // 2
    s = np.arange(-n, n + 1) * TS
    x = a + b * (t0 + s) + 0.5 * c * (t0 + s) ** 2
    assert w0.sum() == pytest.approx(1.0, abs=1e-12)
    # the smoothed quadratic is the quadratic plus c var(w) / 2; its derivatives are exact
    assert w0 @ x == pytest.approx(a + b * t0 + 0.5 * c * t0**2 + 0.5 * c * (w0 @ s**2), abs=1e-8)
    assert w1 @ x == pytest.approx(b + c * t0, abs=1e-8 * (1 + abs(t0)))
    assert w2 @ x == pytest.approx(c, abs=1e-7 * (1 + t0 * t0))


def test_a_window_shorter_than_ten_samples_is_refused():
    with pytest.raises(ValueError, match="fewer than 10 samples"):
        hann_weights(0.08, TS)


def test_zero_window_is_the_reference_itself_and_a_line_passes_unchanged():
    ref = Trapezoid()
    np.testing.assert_array_equal(preview_table(ref, 500, TS, 0.0), ref.evaluate(np.arange(500) * TS))
    line = Line(start=(1.0, -2.0), heading=0.7, speed=1.3)
    np.testing.assert_array_equal(preview_table(line, 800, TS, 1.5), line.evaluate(np.arange(800) * TS))


def test_a_circles_heading_stays_on_its_branch_and_its_rate_is_kept():
    circle = Circle(radius=5.0, speed=2.0)  # 0.4 rad/s: 2.5 turns in 40 s (unwrapped heading)
    n = 4000
    own = circle.evaluate(np.arange(n) * TS)
    pv = preview_table(circle, n, TS, 1.0)
    np.testing.assert_allclose(pv[:, 2], own[:, 2], atol=1e-9)  # heading linear in t: unchanged
    np.testing.assert_allclose(pv[:, 5], 0.4, atol=1e-9)
    # the position cuts inside the circle by about var(w) v^2 / (2 R)
    var = float(hann_weights(1.0, TS)[0] @ (np.arange(-50, 51) * TS) ** 2)
    r = np.hypot(pv[:, 0], pv[:, 1])
    np.testing.assert_allclose(r, 5.0 - var * 4.0 / 5.0 / 2.0, rtol=2e-3)


def test_the_papers_heading_steps_become_turns_that_start_half_a_window_early():
    ref = Trapezoid()
    n, W = 20000, 1.2
    t = np.arange(n) * TS
    own = ref.evaluate(t)
    pv = preview_table(ref, n, TS, W)
    for t_step in (53.0, 62.0, 118.0, 127.0):
        k = int(np.searchsorted(t, t_step + 1e-9))  # the first sample after the step
        jump = abs(own[k, 2] - own[k - 1, 2])
        assert jump > 0.05  # the step: 0.0555 rad within one sample
        # smoothed: no sample-to-sample change larger than the rate bound allows
        assert np.max(np.abs(np.diff(pv[k - 100:k + 100, 2]))) < jump / 10
        # more than half a window before the step: untouched on a line (62 and 127 s follow
        # one), within a few mm and 1e-3 rad on an arc; turning within it
        far = slice(k - int(W / 2 / TS) - 60, k - int(W / 2 / TS) - 1)
        if t_step in (62.0, 127.0):
            np.testing.assert_allclose(pv[far], own[far], atol=1e-9)
        assert np.max(np.abs(pv[far, 2] - own[far, 2])) < 1e-3
        assert np.max(np.abs(pv[far, :2] - own[far, :2])) < 5e-3
        assert abs(pv[k - 20, 2] - own[k - 20, 2]) > 0.005
    # the derivative columns are the derivatives of the smoothed pose (central differences)
    for a in range(3):
        np.testing.assert_allclose(np.gradient(pv[:, a], TS)[1:-1], pv[1:-1, 3 + a], atol=2e-3)
        np.testing.assert_allclose(np.gradient(pv[:, 3 + a], TS)[1:-1], pv[1:-1, 6 + a], atol=2e-2)


class Recorder:
    """A Python controller that holds zero thrust and records the references it is handed."""

    name, diagnostic_names = "recorder", ()

    def __init__(self, n, window):
        self.n_thrusters, self.reference_preview, self.seen = n, window, []

    def reset(self):
        self.seen = []

    def step(self, t, state, reference):
        self.seen.append(np.array(reference))
        return np.zeros(self.n_thrusters), np.zeros(0)


def test_the_controller_sees_the_smoothed_reference_and_the_metrics_the_reference():
    sc = builtin_scenario("paper")
    d = sc.model_dump(mode="json")
    d["simulation"].update(duration=60.0)
    sc = validate_scenario(d)
    rec = Recorder(4, 1.0)
    res = simulate(sc, controller=rec, record_scenario=False)
    n = res.dataset.sizes["time"]
    np.testing.assert_array_equal(np.array(rec.seen), preview_table(sc.reference, n, TS, 1.0))
    np.testing.assert_array_equal(res.dataset["psi_d"].values, sc.reference.evaluate(np.arange(n) * TS)[:, 2])
    rec.reference_preview = "soon"
    with pytest.raises(ValueError, match="reference_preview must be a number"):
        simulate(sc, controller=rec, record_scenario=False)


def _paper_with(controller_section: str, window: float, duration: float = 200.0):
    d = builtin_scenario("paper").model_dump(mode="json")
    d["simulation"]["duration"] = duration
    d["controller"][controller_section]["reference_preview"] = window
    return validate_scenario(d)


def test_preview_cuts_the_heading_error_of_the_papers_steps():
    # 95 % of the steady heading error on `paper` is the recovery from its four heading steps
    # (docs/pefc_fa.md, "Heading"); a 1.2 s preview turns before them: pefc-fa's steady RMS
    # heading falls by more than a quarter (0.0071 -> 0.0038 rad on this machine; the 5-seed
    # ablation of benchmarks/bench_pefc_fa.py: 0.0067 -> 0.0029). (The position changes by a few
    # mm either way from seed to seed: not asserted.)
    off = simulate(_paper_with("pefc_fa", 0.0), controller="pefc-fa", record_scenario=False)
    on = simulate(_paper_with("pefc_fa", 1.2), controller="pefc-fa", record_scenario=False)
    assert not off.diverged and not on.diverged
    assert on.metrics["rms_heading_error_steady"] < 0.75 * off.metrics["rms_heading_error_steady"]
    assert on.metrics["rms_position_error_steady"] < 0.02
    assert on.dataset.attrs["reference_preview"] == 1.2 and "reference_preview" not in off.dataset.attrs


def test_aofc_and_the_baseline_take_a_preview_too():
    for section, name in (("aofc", "aofc"), ("baseline", "baseline")):
        sc = _paper_with(section, 1.0, duration=70.0)
        plain = simulate(_paper_with(section, 0.0, duration=70.0), controller=name, record_scenario=False)
        res = simulate(sc, controller=name, record_scenario=False)
        # on the straight start (x_d = t, y_d = 10 until 47 s) the window changes the reference by
        # rounding only, so the controller gets the reference itself: the same run, bit for bit,
        # until the first arc is within half a window (46.5 s); then a different one, with a
        # smaller heading error over the steps (52-70 s)
        t = res.dataset["time"].values
        cmd, cmd0 = res.dataset["command_raw"].values, plain.dataset["command_raw"].values
        np.testing.assert_array_equal(cmd[t < 46.4], cmd0[t < 46.4])
        late = (t > 52.0) & (t < 70.0)
        assert np.max(np.abs(cmd[late] - cmd0[late])) > 1.0
        e3, e3_0 = res.dataset["e3"].values[late], plain.dataset["e3"].values[late]
        assert np.sqrt(np.mean(e3**2)) < np.sqrt(np.mean(e3_0**2)), name


@pytest.mark.parametrize(("section", "name"), [("pefc_fa", "pefc-fa"), ("aofc", "aofc"), ("baseline", "baseline")])
def test_bad_windows_are_refused_by_check_and_run_alike(tmp_path, section, name):
    d = tomlkit.parse(to_toml(builtin_scenario("calm"))).unwrap()
    d["simulation"].update(duration=2.0, transient=0.0)
    d["controller"]["name"] = name
    for bad in (0.05, -1.0):
        d["controller"][section]["reference_preview"] = bad
        assert_check_and_run_refuse(tmp_path, d, f"controller.{section}.reference_preview")
    d["controller"][section]["reference_preview"] = 0.0
    if section == "pefc_fa":
        for bad in (1.0, 0.05):  # one problem for it, whatever the value
            d["controller"][section]["fault_aware"]["fallback_aofc"]["reference_preview"] = bad
            assert_check_and_run_refuse(tmp_path, d, "controller.pefc_fa.fault_aware.fallback_aofc.reference_preview")


def test_the_window_scales_with_the_vehicles_time_scale():
    src = _paper_with("aofc", 1.2)
    out = scale_to(src, "bluerov2", time_scale=0.5)
    assert out.controller.aofc.reference_preview == pytest.approx(0.6)
