"""Paired medians with their interval, and several campaigns compared as one pool
(``campaign compare DIR DIR ...``)."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pandas as pd
import pytest
import tomlkit
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from marine_ftc.campaign import EXAMPLES, validate_campaign
from marine_ftc.campaign.compare import (
    compare_pooled,
    median_with_interval,
    pooled_markdown,
    summarize_compared,
)
from marine_ftc.cli import app
from marine_ftc.errors import ConfigError

RANDOM_FAULTS = "random-faults"


# ----------------------------------------------------------------------------- the interval


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.01, 10.0, allow_nan=False), min_size=6, max_size=300))
def test_the_interval_brackets_the_median_with_two_of_the_values(values):
    x = np.array(values)
    m = median_with_interval(x)
    lo, hi = m["ci95"]
    assert m["pairs"] == x.size and m["median_ratio"] == np.median(x)
    assert lo <= m["median_ratio"] <= hi
    assert lo in x and hi in x  # order statistics, not resampled
    assert median_with_interval(x[::-1])["ci95"] == m["ci95"]  # order of the runs is irrelevant


def test_too_few_pairs_have_no_interval():
    assert median_with_interval(np.arange(1.0, 6.0))["ci95"] is None
    assert median_with_interval(np.empty(0)) == {"pairs": 0, "median_ratio": None, "ci95": None}
    assert median_with_interval(np.arange(1.0, 7.0))["ci95"] == [1.0, 6.0]


def test_the_interval_covers_the_true_median_at_least_95_percent_of_the_time():
    rng = np.random.default_rng(7)
    for n in (20, 245):
        hits = 0
        for _ in range(400):
            lo, hi = median_with_interval(rng.lognormal(0.0, 0.5, n))["ci95"]
            hits += lo <= 1.0 <= hi  # the median of lognormal(0, s) is 1
        assert hits >= 0.93 * 400, (n, hits)  # exact binomial: at least 95 % expected
        assert hits <= 0.995 * 400, (n, hits)  # and not a trivially wide interval


def test_the_interval_narrows_as_the_pairs_grow():
    rng = np.random.default_rng(3)
    widths = []
    for n in (50, 400, 3200):
        lo, hi = median_with_interval(rng.normal(1.0, 0.1, n))["ci95"]
        widths.append(hi - lo)
    assert widths[0] > widths[1] > widths[2]


# ----------------------------------------------------------------------------- pooling


def _camp(seed=1, **over):
    d = tomllib.loads(EXAMPLES[RANDOM_FAULTS])
    d.update(seed=seed, runs=4, controllers=["pefc", "aofc"], **over)
    return validate_campaign(d)


def _table(pos: dict, thrust: dict, classes: list[str]) -> pd.DataFrame:
    rows = []
    for ctrl in pos:
        for run, (p, t) in enumerate(zip(pos[ctrl], thrust[ctrl], strict=True)):
            rows.append({"run": run, "draw": run, "controller": ctrl, "error": "",
                         "diverged": False, "feasibility": classes[run],
                         "rms_position_error_steady": p, "rms_heading_error_steady": 0.01,
                         "thrust_applied_total": t, "thrust_command_total": t,
                         "update_frequency": 0.5})
    return pd.DataFrame(rows)


def _part(name, df, camp):
    return {"name": name, "df": df, "campaign": camp,
            "summary": summarize_compared(df, camp, reference="pefc")}


def test_pooled_survival_pairs_and_regressions_are_over_both_campaigns():
    feas = ["feasible"] * 4
    a = _table({"pefc": [0.1, 0.1, 0.1, 0.1], "aofc": [0.1, 2.0, 0.1, 0.1]},
               {"pefc": [100.0] * 4, "aofc": [50.0, 50.0, 50.0, 50.0]}, feas)
    b = _table({"pefc": [0.1, 0.1, 3.0, 0.1], "aofc": [0.1, 0.1, 0.1, 0.1]},
               {"pefc": [100.0] * 4, "aofc": [300.0] * 4}, feas)
    parts = [_part("A", a, _camp(1)), _part("B", b, _camp(2))]
    pooled = compare_pooled(parts, reference="pefc")
    surv = pooled["classes"]["feasible"]
    assert (surv["pefc"]["runs"], surv["pefc"]["survived"]) == (8, 7)
    assert (surv["aofc"]["runs"], surv["aofc"]["survived"]) == (8, 7)
    pair = pooled["paired"]["feasible"]["aofc"]["thrust_applied_total"]
    # a pair is the same run of the same campaign: 4 x 0.5 and 4 x 3.0 (never 50/100 of A
    # against 100 of B's pefc at another index)
    assert pair["pairs"] == 8 and pair["median_ratio"] == pytest.approx(1.75)
    regs = [(r["campaign"], r["run"], r["lost"], r["held"]) for r in pooled["regressions"]]
    assert regs == [("A", 1, ["aofc"], ["pefc"]), ("B", 2, ["pefc"], ["aofc"])]
    assert [c["name"] for c in pooled["campaigns"]] == ["A", "B"]
    assert [c["seed"] for c in pooled["campaigns"]] == [1, 2]
    assert [c["regressions"] for c in pooled["campaigns"]] == [1, 1]
    own = pooled["campaigns"][1]["paired"]["feasible"]["aofc"]["thrust_applied_total"]
    assert own["median_ratio"] == pytest.approx(3.0)
    md = pooled_markdown(pooled)
    assert "# Campaigns compared" in md and "## Per campaign" in md
    assert "| B | 2 | 4 | 1 | feasible | aofc | 4 |" in md


def test_pooled_against_names_the_campaign_of_each_run():
    feas = ["feasible"] * 4
    a = _table({"pefc": [0.1, 0.1, 0.1, 0.1], "aofc": [0.1, 2.0, 0.1, 0.1]},
               {"pefc": [1.0] * 4, "aofc": [1.0] * 4}, feas)
    parts = [_part("A", a, _camp(1)), _part("B", a.copy(), _camp(2))]
    pooled = compare_pooled(parts, reference="pefc", against="pefc")
    assert pooled["against"]["classes"]["all"]["aofc"] == {"lost": ["A:1", "B:1"], "held": []}


def test_pooling_refuses_what_it_cannot_pool():
    df = _table({"pefc": [0.1] * 4, "aofc": [0.1] * 4}, {"pefc": [1.0] * 4, "aofc": [1.0] * 4},
                ["feasible"] * 4)
    with pytest.raises(ConfigError) as exc:
        compare_pooled([_part("A", df, _camp(1)),
                        _part("B", df, _camp(2, survival_threshold=1.0))])
    assert exc.value.field == "DIRECTORY" and "survival_threshold" in str(exc.value)
    with pytest.raises(ConfigError) as exc:
        compare_pooled([_part("A", df, _camp(1)), _part("A", df, _camp(2))])
    assert "named twice" in str(exc.value)
    with pytest.raises(ConfigError) as exc:
        compare_pooled([_part("A", df, _camp(1))], reference="nope")
    assert exc.value.field == "--reference"


# ----------------------------------------------------------------------------- the command


def _tiny(tmp_path, seed):
    d = tomllib.loads(EXAMPLES[RANDOM_FAULTS])
    d.update(seed=seed, runs=2, controllers=["pefc", "aofc"])
    d["fixed"] = {"simulation.duration": 12.0, "simulation.transient": 4.0}
    d["faults"]["onset"] = [0.0, 8.0]
    f = tmp_path / f"c{seed}.toml"
    f.write_text(tomlkit.dumps(d))
    out = tmp_path / f"o{seed}"
    r = CliRunner().invoke(app, ["campaign", str(f), "--out", str(out), "--workers", "0"])
    assert r.exit_code == 0, r.output
    return out


def test_compare_of_two_directories_pools_them_and_writes_the_pool(tmp_path):
    one, two = _tiny(tmp_path, 5), _tiny(tmp_path, 6)
    pool = tmp_path / "rep" / "pool.md"
    r = CliRunner().invoke(app, ["campaign", "compare", str(one), str(two), "--reference", "aofc",
                                 "--out", str(pool)])
    assert r.exit_code == 0, r.output
    assert "per campaign" in r.output and "all campaigns" in r.output
    got = json.loads(pool.with_suffix(".json").read_text())
    assert [c["seed"] for c in got["campaigns"]] == [5, 6]
    assert sum(s["runs"] for s in got["classes"].values() for k, s in s.items()
               if k == "pefc") == 4
    pairs = [c["paired"][k]["pefc"]["thrust_applied_total"]["pairs"]
             for c in got["campaigns"] for k in c["paired"]]
    pooled_pairs = sum(got["paired"][k]["pefc"]["thrust_applied_total"]["pairs"]
                       for k in got["paired"])
    assert pooled_pairs == sum(pairs) > 0
    text = pool.read_text()
    assert str(one) in text and str(two) in text and "## Per campaign" in text


@pytest.mark.parametrize(
    ("extra", "field"),
    [(["--out", "pool.txt"], "--out"), (["--reference", "nope"], "--reference")],
)
def test_compare_of_several_directories_refuses_bad_options(tmp_path, extra, field):
    one = _tiny(tmp_path, 5)
    r = CliRunner().invoke(app, ["campaign", "compare", str(one), str(one.parent / "missing"),
                                 *extra])
    assert r.exit_code == 2, r.output
    assert r.output.startswith(f"error: {field}"), r.output
    assert "Traceback" not in r.output
    for dirs in ([one, one.parent / "missing"], [one, one], [one, one.parent / "." / one.name]):
        r = CliRunner().invoke(app, ["campaign", "compare", *map(str, dirs)])
        assert r.exit_code == 2 and r.output.startswith("error: "), r.output
