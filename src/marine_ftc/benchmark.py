"""``marine-ftc benchmark``: a fixed, versioned suite that scores fault-tolerant controllers.

The suite (version :data:`SUITE_VERSION`, defined here and only here; ``docs/benchmark.md``):

- ``paper``: the paper's Section 5 scenario, one run (its own seed);
- ``paper-slow-contact``: the same with the poor contact redrawn every 1 s, one run;
- ``random-faults``: the built-in random-fault campaign (``marine-ftc campaign example
  random-faults``) with ``draws`` draws (default :data:`DEFAULT_DRAWS`).

Every part is a campaign in ``DIR/<part>`` run by the campaign machinery (so the suite
resumes like a campaign: a rerun computes only what is missing), always with the reference
controllers :data:`REFERENCE_CONTROLLERS` beside the ones named.  Beside the runs, the strict
and consistent thrust lower bounds (:func:`marine_ftc.lower_bound.lower_bound`) of every
scenario and of every random draw (about 0.2 s each, controller independent: computed once per
draw, stored in ``DIR/<part>/bounds.parquet``).  The result is ``DIR/scorecard.json`` and
``DIR/scorecard.md`` (:func:`scorecard`), every number a function of the run rows and the bounds.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from marine_ftc._version import __version__
from marine_ftc.campaign import (
    EXAMPLES,
    CampaignPlan,
    run_campaign,
    survived,
    validate_campaigns,
    wilson_interval,
    write_report,
)
from marine_ftc.campaign.compare import FAR, loss_figures, run_classes
from marine_ftc.campaign.feasibility import DEFINITION as FEASIBILITY_DEFINITION
from marine_ftc.campaign.store import _atomic_parquet, _atomic_text
from marine_ftc.controllers import controller_names
from marine_ftc.errors import ConfigError
from marine_ftc.formatting import fmt_number
from marine_ftc.lower_bound import lower_bound
from marine_ftc.report.html import Figure, Section, write_html
from marine_ftc.scenario import builtin_scenario

#: the suite's version: bump it with any change of what follows (parts, draws, thresholds)
SUITE_VERSION = "9"  # 2: pefc-fa's defaults of issue 10; 3: its yaw delta and direction-keeping saturation;
# 4: its fallback on the identified capability, on AOFC's law with the yaw-rate escape; 5: its
# 1.2 s reference preview and AOFC's own gains in that fallback; 6: the fallback's end level 0.4 and
# the latch's 2 s excitation window; 7: the AOFC fallback on the preview again
# (fallback_aofc_without_preview = false); 8: the lag's line of sight over 3 m, its turn limited
# to 0.3 rad (fallback_aofc_lag_lookahead, fallback_aofc_lag_turn_max); 9: the probing re-test
# of a latched thruster (retest_probe = 30 N). SUITE_IDENTITIES does
# not see a changed default of a key in campaign.spec._LATER_SCENARIO_PATHS (such keys are
# dropped at their defaults), so a flipped default is a bump by hand
#: controllers every scorecard carries, beside the ones named
REFERENCE_CONTROLLERS = ("pefc", "aofc")
DEFAULT_DRAWS = 50
SURVIVAL_THRESHOLD = 0.5  # m, as the example campaigns
#: the single-scenario parts (built-in scenarios, their own seed)
SCENARIOS = ("paper", "paper-slow-contact")
RANDOM_FAULTS = "random-faults"
PARTS = (*SCENARIOS, RANDOM_FAULTS)
#: the identity (:meth:`Campaign.identity`) of every part of this suite version; a test holds
#: them, so a change of a built-in scenario or of the random-fault example bumps the version
SUITE_IDENTITIES = {
    "paper": "5b93516dc133650e",
    "paper-slow-contact": "f4e845effce56378",
    RANDOM_FAULTS: "8832861876904b1b",
}
#: the metrics the card reports (median over bounded runs for the random faults)
CARD_METRICS = (
    "rms_position_error_steady",
    "rms_heading_error_steady",
    "thrust_applied_total",
    "thrust_command_total",
    "update_frequency",
    "wall_time_s",
)


def controller_spec(text: str) -> dict:
    """``name`` or ``name:variant`` (a registered name) -> a campaign controller entry.

    Anything else is passed on as a name, for the registry to accept or refuse."""
    name, sep, variant = text.partition(":")
    if sep and name in controller_names() and variant:
        return {"name": name, "variant": variant, "label": text}
    return {"name": text, "label": text}


def suite_controllers(named: list[str]) -> list[dict]:
    """The reference controllers first, then the named ones (each once)."""
    keys = list(dict.fromkeys([*REFERENCE_CONTROLLERS, *named]))
    return [controller_spec(k) for k in keys]


def suite_campaigns(controllers: list[str], draws: int = DEFAULT_DRAWS,
                    duration: float | None = None) -> dict[str, dict]:
    """The campaign dict of every part.  ``duration`` (s) shortens every run (tests only: the
    card then says it is not the suite's)."""
    ctrls = suite_controllers(controllers)
    parts: dict[str, dict] = {}
    for name in SCENARIOS:
        parts[name] = {
            "name": f"benchmark-{name}",
            "description": f"marine-ftc benchmark suite {SUITE_VERSION}: the built-in '{name}'",
            "base": name,
            "seed": 0,
            "runs": 1,
            "controllers": ctrls,
            "survival_threshold": SURVIVAL_THRESHOLD,
            "vary_noise_seed": False,
            "feasibility_class": True,
        }
    rf = tomllib.loads(EXAMPLES[RANDOM_FAULTS])
    rf.update(name=f"benchmark-{RANDOM_FAULTS}", runs=draws, controllers=ctrls,
              survival_threshold=SURVIVAL_THRESHOLD)
    rf["description"] = f"marine-ftc benchmark suite {SUITE_VERSION}: " + rf["description"]
    parts[RANDOM_FAULTS] = rf
    if duration is not None:
        for name, data in parts.items():
            data["fixed"] = {**data.get("fixed", {}), "simulation.duration": duration,
                             "simulation.transient": min(10.0, duration / 4)}
            if name == RANDOM_FAULTS:
                data["faults"] = {**data["faults"], "onset": [0.0, 0.75 * duration]}
            else:  # a fault past the end would be refused: keep every fault of the built-in
                last = max((f.start for f in builtin_scenario(name).faults), default=0.0)
                data["fixed"]["simulation.duration"] = max(duration, last + 1.0)
    return parts


@dataclass
class BenchmarkOutcome:
    out: Path
    scorecard: dict
    computed: dict = field(default_factory=dict)  # part -> pairs computed by this call
    skipped: dict = field(default_factory=dict)  # part -> pairs already there
    bounds_computed: int = 0
    interrupted: bool = False
    notes: list = field(default_factory=list)


def _check_manifest(out: Path, manifest: dict) -> None:
    path = out / "benchmark.json"
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ConfigError("--out", f"cannot read {path}: {exc}") from None
        for key in ("suite_version", "duration_override"):
            if old.get(key) != manifest[key]:
                raise ConfigError(
                    "--out",
                    f"{out} holds a benchmark of another suite ({key} = {old.get(key)!r}, "
                    f"not {manifest[key]!r}); choose another directory",
                )
    out.mkdir(parents=True, exist_ok=True)
    _atomic_text(json.dumps(manifest, indent=1), path)


def _bound_row(sc) -> dict:
    try:
        lb = lower_bound(sc)
    except Exception as exc:  # a bound that cannot be computed is a gap, not a crash
        nan = float("nan")
        return dict(strict_applied=nan, strict_command=nan, consistent_applied=nan,
                    consistent_command=nan, infeasible_s=nan, bound_error=f"{type(exc).__name__}: {exc}")
    return dict(strict_applied=lb.strict_applied, strict_command=lb.strict_command,
                consistent_applied=lb.consistent_applied,
                consistent_command=lb.consistent_command,
                infeasible_s=float(lb.infeasible_duration), bound_error="")


def compute_bounds(part_dir: Path, plan: CampaignPlan, advance: Callable[[int], None],
                   save_every: int = 10) -> tuple[pd.DataFrame, int]:
    """The lower bounds of every run of a part (``bounds.parquet``), computing only the
    missing ones (saved every ``save_every``, so an interruption loses little)."""
    path = part_dir / "bounds.parquet"
    have = pd.read_parquet(path) if path.exists() else pd.DataFrame(columns=["run"])
    done = set(have["run"].astype(int))
    rows, new = have.to_dict("records"), 0
    ctrl = plan.campaign.controllers[0].key
    for run in range(plan.n_runs):
        if run in done:
            continue
        rows.append({"run": run, **_bound_row(plan.scenario(run, ctrl))})
        new += 1
        advance(1)
        if new % save_every == 0:
            _atomic_parquet(pd.DataFrame(rows), path)
    if new or not path.exists():
        _atomic_parquet(pd.DataFrame(rows), path)
    df = pd.DataFrame(rows).sort_values("run").reset_index(drop=True)
    return df[df["run"] < plan.n_runs], new


def run_benchmark(controllers: list[str], out: str | Path = "out/benchmark", *,
                  draws: int = DEFAULT_DRAWS, workers: int | None = None,
                  progress: bool = True, duration: float | None = None) -> BenchmarkOutcome:
    """Run (or resume) the suite in ``out`` and write ``scorecard.json`` and ``scorecard.md``.

    ``workers`` as for campaigns (default all cores, 0 this process).  ``duration`` shortens
    every run (tests only)."""
    if draws < 1:
        raise ConfigError("--draws", f"must be >= 1, got {draws}")
    if workers is not None and workers < 0:
        raise ConfigError("--workers", "must be >= 0")
    out = Path(out)
    t0 = time.perf_counter()
    camps = validate_campaigns(suite_campaigns(controllers, draws, duration))
    manifest = {"suite_version": SUITE_VERSION, "duration_override": duration,
                "marine_ftc_version": __version__, "draws": draws,
                "controllers": [c.key for c in camps[RANDOM_FAULTS].controllers]}
    _check_manifest(out, manifest)
    plans = {part: CampaignPlan(c) for part, c in camps.items()}
    total = sum(p.n_runs * (len(c.controllers) + 1) for p, c in
                ((plans[k], camps[k]) for k in PARTS))
    outcome = BenchmarkOutcome(out=out, scorecard={})
    bar = _SuiteBar(total, enabled=progress)
    tables, bounds = {}, {}
    with bar:
        offset = 0
        for part in PARTS:
            camp, plan = camps[part], plans[part]
            n_pairs = plan.n_runs * len(camp.controllers)
            bar.describe(f"{part}: runs")
            res = run_campaign(camp, out / part, workers=workers, resume=True, progress=False,
                               report=False,
                               on_chunk=lambda done, _t, o=offset: bar.set(o + done))
            outcome.computed[part], outcome.skipped[part] = res.computed, res.skipped
            outcome.notes += [f"{part}: {n}" for n in res.notes]
            if res.interrupted:
                outcome.interrupted = True
                return outcome
            bar.set(offset + n_pairs)
            offset += n_pairs
            tables[part] = res.table
            write_report(out / part, res.table, camp, complete=True,
                         plots=part == RANDOM_FAULTS)
            bar.describe(f"{part}: lower bounds")
            bounds[part], n_new = compute_bounds(out / part, plan, bar.advance)
            outcome.bounds_computed += n_new
            offset += plan.n_runs
            bar.set(offset)
    card = scorecard(tables, bounds, camps, manifest)
    card["elapsed_s"] = time.perf_counter() - t0
    (out / "scorecard.json").write_text(json.dumps(card, indent=2, allow_nan=False,
                                                   default=_json_default))
    (out / "scorecard.md").write_text(scorecard_markdown(card))
    write_scorecard_html(out / "report.html", card)
    outcome.scorecard = card
    return outcome


# ----------------------------------------------------------------------------- the card

def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o))


def _num(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _survival(ok: pd.Series) -> dict:
    n, k = int(ok.size), int(ok.sum())
    lo, hi = wilson_interval(k, n)
    return {"runs": n, "survived": k, "rate": k / n if n else None,
            "ci95": [_num(lo), _num(hi)]}


def _bounded(d: pd.DataFrame) -> pd.Series:
    return (d["error"] == "") & ~d["diverged"].astype(bool)


def _median(x: pd.Series):
    x = x.astype(float)
    x = x[np.isfinite(x)]
    return _num(x.median()) if len(x) else None


def part_entry(d: pd.DataFrame, b: pd.DataFrame, threshold: float) -> dict:
    """One controller's figures on one part: ``d`` its rows, ``b`` the part's bounds."""
    d = d.sort_values("run").reset_index(drop=True)
    ok = survived(d, threshold)
    cls = run_classes(d)
    ok_b = _bounded(d)
    rms = d.get("rms_position_error_steady")
    e: dict = {
        "runs": len(d),
        "survival": _survival(ok),
        "survival_by_class": {c: _survival(ok[cls == c]) for c in sorted(set(cls))},
        "losses": loss_figures(ok, ok_b, rms, threshold),
        "losses_by_class": {c: loss_figures(ok[cls == c], ok_b[cls == c],
                                            None if rms is None else rms[cls == c], threshold)
                            for c in sorted(set(cls))},
        "diverged": int(d["diverged"].astype(bool).sum()),
        "errors": int((d["error"] != "").sum()),
        "bounded": int(ok_b.sum()),
    }
    bd = d[ok_b]
    for m in CARD_METRICS:
        e[f"median_{m}"] = _median(bd[m]) if m in bd else None
    e["wall_time_s_total"] = float(d["wall_time_s"].fillna(0.0).sum()) if "wall_time_s" in d else None
    merged = bd.merge(b[["run", "strict_applied"]], on="run", how="inner")
    good = merged["strict_applied"].astype(float) > 0
    ratio = merged.loc[good, "thrust_applied_total"].astype(float) / merged.loc[good, "strict_applied"]
    e["median_applied_over_strict_bound"] = _median(ratio)
    e["bound_pairs"] = int(np.isfinite(ratio).sum())
    return e


def scorecard(tables: dict, bounds: dict, camps: dict, manifest: dict) -> dict:
    """The scorecard (``scorecard.json``) from the parts' run tables and bounds."""
    keys = [c.key for c in camps[RANDOM_FAULTS].controllers]
    card: dict = {
        "suite_version": SUITE_VERSION,
        "marine_ftc_version": __version__,
        "duration_override": manifest["duration_override"],
        "draws": manifest["draws"],
        "survival_threshold_m": SURVIVAL_THRESHOLD,
        "survival_definition": "no error, not diverged, and rms_position_error_steady < "
                               "survival_threshold",
        "feasibility_definition": FEASIBILITY_DEFINITION,
        "reference_controllers": list(REFERENCE_CONTROLLERS),
        "controllers_named": keys,
        "command": "marine-ftc benchmark " + " ".join(
            k for k in keys if k not in REFERENCE_CONTROLLERS)
            + f" --draws {manifest['draws']}",
        "parts": {},
        "controllers": {},
    }
    for part in PARTS:
        camp, df, b = camps[part], tables[part], bounds[part]
        plan_seed = {"campaign_seed": camp.seed, "identity": camp.identity()}
        if camp.vary_noise_seed:
            seeds = (df.drop_duplicates("run").sort_values("run")
                     .set_index("run")["simulation.seed"].astype(int))
            plan_seed["draw_streams"] = f"numpy.random.SeedSequence([{camp.seed}, m]) for draw m"
            plan_seed["simulation_seed"] = {str(r): int(s) for r, s in seeds.items()}
        else:
            plan_seed["simulation_seed"] = {"0": int(camp.base["simulation"]["seed"])}
        classes = run_classes(df.drop_duplicates("run"))
        card["parts"][part] = {
            "directory": part,
            "runs": camp.n_runs,
            "duration_s": float(camp.fixed.get("simulation.duration",
                                               camp.base["simulation"]["duration"])),
            "seeds": plan_seed,
            "classes": {c: int((classes == c).sum()) for c in sorted(set(classes))},
            "lower_bound": {
                "strict_applied_median": _median(b["strict_applied"]),
                "strict_command_median": _median(b["strict_command"]),
                "consistent_applied_median": _median(b["consistent_applied"]),
                "per_run": {str(int(r["run"])): {k: _num(r[k]) for k in (
                    "strict_applied", "strict_command", "consistent_applied",
                    "consistent_command", "infeasible_s")} for _, r in b.iterrows()},
            },
        }
    for key in keys:
        entry = {}
        for part in PARTS:
            df = tables[part]
            entry[part] = part_entry(df[df["controller"] == key], bounds[part],
                                     camps[part].survival_threshold)
        entry["wall_time_s_total"] = sum(entry[p]["wall_time_s_total"] or 0.0 for p in PARTS)
        card["controllers"][key] = entry
    body = json.dumps({k: v for k, v in card.items()}, sort_keys=True, default=_json_default)
    card["digest"] = hashlib.sha256(body.encode()).hexdigest()[:16]
    return card


def _pct(s: dict) -> str:
    if not s or s["rate"] is None:
        return "-"
    lo, hi = s["ci95"]
    return f"{100 * s['rate']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}] ({s['survived']}/{s['runs']})"


def _ok(s: dict) -> str:
    return "-" if not s or s["runs"] == 0 else ("yes" if s["survived"] == s["runs"] else "no")


def _far(s: dict | None) -> str:
    return "-" if not s else f"{s['lost_far']} / {fmt_number(s['lost_median'])}"


def _table(header, rows) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return out + ["| " + " | ".join(r) + " |" for r in rows]


def scorecard_markdown(card: dict) -> str:
    ctrls = card["controllers"]
    rf = RANDOM_FAULTS
    lines = [f"# marine-ftc benchmark scorecard (suite {card['suite_version']})", ""]
    if card["duration_override"] is not None:
        lines += [f"**Not the suite**: every run shortened to {card['duration_override']:g} s "
                  "(a test override); do not compare with other cards.", ""]
    lines += [
        f"marine-ftc {card['marine_ftc_version']}; parts `paper`, `paper-slow-contact` (one "
        f"run each) and `random-faults` ({card['draws']} draws); reference controllers "
        f"{', '.join(card['reference_controllers'])}. Reproduce: `{card['command']}`.",
        "",
        f"Survival: {card['survival_definition']} ({card['survival_threshold_m']:g} m); "
        f"interval: 95 % Wilson. Classes: {card['feasibility_definition']}. Medians over "
        "bounded runs.",
        "",
        "## Survival",
        "",
    ]
    classes = sorted({c for e in ctrls.values() for c in e[rf]["survival_by_class"]})
    header = ["controller", "paper", "paper-slow-contact",
              *[f"random {c} [95% CI]" for c in classes], "random all [95% CI]"]
    rows = []
    for k, e in ctrls.items():
        rows.append([k, _ok(e["paper"]["survival"]), _ok(e["paper-slow-contact"]["survival"]),
                     *[_pct(e[rf]["survival_by_class"].get(c)) for c in classes],
                     _pct(e[rf]["survival"])])
    lines += [*_table(header, rows), ""]
    lines += ["## How far the lost random-fault runs went", "",
              f"Lost far: lost by at least {FAR:g} survival thresholds "
              f"({FAR * card['survival_threshold_m']:g} m) or not bounded. Median: the steady "
              "RMS position error of the lost runs that stayed bounded (m). Two controllers "
              "that survive the same draws can differ in how far the vehicles they lose go.", ""]
    header = ["controller", *[f"{c}: lost far / median (m)" for c in classes],
              "all: lost far / median (m)"]
    rows = [[k, *[_far(e[rf]["losses_by_class"].get(c)) for c in classes], _far(e[rf]["losses"])]
            for k, e in ctrls.items()]
    lines += [*_table(header, rows), ""]
    lines += ["## Thrust against the strict lower bound", "",
              "Applied thrust (N s) / `lower_bound(scenario).strict_applied` (the least thrust "
              "that tracks the reference exactly, knowing faults and current); for the random "
              "faults the median over bounded runs of the per-draw ratio.", ""]
    header = ["controller", "paper", "paper-slow-contact", "random (median, runs)",
              "random thrust applied (median, N s)", "random thrust command (median, N s)"]
    rows = [[k, fmt_number(e["paper"]["median_applied_over_strict_bound"]),
             fmt_number(e["paper-slow-contact"]["median_applied_over_strict_bound"]),
             f"{fmt_number(e[rf]['median_applied_over_strict_bound'])} ({e[rf]['bound_pairs']})",
             fmt_number(e[rf]["median_thrust_applied_total"]),
             fmt_number(e[rf]["median_thrust_command_total"])] for k, e in ctrls.items()]
    lines += [*_table(header, rows), ""]
    lines += ["## Tracking (steady-state RMS)", ""]
    header = ["controller", "paper pos. (m)", "paper heading (rad)", "slow-contact pos. (m)",
              "slow-contact heading (rad)", "random pos. (median, m)",
              "random heading (median, rad)"]
    rows = [[k, *[fmt_number(e[p][f"median_{m}"]) for p in PARTS for m in (
        "rms_position_error_steady", "rms_heading_error_steady")]] for k, e in ctrls.items()]
    lines += [*_table(header, rows), ""]
    lines += ["## Updates and time", "",
              "Update frequency: share of control samples at which the command changes. Wall "
              "time: the simulation loops, summed over the part's runs.", ""]
    header = ["controller", "paper upd.", "slow-contact upd.", "random upd. (median)",
              "wall paper (s)", "wall slow-contact (s)", "wall random (s)", "wall total (s)"]
    rows = [[k, *[fmt_number(e[p]["median_update_frequency"]) for p in PARTS],
             *[f"{e[p]['wall_time_s_total']:.2f}" for p in PARTS],
             f"{e['wall_time_s_total']:.2f}"] for k, e in ctrls.items()]
    lines += [*_table(header, rows), ""]
    lines += ["## Parts, bounds and seeds", ""]
    header = ["part", "runs", "duration (s)", "classes", "strict bound applied (N s, median)",
              "consistent bound applied (N s, median)", "seeds"]
    rows = []
    for p, info in card["parts"].items():
        s = info["seeds"]
        seeds = (f"campaign seed {s['campaign_seed']}, draw m: SeedSequence([{s['campaign_seed']}, m])"
                 if "draw_streams" in s else f"simulation.seed {s['simulation_seed']['0']}")
        rows.append([p, str(info["runs"]), f"{info['duration_s']:g}",
                     ", ".join(f"{c} {n}" for c, n in info["classes"].items()),
                     fmt_number(info["lower_bound"]["strict_applied_median"]),
                     fmt_number(info["lower_bound"]["consistent_applied_median"]), seeds])
    lines += [*_table(header, rows), ""]
    lines += [f"Every run's noise seed and bound: `scorecard.json`; rows: `<part>/runs.parquet`; "
              f"regressions against {card['reference_controllers'][0]}: "
              f"`{rf}/summary.md`. Card digest {card['digest']}.", ""]
    return "\n".join(lines)


class _SuiteBar:
    """One rich progress bar over the whole suite (runs and bounds), on stderr."""

    def __init__(self, total: int, enabled: bool = True):
        self.progress = None
        if enabled:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.progress = Progress(TextColumn("[bold]benchmark[/] {task.description}"),
                                     BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                                     TimeRemainingColumn(), console=Console(stderr=True))
            self.task = self.progress.add_task("", total=total)

    def __enter__(self):
        if self.progress:
            self.progress.start()
        return self

    def __exit__(self, *exc):
        if self.progress:
            self.progress.stop()
        return False

    def describe(self, text: str) -> None:
        if self.progress:
            self.progress.update(self.task, description=text)

    def set(self, completed: int) -> None:
        if self.progress:
            self.progress.update(self.task, completed=completed)

    def advance(self, n: int) -> None:
        if self.progress:
            self.progress.advance(self.task, n)


# ----------------------------------------------------------------------------- report.html

def survival_figure(card: dict) -> bytes:
    """PNG: survival of each controller per random-fault class, with its 95 % interval."""
    import io

    from matplotlib.figure import Figure as MplFigure

    keys = list(card["controllers"])
    classes = sorted({c for k in keys for c in card["controllers"][k][RANDOM_FAULTS]["survival_by_class"]})
    fig = MplFigure(figsize=(7.0, 3.2), dpi=90)
    ax = fig.add_subplot()
    width = 0.8 / max(len(keys), 1)
    for j, key in enumerate(keys):
        by = card["controllers"][key][RANDOM_FAULTS]["survival_by_class"]
        xs, ys, lo, hi = [], [], [], []
        for i, c in enumerate(classes):
            s = by.get(c)
            if not s or not s["runs"]:
                continue
            xs.append(i + (j - (len(keys) - 1) / 2) * width)
            ys.append(100 * s["rate"])
            # a Wilson bound can sit a rounding error inside the rate (100 % of n: 0.99999...)
            lo.append(100 * max(0.0, s["rate"] - s["ci95"][0]))
            hi.append(100 * max(0.0, s["ci95"][1] - s["rate"]))
        ax.bar(xs, ys, width=width, yerr=[lo, hi], capsize=3, label=key)
    ax.set_xticks(range(len(classes)), classes)
    ax.set_ylabel("survival (%)")
    ax.set_ylim(0, 105)
    ax.set_title(f"random faults: survival per class ({card['draws']} draws, 95 % intervals)")
    ax.legend(fontsize=8, loc="lower left")
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.12, top=0.88)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def write_scorecard_html(path: Path, card: dict) -> None:
    """``report.html``: the scorecard's sections as one self-contained page, with the survival
    figure; every number is the card's (``scorecard.json``)."""
    text = scorecard_markdown(card)
    intro, *chunks = text.split("\n## ")
    sections = [Section(chunk.split("\n", 1)[0].strip(), [chunk.split("\n", 1)[1] if "\n" in chunk else ""])
                for chunk in chunks]
    sections.insert(0, Section("Survival per class", [Figure(survival_figure(card),
                                                             caption="from scorecard.json")]))
    title = intro.splitlines()[0].lstrip("# ").strip() or "marine-ftc benchmark"
    write_html(path, title, sections, intro="\n".join(intro.splitlines()[1:]).strip())
