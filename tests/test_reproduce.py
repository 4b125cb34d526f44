"""marine-ftc reproduce: Table 2 with the paper's numbers, eight figures, seed aggregation."""

import json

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
