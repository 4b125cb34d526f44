"""marine-ftc reproduce: Table 2 with the paper's numbers, eight figures, seed aggregation."""

import base64
import json
import re

import numpy as np
import pytest

from marine_ftc.lower_bound import lower_bound
from marine_ftc.report import BUILDERS, FIGURES, PAPER_TABLE2
from marine_ftc.reproduce import _aggregate, reproduce
from marine_ftc.scenario import builtin_scenario
from marine_ftc.simulate import simulate


def _short(duration: float, transient: float):
    base = builtin_scenario("paper")
    return base.model_copy(update={"simulation": base.simulation.model_copy(
        update={"duration": duration, "transient": transient}),
        "faults": [f for f in base.faults if f.start < duration]})


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    result = reproduce(out, seeds=2, scenario=_short(45.0, 5.0), controllers=("pefc", "pfc", "aofc"))
    return out, result


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    """One seed: every ratio of metrics.json is one run's thrust over that seed's bound."""
    out = tmp_path_factory.mktemp("rep1")
    reproduce(out, seeds=1, scenario=_short(20.0, 5.0), controllers=("pefc", "aofc"))
    return json.loads((out / "metrics.json").read_text())


def test_table2_carries_the_papers_numbers_exactly(study):
    out, _ = study
    text = (out / "table2.md").read_text()
    for row in ("14,340.16 | 3,955.78 | 784.06 | 6,720.86 | 25,800.88 | 71.05% | 25%",
                "11,313.94 | 8,945.63 | 3,286.18 | 12,770.23 | 36,316.00 | 100.00% | 100%"):
        assert row in text
    assert PAPER_TABLE2["pefc"]["total"] == 25800.88
    # the published per-thruster values sum to the published totals (to rounding)
    for r in PAPER_TABLE2.values():
        assert sum(r["per_thruster"]) == pytest.approx(r["total"], abs=0.05)


def test_all_eight_figures_are_written_with_data_drawn(study):
    from matplotlib.image import imread

    out, _ = study
    assert len(FIGURES) == 8 and [n for n, _ in FIGURES] == list(BUILDERS)
    for name, _title in FIGURES:
        img = imread(out / name)[..., :3]
        # the data are drawn in colour (C0, C1, ...); a blank canvas, its frames, ticks and
        # text are white, black and grey
        colour = img.max(axis=-1) - img.min(axis=-1) > 0.25
        assert colour.mean() > 1e-3, name


@pytest.fixture(scope="module")
def runs():
    sc = _short(10.0, 2.0)
    datasets = {c: simulate(sc, controller=c).dataset for c in ("pefc", "pfc", "aofc")}
    return datasets, lower_bound(sc)


def _lines(ax) -> dict:
    return {ln.get_label(): ln for ln in ax.get_lines()}


def test_each_figure_function_draws_the_runs_data(runs):
    import matplotlib.pyplot as plt

    datasets, bound = runs
    pe = datasets["pefc"]
    figs = {name: build(datasets, bound) for name, build in BUILDERS.items()}
    try:
        for name, fig in figs.items():  # every figure has finite data on some axes
            assert any(np.isfinite(np.asarray(ln.get_ydata(), float)).sum() > 1
                       for ax in fig.axes for ln in ax.get_lines()), name
        traj = _lines(figs["fig06_trajectory.png"].axes[0])
        for c, ds in datasets.items():
            np.testing.assert_array_equal(traj[c.upper()].get_xdata(), ds["x"].values)
            np.testing.assert_array_equal(traj[c.upper()].get_ydata(), ds["y"].values)
        errs = figs["fig07_errors.png"].axes
        for k, var in enumerate(("e1", "e2", "e3")):
            for c, ds in datasets.items():
                np.testing.assert_array_equal(_lines(errs[k])[c.upper()].get_ydata(), ds[var].values)
        for i, ax in enumerate(figs["fig09_thrust.png"].axes):
            np.testing.assert_array_equal(_lines(ax)["PEFC command"].get_ydata(), pe["command"].values[:, i])
            np.testing.assert_array_equal(_lines(ax)["AOFC command"].get_ydata(),
                                          datasets["aofc"]["command"].values[:, i])
        vel = figs["fig12_velocities.png"].axes
        for k, var in enumerate("uvr"):
            np.testing.assert_array_equal(_lines(vel[k])["reference"].get_ydata(), bound.body_velocity[:, k])
            np.testing.assert_array_equal(_lines(vel[k])["PFC"].get_ydata(), datasets["pfc"][var].values)
    finally:
        for fig in figs.values():
            plt.close(fig)


def test_metrics_json_structure_and_ratios(study):
    out, _ = study
    data = json.loads((out / "metrics.json").read_text())
    assert set(data["controllers"]) == {"pefc", "pfc", "aofc"}
    aofc = data["controllers"]["aofc"]
    assert aofc["share_of_aofc"] == pytest.approx(1.0)
    for name, m in data["controllers"].items():
        for key in ("thrust_applied", "thrust_command", "update_frequency", "rms_position_error_steady",
                    "lower_bound_ratio", "share_of_aofc", "diverged", "std"):
            assert key in m, (name, key)
        # the bound is the yardstick of controllers that track; one tracking worse may spend
        # less (docs/lower_bound.md), so the ratio is a positive number, not one above 1
        assert np.isfinite(m["lower_bound_ratio"]) and m["lower_bound_ratio"] > 0
    assert data["seeds"] == 2
    assert (out / "report.md").read_text().count("![") == 8


def test_seed_aggregation_is_mean_and_std():
    rows = [{"a": 1.0, "b": [1.0, 3.0], "c": False, "d": "x"},
            {"a": 3.0, "b": [3.0, 5.0], "c": True, "d": "x"}]
    mean, std = _aggregate(rows)
    assert mean["a"] == 2.0 and std["a"] == 1.0
    assert mean["b"] == [2.0, 4.0] and std["b"] == [1.0, 1.0]
    assert mean["c"] is True  # a divergence in any seed is reported
    assert mean["d"] == "x"


def test_seeds_differ_and_mean_matches(study):
    _, result = study
    m = result["controllers"]["pefc"]
    assert m["std"]["thrust_applied_total"] > 0.0  # two noise seeds, two different runs
    assert np.isfinite(m["thrust_applied_total"])


def test_lower_bound_ratios_are_thrust_over_the_bound(single):
    lb = single["lower_bound"]
    for name, m in single["controllers"].items():
        for key, thrust, bound in (("lower_bound_ratio", "thrust_applied_total", "strict_applied"),
                                   ("lower_bound_ratio_consistent", "thrust_applied_total", "consistent_applied"),
                                   ("lower_bound_ratio_command", "thrust_command_total", "strict_command")):
            assert np.isfinite(m[key]) and m[key] > 0, (name, key)
            assert m[key] == pytest.approx(m[thrust] / lb[bound], rel=1e-12), (name, key)
        assert lb["consistent_applied"] >= lb["strict_applied"] > 0


# ----------------------------------------------------------------------------- report.html, honesty

def _pefc_mech(out):
    return json.loads((out / "metrics.json").read_text())["mechanisms"]["pefc"]


def test_report_numbers_are_the_runs(study):
    """The report's figures equal metrics.json's: the third reading, the mechanisms, the scale."""
    from marine_ftc.report.paper import _num

    out, _ = study
    data = json.loads((out / "metrics.json").read_text())
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    pe = data["controllers"]["pefc"]
    # the third reading, zeta sat(command): equal to applied where no thruster is stuck, and the
    # stuck thruster's share is the applied one minus its stuck bias (50 N from 40 s on)
    assert pe["thrust_effective"][0] == pytest.approx(pe["thrust_applied"][0], rel=1e-9)
    assert pe["thrust_applied"][2] - pe["thrust_effective"][2] == pytest.approx(50.0 * 5.0, rel=1e-6)
    row = "| PEFC (ours, zeta x command) | " + " | ".join(_num(v) for v in pe["thrust_effective"])
    assert row in md
    mech = data["mechanisms"]["pefc"]
    for text in (f"{mech['events_total']} events over {mech['samples']} samples",
                 f"zeta_hat stays in [{mech['zeta_hat_min']:.5f}, {mech['zeta_hat_max']:.5f}]",
                 f"adds at most {_num(mech['fault_compensation_max_N'], 2)} N"):
        assert text in md and text in page
    # R12: the command is the projection of the held virtual input, to round-off
    assert mech["projection_gap_max_N"] < 1e-9
    assert 0.99 < mech["zeta_hat_min"] <= mech["zeta_hat_max"] <= 1.0
    assert mech["events_total"] == sum(mech["events"]) > 0
    facts = data["scenario_facts"]
    assert f"needs {_num(facts['surge_drag_N'], 0)} N of surge force" in md
    assert f"at least {_num(facts['cruise_thrust_N'], 0)} N of summed thrust" in md
    assert f"over {_num(facts['duration_s'], 0)} s" in md and facts["duration_s"] == 45.0
    assert "not unique" in md and "degenerate" in md


@pytest.fixture(scope="module")
def other_vehicle(tmp_path_factory):
    """Another scenario: half the surge damping, another start, 10 s; its report must follow."""
    base = _short(10.0, 2.0)
    veh = base.vehicle.model_copy(update={
        "X_u": -30.0, "X_uu": -60.0,
        "initial_state": base.vehicle.initial_state.model_copy(update={"y": 9.0})})
    out = tmp_path_factory.mktemp("rep-other")
    reproduce(out, seeds=1, scenario=base.model_copy(update={"vehicle": veh}), controllers=("pefc", "aofc"))
    return out


def test_report_numbers_follow_the_scenario(study, other_vehicle):
    out, _ = study
    md_paper = (out / "report.md").read_text()
    md = (other_vehicle / "report.md").read_text()
    facts = json.loads((other_vehicle / "metrics.json").read_text())["scenario_facts"]
    # the paper scenario's cruise drag (65.5 + 120.9 N at 1 m/s) and its thrust through G ...
    assert "needs 186 N of surge force" in md_paper and "at least 264 N" in md_paper
    # ... are gone with another damping: 30 + 60 = 90 N, i.e. 90 / cos 45 deg = 127 N summed
    assert facts["surge_drag_N"] == pytest.approx(90.0)
    assert facts["cruise_thrust_N"] == pytest.approx(90.0 / np.sqrt(0.5), rel=1e-9)
    assert "needs 90 N of surge force" in md and "at least 127 N of summed thrust" in md
    assert "186 N" not in md and "263 N" not in md and "264 N" not in md
    assert "(0.00, 9.00, 0.00, 0.00, 0.00, 0.00)" in md and "over 10 s" in md


def test_report_html_is_self_contained_with_the_figures(study):
    out, _ = study
    page = (out / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>")
    assert "<script" not in page and "<link" not in page and "@import" not in page
    assert not re.search(r'src="(?!data:)', page)  # every src is embedded data
    imgs = re.findall(r'<img src="data:image/png;base64,([^"]+)"', page)
    assert [base64.b64decode(x) for x in imgs] == [(out / n).read_bytes() for n, _ in FIGURES]
    for heading in ("Table 2", "The paper&#x27;s claims", "What the repaired PEFC&#x27;s mechanisms do",
                    "How we read the paper"):
        assert f">{heading}</h2>" in page
    # the claims with their verdicts, as cells
    assert page.count('<td class="yes">yes</td>') + page.count('<td class="no">no</td>') == 5


def _chromium():
    import os
    import shutil

    exe = os.environ.get("MARINE_FTC_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        pytest.skip("chromium not installed: apt-get install -y chromium (or set MARINE_FTC_CHROMIUM)")
    return exe


def _browse(exe, tmp_path, url, *args):
    import subprocess
    import tempfile

    profile = tempfile.mkdtemp(dir=tmp_path, prefix="chromium-profile-")
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={profile}", *args, url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True).stdout


#: appended to a copy of the page: on load, mark each <img> loaded (decoded, non-zero width) or not
_PROBE = ('<script>window.addEventListener("load",function(){var r=[];'
          'document.querySelectorAll("img").forEach(function(i){var ok=i.complete&&i.naturalWidth>0;'
          'r.push(ok?"1":"0")});document.body.setAttribute("data-probe","["+r.join("")+"]")});</script>')


def _probe(exe, tmp_path, page: str, name: str) -> str:
    path = tmp_path / name
    path.write_text(page.replace("</body>", _PROBE + "</body>"), encoding="utf-8")
    dom = _browse(exe, tmp_path, path.as_uri(), "--virtual-time-budget=5000", "--dump-dom")
    m = re.search(r'data-probe="\[([01]*)\]"', dom)
    assert m, "the probe did not run"
    return m.group(1)


def test_report_html_renders_in_a_real_browser(study, tmp_path):
    """Headless Chromium: the screenshot is not blank and every figure decoded."""
    from matplotlib.image import imread

    from marine_ftc.report.html import Figure, Section, render_html

    exe = _chromium()
    out, _ = study
    shot = tmp_path / "report.png"
    _browse(exe, tmp_path, (out / "report.html").as_uri(), f"--screenshot={shot}", "--window-size=1200,3000")
    img = imread(shot)[..., :3]
    assert img.shape[:2] == (3000, 1200)
    assert (img.min(axis=-1) < 0.9).mean() > 0.05  # text, tables, figures: not a white page
    assert len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 500
    # every figure loaded in the browser ...
    assert _probe(exe, tmp_path, (out / "report.html").read_text(), "probe.html") == "1" * len(FIGURES)
    # ... and the probe does see a figure that does not decode (a PNG signature and nothing else)
    broken = render_html("t", [Section("s", [Figure((out / FIGURES[0][0]).read_bytes()),
                                             Figure(b"\x89PNG\r\n\x1a\n")])])
    assert _probe(exe, tmp_path, broken, "broken.html") == "10"
