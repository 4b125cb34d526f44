"""Controllers compared run by run: survival per feasibility class, paired medians against a
reference controller, and the regressions (see ``docs/campaigns.md``).

- **Per class**: survival (with its 95 % Wilson interval) of every controller over the runs of
  each feasibility class (the ``feasibility`` column, :mod:`marine_ftc.campaign.feasibility`;
  a campaign without it has the one class ``all``).
- **Paired**: for every other controller, the median over runs of ``value / reference value``
  for applied and command thrust, steady RMS position and heading error and update frequency.
  A pair is the same run index (the same draws); it counts when both runs were built and stayed
  bounded and both values are finite with a positive reference value.
- **Regressions**: runs that one controller loses while another holds (survival as in the
  report: no error, bounded, ``rms_position_error_steady < survival_threshold``), each with the
  scenario of the run written out (``DIR/regressions/run-NNNNNN.toml``) and the
  ``marine-ftc run`` command that reproduces the losing controller's row.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from marine_ftc.campaign.feasibility import CLASSES, DEFINITION
from marine_ftc.campaign.paths import set_path
from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.campaign.recheck import HEADING_OFFSET, POSITION_OFFSET
from marine_ftc.campaign.report import (
    _md_table,
    _survival,
    compare_table,
    summarize,
    summary_markdown,
    survived,
)
from marine_ftc.campaign.spec import Campaign
from marine_ftc.errors import ConfigError
from marine_ftc.formatting import fmt_number
from marine_ftc.scenario import Scenario, to_toml, validate_scenario

#: (metric, short name) of the paired ratios
PAIRED = (
    ("thrust_applied_total", "thrust applied"),
    ("thrust_command_total", "thrust command"),
    ("rms_position_error_steady", "RMS pos. err."),
    ("rms_heading_error_steady", "RMS heading err."),
    ("update_frequency", "update freq."),
)
#: the class of every run of a campaign without a ``feasibility`` column
ALL = "all"
#: a run is lost far when its steady RMS position error is at least this many survival
#: thresholds (5 m at 0.5 m), or it did not stay bounded
FAR = 10.0


def run_classes(df: pd.DataFrame) -> pd.Series:
    """The feasibility class of every row (``all`` when the campaign has no classes)."""
    if "feasibility" in df:
        return df["feasibility"].fillna("invalid").astype(str)
    return pd.Series(ALL, index=df.index)


def _class_order(classes) -> list[str]:
    present = list(dict.fromkeys(classes))
    return [c for c in (*CLASSES, ALL) if c in present] + [c for c in present if c not in CLASSES
                                                           and c != ALL]


def _bounded(df: pd.DataFrame) -> pd.Series:
    err = df["error"] if "error" in df else pd.Series("", index=df.index)
    div = df["diverged"].astype(bool) if "diverged" in df else pd.Series(False, index=df.index)
    return (err == "") & ~div


def _named(option: str, name: str, present: list[str]) -> None:
    if name not in present:
        raise ConfigError(
            option,
            f"'{name}' is not a controller of this campaign (its controllers: "
            f"{', '.join(present) or 'none yet'})",
        )


def loss_figures(ok: pd.Series, bounded: pd.Series, rms: pd.Series | None,
                 threshold: float) -> dict:
    """How far the lost runs went (``ok`` False): ``lost_far``, the runs lost by at least
    :data:`FAR` thresholds or not bounded, and ``lost_median``, the median steady RMS position
    error ``rms`` of the lost runs that stayed bounded (None without one)."""
    ok, bounded = ok.astype(bool).to_numpy(), bounded.astype(bool).to_numpy()
    lost = ~ok
    err = (rms.astype(float).to_numpy()[lost & bounded] if rms is not None
           else np.empty(0))
    err = err[~np.isnan(err)]
    return {"lost_far": int((lost & ~bounded).sum() + (err >= FAR * threshold).sum()),
            "lost_median": float(np.median(err)) if len(err) else None}


#: confidence of the interval given with each paired median
MEDIAN_CONFIDENCE = 0.95


def median_with_interval(r: np.ndarray) -> dict:
    """``pairs``, ``median_ratio`` and ``ci95`` of the ratios ``r``: the distribution-free
    95 % interval of the median from the order statistics (the binomial quantile test,
    :func:`scipy.stats.quantile_test`), no resampling, so the same table gives the same interval.
    ``ci95`` is None when too few pairs bound it on both sides (fewer than 6)."""
    from scipy.stats import quantile_test

    r = np.asarray(r, float)
    out = {"pairs": int(r.size), "median_ratio": float(np.median(r)) if r.size else None,
           "ci95": None}
    if r.size:
        ci = quantile_test(r, p=0.5).confidence_interval(MEDIAN_CONFIDENCE)
        if np.isfinite(ci.low) and np.isfinite(ci.high):
            out["ci95"] = [float(ci.low), float(ci.high)]
    return out


def _losses(g: pd.DataFrame, threshold: float) -> dict:
    return loss_figures(g["_ok"], g["_bounded"], g.get("rms_position_error_steady"), threshold)


def compare_runs(df: pd.DataFrame, camp: Campaign, reference: str | None = None,
                 against: str | None = None) -> dict:
    """The ``reference``, ``classes``, ``paired`` and ``regressions`` entries of the summary,
    and with ``against`` the ``against`` entry (:func:`against_counts`)."""
    df = df.reset_index(drop=True)
    order = [c.key for c in camp.controllers]
    seen = list(df["controller"].unique()) if len(df) else []
    present = [k for k in order if k in seen] + [k for k in seen if k not in order]
    if reference is None:
        reference = present[0] if present else order[0]
    else:
        _named("--reference", reference, present)
    if against is not None:
        _named("--against", against, present)
    d = df.assign(_ok=survived(df, camp.survival_threshold).to_numpy(),
                  _bounded=_bounded(df).to_numpy(), _cls=run_classes(df).to_numpy())
    out: dict = {"reference": reference, "classes": {}, "paired": {}, "regressions": []}
    by_ctrl = {k: d[d["controller"] == k].set_index("run") for k in present}
    ref = by_ctrl.get(reference)
    for c in _class_order(d["_cls"]):
        out["classes"][c] = {
            k: {**_survival(g["_ok"]), **_losses(g, camp.survival_threshold)} for k in present
            if len(g := by_ctrl[k][by_ctrl[k]["_cls"] == c])
        }
        entry = {}
        for k in present:
            if k == reference or ref is None:
                continue
            dk = by_ctrl[k]
            runs = dk.index[dk["_bounded"] & (dk["_cls"] == c)]
            runs = runs.intersection(ref.index[ref["_bounded"]])
            metrics = {}
            for name, _ in PAIRED:
                if name not in dk or name not in ref:
                    continue
                a = dk.loc[runs, name].astype(float).to_numpy()
                b = ref.loc[runs, name].astype(float).to_numpy()
                good = np.isfinite(a) & np.isfinite(b) & (b > 0)
                metrics[name] = median_with_interval(a[good] / b[good])
            entry[k] = metrics
        if entry:
            out["paired"][c] = entry
    if len(d):
        first = d.groupby("run").first()
        table = d.pivot_table(index="run", columns="controller", values="_ok", aggfunc="first")
        for run, row in table.iterrows():
            row = row.dropna().astype(bool)
            lost = [k for k in present if k in row.index and not row[k]]
            held = [k for k in present if k in row.index and row[k]]
            if lost and held:
                out["regressions"].append({
                    "run": int(run),
                    "draw": int(first.loc[run, "draw"]) if "draw" in first else int(run),
                    "class": str(first.loc[run, "_cls"]),
                    "lost": lost,
                    "held": held,
                })
    if against is not None:
        out["against"] = against_counts(out["regressions"], against, present,
                                        _class_order(d["_cls"]))
    return out


def against_counts(regressions: list[dict], against: str, controllers: list[str],
                   classes: list[str] = ()) -> dict:
    """Per controller, the runs it loses while ``against`` holds them (``lost``) and the runs it
    holds while ``against`` loses them (``held``), over all classes (``all``) and per class: the
    columns of an ablation read against the full controller. From the regressions, so a run
    counts where both were built (a run one of them has no row for is in neither list)."""
    classes = _class_order([*classes, *(r["class"] for r in regressions)])
    out: dict = {"controller": against, "classes": {}}
    for c in [ALL, *[c for c in classes if c != ALL]]:
        regs = [r for r in regressions if c == ALL or r["class"] == c]
        out["classes"][c] = {
            k: {"lost": [r["run"] for r in regs if k in r["lost"] and against in r["held"]],
                "held": [r["run"] for r in regs if k in r["held"] and against in r["lost"]]}
            for k in controllers if k != against
        }
    return out


def summarize_compared(df: pd.DataFrame, camp: Campaign, complete: bool = True,
                       reference: str | None = None, against: str | None = None) -> dict:
    """The report's summary (:func:`~marine_ftc.campaign.report.summarize`) plus the
    comparison: ``reference``, ``classes``, ``paired``, ``regressions`` (and ``against``)."""
    summary = summarize(df, camp, complete=complete)
    keys = [c.key for c in camp.controllers]
    sel = df[df["controller"].isin(keys) & (df["run"] < camp.n_runs)] if len(df) else df
    summary["feasibility_definition"] = DEFINITION if "feasibility" in df else (
        "no feasibility column: one class, all")
    summary.update(compare_runs(sel, camp, reference, against))
    return summary


def compare_pooled(parts: list[dict], reference: str | None = None,
                   against: str | None = None) -> dict:
    """Several campaigns compared as one: ``parts`` are ``{"name", "df", "campaign",
    "summary"}`` (``summary`` that campaign's own :func:`summarize_compared`, whose regressions
    carry their ``reproduce`` commands). Survival per class and the paired medians (with their
    intervals) are over the runs of all of them, a pair being the same run of the same campaign;
    the regressions name their campaign; ``campaigns`` has each one's own figures. The
    campaigns must share the survival threshold (the pooled survival would mean nothing
    otherwise) and each must have ``reference``."""
    if not parts:
        raise ConfigError("DIRECTORY", "no campaign to compare")
    names = [p["name"] for p in parts]
    if len(set(names)) != len(names):
        raise ConfigError("DIRECTORY", f"a campaign is named twice ({', '.join(names)})")
    threshold = parts[0]["campaign"].survival_threshold
    for p in parts[1:]:
        if p["campaign"].survival_threshold != threshold:
            raise ConfigError(
                "DIRECTORY",
                f"{p['name']}: survival_threshold {p['campaign'].survival_threshold:g} m, but "
                f"{parts[0]['name']} has {threshold:g} m; pooled survival needs one threshold")
    frames, where, offset = [], {}, 0
    for p in parts:
        df = p["df"]
        n = max(p["campaign"].n_runs, int(df["run"].max()) + 1 if len(df) else 0)
        frames.append(df.assign(run=df["run"] + offset))
        where.update({offset + r: (p["name"], r) for r in range(n)})
        offset += n
    pooled = compare_runs(pd.concat(frames, ignore_index=True), parts[0]["campaign"],
                          reference, against)
    own = {(p["name"], r["run"]): r for p in parts for r in p["summary"].get("regressions", [])}
    regressions = []
    for reg in pooled["regressions"]:
        name, run = where[reg["run"]]
        regressions.append({**own.get((name, run), {}), **reg, "campaign": name, "run": run})
    if against is not None:
        for per in pooled["against"]["classes"].values():
            for v in per.values():
                v["lost"] = [":".join(map(str, where[r])) for r in v["lost"]]
                v["held"] = [":".join(map(str, where[r])) for r in v["held"]]
    campaigns = [{"name": p["name"], "seed": p["campaign"].seed, "runs": p["campaign"].n_runs,
                  "rows": len(p["df"]),
                  "regressions": len(p["summary"].get("regressions", [])),
                  "paired": p["summary"].get("paired", {})} for p in parts]
    return {**pooled, "regressions": regressions, "campaigns": campaigns,
            "feasibility_definition": parts[0]["summary"].get("feasibility_definition"),
            "survival_threshold": threshold}


def regressions_of(df: pd.DataFrame, camp: Campaign) -> list[dict]:
    """The regressions of a run table (run, draw, class, lost, held); no file written."""
    return compare_runs(df, camp)["regressions"]


def _safe(controller: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in controller)


def scenario_file(run: int, camp: Campaign | None = None, controller: str | None = None) -> str:
    """Where a run's scenario is written, relative to the campaign directory: one file per run,
    shared by every controller without keys of its own; a controller with ``set`` keys gets its
    own file (``run-NNNNNN-<label>.toml``), which carries them."""
    if camp is not None and controller is not None and camp.controller(controller).set:
        return f"regressions/run-{run:06d}-{_safe(controller)}.toml"
    return f"regressions/run-{run:06d}.toml"


def run_command(scenario: str | Path, camp: Campaign, controller: str) -> str:
    """``marine-ftc run SCENARIO`` with the controller (and variant) of label ``controller``."""
    spec = camp.controller(controller)
    cmd = f"marine-ftc run {scenario} --controller {spec.name}"
    return cmd + (f" --variant {spec.variant}" if spec.variant else "")


def reproduce_command(out: str | Path, camp: Campaign, run: int, controller: str) -> str:
    """The ``marine-ftc run`` command that redoes the row of (run, controller)."""
    cmd = run_command(Path(out) / scenario_file(run, camp, controller), camp, controller)
    return cmd + f" --out out/{camp.name}-run-{run:06d}-{_safe(controller)}"


def run_scenario(camp: Campaign, run: int, controller: str, plan: CampaignPlan | None = None,
                 keys: dict | None = None) -> Scenario:
    """The scenario of run ``run`` of ``camp`` for ``controller`` (a label: its ``set`` keys
    included), named and described after the campaign: what ``marine-ftc run`` needs to redo
    that row exactly. ``keys`` (dotted path -> value) are set on top, to try a change on that
    draw (a :class:`ConfigError` names a bad one)."""
    data, _ = (plan or CampaignPlan(camp)).scenario_dict(run, controller)
    for path, value in (keys or {}).items():
        try:
            set_path(data, path, value)
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError("--set", f"{path}: {exc.args[0] if exc.args else exc}") from None
    sc = validate_scenario(data)
    own = f" with the keys of controller '{controller}'" if camp.controller(controller).set else ""
    if keys:
        own += (" and" if own else " with") + " " + ", ".join(f"{k} = {v!r}" for k, v in keys.items())
    return sc.model_copy(update={"name": f"{camp.name}-run-{run:06d}",
                                 "description": f"run {run} of campaign '{camp.name}'{own}"})


def write_regression_scenarios(out: str | Path, camp: Campaign, regressions: list[dict]) -> None:
    """Write the scenario of every regression's run for its losing controllers (one file per
    run, set for the first of them; one of its own for each with ``set`` keys) and add
    ``scenario`` (the first losing controller's file), ``scenarios`` (controller -> file) and
    ``reproduce`` (one command per losing controller) to each entry. A file already there is
    written again if it differs from the run's scenario as the campaign is read now."""
    out = Path(out)
    if not regressions:
        return
    plan = CampaignPlan(camp)
    (out / "regressions").mkdir(parents=True, exist_ok=True)
    written: set[str] = set()
    for reg in regressions:
        run, lost = reg["run"], reg["lost"]
        files = {k: scenario_file(run, camp, k) for k in lost}
        for k, name in files.items():
            path = out / name
            if name in written:  # the shared file, already written for an earlier controller
                continue
            text = to_toml(run_scenario(camp, run, k, plan))
            # written again when it differs: a file of an earlier compare may lack a key added
            # since, which would then read as today's default, not as the run was made
            if not path.exists() or path.read_text() != text:
                path.write_text(text)
            written.add(name)
        reg["scenario"] = files[lost[0]]
        reg["scenarios"] = files
        reg["reproduce"] = {k: reproduce_command(out, camp, run, k) for k in lost}


def _rate(s: dict | None) -> str:
    if not s or s["rate"] is None:
        return "-"
    lo, hi = s["ci95"]
    return f"{100 * s['rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] ({s['survived']}/{s['runs']})"


def class_rows(summary: dict) -> list[list[str]]:
    return [
        [c, k, _rate(s), str(s["lost_far"]) if "lost_far" in s else "-",
         fmt_number(s.get("lost_median"))]
        for c, per in summary.get("classes", {}).items()
        for k, s in per.items()
    ]


#: what the two columns of the lost runs say (summary.md, and the table's caption)
LOSSES_NOTE = (f"How far the lost runs went: lost far counts those lost by at least {FAR:g} survival "
               "thresholds or not bounded; the median is over the lost runs that stayed bounded.")
CLASS_HEADER = ["class", "controller", "survival [95% CI] (survived/runs)",
                f"lost far (>= {FAR:g}x threshold)", "lost: median RMS pos. (m)"]
PAIRED_HEADER = ["class", "controller", "pairs", *[short for _, short in PAIRED]]
#: what the brackets of a paired median say
INTERVAL_NOTE = ("In brackets, the 95 % interval of the median (distribution-free, from the order "
                 "statistics: scipy.stats.quantile_test); none below 6 pairs.")


def median_cell(m: dict | None, interval: bool = True) -> str:
    """``0.855 [0.817, 0.869]``: a paired median with its 95 % interval (when it has one)."""
    if not m or m.get("median_ratio") is None:
        return "-"
    cell = fmt_number(m["median_ratio"])
    ci = m.get("ci95")
    return cell + (f" [{fmt_number(ci[0])}, {fmt_number(ci[1])}]" if interval and ci else "")


def paired_rows(summary: dict, interval: bool = True) -> list[list[str]]:
    rows = []
    for c, per in summary.get("paired", {}).items():
        for k, metrics in per.items():
            pairs = max((m["pairs"] for m in metrics.values()), default=0)
            rows.append([c, k, str(pairs)] + [
                median_cell(metrics.get(name), interval) for name, _ in PAIRED
            ])
    return rows


CAMPAIGN_HEADER = ["campaign", "seed", "runs", "regressions", *PAIRED_HEADER]


def campaign_rows(summary: dict) -> list[list[str]]:
    """The per-campaign rows of a pooled comparison: each campaign's paired medians."""
    rows = []
    for camp in summary.get("campaigns", []):
        head = [camp["name"], str(camp["seed"]), str(camp["runs"]), str(camp["regressions"])]
        rows += [head + row for row in paired_rows(camp, interval=False)] or [
            head + ["-"] * len(PAIRED_HEADER)]
    return rows


REGRESSION_HEADER = ["run", "class", "lost", "held", "reproduce"]
#: the extra column when the regressions were re-checked (``campaign compare --recheck N``)
RECHECK_HEADER = "re-check: copies held"


def recheck_cell(reg: dict) -> str:
    """``pefc 0/8, aofc 8/8: robust`` (or ``marginal``) for a re-checked regression."""
    counts, k = reg["recheck"], reg["recheck_copies"]
    held = ", ".join(f"{c} {n}/{k}" for c, n in counts.items())
    return f"{held}: {'robust' if reg['robust'] else 'marginal'}"


def regression_header(summary: dict) -> list[str]:
    regs = summary.get("regressions", [])
    rechecked = any("recheck" in r for r in regs)
    pooled = ["campaign"] if "campaigns" in summary else []
    return [*pooled, *REGRESSION_HEADER[:4], *([RECHECK_HEADER] if rechecked else []),
            REGRESSION_HEADER[4]]


def regression_rows(summary: dict, limit: int | None = None) -> list[list[str]]:
    regs = summary.get("regressions", [])
    rechecked = any("recheck" in r for r in regs)
    rows = []
    for reg in regs[:limit]:
        cmds = reg.get("reproduce") or {}
        cmd = "; ".join(f"`{c}`" for c in cmds.values()) or reg.get("scenario", "")
        extra = [recheck_cell(reg) if "recheck" in reg else "-"] if rechecked else []
        pooled = [str(reg.get("campaign", ""))] if "campaigns" in summary else []
        rows.append([*pooled, str(reg["run"]), reg["class"], ", ".join(reg["lost"]),
                     ", ".join(reg["held"]), *extra, cmd])
    return rows


def against_header(summary: dict) -> list[str]:
    c = summary["against"]["controller"]
    return ["class", "controller", f"lost, {c} holds", f"held, {c} loses", "runs lost / held"]


def against_rows(summary: dict, limit: int = 12) -> list[list[str]]:
    """One row per class (``all`` first) and controller: the two counts and the first runs."""
    def runs(r: list[int]) -> str:
        return (", ".join(map(str, r[:limit])) + (", ..." if len(r) > limit else "")) or "-"
    return [[c, k, str(len(v["lost"])), str(len(v["held"])), f"{runs(v['lost'])} / {runs(v['held'])}"]
            for c, per in summary["against"]["classes"].items() for k, v in per.items()]


def compare_markdown(summary: dict, limit: int = 100) -> list[str]:
    """The per-class, paired and regression sections of summary.md."""
    if "classes" not in summary:
        return []
    lines = ["## Survival by feasibility class", ""]
    if summary.get("feasibility_definition"):
        lines += [summary["feasibility_definition"] + ".", ""]
    lines += [LOSSES_NOTE, "", *_md_table(CLASS_HEADER, class_rows(summary)), ""]
    ref = summary.get("reference")
    same = "the same run of the same campaign" if "campaigns" in summary else "same run index"
    lines += [f"## Paired against `{ref}`", "",
              f"Median over runs of (controller / {ref}), {same}; pairs where both runs are "
              f"bounded. {INTERVAL_NOTE}", ""]
    rows = paired_rows(summary)
    lines += [*_md_table(PAIRED_HEADER, rows), ""] if rows else ["No other controller.", ""]
    if "campaigns" in summary:
        lines += ["## Per campaign", "",
                  "Each campaign's own paired medians and its count of regressions.", "",
                  *_md_table(CAMPAIGN_HEADER, campaign_rows(summary)), ""]
    if "against" in summary:
        c = summary["against"]["controller"]
        lines += [f"## Against `{c}`", "",
                  f"Per controller, the runs it loses that `{c}` holds and the runs it holds "
                  f"that `{c}` loses (`compare --against {c}`).", "",
                  *_md_table(against_header(summary), against_rows(summary)), ""]
    regs = summary.get("regressions", [])
    lines += ["## Regressions", "",
              f"Runs one controller loses while another holds: {len(regs)}."
              + (f" The first {limit} (all in summary.json):" if len(regs) > limit else ""), ""]
    if any("recheck" in r for r in regs):
        k = regs[0]["recheck_copies"]
        robust = sum(bool(r.get("robust")) for r in regs)
        lines += [f"Re-checked with {k} copies of each run, the initial pose moved by "
                  f"{POSITION_OFFSET * 1e3:g} mm and {HEADING_OFFSET * 1e3:g} mrad: {robust} of "
                  f"{len(regs)} robust (every copy the same way), the rest marginal.", ""]
    if regs:
        lines += [*_md_table(regression_header(summary), regression_rows(summary, limit)), ""]
    return lines


def pooled_markdown(summary: dict) -> str:
    """The Markdown of a pooled comparison (:func:`compare_pooled`)."""
    camps = summary.get("campaigns", [])
    runs = sum(c["runs"] for c in camps)
    lines = ["# Campaigns compared", "",
             f"{len(camps)} campaigns, {runs} runs each controller: "
             + ", ".join(f"{c['name']} (seed {c['seed']})" for c in camps) + ".", "",
             f"Survival threshold {summary['survival_threshold']:g} m (steady RMS position "
             "error).", "", *compare_markdown(summary)]
    return "\n".join(lines).rstrip("\n") + "\n"


def compared_markdown(summary: dict) -> str:
    """summary.md: the report's Markdown followed by the comparison sections."""
    return summary_markdown(summary).rstrip("\n") + "\n\n" + "\n".join(compare_markdown(summary))


def comparison_tables(summary: dict, limit: int = 30) -> list:
    """Rich tables for ``campaign compare``: per controller, per class, paired, regressions."""
    from rich.table import Table

    pooled = "campaigns" in summary
    tables = [] if pooled else [compare_table(summary)]
    if "classes" not in summary:
        return tables
    caption = ". ".join(x for x in (summary.get("feasibility_definition"), LOSSES_NOTE) if x)
    t = Table(title="survival by feasibility class", caption=caption)
    for j, h in enumerate(CLASS_HEADER):
        t.add_column(h, justify="left" if j < 2 else "right")
    for row in class_rows(summary):
        t.add_row(*row)
    tables.append(t)
    rows = paired_rows(summary)
    if rows:
        ref = summary["reference"]
        t = Table(title=f"paired against {ref}: median of (controller / {ref}) over runs both "
                  "keep bounded" + (", all campaigns" if pooled else ""), caption=INTERVAL_NOTE)
        for j, h in enumerate(PAIRED_HEADER):
            t.add_column(h, justify="left" if j < 2 else "right")
        for row in rows:
            t.add_row(*row)
        tables.append(t)
    if pooled:
        t = Table(title="per campaign: its own paired medians and regressions")
        for j, h in enumerate(CAMPAIGN_HEADER):
            t.add_column(h, justify="left" if j in (0, 4, 5) else "right")
        for row in campaign_rows(summary):
            t.add_row(*row)
        tables.append(t)
    if "against" in summary:
        c = summary["against"]["controller"]
        t = Table(title=f"against {c}: runs each controller loses that {c} holds, and holds "
                  f"that {c} loses")
        for j, h in enumerate(against_header(summary)):
            t.add_column(h, justify="right" if j in (2, 3) else "left", overflow="fold")
        for row in against_rows(summary):
            t.add_row(*row)
        tables.append(t)
    regs = summary.get("regressions", [])
    t = Table(title=f"regressions: {len(regs)} runs one controller loses while another holds"
              + (f" (first {limit}; all in summary.json)" if len(regs) > limit else ""))
    for h in regression_header(summary):
        t.add_column(h, overflow="fold")
    for row in regression_rows(summary, limit):
        t.add_row(*[c.replace("`", "") for c in row])
    tables.append(t)
    return tables
