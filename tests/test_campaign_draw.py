"""``marine-ftc campaign draw FILE RUN``: the scenario of one run of a campaign, as drawn, without
running the campaign; ``marine-ftc run`` on it redoes that row."""

import pytest
from typer.testing import CliRunner

from marine_ftc.campaign import run_campaign
from marine_ftc.campaign.load import load_campaign
from marine_ftc.campaign.worker import warm_up_kernels
from marine_ftc.cli import app
from marine_ftc.scenario import load_scenario
from marine_ftc.simulate import simulate

CAMPAIGN = """
name = "draws"
base = "paper"
seed = 7
runs = 2
controllers = ["pefc", {name = "pefc-fa", label = "pefc-fa-soft", set = {SOFT}}]
survival_threshold = 0.5
[fixed]
"simulation.duration" = 30.0
"simulation.transient" = 10.0
[faults]
kinds = ["loss_of_effectiveness", "stuck"]
onset = [5.0, 20.0]
""".replace("{SOFT}", '{"controller.pefc_fa.delta" = [500.0, 500.0, 2000.0]}')


@pytest.fixture(scope="module", autouse=True)
def _kernels():
    warm_up_kernels()


def _file(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text(CAMPAIGN)
    return f


def test_a_drawn_scenario_redoes_its_campaign_row_bit_for_bit(tmp_path):
    f = _file(tmp_path)
    res = run_campaign(load_campaign(f), tmp_path / "out", workers=0, progress=False, report=False)
    rows = res.table.set_index(["run", "controller"])
    for run, label, name in ((1, "pefc-fa-soft", "pefc-fa"), (0, "pefc", "pefc")):
        out = tmp_path / f"run{run}.toml"
        r = CliRunner().invoke(app, ["campaign", "draw", str(f), str(run), "--controller", label,
                                     "--out", str(out)])
        assert r.exit_code == 0, r.output
        sc = load_scenario(out)
        assert sc.name == f"draws-run-{run:06d}"
        got = simulate(sc, controller=name, record_scenario=False).metrics
        for k in ("rms_position_error_steady", "thrust_applied_total", "update_frequency"):
            assert got[k] == rows.loc[(run, label), k]
    # the variant's keys are in its scenario, and only there
    soft = CliRunner().invoke(app, ["campaign", "draw", str(f), "1", "--controller", "pefc-fa-soft"]).output
    plain = CliRunner().invoke(app, ["campaign", "draw", str(f), "1"]).output  # the first: pefc
    assert "with the keys of controller 'pefc-fa-soft'" in soft and "with the keys" not in plain
    assert 'name = "pefc-fa"' in soft and 'name = "pefc"' in plain


@pytest.mark.parametrize(("args", "field"), [(["2"], "RUN"), (["7"], "RUN"),
                                             (["0", "--controller", "aofc"], "--controller")])
def test_a_run_or_controller_the_campaign_does_not_have_is_refused(tmp_path, args, field):
    r = CliRunner().invoke(app, ["campaign", "draw", str(_file(tmp_path)), *args])
    assert r.exit_code == 2, r.output
    assert f"error: {field}:" in r.output and "Traceback" not in r.output


def test_set_tries_a_change_on_the_draw_and_keeps_everything_else(tmp_path):
    f = _file(tmp_path)
    key = "controller.pefc_fa.fault_aware.fallback_aofc_escape"

    def draw(*extra):
        out = tmp_path / "d.toml"
        r = CliRunner().invoke(app, ["campaign", "draw", str(f), "1", "--controller", "pefc-fa-soft",
                                     "--out", str(out), *extra])
        assert r.exit_code == 0, r.output
        return load_scenario(out).model_dump(mode="json")

    plain = draw()
    changed = draw("--set", f"{key}=2.5", "--set", "controller.pefc_fa.fault_aware.fallback_aofc_lead = [0.3, 0.7]")
    assert changed["controller"]["pefc_fa"]["fault_aware"]["fallback_aofc_escape"] == 2.5
    assert changed["controller"]["pefc_fa"]["fault_aware"]["fallback_aofc_lead"] == [0.3, 0.7]
    assert changed["controller"]["pefc_fa"]["delta"] == [500.0, 500.0, 2000.0]  # the variant's own
    assert f"and {key} = 2.5" in changed["description"]
    for d in (plain, changed):
        d["controller"]["pefc_fa"]["fault_aware"].update(fallback_aofc_escape=0.0, fallback_aofc_lead=None)
        d.pop("description")
    assert changed == plain  # the same draw: faults, current, noise seed


@pytest.mark.parametrize(("item", "field"), [
    ("controller.pefc_fa.fault_aware.fallback_aofc_escape=0.5", "controller.pefc_fa.fault_aware.fallback_aofc_escape"),
    ("controller.pefc_fa.no_such_gain=1", "--set"),
    ("controller.pefc_fa.fault_aware.fallback_aofc_escape=abc", "--set"),
    ("no-value", "--set"),
])
def test_a_bad_set_is_refused_naming_it(tmp_path, item, field):
    r = CliRunner().invoke(app, ["campaign", "draw", str(_file(tmp_path)), "0", "--controller", "pefc-fa-soft",
                                 "--set", item])
    assert r.exit_code == 2, r.output
    assert f"error: {field}:" in r.output and "Traceback" not in r.output
