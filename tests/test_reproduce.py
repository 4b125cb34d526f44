"""marine-ftc reproduce: Table 2 with the paper's numbers, eight figures, seed aggregation."""

import json

import numpy as np
import pytest

from marine_ftc.reproduce import FIGURES, PAPER_TABLE2, _aggregate, reproduce
from marine_ftc.scenario import builtin_scenario


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    base = builtin_scenario("paper")
    short = base.model_copy(update={"simulation": base.simulation.model_copy(
        update={"duration": 45.0, "transient": 5.0})})
    result = reproduce(out, seeds=2, scenario=short, controllers=("pefc", "pfc", "aofc"))
    return out, result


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


def test_all_eight_figures_are_written_and_not_empty(study):
    out, _ = study
    assert len(FIGURES) == 8
    for name, _title in FIGURES:
        f = out / name
        assert f.exists() and f.stat().st_size > 20_000, name  # a real plot, not a blank canvas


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
        assert m["lower_bound_ratio"] >= 1.0  # nobody beats the oracle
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
