"""Campaigns: seeds, executors (process pool, Dask), interruption and resume, validation, report.

Short scenarios (10 s of the paper's trajectory) and the baseline controller keep this fast.
"""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from marine_ftc.campaign import (
    EXAMPLE,
    CampaignPlan,
    RunStore,
    check_controllers,
    comparable,
    load_campaign,
    make_chunks,
    run_campaign,
    validate_campaign,
    warm_up_kernels,
    wilson_interval,
)
from marine_ftc.cli import app
from marine_ftc.errors import ConfigError

CAMPAIGN = """
name = "test"
base = "paper"
seed = 7
runs = {runs}
controllers = ["baseline"]
survival_threshold = 0.5

[fixed]
"simulation.duration" = 10.0
"simulation.transient" = 2.0

[faults]
kinds = ["normal", "loss_of_effectiveness", "stuck", "interruption", "poor_contact"]
max_faulty = 2
onset = [0.0, 5.0]
zeta = [0.2, 0.9]
stuck_bias = [-80.0, 80.0]
poor_contact_hold = [0.01, 1.0]

[[draws]]
path = "disturbance.amplitude"
dist = "uniform"
low = 0.0
high = 60.0

[grid]
"controller.baseline.velocity_gain" = [[2.0, 2.0, 4.0], [3.0, 3.0, 5.0]]
"""


def write_campaign(tmp_path: Path, runs: int, name: str = "c.toml") -> Path:
    p = tmp_path / name
    p.write_text(CAMPAIGN.format(runs=runs))
    return p


def campaign(runs: int):
    return validate_campaign(tomllib.loads(CAMPAIGN.format(runs=runs)))


@pytest.fixture(scope="module", autouse=True)
def _kernels():
    # compile (or load) the kernels here first, so worker processes find them in numba's cache
    warm_up_kernels()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted table of a 12-draw campaign (24 runs), computed in this process."""
    out = tmp_path_factory.mktemp("ref")
    res = run_campaign(campaign(12), out, workers=0, progress=False, report=False)
    assert res.computed == 24 and res.errors == 0
    return comparable(res.table)


# ----------------------------------------------------------------------------- seeds


def test_parameters_depend_only_on_seed_and_index():
    a, b = CampaignPlan(campaign(12)), CampaignPlan(campaign(40))
    for run in range(24):
        pa, pb = a.parameters(run), b.parameters(run)
        assert json.dumps(pa, sort_keys=True, default=str) == json.dumps(
            pb, sort_keys=True, default=str
        )
    rows = [a.parameters(r)[2] for r in range(24)]
    # grid point g = run % 2 and draw m = run // 2: both grid points see the same draws
    assert rows[0]["disturbance.amplitude"] == rows[1]["disturbance.amplitude"]
    assert (
        rows[0]["controller.baseline.velocity_gain[0]"]
        != rows[1]["controller.baseline.velocity_gain[0]"]
    )
    amps = {r["disturbance.amplitude"] for r in rows}
    assert len(amps) == 12  # independent draws
    kinds = {r[f"fault.T{i}.kind"] for r in rows for i in range(1, 5)}
    assert {"normal", "stuck", "loss_of_effectiveness"} <= kinds
    for r in rows:
        assert sum(r[f"fault.T{i}.kind"] != "normal" for i in range(1, 5)) <= 2  # max_faulty
    sc = a.scenario(3, "baseline")
    assert sc.disturbance.amplitude == (rows[3]["disturbance.amplitude"],) * 3
    assert sc.controller.baseline.velocity_gain == (3.0, 3.0, 5.0)
    assert sc.simulation.duration == 10.0


def test_chunks_cover_every_pair_once():
    pairs = [(i, "c") for i in range(1000)]
    chunks = make_chunks(pairs, workers=2)
    assert [p for ch in chunks for p in ch] == pairs
    assert max(map(len, chunks)) <= 16 and len(chunks[-1]) == 1


def test_wilson_interval():
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0


# ----------------------------------------------------------------------------- executors


def test_one_and_two_workers_give_the_same_table(tmp_path, reference):
    one = run_campaign(campaign(12), tmp_path / "w1", workers=1, progress=False, report=False)
    two = run_campaign(campaign(12), tmp_path / "w2", workers=2, progress=False)
    pd.testing.assert_frame_equal(comparable(one.table), reference)
    pd.testing.assert_frame_equal(comparable(two.table), reference)
    assert len({(r, c) for r, c in zip(two.table.run, two.table.controller, strict=True)}) == 24
    # the report
    out = tmp_path / "w2"
    summary = json.loads((out / "summary.json").read_text())
    s = summary["controllers"]["baseline"]["survival"]
    assert s["runs"] == 24 and 0 <= s["ci95"][0] <= s["rate"] <= s["ci95"][1] <= 1
    assert summary["controllers"]["baseline"]["by_fault"]
    assert len(summary["controllers"]["baseline"]["by_grid_point"]) == 2
    for f in (
        "summary.md",
        "errors.png",
        "thrust.png",
        "survival_heatmap.png",
        "thrust_vs_error.png",
    ):
        assert (out / f).stat().st_size > 0
    r = CliRunner().invoke(app, ["campaign", "compare", str(out)])
    assert r.exit_code == 0, r.output
    assert "baseline" in r.output and "24/24 runs" in r.output


def test_dask_local_cluster_same_table_and_killed_worker_loses_nothing(tmp_path, reference):
    distributed = pytest.importorskip("distributed")
    import logging

    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        res = run_campaign(
            campaign(12), tmp_path / "dask", scheduler=client, progress=False, report=False
        )
        pd.testing.assert_frame_equal(comparable(res.table), reference)

        killed = []

        def kill_one_worker(done, total):
            if not killed and done < total:
                pids = client.run(os.getpid)
                pid = sorted(pids.values())[0]
                os.kill(pid, signal.SIGKILL)
                killed.append((pid, done, total))

        big = campaign(30)
        res = run_campaign(
            big,
            tmp_path / "dask-kill",
            scheduler=client,
            progress=False,
            report=False,
            on_chunk=kill_one_worker,
            max_chunk=4,
        )
        assert killed and killed[0][1] < killed[0][2]
    ref = run_campaign(big, tmp_path / "pool-big", workers=2, progress=False, report=False)
    pd.testing.assert_frame_equal(comparable(res.table), comparable(ref.table))
    assert len(res.table) == 60


def _default_signals() -> None:
    # a job started in the background by a non-interactive shell inherits SIGINT ignored, and
    # Python then keeps it ignored: the child gets Ctrl-C's default, whoever runs the tests
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _cli(*args, **kw):
    return subprocess.Popen(
        [sys.executable, "-c", "from marine_ftc.cli import main; main()", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_default_signals,
        **kw,
    )


def _wait_for_parts(out: Path, n: int, proc, timeout: float = 240.0) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        parts = list((out / "runs").glob("part-*.parquet")) if (out / "runs").is_dir() else []
        if len(parts) >= n:
            return len(parts)
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError("no results appeared")


def _live_group_members(pgid: int) -> list[int]:
    """Processes of group ``pgid`` that are not zombies (read from /proc)."""
    out = []
    for d in Path("/proc").glob("[0-9]*"):
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(d.name))
    return out


def _reap(proc, timeout: float = 15.0) -> None:
    """The campaign's worker processes exit by themselves once it is gone."""
    if not Path("/proc/self/stat").exists():
        return
    deadline = time.monotonic() + timeout
    while _live_group_members(proc.pid):
        if time.monotonic() > deadline:
            os.killpg(proc.pid, signal.SIGKILL)
            pytest.fail("worker processes outlived the campaign process")
        time.sleep(0.2)


def test_killed_campaign_resumes_without_loss_duplicates_or_recomputation(tmp_path):
    cfile, out = write_campaign(tmp_path, runs=100), tmp_path / "out"
    proc = _cli("campaign", str(cfile), "--out", str(out), "--workers", "2", "--no-progress")
    _wait_for_parts(out, 3, proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    _reap(proc)
    before = RunStore(out).read()
    assert 0 < len(before) < 200
    assert not before.duplicated(["run", "controller"]).any()

    r = CliRunner().invoke(
        app, ["campaign", str(cfile), "--out", str(out), "--workers", "2", "--no-progress"]
    )
    assert r.exit_code == 2 and "--resume" in r.output  # a directory in use needs --resume
    r = CliRunner().invoke(
        app,
        ["campaign", str(cfile), "--out", str(out), "--workers", "2", "--resume", "--no-progress"],
    )
    assert r.exit_code == 0, r.output
    assert f"{200 - len(before)} runs computed, {len(before)} already there" in r.output
    after = pd.read_parquet(out / "runs.parquet")
    assert len(after) == 200 and not after.duplicated(["run", "controller"]).any()
    assert not list((out / "runs").glob("*"))  # consolidated, no temporary file left
    # finished runs were not recomputed: their timings are those of the first process
    merged = before.merge(after, on=["run", "controller"], suffixes=("_a", "_b"))
    assert (merged["worker_time_s_a"] == merged["worker_time_s_b"]).all()
    ref = run_campaign(campaign(100), tmp_path / "ref", workers=2, progress=False, report=False)
    pd.testing.assert_frame_equal(comparable(after), comparable(ref.table))


def test_interrupt_keeps_finished_runs(tmp_path):
    # far more runs than can finish before the signal lands (200 pairs once took ~3 s, and the
    # campaign could end before the Ctrl-C did): the interrupt, not the end, must stop it
    cfile, out = write_campaign(tmp_path, runs=2000), tmp_path / "out"
    proc = _cli("campaign", str(cfile), "--out", str(out), "--workers", "2", "--no-progress")
    _wait_for_parts(out, 2, proc)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    _reap(proc)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    kept = pd.read_parquet(out / "runs.parquet")
    assert 0 < len(kept) < 4000 and not kept.duplicated(["run", "controller"]).any()
    r = CliRunner().invoke(app, ["campaign", "compare", str(out)])
    assert r.exit_code == 0 and "(incomplete)" in r.output and f"{len(kept)}/4000 runs" in r.output


def test_resume_refuses_a_different_campaign(tmp_path):
    cfile, out = write_campaign(tmp_path, runs=2), tmp_path / "out"
    assert (
        CliRunner()
        .invoke(app, ["campaign", str(cfile), "--out", str(out), "--workers", "0", "--no-progress"])
        .exit_code
        == 0
    )
    other = tmp_path / "other.toml"
    other.write_text(cfile.read_text().replace("seed = 7", "seed = 8"))
    r = CliRunner().invoke(
        app,
        ["campaign", str(other), "--out", str(out), "--resume", "--workers", "0", "--no-progress"],
    )
    assert r.exit_code == 2 and "seed" in r.output
    # more draws on resume extend the campaign, keeping the runs already made
    r = CliRunner().invoke(
        app,
        [
            "campaign",
            str(cfile),
            "--out",
            str(out),
            "--resume",
            "--runs",
            "3",
            "--workers",
            "0",
            "--no-progress",
        ],
    )
    assert r.exit_code == 0 and "2 runs computed, 4 already there" in r.output


# ----------------------------------------------------------------------------- validation

BAD = [
    ("seed = 7", "seed = -1", "seed"),
    ("runs = {runs}", "runs = 0", "runs"),
    ('base = "paper"', 'base = "no-such-scenario"', "base"),
    ("survival_threshold = 0.5", "survival_threshold = 0.5\nbogus = 1", "bogus"),
    ("zeta = [0.2, 0.9]", "zeta = [0.0, 0.9]", "faults.zeta"),
    ("onset = [0.0, 5.0]", "onset = [0.0, 50.0]", "faults.onset"),
    ("max_faulty = 2", "max_faulty = 9", "faults.max_faulty"),
    ('path = "disturbance.amplitude"', 'path = "disturbance.amplitud"', "draws[0].path"),
    ("high = 60.0", "", "draws[0].high"),
    ('"simulation.transient" = 2.0', '"simulation.transient" = 20.0', "simulation.transient"),
    (
        "[[2.0, 2.0, 4.0], [3.0, 3.0, 5.0]]",
        '[[2.0, 2.0, 4.0], "fast"]',
        "grid.controller.baseline.velocity_gain",
    ),
    ('controllers = ["baseline"]', 'controllers = ["baseline", "baseline"]', "controllers[1]"),
    ('controllers = ["baseline"]', 'controllers = ["no-such-controller"]', "controllers[0]"),
]


@pytest.mark.parametrize(("old", "new", "field"), BAD, ids=[b[2] + "-" + b[1][:12] for b in BAD])
def test_bad_campaign_files_are_refused_with_the_field_named(tmp_path, old, new, field):
    text = CAMPAIGN.replace(old, new).format(runs=2)
    assert text != CAMPAIGN.format(runs=2)
    p = tmp_path / "bad.toml"
    p.write_text(text)
    r = CliRunner().invoke(
        app, ["campaign", str(p), "--out", str(tmp_path / "o"), "--workers", "0"]
    )
    assert r.exit_code == 2, r.output
    first = next(ln for ln in r.output.splitlines() if ln.startswith("error: "))
    assert field in first, first
    assert "Traceback" not in r.output
    assert not (tmp_path / "o" / "runs").exists()


def test_unreadable_files_exit_2(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("seed = = 3")
    for args in (
        ["campaign", str(p)],
        ["campaign", str(tmp_path / "missing.toml")],
        ["campaign", "compare", str(tmp_path)],
    ):
        r = CliRunner().invoke(app, args)
        assert r.exit_code == 2 and r.output.startswith("error: "), r.output


def test_example_prints_and_validates(tmp_path):
    r = CliRunner().invoke(app, ["campaign", "example"])
    assert r.exit_code == 0 and r.output == EXAMPLE
    p = tmp_path / "example.toml"
    p.write_text(r.output)
    camp = load_campaign(p)
    assert [c.key for c in camp.controllers] == ["pefc", "pfc", "aofc"]
    assert camp.faults is not None and camp.draws and camp.base["name"] == "paper"
    try:
        check_controllers(camp)
    except ConfigError as exc:  # PEFC/PFC/AOFC not registered yet: named clearly
        assert exc.field.startswith("controllers[")
    # its draws make valid scenarios for a registered controller
    data = tomllib.loads(EXAMPLE)
    data["controllers"] = ["baseline"]
    plan = CampaignPlan(validate_campaign(data))
    for run in range(20):
        sc = plan.scenario(run, "baseline")
        assert 0.0 <= sc.disturbance.amplitude[0] <= 60.0
    assert load_campaign(p, runs=5).n_runs == 5


def test_inline_base_table_and_relative_path(tmp_path):
    from marine_ftc.scenario import builtin_scenario, to_toml

    (tmp_path / "sc.toml").write_text(to_toml(builtin_scenario("line")))
    sub = tmp_path / "sub"
    sub.mkdir()
    text = CAMPAIGN.replace('base = "paper"', 'base = "../sc.toml"').format(runs=2)
    (sub / "c.toml").write_text(text)
    assert load_campaign(sub / "c.toml").base["name"] == "line"
    data = tomllib.loads(CAMPAIGN.format(runs=2))
    data["base"] = {"name": "inline", "disturbance": {"enabled": False}}
    assert validate_campaign(data).base["name"] == "inline"
    data["base"]["simulation"] = {"dt": -1.0}
    with pytest.raises(ConfigError) as exc:
        validate_campaign(data)
    assert exc.value.field == "base.simulation.dt"


def test_run_errors_are_rows_not_crashes(tmp_path):
    data = tomllib.loads(CAMPAIGN.format(runs=3))
    # a normal draw of a damping coefficient that must be <= 0: some draws are invalid
    data["draws"].append({"path": "vehicle.X_u", "dist": "normal", "mean": -65.5, "std": 200.0})
    camp = validate_campaign(data)
    res = run_campaign(camp, tmp_path / "o", workers=0, progress=False)
    assert len(res.table) == 6
    assert "rms_position_error_steady" in res.table  # even if the first row of a chunk failed
    bad = res.table[res.table["error"] != ""]
    assert len(bad) == res.errors > 0
    assert bad["error"].str.contains("vehicle.X_u").all()
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["controllers"]["baseline"]["errors"] == res.errors
    assert np.isnan(bad["rms_position_error_steady"]).all()
    # chunks of 2 pairs = one draw: a chunk made only of failed runs still keeps its rows
    assert set(bad["run"]) in ({2, 3}, {4, 5}, {2, 3, 4, 5})


def test_example_file_is_package_data_that_parses_and_validates():
    from importlib import resources

    text = resources.files("marine_ftc.campaign").joinpath("example.toml").read_text("utf-8")
    assert text == EXAMPLE
    camp = validate_campaign(tomllib.loads(text))
    assert camp.name == "paper-monte-carlo" and camp.base["name"] == "paper"
    assert [c.key for c in camp.controllers] == ["pefc", "pfc", "aofc"]


def _checking_gains_of(monkeypatch, name: str, calls: list):
    """validate_scenario, plus a stand-in gain check that fails for controller ``name``."""
    import marine_ftc.campaign.plan as plan_mod

    real = plan_mod.validate_scenario

    def validate(data):
        ctrl = data["controller"]
        calls.append((ctrl["name"], ctrl["variant"]))
        if ctrl["name"] == name:
            raise ConfigError(f"controller.{name}.fault_rate", "has 3 entries for 4 thrusters")
        return real(data)

    monkeypatch.setattr(plan_mod, "validate_scenario", validate)


def test_every_controller_is_checked_against_the_base_before_any_run(tmp_path, monkeypatch):
    calls: list = []
    _checking_gains_of(monkeypatch, "pefc", calls)
    text = CAMPAIGN.replace(
        'controllers = ["baseline"]',
        'controllers = ["baseline", {{name = "pefc", variant = "printed", label = "printed"}}]',
    ).format(runs=2)
    with pytest.raises(ConfigError) as exc:
        validate_campaign(tomllib.loads(text))
    assert ("baseline", None) in calls and ("pefc", "printed") in calls
    assert exc.value.lines == (
        "controllers[1]: grid point 0 makes an invalid scenario: controller.pefc.fault_rate: "
        "has 3 entries for 4 thrusters (controller 'printed')",
    )
    # a key of the campaign that sets the field is named first
    fixed = text.replace("[fixed]\n", '[fixed]\n"controller.pefc.fault_rate" = [1.0, 2.0, 3.0]\n')
    with pytest.raises(ConfigError) as exc:
        validate_campaign(tomllib.loads(fixed))
    assert exc.value.field == "fixed.controller.pefc.fault_rate"
    assert "(controller 'printed')" in exc.value.lines[0]
    # the CLI exits 2 before any run
    p = tmp_path / "c.toml"
    p.write_text(text)
    r = CliRunner().invoke(app, ["campaign", str(p), "--out", str(tmp_path / "o"), "--workers", "0"])
    assert r.exit_code == 2, r.output
    assert r.output.startswith("error: controllers[1]: grid point 0 makes an invalid scenario")
    assert not (tmp_path / "o").exists()


def test_a_problem_of_every_controller_is_not_put_on_one(monkeypatch):
    text = CAMPAIGN.replace('controllers = ["baseline"]', 'controllers = ["baseline", "pefc"]')
    text = text.replace('"simulation.transient" = 2.0', '"simulation.transient" = 20.0')
    with pytest.raises(ConfigError) as exc:
        validate_campaign(tomllib.loads(text.format(runs=2)))
    assert exc.value.field == "fixed.simulation.transient"
    assert "grid point 0 makes an invalid scenario: simulation.transient:" in exc.value.lines[0]
    assert "(controller" not in exc.value.lines[0]


def test_a_wrong_gain_exits_2_before_any_run(tmp_path):
    text = CAMPAIGN.replace('controllers = ["baseline"]', 'controllers = ["pefc"]').format(runs=2)
    text = text.replace("[fixed]\n", '[fixed]\n"controller.pefc.fault_rate" = [10.0, 150.0, 20.0]\n')
    p = tmp_path / "c.toml"
    p.write_text(text)
    r = CliRunner().invoke(app, ["campaign", str(p), "--out", str(tmp_path / "o"), "--workers", "0"])
    assert r.exit_code == 2, r.output
    first = r.output.splitlines()[0]
    assert first.startswith("error: fixed.controller.pefc.fault_rate: grid point 0 makes an invalid")
    assert "(controller 'pefc')" in first
    assert not (tmp_path / "o" / "runs").exists()
    # the same gains do not concern a campaign that does not run PEFC
    validate_campaign(tomllib.loads(text.replace('controllers = ["pefc"]', 'controllers = ["baseline"]')))


def test_a_renamed_gain_key_in_a_campaign_path_still_works_with_a_warning():
    """controller.pefc.gamma (the paper's symbol, reused three times) is now fault_rate."""
    from marine_ftc.config.controllers import current_path

    with pytest.warns(FutureWarning, match="'gamma' is now 'fault_rate'"):
        assert current_path("controller.pefc.gamma") == "controller.pefc.fault_rate"
    with pytest.warns(FutureWarning, match="'zeta' is now 'h_rate'"):
        assert current_path("controller.pefc_fa.observer.zeta") == "controller.pefc_fa.observer.h_rate"
    with pytest.warns(FutureWarning):
        assert current_path("controller.pefc.psi[2]") == "controller.pefc.fault_leakage[2]"
    assert current_path("controller.aofc.adaptation_rate") == "controller.aofc.adaptation_rate"
    assert current_path("vehicle.initial_state.psi") == "vehicle.initial_state.psi"


def test_validate_campaigns_names_the_part_a_problem_comes_from():
    from marine_ftc.campaign import EXAMPLES, validate_campaigns

    good = tomllib.loads(EXAMPLES["paper-monte-carlo"])
    bad = copy.deepcopy(good)
    bad["runs"] = 0
    camps = validate_campaigns({"a": good, "b": good})
    assert list(camps) == ["a", "b"] and camps["a"].identity() == camps["b"].identity()
    with pytest.raises(ConfigError) as exc:
        validate_campaigns({"a": good, "b": bad})
    assert exc.value.lines and all(ln.startswith("b: ") for ln in exc.value.lines), exc.value.lines
    assert good == tomllib.loads(EXAMPLES["paper-monte-carlo"])  # each left as given
