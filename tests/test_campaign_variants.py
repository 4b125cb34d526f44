"""A controller's own keys in a campaign (``controllers = [{name, label, set}]``): a variant of a
controller's gains runs on the same draws as the others, so that survival, paired medians and
regressions compare it run by run (docs/campaigns.md, "Variants of a controller")."""

import json
import tomllib

import pytest
from typer.testing import CliRunner

from marine_ftc.campaign import run_campaign
from marine_ftc.campaign.compare import reproduce_command, write_regression_scenarios
from marine_ftc.campaign.load import validate_campaign
from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.campaign.worker import warm_up_kernels
from marine_ftc.cli import app
from marine_ftc.config.controllers import pefc_fa_defaults
from marine_ftc.errors import ConfigError
from marine_ftc.scenario import load_scenario

SOFT = "controller.pefc_fa.delta"  # PEFC-FA's force gains of Eq. 44 (N s/m, N s/m, N m s)

CAMPAIGN = """
name = "variants"
base = "paper"
seed = 5
runs = {runs}
controllers = ["pefc-fa", {{name = "pefc-fa", label = "pefc-fa-soft", set = {{"{soft}" = [500.0, 500.0, 2000.0]}}}}]
survival_threshold = 0.5
[fixed]
"simulation.duration" = 45.0
"simulation.transient" = 10.0
"""


def _text(runs=2, soft=SOFT):
    return CAMPAIGN.format(runs=runs, soft=soft)


def _campaign(runs=2, **kw):
    return validate_campaign(tomllib.loads(_text(runs, **kw)))


@pytest.fixture(scope="module", autouse=True)
def _kernels():
    warm_up_kernels()


def test_the_keys_are_set_in_that_controllers_scenarios_only_on_the_same_draws():
    plan = CampaignPlan(_campaign(runs=3))
    for run in range(3):
        plain, row = plan.scenario_dict(run, "pefc-fa")
        soft, row_soft = plan.scenario_dict(run, "pefc-fa-soft")
        assert soft["controller"]["pefc_fa"]["delta"] == [500.0, 500.0, 2000.0]
        assert plain["controller"]["pefc_fa"]["delta"] != [500.0, 500.0, 2000.0]
        assert row == row_soft  # the same draw: noise seed, faults, current
        soft["controller"]["pefc_fa"]["delta"] = plain["controller"]["pefc_fa"]["delta"]
        assert soft == plain  # nothing else differs
        assert soft["controller"]["name"] == "pefc-fa"


def test_a_campaign_runs_the_variant_and_its_rows_show_its_gains(tmp_path):
    res = run_campaign(_campaign(runs=2), tmp_path / "out", workers=0, progress=False, report=True)
    assert res.computed == 4 and res.errors == 0
    df = res.table.set_index(["run", "controller"])
    for run in range(2):
        plain = df.loc[(run, "pefc-fa"), "rms_position_error_steady"]
        soft = df.loc[(run, "pefc-fa-soft"), "rms_position_error_steady"]
        # a sixth to a quarter of the force gains: measured 1.4-1.7 mm against 50-60 mm
        assert soft > 1.5 * plain
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "pefc-fa-soft" in summary


def test_a_regressions_scenario_file_carries_the_losing_variants_keys(tmp_path):
    camp = _campaign(runs=2)
    regs = [{"run": 1, "draw": 1, "class": "all", "lost": ["pefc-fa-soft", "pefc-fa"], "held": []}]
    write_regression_scenarios(tmp_path, camp, regs)
    files = regs[0]["scenarios"]
    assert files == {"pefc-fa-soft": "regressions/run-000001-pefc-fa-soft.toml",
                     "pefc-fa": "regressions/run-000001.toml"}
    assert regs[0]["scenario"] == files["pefc-fa-soft"]
    soft = load_scenario(tmp_path / files["pefc-fa-soft"])
    plain = load_scenario(tmp_path / files["pefc-fa"])
    assert tuple(soft.controller.pefc_fa.delta) == (500.0, 500.0, 2000.0)
    assert tuple(plain.controller.pefc_fa.delta) != (500.0, 500.0, 2000.0)
    assert f"{tmp_path}/{files['pefc-fa-soft']} --controller pefc-fa " in reproduce_command(
        tmp_path, camp, 1, "pefc-fa-soft")
    assert f"{tmp_path}/{files['pefc-fa']} --controller pefc-fa " in reproduce_command(tmp_path, camp, 1, "pefc-fa")


def test_compare_writes_again_a_regressions_file_that_no_longer_matches_the_run(tmp_path):
    # a file of an earlier compare, made before a key existed, lacks it and would read as
    # today's default; written again, it carries the run's value (the stored base's)
    camp = _campaign(runs=2)
    # the base of a directory made before the key existed, as the store reads it (its value then)
    camp.base["controller"]["pefc_fa"]["fault_aware"]["fallback_aofc_lag_turn_max"] = 0.0

    def write():
        regs = [{"run": 1, "draw": 1, "class": "all", "lost": ["pefc-fa-soft", "pefc-fa"], "held": []}]
        write_regression_scenarios(tmp_path, camp, regs)
        return {k: tmp_path / v for k, v in regs[0]["scenarios"].items()}

    files = write()
    fresh = {k: f.read_text() for k, f in files.items()}
    for f in files.values():  # as if written before fallback_aofc_lag_turn_max existed
        lines = f.read_text().splitlines(keepends=True)
        kept = [line for line in lines if not line.startswith("fallback_aofc_lag_turn_max")]
        assert len(kept) < len(lines)
        f.write_text("".join(kept))
    stale = load_scenario(files["pefc-fa"]).controller.pefc_fa.fault_aware.fallback_aofc_lag_turn_max
    files = write()
    assert {k: f.read_text() for k, f in files.items()} == fresh
    for f in files.values():
        assert load_scenario(f).controller.pefc_fa.fault_aware.fallback_aofc_lag_turn_max == 0.0
    assert stale == pefc_fa_defaults().fault_aware.fallback_aofc_lag_turn_max == 0.3


@pytest.mark.parametrize(("soft", "field", "problem"), [
    ("controller.name", "controllers[1].set.controller.name", "own name and variant"),
    ("simulation.seed", "controllers[1].set.simulation.seed", "must be a key of [controller]"),
    ("thrusters.theta_max", "controllers[1].set.thrusters.theta_max", "same vehicle"),
    ("controller.pefc_fa.no_such_gain", "controllers[1].set.controller.pefc_fa.no_such_gain", ""),
])
def test_a_bad_key_of_a_controller_is_refused_before_any_run_naming_it(tmp_path, soft, field, problem):
    f = tmp_path / "c.toml"
    f.write_text(_text(soft=soft))
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["campaign", str(f), "--out", str(out), "--workers", "0", "--no-progress"])
    assert r.exit_code == 2, r.output
    assert field in r.output and problem in r.output, r.output
    assert "Traceback" not in r.output
    assert not list(out.glob("**/*.parquet"))
    with pytest.raises(ConfigError):
        _campaign(soft=soft)


def test_a_key_fixed_for_every_run_is_not_also_a_controllers_own():
    text = _text() + '"controller.pefc_fa" = {delta = [3000.0, 2500.0, 8000.0]}\n'
    with pytest.raises(ConfigError, match=r"controllers\[1\]\.set\.controller\.pefc_fa\.delta: is also set "
                                          r"by fixed\.controller\.pefc_fa\.delta"):
        validate_campaign(tomllib.loads(text))


def test_a_value_the_scenario_refuses_is_reported_as_that_controllers_key(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text(_text().replace("[500.0, 500.0, 2000.0]", "[-1.0, 500.0, 2000.0]"))
    r = CliRunner().invoke(app, ["campaign", str(f), "--out", str(tmp_path / "out"), "--workers", "0",
                                 "--no-progress"])
    assert r.exit_code == 2, r.output
    assert r.output.startswith(f"error: controllers[1].set.{SOFT}"), r.output


def test_resume_refuses_a_label_whose_keys_changed(tmp_path):
    f, out = tmp_path / "c.toml", tmp_path / "out"
    f.write_text(_text(runs=1))
    args = ["campaign", str(f), "--out", str(out), "--workers", "0", "--no-progress"]
    assert CliRunner().invoke(app, args).exit_code == 0
    f.write_text(_text(runs=1).replace("[500.0, 500.0, 2000.0]", "[600.0, 500.0, 2000.0]"))
    r = CliRunner().invoke(app, [*args, "--resume"])
    assert r.exit_code == 2 and "controllers[1]" in r.output and "another label" in r.output, r.output
    # the same keys resume (nothing left to run)
    f.write_text(_text(runs=1))
    r = CliRunner().invoke(app, [*args, "--resume"])
    assert r.exit_code == 0 and "0 runs computed, 2 already there" in r.output, r.output
    # dropped on one resume, the label cannot come back with other keys on the next
    f.write_text(_text(runs=1).replace(', {name = "pefc-fa", label = "pefc-fa-soft", set = {"'
                                       + SOFT + '" = [500.0, 500.0, 2000.0]}}', ""))
    assert CliRunner().invoke(app, [*args, "--resume"]).exit_code == 0
    f.write_text(_text(runs=1).replace("[500.0, 500.0, 2000.0]", "[600.0, 500.0, 2000.0]"))
    r = CliRunner().invoke(app, [*args, "--resume"])
    assert r.exit_code == 2 and "has rows in" in r.output and "another label" in r.output, r.output


def _directory_before(tmp_path, key):
    """A one-run pefc-fa campaign directory made as before the fault-aware ``key`` existed: its
    stored base lacks it (removed by hand). Returns (campaign file, directory, its text, the
    command's arguments, the stored base as made)."""
    f, out = tmp_path / "c.toml", tmp_path / "out"
    one = _text(runs=1).replace(', {name = "pefc-fa", label = "pefc-fa-soft", set = {"'
                                + SOFT + '" = [500.0, 500.0, 2000.0]}}', "")
    f.write_text(one)
    args = ["campaign", str(f), "--out", str(out), "--workers", "0", "--no-progress"]
    assert CliRunner().invoke(app, args).exit_code == 0
    stored = json.loads((out / "campaign.json").read_text())
    made = json.loads(json.dumps(stored))
    for c in ("pefc", "pefc_fa"):
        del stored["base"]["controller"][c]["fault_aware"][key]
    (out / "campaign.json").write_text(json.dumps(stored))
    return f, out, one, args, made["base"]


def test_a_variant_may_set_on_resume_a_key_added_to_the_scenario_after_the_campaign_began(tmp_path):
    # a directory made before a key existed: its stored base lacks it (here removed by hand)
    new = "fallback_aofc_yaw_first"
    f, out, one, args, _ = _directory_before(tmp_path, new)
    path = f"controller.pefc_fa.fault_aware.{new}"
    f.write_text(one.replace('controllers = ["pefc-fa"]', 'controllers = ["pefc-fa", {name = "pefc-fa", '
                             f'label = "yaw-first", set = {{"{path}" = [0.1, 0.3]}}}}]'))
    r = CliRunner().invoke(app, [*args, "--resume"])
    assert r.exit_code == 0 and "1 runs computed, 1 already there" in r.output, r.output
    assert "base scenario has changed" not in r.output  # a key at its default is no change
    base = json.loads((out / "campaign.json").read_text())["base"]["controller"]["pefc_fa"]
    assert base["fault_aware"][new] == [0.0, 0.0]  # the stored base, completed with the default


def test_a_directory_made_before_a_pefc_fa_key_existed_resumes_with_it_as_it_was_then(tmp_path):
    # the line of sight's turn limit was added off and then turned on in pefc-fa's defaults
    # (0.3 rad): a directory stored before it existed (the key removed by hand) made its rows
    # without a limit, so it resumes -- and its regressions are reproduced -- with the key at
    # 0, PEFC's own default, not at pefc-fa's of today; its identity is unchanged
    from marine_ftc.campaign import RunStore
    from marine_ftc.config.controllers import pefc_fa_defaults

    key = "fallback_aofc_lag_turn_max"
    assert pefc_fa_defaults().fault_aware.fallback_aofc_lag_turn_max > 0.0  # on today
    f, out, one, args, made = _directory_before(tmp_path, key)
    assert made["controller"]["pefc_fa"]["fault_aware"][key] > 0.0
    loaded = RunStore(out).load_campaign()
    assert loaded.base["controller"]["pefc_fa"]["fault_aware"][key] == 0.0
    other = "fallback_aofc_lag_lookahead"  # stored keys are kept as stored
    assert loaded.base["controller"]["pefc_fa"]["fault_aware"][other] == \
        made["controller"]["pefc_fa"]["fault_aware"][other]
    f.write_text(one.replace("runs = 1", "runs = 2"))
    r = CliRunner().invoke(app, [*args, "--resume"])
    assert r.exit_code == 0 and "1 runs computed, 1 already there" in r.output, r.output
    assert "base scenario has changed" in r.output and key in r.output  # today's default differs
    resumed = json.loads((out / "campaign.json").read_text())["base"]["controller"]
    assert resumed["pefc_fa"]["fault_aware"][key] == 0.0
    assert resumed["pefc"]["fault_aware"][key] == 0.0  # PEFC's section: its default, the same


def test_resume_says_which_keys_a_new_variant_takes_from_a_stored_base_that_differs_from_today(tmp_path):
    # a variant is the stored base with its own keys: on a directory made before the turn limit
    # existed (stored without it: 0, where pefc-fa's default is 0.3 today) a variant that sets
    # only the lookahead runs without a limit, and resume says so, naming the key and both
    # values; one that sets the limit too is not named
    key = "controller.pefc_fa.fault_aware.fallback_aofc_lag_turn_max"
    look = "controller.pefc_fa.fault_aware.fallback_aofc_lag_lookahead"
    f, _, one, args, _ = _directory_before(tmp_path, "fallback_aofc_lag_turn_max")
    f.write_text(one.replace('controllers = ["pefc-fa"]', 'controllers = ["pefc-fa", '
                             f'{{name = "pefc-fa", label = "lag2", set = {{"{look}" = 2.0}}}}, '
                             f'{{name = "pefc-fa", label = "lag2c", set = {{"{look}" = 2.0, "{key}" = 0.3}}}}]'))
    r = CliRunner().invoke(app, [*args, "--resume"])
    assert r.exit_code == 0 and "2 runs computed, 1 already there" in r.output, r.output
    text = " ".join(r.output.split())
    assert f"'lag2' is new here: its rows run the stored base's {key} = 0.0 (today 0.3)" in text, text
    assert "'lag2c' is new here" not in text
    assert "'pefc-fa' is new here" not in text  # its rows were made on the stored base


def test_the_ablation_example_turns_one_default_of_pefc_fa_each_on_random_faults_draws():
    from marine_ftc.campaign import EXAMPLES
    from marine_ftc.config.controllers import pefc_fa_defaults

    r = CliRunner().invoke(app, ["campaign", "example", "pefc-fa-ablation"])
    assert r.exit_code == 0 and r.output == EXAMPLES["pefc-fa-ablation"]
    abl = validate_campaign(tomllib.loads(EXAMPLES["pefc-fa-ablation"]))
    rf = validate_campaign(tomllib.loads(EXAMPLES["random-faults"]))
    assert abl.identity() == rf.identity()  # the same draws: a random-faults directory resumes with it
    variants = [c for c in abl.controllers if c.set]
    assert len(variants) >= 12 and {c.name for c in variants} == {"pefc-fa"}
    defaults = {"controller": {"pefc_fa": pefc_fa_defaults().model_dump(mode="json")}}
    for c in variants:
        assert len(c.set) == 1
        (path, value), = c.set.items()
        node = defaults
        for part in path.split("."):
            node = node[part]
        assert node != value, f"{c.key}: {path} is already {value} in pefc-fa's defaults"
