"""Campaign plots: error and thrust distributions, survival by fault kind x severity, thrust
vs error (matplotlib, imported when a plot is made)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from marine_ftc.campaign.plan import SEVERITY_BINS
from marine_ftc.campaign.report import _bin_label, _kind_severity_long, survived
from marine_ftc.campaign.spec import Campaign


def _boxes(ax, data, labels, title, ylabel, log=False):
    vals = [np.asarray(d, float)[np.isfinite(d)] for d in data]
    if log:
        vals = [v[v > 0] for v in vals]
    if any(v.size for v in vals):
        ax.boxplot([v if v.size else [np.nan] for v in vals], tick_labels=labels, showfliers=True)
    if log and any(v.size for v in vals):
        ax.set_yscale("log")
    ax.set_title(title, fontsize=10)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


def _col(d: pd.DataFrame, name: str) -> np.ndarray:
    """Column ``name`` of ``d`` as floats (empty when the table has no such column)."""
    return d[name].to_numpy(float) if name in d else np.array([])


def _per_controller(bounded: pd.DataFrame, keys: list[str], name: str) -> list[np.ndarray]:
    """Column ``name`` of the bounded runs, one array per controller key."""
    return [_col(bounded[bounded.controller == k], name) for k in keys]


def _save(fig, path: Path, plt, **kw) -> Path:
    """Write ``fig`` to ``path`` at 110 dpi and close it."""
    fig.savefig(path, dpi=110, **kw)
    plt.close(fig)
    return path


def _plot_errors(plt, out: Path, bounded: pd.DataFrame, keys: list[str], camp: Campaign) -> Path:
    """errors.png: steady-state RMS position and heading errors per controller (log scale)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    _boxes(
        axes[0],
        _per_controller(bounded, keys, "rms_position_error_steady"),
        keys,
        "steady-state RMS position error (bounded runs)",
        "m",
        log=True,
    )
    axes[0].axhline(camp.survival_threshold, color="C3", ls="--", lw=1, label="survival threshold")
    axes[0].legend(fontsize=8)
    _boxes(
        axes[1],
        _per_controller(bounded, keys, "rms_heading_error_steady"),
        keys,
        "steady-state RMS heading error (bounded runs)",
        "rad",
        log=True,
    )
    fig.tight_layout()
    return _save(fig, out / "errors.png", plt)


def _plot_thrust(plt, out: Path, bounded: pd.DataFrame, keys: list[str]) -> Path:
    """thrust.png: applied and commanded thrust totals and the update frequency per controller."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, (name, unit, title) in zip(
        axes,
        [
            ("thrust_applied_total", "N s", "thrust applied, sum over thrusters"),
            ("thrust_command_total", "N s", "thrust command, sum over thrusters"),
            ("update_frequency", "1", "update frequency"),
        ],
        strict=True,
    ):
        _boxes(ax, _per_controller(bounded, keys, name), keys, title, unit)
    fig.tight_layout()
    return _save(fig, out / "thrust.png", plt)


def _survival_grid(lk: pd.DataFrame, kinds: list[str], nb: int):
    """Survival share and run count per (fault kind, severity bin) of one controller's rows."""
    grid = np.full((len(kinds), nb), np.nan)
    count = np.zeros((len(kinds), nb), int)
    for (kind, b), g in lk.groupby(["kind", "bin"]):
        if kind in kinds:
            grid[kinds.index(kind), int(b)] = g["ok"].mean()
            count[kinds.index(kind), int(b)] = len(g)
    return grid, count


def _survival_panel(ax, key: str, grid: np.ndarray, count: np.ndarray, kinds: list[str]):
    """One controller's heatmap, each non-empty cell labelled ``share % (runs)``."""
    nb = grid.shape[1]
    im = ax.imshow(grid, vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
    for i in range(len(kinds)):
        for b in range(nb):
            if count[i, b]:
                ax.text(
                    b,
                    i,
                    f"{100 * grid[i, b]:.0f}%\n({count[i, b]})",
                    ha="center",
                    va="center",
                    fontsize=7,
                )
    ax.set_xticks(range(nb), [_bin_label(b) for b in range(nb)], fontsize=7)
    ax.set_yticks(range(len(kinds)), [k.replace("_", " ") for k in kinds], fontsize=8)
    ax.set_xlabel("severity")
    ax.set_title(f"{key}: survival", fontsize=10)
    return im


def _plot_survival(plt, out: Path, df: pd.DataFrame, ok, keys: list[str]) -> Path:
    """survival_heatmap.png: survival by fault kind x severity, one panel per controller."""
    long = _kind_severity_long(df, ok)
    kinds = [
        k
        for k in ("loss_of_effectiveness", "stuck", "interruption", "poor_contact")
        if k in set(long["kind"])
    ]
    nb = len(SEVERITY_BINS) - 1
    fig, axes = plt.subplots(
        1, max(len(keys), 1), figsize=(4.2 * max(len(keys), 1), 3.4), squeeze=False
    )
    im = None
    for ax, key in zip(axes[0], keys, strict=False):
        grid, count = _survival_grid(long[long["controller"] == key], kinds, nb)
        im = _survival_panel(ax, key, grid, count, kinds)
    if im is not None:
        fig.colorbar(im, ax=axes[0].tolist(), shrink=0.8)
    return _save(fig, out / "survival_heatmap.png", plt, bbox_inches="tight")


def _plot_thrust_vs_error(plt, out: Path, bounded: pd.DataFrame, keys: list[str],
                          camp: Campaign) -> Path:
    """thrust_vs_error.png: applied thrust against steady-state position error, per run."""
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for j, key in enumerate(keys):
        d = bounded[bounded.controller == key]
        x, y = _col(d, "thrust_applied_total"), _col(d, "rms_position_error_steady")
        ax.scatter(x, y, s=10, alpha=0.6, color=f"C{j}", label=key)
    ax.axhline(camp.survival_threshold, color="C3", ls="--", lw=1)
    if np.any(_col(bounded, "rms_position_error_steady") > 0):
        ax.set_yscale("log")
    ax.set_xlabel("thrust applied, sum over thrusters (N s)")
    ax.set_ylabel("steady-state RMS position error (m)")
    ax.set_title("thrust vs error (bounded runs)", fontsize=10)
    ax.grid(alpha=0.3)
    if keys:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, out / "thrust_vs_error.png", plt)


def write_plots(out: Path, df: pd.DataFrame, camp: Campaign) -> list[Path]:
    """The campaign's four PNGs in ``out``; returns their paths.

    Error and thrust distributions use the bounded runs (no error, not diverged); the survival
    heatmap uses every run; controllers appear in the campaign's order.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in [c.key for c in camp.controllers] if k in set(df["controller"])]
    ok = survived(df, camp.survival_threshold)
    bounded = df[(df["error"] == "") & ~df["diverged"].astype(bool)]
    return [
        _plot_errors(plt, out, bounded, keys, camp),
        _plot_thrust(plt, out, bounded, keys),
        _plot_survival(plt, out, df, ok, keys),
        _plot_thrust_vs_error(plt, out, bounded, keys, camp),
    ]
