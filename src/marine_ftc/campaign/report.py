"""Campaign report: per-controller survival with a 95 % Wilson interval, distributions of
thrust, updates and errors, survival by fault kind x severity and by grid point; as
``summary.json`` content, Markdown and a rich table.  The plots are :mod:`marine_ftc.campaign.plots`.

A run *survives* when it was built and ran (no ``error``), stayed bounded (not ``diverged``)
and its ``rms_position_error_steady`` is below the campaign's ``survival_threshold``.
Distributions are over the bounded runs (a diverged run's integrals cover a shorter time).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd

from marine_ftc.campaign.plan import SEVERITY_BINS
from marine_ftc.campaign.spec import Campaign
from marine_ftc.formatting import fmt_number

Z95 = 1.959963984540054
#: metrics whose distributions are reported (those present in the table)
DISTRIBUTIONS = (
    ("rms_position_error_steady", "m"),
    ("max_position_error_steady", "m"),
    ("rms_heading_error_steady", "rad"),
    ("thrust_applied_total", "N s"),
    ("thrust_command_total", "N s"),
    ("update_frequency", "1"),
    ("saturated_share_steady", "1"),
)
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (95 % by default)."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    denom = 1 + z * z / n
    center = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, center - half), min(1.0, center + half))


def survived(df: pd.DataFrame, threshold: float) -> pd.Series:
    err = df["error"] if "error" in df else pd.Series("", index=df.index)
    div = df["diverged"].astype(bool) if "diverged" in df else pd.Series(False, index=df.index)
    rms = df["rms_position_error_steady"] if "rms_position_error_steady" in df else np.nan
    ok = (err == "") & ~div & (pd.Series(rms, index=df.index).astype(float) < threshold)
    return ok.fillna(False).astype(bool)


def _stats(x: pd.Series) -> dict:
    x = x.astype(float).dropna()
    out = {"n": int(x.size)}
    if x.size == 0:
        return out | {
            "mean": None,
            "std": None,
            "min": None,
            "max": None,
            **{f"q{round(q * 100):02d}": None for q in QUANTILES},
        }
    out.update(
        mean=float(x.mean()),
        std=float(x.std(ddof=1)) if x.size > 1 else 0.0,
        min=float(x.min()),
        max=float(x.max()),
    )
    for q in QUANTILES:
        out[f"q{round(q * 100):02d}"] = float(x.quantile(q))
    return out


def _survival(ok: pd.Series) -> dict:
    n, k = int(ok.size), int(ok.sum())
    lo, hi = wilson_interval(k, n)
    return {
        "runs": n,
        "survived": k,
        "rate": k / n if n else None,
        "ci95": [None if math.isnan(lo) else lo, None if math.isnan(hi) else hi],
    }


def fault_columns(df: pd.DataFrame) -> list[str]:
    """Thruster labels with drawn faults: ['T1', 'T2', ...]."""
    return [c.split(".")[1] for c in df.columns if c.startswith("fault.") and c.endswith(".kind")]


def _kind_severity_long(df: pd.DataFrame, ok: pd.Series) -> pd.DataFrame:
    """One row per (run, faulty thruster): kind, severity bin, survived."""
    frames = []
    for t in fault_columns(df):
        kind = df[f"fault.{t}.kind"]
        mask = kind.notna() & (kind != "normal")
        if not mask.any():
            continue
        frames.append(
            pd.DataFrame(
                {
                    "controller": df.loc[mask, "controller"],
                    "kind": kind[mask],
                    "severity": df.loc[mask, f"fault.{t}.severity"].astype(float),
                    "ok": ok[mask],
                }
            )
        )
    if not frames:
        return pd.DataFrame(columns=["controller", "kind", "severity", "ok", "bin"])
    long = pd.concat(frames, ignore_index=True)
    edges = np.asarray(SEVERITY_BINS)
    long["bin"] = np.clip(
        np.searchsorted(edges, long["severity"], side="right") - 1, 0, len(edges) - 2
    )
    return long


def _bin_label(b: int) -> str:
    return f"{SEVERITY_BINS[b]:.1f}-{SEVERITY_BINS[b + 1]:.1f}"


def summarize(df: pd.DataFrame, camp: Campaign, complete: bool = True) -> dict:
    """The ``summary.json`` content."""
    thr = camp.survival_threshold
    order = [c.key for c in camp.controllers]
    order += [c for c in df["controller"].unique() if c not in order] if len(df) else []
    df = df[df["controller"].isin(order) & (df["run"] < camp.n_runs)]
    ok = survived(df, thr)
    summary = {
        "campaign": camp.name,
        "description": camp.description,
        "complete": complete,
        "survival_threshold_m": thr,
        "survival_definition": "no error, not diverged, and "
        "rms_position_error_steady < survival_threshold",
        "runs_per_controller": camp.n_runs,
        "controllers": {},
    }
    long = _kind_severity_long(df, ok)
    grid_points = list(itertools.product(*camp.grid.values())) if camp.grid else []
    for key in order:
        sel = df["controller"] == key
        if not sel.any():
            continue
        d = df[sel]
        bounded = d[(d["error"] == "") & ~d["diverged"].astype(bool)] if "error" in d else d
        entry = {
            "survival": _survival(ok[sel]),
            "diverged": int(d["diverged"].astype(bool).sum()),
            "errors": int((d["error"] != "").sum()) if "error" in d else 0,
            "distributions": {},
        }
        for name, unit in DISTRIBUTIONS:
            if name in d:
                entry["distributions"][name] = {"unit": unit, **_stats(bounded[name])}
        if "worker_time_s" in d:
            entry["mean_run_time_s"] = float(d["worker_time_s"].mean())
        ks = long[long["controller"] == key]
        entry["by_fault"] = {
            kind: {_bin_label(int(b)): _survival(g["ok"]) for b, g in gk.groupby("bin")}
            for kind, gk in ks.groupby("kind")
        }
        if camp.grid:
            entry["by_grid_point"] = []
            for g, dg in d.groupby("grid_point"):
                point = grid_points[int(g)] if int(g) < len(grid_points) else ()
                gp = dict(zip(camp.grid, point, strict=False))
                rms = (
                    dg["rms_position_error_steady"]
                    if "rms_position_error_steady" in dg
                    else pd.Series([])
                )
                entry["by_grid_point"].append(
                    {
                        "grid_point": int(g),
                        "values": gp,
                        "survival": _survival(ok[dg.index]),
                        "median_rms_position_error_steady": _json_value(rms.median()),
                    }
                )
        summary["controllers"][key] = entry
    return summary


def _json_value(v):
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _pct(s: dict) -> str:
    if s["rate"] is None:
        return "-"
    lo, hi = s["ci95"]
    return f"{100 * s['rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"


def controller_rows(summary: dict) -> list[list[str]]:
    """Per-controller table rows (shared by summary.md and ``campaign compare``)."""
    rows = []
    for key, e in summary["controllers"].items():
        dist = e["distributions"]

        def med(name, dist=dist):
            return fmt_number(dist.get(name, {}).get("q50"))

        s = e["survival"]
        rows.append(
            [
                key,
                str(s["runs"]),
                str(s["survived"]),
                _pct(s),
                str(e["diverged"]),
                str(e["errors"]),
                med("rms_position_error_steady"),
                med("rms_heading_error_steady"),
                med("thrust_applied_total"),
                med("thrust_command_total"),
                med("update_frequency"),
            ]
        )
    return rows


CONTROLLER_HEADER = [
    "controller",
    "runs",
    "survived",
    "survival [95% CI]",
    "diverged",
    "errors",
    "RMS pos. err. (m)",
    "RMS heading err. (rad)",
    "thrust applied (N s)",
    "thrust command (N s)",
    "update freq.",
]


def _md_table(header, rows) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def summary_markdown(summary: dict) -> str:
    lines = [f"# Campaign `{summary['campaign']}`", ""]
    if summary["description"]:
        lines += [summary["description"], ""]
    if not summary["complete"]:
        lines += ["**Incomplete**: not every run has finished (rerun with `--resume`).", ""]
    lines += [
        f"Survival: {summary['survival_definition']} "
        f"({summary['survival_threshold_m']:g} m). Interval: 95 % Wilson score. "
        f"Distributions over bounded runs.",
        "",
    ]
    lines += [*_md_table(CONTROLLER_HEADER, controller_rows(summary)), ""]
    lines += [
        "Errors are steady-state RMS; errors, thrust and update frequency are medians over "
        "bounded runs.",
        "",
    ]
    lines += ["## Distributions", ""]
    qs = [f"q{round(q * 100):02d}" for q in QUANTILES]
    header = ["controller", "metric", "unit", "n", "mean", "std", *qs]
    rows = []
    for key, e in summary["controllers"].items():
        for name, st in e["distributions"].items():
            rows.append(
                [
                    key,
                    name,
                    st["unit"],
                    str(st["n"]),
                    fmt_number(st["mean"]),
                    fmt_number(st["std"]),
                    *[fmt_number(st[q]) for q in qs],
                ]
            )
    lines += [*_md_table(header, rows), ""]
    if any(e["by_fault"] for e in summary["controllers"].values()):
        lines += [
            "## Survival by fault kind and severity",
            "",
            "Each faulty thruster of a run counts that run in its (kind, severity) cell.",
            "",
        ]
        header = ["controller", "kind", *[_bin_label(b) for b in range(len(SEVERITY_BINS) - 1)]]
        rows = []
        for key, e in summary["controllers"].items():
            for kind, bins in e["by_fault"].items():
                cells = []
                for b in range(len(SEVERITY_BINS) - 1):
                    s = bins.get(_bin_label(b))
                    cells.append(f"{100 * s['rate']:.0f} % ({s['runs']})" if s else "-")
                rows.append([key, kind, *cells])
        lines += [*_md_table(header, rows), ""]
    if any("by_grid_point" in e for e in summary["controllers"].values()):
        lines += ["## By grid point", ""]
        header = [
            "controller",
            "grid point",
            "values",
            "survival [95% CI]",
            "median RMS pos. err. (m)",
        ]
        rows = []
        for key, e in summary["controllers"].items():
            for gp in e.get("by_grid_point", []):
                vals = ", ".join(f"{k} = {v}" for k, v in gp["values"].items())
                rows.append(
                    [
                        key,
                        str(gp["grid_point"]),
                        vals,
                        _pct(gp["survival"]),
                        fmt_number(gp["median_rms_position_error_steady"]),
                    ]
                )
        lines += [*_md_table(header, rows), ""]
    lines += [
        "Plots: `errors.png`, `thrust.png`, `survival_heatmap.png`, `thrust_vs_error.png`.",
        "",
    ]
    return "\n".join(lines)


SHORT_HEADER = [
    "controller",
    "runs",
    "ok",
    "survival [95% CI]",
    "div.",
    "err.",
    "pos. err. m",
    "head. err. rad",
    "thrust appl. N s",
    "thrust cmd N s",
    "upd. freq.",
]


def console():
    """A rich console; wide enough for the table when the output is not a terminal."""
    from rich.console import Console

    c = Console()
    return c if c.is_terminal else Console(width=150)


def compare_table(summary: dict):
    """A rich table of the per-controller summary (``marine-ftc campaign compare``)."""
    from rich.table import Table

    table = Table(
        title=f"campaign {summary['campaign']}"
        + ("" if summary["complete"] else " (incomplete)")
        + f": survival = bounded and RMS position error < {summary['survival_threshold_m']:g} m",
        caption="errors (steady-state RMS), thrust and update frequency: medians over bounded runs",
    )
    for j, h in enumerate(SHORT_HEADER):
        table.add_column(h, justify="left" if j == 0 else "right")
    for row in controller_rows(summary):
        table.add_row(*row)
    return table
