"""The random-fault campaign, feasibility classes, campaign compare's regressions and the
``marine-ftc benchmark`` suite end to end (tiny: 4 draws, short runs, in this process)."""

from __future__ import annotations

import copy
import json
import math
import tomllib

import numpy as np
import pandas as pd
import pytest
import tomlkit
from typer.testing import CliRunner

from marine_ftc.benchmark import (
    PARTS,
    RANDOM_FAULTS,
    SUITE_IDENTITIES,
    SUITE_VERSION,
    part_entry,
    run_benchmark,
    suite_campaigns,
)
from marine_ftc.campaign import EXAMPLES, CampaignPlan, validate_campaign, wilson_interval
from marine_ftc.campaign.compare import (
    compare_runs,
    regressions_of,
    write_regression_scenarios,
)
from marine_ftc.campaign.feasibility import feasibility_class, usable_thrusters
from marine_ftc.campaign.recheck import (
    HEADING_OFFSET,
    POSITION_OFFSET,
    perturbed_scenario,
    recheck_regressions,
)
from marine_ftc.cli import app
from marine_ftc.errors import ConfigError
from marine_ftc.scenario import builtin_scenario, load_scenario, validate_scenario
from marine_ftc.simulate import simulate


def _random_faults():
    return validate_campaign(tomllib.loads(EXAMPLES[RANDOM_FAULTS]))


# ----------------------------------------------------------------------------- the example


def test_random_fault_example_prints_validates_and_draws_what_it_says():
    r = CliRunner().invoke(app, ["campaign", "example", "random-faults"])
    assert r.exit_code == 0 and r.output == EXAMPLES[RANDOM_FAULTS]
    assert CliRunner().invoke(app, ["campaign", "example"]).output == EXAMPLES["paper-monte-carlo"]
    r = CliRunner().invoke(app, ["campaign", "example", "nope"])
    assert r.exit_code == 2 and "random-faults" in r.output
    camp = _random_faults()
    assert camp.feasibility_class and camp.vary_noise_seed
    plan = CampaignPlan(camp)
    kinds, ends, n_faults, signs, seeds = set(), [], [], set(), set()
    for run in range(60):
        values, faults, _row = plan.parameters(run)
        n_faults.append(len(faults))
        assert len({f["thruster"] for f in faults}) == len(faults)  # distinct thrusters
        assert 0.0 <= values["disturbance.amplitude"] <= 60.0
        seeds.add(values["simulation.seed"])
        for f in faults:
            kinds.add(f["kind"])
            assert 0.0 <= f["start"] <= 150.0
            ends.append("end" in f)
            if "end" in f:
                assert 5.0 <= f["end"] - f["start"] <= 60.0
            if f["kind"] == "loss_of_effectiveness":
                assert 0.1 <= f["zeta"] <= 0.9
            if f["kind"] == "stuck":
                assert 20.0 <= abs(f["bias"]) <= 300.0
                signs.add(np.sign(f["bias"]))
            if f["kind"] == "poor_contact":
                assert 0.0 <= f["lo"] <= 0.5 and f["lo"] + 0.2 <= f["hi"] <= 1.0
                assert 0.01 <= f["hold"] <= 2.0
    assert set(n_faults) == {1, 2, 3}
    assert kinds == {"loss_of_effectiveness", "stuck", "interruption", "poor_contact"}
    assert signs == {-1.0, 1.0} and len(seeds) == 60
    assert 0.1 < np.mean(ends) < 0.4


@pytest.mark.parametrize(
    ("key", "value", "field"),
    [
        ("n_faulty", [0, 2], "faults.n_faulty"),
        ("n_faulty", [1, 5], "faults.n_faulty"),
        ("kinds", ["normal", "stuck"], "faults.kinds"),
        ("end_probability", 1.5, "faults.end_probability"),
        ("fault_duration", [0.0, 3.0], "faults.fault_duration"),
        ("poor_contact_hi", [0.6, 1.0], "faults.poor_contact_hi"),
        ("stuck_bias", [-5.0, 5.0], "faults.stuck_bias_magnitude"),
        ("poor_contact_zeta", [0.1, 0.9], "faults.poor_contact_lo"),
    ],
)
def test_bad_fault_draws_name_the_field(key, value, field):
    data = tomllib.loads(EXAMPLES[RANDOM_FAULTS])
    data["faults"][key] = value
    with pytest.raises(ConfigError) as exc:
        validate_campaign(data)
    assert exc.value.lines[0].startswith(field + ":"), exc.value.lines


def test_new_fault_fields_leave_old_campaigns_and_their_identity_unchanged():
    camp = validate_campaign(tomllib.loads(EXAMPLES["paper-monte-carlo"]))
    # before the fields existed (9a32a3482179c5cf until pefc-fa's issue-10 defaults, which the
    # resolved base scenario holds; 39bd2d65d03c81bf until its yaw delta and saturation changed)
    assert camp.identity() == "cacf0d83b6a0ce35"
    _, _, row = CampaignPlan(camp).parameters(3)
    assert "fault.T1.end" not in row and "feasibility" not in row


# ----------------------------------------------------------------------------- classes


def _with_faults(faults, duration=20.0):
    data = builtin_scenario("paper").model_dump(mode="json")
    data["simulation"].update(duration=duration, transient=2.0)
    data["faults"] = faults
    return validate_scenario(data)


@pytest.mark.parametrize(
    ("faults", "expected"),
    [
        ([], "feasible"),
        ([{"kind": "interruption", "thruster": 1, "start": 0.0}], "feasible"),
        ([{"kind": "stuck", "thruster": 2, "start": 3.0, "bias": 100.0}], "feasible"),
        ([{"kind": "loss_of_effectiveness", "thruster": 1, "start": 0.0, "zeta": 0.3},
          {"kind": "loss_of_effectiveness", "thruster": 2, "start": 0.0, "zeta": 0.3}],
         "feasible"),  # 0.3 is usable
        ([{"kind": "loss_of_effectiveness", "thruster": 1, "start": 0.0, "zeta": 0.29},
          {"kind": "interruption", "thruster": 2, "start": 15.0}], "infeasible"),
        # two faults that never overlap in time: always three usable thrusters
        ([{"kind": "interruption", "thruster": 1, "start": 1.0, "end": 5.0},
          {"kind": "stuck", "thruster": 2, "start": 5.0, "bias": -50.0}], "feasible"),
        # ... and overlapping by one sample
        ([{"kind": "interruption", "thruster": 1, "start": 1.0, "end": 5.01},
          {"kind": "stuck", "thruster": 2, "start": 5.0, "bias": -50.0}], "infeasible"),
        # a poor contact that stays above 0.3 is usable; one that dips below is not
        ([{"kind": "poor_contact", "thruster": 1, "start": 0.0, "lo": 0.3, "hi": 1.0,
           "hold": 0.01}, {"kind": "interruption", "thruster": 3, "start": 0.0}], "feasible"),
        ([{"kind": "poor_contact", "thruster": 1, "start": 0.0, "lo": 0.0, "hi": 1.0,
           "hold": 0.5}, {"kind": "interruption", "thruster": 3, "start": 0.0}], "infeasible"),
    ],
)
def test_feasibility_class_on_hand_made_faults(faults, expected):
    assert feasibility_class(_with_faults(faults)) == expected


def test_usable_thrusters_follow_the_fault_timeline():
    sc = _with_faults([{"kind": "interruption", "thruster": 1, "start": 1.0, "end": 2.0},
                       {"kind": "stuck", "thruster": 4, "start": 1.5, "bias": 10.0}], 4.0)
    n = usable_thrusters(sc)
    assert n.shape == (400,)
    assert (n[:100] == 4).all() and (n[100:150] == 3).all() and (n[150:200] == 2).all()
    assert (n[200:] == 3).all()
    assert feasibility_class(builtin_scenario("paper")) == "infeasible"  # T1 dips, T3 stuck


# ----------------------------------------------------------------------------- compare


def _table(ok: dict[str, list[bool]], classes: list[str]) -> pd.DataFrame:
    rows = []
    for ctrl, oks in ok.items():
        for run, good in enumerate(oks):
            rows.append({"run": run, "draw": run, "controller": ctrl, "error": "",
                         "diverged": False, "feasibility": classes[run],
                         "rms_position_error_steady": 0.1 if good else 2.0,
                         "rms_heading_error_steady": 0.01, "thrust_applied_total": 100.0 * (run + 1),
                         "thrust_command_total": 120.0, "update_frequency": 0.5})
    return pd.DataFrame(rows)


def test_compare_regressions_and_pairs_on_a_hand_made_table():
    camp = validate_campaign({**tomllib.loads(EXAMPLES[RANDOM_FAULTS]), "runs": 4,
                              "controllers": ["pefc", "aofc", "baseline"]})
    df = _table({"pefc": [True, False, True, False], "aofc": [True, True, False, False],
                 "baseline": [True, True, True, False]},
                ["feasible", "feasible", "infeasible", "infeasible"])
    df.loc[(df.controller == "aofc") & (df.run == 0), "thrust_applied_total"] = 50.0
    regs = regressions_of(df, camp)
    assert [(r["run"], r["lost"], r["held"], r["class"]) for r in regs] == [
        (1, ["pefc"], ["aofc", "baseline"], "feasible"),
        (2, ["aofc"], ["pefc", "baseline"], "infeasible"),
    ]  # run 0: all hold; run 3: all lose
    res = compare_runs(df, camp, reference="pefc")
    assert res["classes"]["feasible"]["pefc"]["survived"] == 1
    assert res["classes"]["infeasible"]["baseline"]["runs"] == 2
    # aofc/pefc thrust over the feasible runs: run 0 50/100 and run 1 200/200
    pair = res["paired"]["feasible"]["aofc"]["thrust_applied_total"]
    assert pair == {"pairs": 2, "median_ratio": 0.75, "ci95": None}  # too few for an interval
    with pytest.raises(ConfigError) as exc:
        compare_runs(df, camp, reference="nope")
    assert exc.value.field == "--reference"


def test_against_counts_the_runs_each_controller_loses_and_holds_against_one():
    camp = validate_campaign({**tomllib.loads(EXAMPLES[RANDOM_FAULTS]), "runs": 5,
                              "controllers": ["pefc", "aofc", "baseline"]})
    df = _table({"pefc": [True, False, True, False, True],
                 "aofc": [True, True, False, False, False],
                 "baseline": [False, True, True, False, False]},
                ["feasible", "feasible", "infeasible", "infeasible", "infeasible"])
    res = compare_runs(df, camp, reference="aofc", against="pefc")
    assert "against" not in compare_runs(df, camp)  # only when asked
    got = res["against"]
    assert got["controller"] == "pefc"
    assert got["classes"]["all"] == {"aofc": {"lost": [2, 4], "held": [1]},
                                     "baseline": {"lost": [0, 4], "held": [1]}}
    assert got["classes"]["feasible"] == {"aofc": {"lost": [], "held": [1]},
                                          "baseline": {"lost": [0], "held": [1]}}
    assert got["classes"]["infeasible"]["aofc"] == {"lost": [2, 4], "held": []}
    # a class without a regression still has its rows (zero counts)
    clean = _table({"pefc": [True, True], "aofc": [True, True]}, ["feasible", "infeasible"])
    camp2 = validate_campaign({**tomllib.loads(EXAMPLES[RANDOM_FAULTS]), "runs": 2,
                               "controllers": ["pefc", "aofc"]})
    assert compare_runs(clean, camp2, against="aofc")["against"]["classes"] == {
        c: {"pefc": {"lost": [], "held": []}} for c in ("all", "feasible", "infeasible")}
    with pytest.raises(ConfigError) as exc:
        compare_runs(df, camp, against="nope")
    assert exc.value.field == "--against"


def test_the_classes_say_how_far_the_lost_runs_went():
    camp = validate_campaign({**tomllib.loads(EXAMPLES[RANDOM_FAULTS]), "runs": 4,
                              "controllers": ["pefc", "aofc"]})
    df = _table({"pefc": [False, False, False, True], "aofc": [True, True, True, True]},
                ["infeasible"] * 4)
    pefc = df.controller == "pefc"
    df.loc[pefc & (df.run == 0), "rms_position_error_steady"] = 7.0  # >= 10 x 0.5 m
    df.loc[pefc & (df.run == 1), "rms_position_error_steady"] = 4.9  # lost, not far
    df.loc[pefc & (df.run == 2), "diverged"] = True  # not bounded: far, and out of the median
    cls = compare_runs(df, camp)["classes"]["infeasible"]
    assert cls["pefc"]["lost_far"] == 2
    assert cls["pefc"]["lost_median"] == pytest.approx((7.0 + 4.9) / 2)
    assert cls["aofc"]["lost_far"] == 0 and cls["aofc"]["lost_median"] is None


def test_the_scorecard_says_how_far_the_lost_runs_went_as_compare_does():
    camp = validate_campaign({**tomllib.loads(EXAMPLES[RANDOM_FAULTS]), "runs": 5,
                              "controllers": ["pefc", "aofc"]})
    df = _table({"pefc": [False, False, False, True, False], "aofc": [True] * 5},
                ["infeasible"] * 4 + ["feasible"])
    pefc = df.controller == "pefc"
    df.loc[pefc & (df.run == 0), "rms_position_error_steady"] = 7.0
    df.loc[pefc & (df.run == 1), "rms_position_error_steady"] = 4.9
    df.loc[pefc & (df.run == 2), "diverged"] = True
    df["wall_time_s"] = 0.1
    bounds = pd.DataFrame({"run": range(5), "strict_applied": 50.0})
    e = part_entry(df[pefc], bounds, camp.survival_threshold)
    cls = compare_runs(df, camp)["classes"]
    for c in ("feasible", "infeasible"):
        assert e["losses_by_class"][c] == {k: cls[c]["pefc"][k] for k in ("lost_far", "lost_median")}
    assert e["losses_by_class"]["infeasible"] == {"lost_far": 2, "lost_median": pytest.approx(5.95)}
    assert e["losses_by_class"]["feasible"] == {"lost_far": 0, "lost_median": 2.0}
    assert e["losses"] == {"lost_far": 2, "lost_median": pytest.approx(4.9)}  # 7.0, 4.9, 2.0
    assert part_entry(df[~pefc], bounds, 0.5)["losses"] == {"lost_far": 0, "lost_median": None}


def test_a_regression_is_written_as_the_scenario_of_its_run(tmp_path):
    camp = validate_campaign({**tomllib.loads(EXAMPLES[RANDOM_FAULTS]), "runs": 3,
                              "controllers": ["pefc", {"name": "pefc", "variant": "printed",
                                                       "label": "printed"}]})
    regs = [{"run": 2, "draw": 2, "class": "feasible", "lost": ["printed"], "held": ["pefc"]}]
    write_regression_scenarios(tmp_path, camp, regs)
    assert regs[0]["scenario"] == "regressions/run-000002.toml"
    cmd = regs[0]["reproduce"]["printed"]
    assert cmd.startswith(f"marine-ftc run {tmp_path}/regressions/run-000002.toml "
                          "--controller pefc --variant printed")
    got = load_scenario(tmp_path / regs[0]["scenario"])
    want = CampaignPlan(camp).scenario(2, "printed")
    assert got.model_copy(update={"name": want.name, "description": want.description}) == want


def _tiny_random_faults_dict(**over):
    d = tomllib.loads(EXAMPLES[RANDOM_FAULTS])
    d.update(runs=2, controllers=["pefc", "aofc"], **over)
    d["fixed"] = {"simulation.duration": 12.0, "simulation.transient": 4.0}
    d["faults"]["onset"] = [0.0, 8.0]
    return d


def _tiny_random_faults(**over):
    return validate_campaign(_tiny_random_faults_dict(**over))


def test_a_recheck_copy_moves_only_the_initial_pose():
    camp = _tiny_random_faults()
    plan = CampaignPlan(camp)
    base, _ = plan.scenario_dict(1, "pefc")
    copies = [perturbed_scenario(plan, 1, "pefc", k) for k in range(4)]
    for c in copies:
        b, p = base["vehicle"]["initial_state"], c["vehicle"]["initial_state"]
        assert math.hypot(p["x"] - b["x"], p["y"] - b["y"]) == pytest.approx(POSITION_OFFSET)
        assert abs(p["psi"] - b["psi"]) == pytest.approx(HEADING_OFFSET)
        c2 = copy.deepcopy(c)
        c2["vehicle"]["initial_state"] = b
        assert c2 == base  # faults, current, noise seed: the run's own
    assert len({c["vehicle"]["initial_state"]["x"] for c in copies}) == 4  # four directions
    assert perturbed_scenario(plan, 1, "pefc", 2) == copies[2]  # reproducible


@pytest.mark.parametrize(("threshold", "held"), [(1e3, 2), (1e-9, 0)])
def test_recheck_counts_the_copies_each_controller_holds(threshold, held):
    # a threshold every bounded run is under (or none is): each copy held (or lost) for sure
    camp = _tiny_random_faults(survival_threshold=threshold)
    regs = [{"run": 0, "draw": 0, "class": "feasible", "lost": ["pefc"], "held": ["aofc"]}]
    recheck_regressions(camp, regs, copies=2)
    assert regs[0]["recheck"] == {"pefc": held, "aofc": held}
    assert regs[0]["recheck_copies"] == 2
    assert regs[0]["robust"] is False  # the loser held (or the holder lost) its copies
    regs = [{"run": 0, "draw": 0, "class": "feasible", "lost": [], "held": ["aofc"]}]
    recheck_regressions(camp, regs, copies=2)
    assert regs[0]["robust"] is (held == 2)


def test_compare_recheck_reports_what_the_copies_do(tmp_path):
    camp_file = tmp_path / "c.toml"
    d = _tiny_random_faults_dict()
    camp_file.write_text(tomlkit.dumps(d))
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["campaign", str(camp_file), "--out", str(out), "--workers", "0"])
    assert r.exit_code == 0, r.output
    # make run 1 a regression by hand: pefc's row says lost (the copies on a pool of 2 processes)
    runs = pd.read_parquet(out / "runs.parquet")
    runs.loc[(runs.run == 1) & (runs.controller == "pefc"), "rms_position_error_steady"] = 9.0
    runs.to_parquet(out / "runs.parquet")
    r = CliRunner().invoke(app, ["campaign", "compare", str(out), "--recheck", "2", "--workers", "2"])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    (reg,) = summary["regressions"]
    camp = validate_campaign(d)
    plan = CampaignPlan(camp)
    want = {}
    for ctrl in ("pefc", "aofc"):  # the copies, simulated here
        n = 0
        for k in range(2):
            res = simulate(validate_scenario(perturbed_scenario(plan, 1, ctrl, k)), controller=ctrl,
                           record_scenario=False)
            n += int(not res.diverged and res.metrics["rms_position_error_steady"] < 0.5)
        want[ctrl] = n
    assert reg["recheck"] == want and reg["recheck_copies"] == 2
    assert "re-check: copies held" in (out / "summary.md").read_text()
    assert f"pefc {want['pefc']}/2" in r.output
    r = CliRunner().invoke(app, ["campaign", "compare", str(out), "--recheck", "-1"])
    assert r.exit_code == 2
    # --against on the same table: pefc loses run 1, which aofc holds (in the table and the files)
    r = CliRunner().invoke(app, ["campaign", "compare", str(out), "--against", "aofc"])
    assert r.exit_code == 0, r.output
    assert "lost, aofc holds" in r.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["against"]["classes"]["all"]["pefc"] == {"lost": [1], "held": []}
    assert "## Against `aofc`" in (out / "summary.md").read_text()
    r = CliRunner().invoke(app, ["campaign", "compare", str(out), "--against", "nope"])
    assert r.exit_code == 2 and r.output.startswith("error: --against"), r.output


# ----------------------------------------------------------------------------- benchmark


def test_suite_is_pinned_to_its_version():
    parts = suite_campaigns([])
    assert tuple(parts) == PARTS
    ids = {k: validate_campaign(v).identity() for k, v in parts.items()}
    assert ids == SUITE_IDENTITIES, f"the suite changed: bump SUITE_VERSION ({SUITE_VERSION})"


def test_benchmark_end_to_end_numbers_are_the_rows_and_rerun_resumes(tmp_path):
    out = tmp_path / "bm"
    res = run_benchmark(["baseline"], out, draws=4, workers=0, progress=False, duration=8.0)
    card = json.loads((out / "scorecard.json").read_text())
    md = (out / "scorecard.md").read_text()
    assert card["suite_version"] == SUITE_VERSION and card["duration_override"] == 8.0
    assert list(card["controllers"]) == ["pefc", "aofc", "baseline"]
    assert "Not the suite" in md and "| baseline |" in md
    assert "## How far the lost random-fault runs went" in md
    page = (out / "report.html").read_text()  # self-contained: the card's tables, one figure
    assert page.count("<img") == 1 and "data:image/png;base64," in page and "<script" not in page
    assert "baseline" in page and card["digest"] in page
    assert res.computed == {"paper": 3, "paper-slow-contact": 3, RANDOM_FAULTS: 12}
    rf = pd.read_parquet(out / RANDOM_FAULTS / "runs.parquet")
    bounds = pd.read_parquet(out / RANDOM_FAULTS / "bounds.parquet")
    assert len(bounds) == 4 and card["parts"][RANDOM_FAULTS]["seeds"]["simulation_seed"] == {
        str(r): int(s) for r, s in rf.drop_duplicates("run")[["run", "simulation.seed"]].values}
    for key, e in card["controllers"].items():
        d = rf[rf.controller == key].sort_values("run")
        ok = (d.error == "") & ~d.diverged & (d.rms_position_error_steady < 0.5)
        assert e[RANDOM_FAULTS]["survival"]["survived"] == int(ok.sum())
        for cls, s in e[RANDOM_FAULTS]["survival_by_class"].items():
            assert s["runs"] == int((d.feasibility == cls).sum())
        bounded = (d.error == "") & ~d.diverged
        far = ~ok & (~bounded | (d.rms_position_error_steady >= 5.0))
        assert e[RANDOM_FAULTS]["losses"]["lost_far"] == int(far.sum())
        b = d[(d.error == "") & ~d.diverged].merge(bounds, on="run")
        assert e[RANDOM_FAULTS]["median_applied_over_strict_bound"] == pytest.approx(
            float((b.thrust_applied_total / b.strict_applied).median()))
        assert e[RANDOM_FAULTS]["median_rms_position_error_steady"] == pytest.approx(
            float(b.rms_position_error_steady.median()))
        p = pd.read_parquet(out / "paper" / "runs.parquet")
        p = p[p.controller == key].iloc[0]
        pb = pd.read_parquet(out / "paper" / "bounds.parquet").iloc[0]
        assert e["paper"]["median_applied_over_strict_bound"] == pytest.approx(
            p.thrust_applied_total / pb.strict_applied)
        assert e["paper"]["survival_by_class"] == {"infeasible": e["paper"]["survival"]}
    # rerun: nothing recomputed, the same card
    again = run_benchmark(["baseline"], out, draws=4, workers=0, progress=False, duration=8.0)
    assert sum(again.computed.values()) == 0 and again.bounds_computed == 0
    assert again.scorecard["digest"] == card["digest"]
    # a regression's command reproduces its row exactly (if the draws made one)
    summary = json.loads((out / RANDOM_FAULTS / "summary.json").read_text())
    for reg in summary["regressions"][:1]:
        sc = load_scenario(out / RANDOM_FAULTS / reg["scenario"])
        row = rf[(rf.run == reg["run"]) & (rf.controller == reg["lost"][0])].iloc[0]
        got = simulate(sc, controller=reg["lost"][0]).metrics["rms_position_error_steady"]
        assert got == row.rms_position_error_steady
    # another suite in the same directory is refused
    with pytest.raises(ConfigError) as exc:
        run_benchmark([], out, draws=4, workers=0, progress=False, duration=9.0)
    assert exc.value.field == "--out"


def test_benchmark_cli_refuses_bad_options(tmp_path):
    r = CliRunner().invoke(app, ["benchmark", "--draws", "0", "--out", str(tmp_path / "b")])
    assert r.exit_code == 2 and "error: --draws:" in r.output
    r = CliRunner().invoke(app, ["benchmark", "nosuch", "--out", str(tmp_path / "b")])
    assert r.exit_code == 2 and "nosuch" in r.output


def test_survival_figure_takes_full_and_empty_survival():
    """100 % and 0 % of a class: the interval's bounds may sit a rounding error inside the rate."""
    from marine_ftc.benchmark import survival_figure

    def entry(k, n):
        lo, hi = wilson_interval(k, n)
        return {"runs": n, "survived": k, "rate": k / n, "ci95": [lo, hi]}

    card = {"draws": 7, "controllers": {
        "a": {RANDOM_FAULTS: {"survival_by_class": {"feasible": entry(5, 5), "infeasible": entry(0, 2)}}},
        "b": {RANDOM_FAULTS: {"survival_by_class": {"feasible": entry(4, 5), "infeasible": entry(2, 2)}}}}}
    png = survival_figure(card)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 1000


def test_later_scenario_sections_change_the_identity_only_when_used():
    data = tomllib.loads(EXAMPLES["paper-monte-carlo"])
    plain = validate_campaign(data).identity()
    base = builtin_scenario("paper").model_dump(mode="json")
    base["thrusters"]["reverse_limit"] = 800.0
    data["base"] = base
    assert validate_campaign(data).identity() != plain
    base["thrusters"].pop("reverse_limit")
    assert validate_campaign(data).identity() == plain


def test_the_fallback_gains_change_the_identity_only_when_set():
    # fault_aware.fallback_delta came in the fifth session: at its default (0, pefc-fa's own
    # gains) a stored campaign keeps its identity; set, the runs differ, and so does it
    data = tomllib.loads(EXAMPLES["paper-monte-carlo"])
    plain = validate_campaign(data).identity()
    base = builtin_scenario("paper").model_dump(mode="json")
    base["controller"]["pefc_fa"]["fault_aware"]["fallback_delta"] = [4690.0, 5800.0, 54960.0]
    data["base"] = copy.deepcopy(base)
    assert validate_campaign(data).identity() != plain
    base["controller"]["pefc_fa"]["fault_aware"]["fallback_delta"] = [0.0, 0.0, 0.0]
    data["base"] = copy.deepcopy(base)
    assert validate_campaign(data).identity() == plain
