"""Figures (matplotlib, imported when a figure is made, non-interactive backend).

The paper's Figures 5-12 from the seed-0 runs of :func:`marine_ftc.reproduce.reproduce`: each
``figNN_*(datasets, bound)`` builds one :class:`~matplotlib.figure.Figure` from the runs'
datasets (controller name -> :class:`xarray.Dataset`) and the lower bound
(:class:`~marine_ftc.lower_bound.LowerBound`, whose reference body velocities Fig. 12 draws);
:func:`make_figures` writes them all.  :func:`summary_figure` is the one-run figure of
``marine-ftc run``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: the figure files of the study and what they show
FIGURES = (
    ("fig05_faults.png", "fault profile per thruster"),
    ("fig06_trajectory.png", "trajectory vs reference"),
    ("fig07_errors.png", "pose errors"),
    ("fig08_adaptive.png", "adaptive parameters of PEFC"),
    ("fig09_thrust.png", "thruster outputs, PEFC vs AOFC"),
    ("fig10_event_thrust.png", "event-triggered thrust (PEFC vs PFC)"),
    ("fig11_intervals.png", "time between thruster updates"),
    ("fig12_velocities.png", "velocities"),
)
#: where Figures 6-12 put their legends: a fixed corner, not matplotlib's "best", which tests
#: every point of every line of the axes (20000 samples a run) and took ~1.5 s of the study
LEGEND_LOC = "upper right"
#: line style of each controller in the comparison figures
STYLES = {"pefc": dict(color="C0"), "pfc": dict(color="C2", ls="--"),
          "aofc": dict(color="C3"), "baseline": dict(color="C4", ls="-."),
          "pefc-fa": dict(color="C1", ls="-.")}


def _pyplot():
    """matplotlib's pyplot on the non-interactive Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _onsets(ds):
    """Fault onset times (s) per thruster from the logged effectiveness/stuck factors."""
    z = ds["zeta"].values
    chi = ds["chi"].values
    t = ds["time"].values
    out = []
    for i in range(z.shape[1]):
        healthy = (z[:, i] == 1.0) & (chi[:, i] == 0.0)
        change = np.flatnonzero(np.diff(healthy.astype(int)) != 0) + 1
        first = [] if healthy[0] else [t[0]]
        out.append(first + [t[k] for k in change if not healthy[k]][:3])
    return out


def _mark_onsets(ax, onsets):
    for ts in onsets:
        for t in ts:
            ax.axvline(t, color="0.6", ls=":", lw=0.8)


def _first(datasets: dict):
    """The first run's dataset: time axis, thruster count and fault profile of every figure."""
    return next(iter(datasets.values()))


def _all_onsets(ds) -> list[float]:
    """Every thruster's fault onsets, sorted, without repeats."""
    return sorted({x for ts in _onsets(ds) for x in ts})


# ----------------------------------------------------------------------------- Figs 5-12

def _thruster_axes(plt, n: int):
    """One row of axes per thruster, sharing the time axis (Figs 5, 9, 10, 11)."""
    fig, axes = plt.subplots(n, 1, figsize=(10, 2.0 * n), sharex=True, constrained_layout=True)
    return fig, np.atleast_1d(axes)


def fig05_faults(datasets: dict, bound) -> Figure:
    """Fig. 5: effectiveness zeta, stuck indicator chi and stuck thrust theta_s per thruster."""
    plt = _pyplot()
    ref = _first(datasets)
    t, n, onsets = ref["time"].values, ref.sizes["thruster"], _onsets(ref)
    fig, axes = _thruster_axes(plt, n)
    for i, ax in enumerate(axes):
        ax.plot(t, ref["zeta"].values[:, i], lw=0.6, label="effectiveness zeta")
        ax.plot(t, ref["chi"].values[:, i], lw=1.2, label="stuck indicator chi")
        ax2 = ax.twinx()
        ax2.plot(t, ref["theta_s"].values[:, i], color="C3", lw=1, label="stuck thrust theta_s (N)")
        ax2.set_ylabel("theta_s (N)")
        ax.set(ylabel=f"T{i + 1}", ylim=(-0.05, 1.1))
        _mark_onsets(ax, [onsets[i]])
        if i == 0:
            ax.legend(loc="lower right", fontsize=7)
            ax2.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 5 -- fault profile per thruster (Eq. 13, Table 1)")
    return fig


def fig06_trajectory(datasets: dict, bound) -> Figure:
    """Fig. 6: every controller's path against the reference."""
    plt = _pyplot()
    ref = _first(datasets)
    fig, ax = plt.subplots(figsize=(10, 5), constrained_layout=True)
    ax.plot(ref["x_d"], ref["y_d"], "k-", lw=2, alpha=0.4, label="reference (Eqs. 58-60)")
    for c, ds in datasets.items():
        ax.plot(ds["x"], ds["y"], lw=1, label=c.upper(), **STYLES.get(c, {}))
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Fig. 6 -- trajectory tracking")
    ax.legend(loc=LEGEND_LOC)
    return fig


def fig07_errors(datasets: dict, bound) -> Figure:
    """Fig. 7: pose errors e1, e2, e3 of every controller; dotted: fault onsets."""
    plt = _pyplot()
    all_onsets = _all_onsets(_first(datasets))
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True, constrained_layout=True)
    for k, (var, lab) in enumerate((("e1", "x_e (m)"), ("e2", "y_e (m)"), ("e3", "psi_e (rad)"))):
        for c, ds in datasets.items():
            axes[k].plot(ds["time"], ds[var], lw=0.8, label=c.upper(), **STYLES.get(c, {}))
        axes[k].set_ylabel(lab)
        _mark_onsets(axes[k], [all_onsets])
    axes[0].legend(loc=LEGEND_LOC, ncol=4)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 7 -- pose errors (Eq. 2); dotted: fault onsets")
    return fig


def fig08_adaptive(datasets: dict, bound) -> Figure:
    """Fig. 8: PEFC's adaptive parameters (zeta_hat, Theta_hat, observer D_hat and H_hat)."""
    plt = _pyplot()
    ref = _first(datasets)
    t, n, all_onsets = ref["time"].values, ref.sizes["thruster"], _all_onsets(ref)
    pe = datasets.get("pefc")
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True, constrained_layout=True)
    if pe is not None:
        for i in range(n):
            axes[0, 0].plot(t, pe[f"diag_zeta_hat_{i + 1}"], lw=0.8, label=f"zeta_hat_{i + 1}")
        for a in range(3):
            axes[0, 1].plot(t, pe[f"diag_Theta_hat_{a + 1}"], lw=0.8, label=f"Theta_hat_{a + 1}")
        for ax_ in "uvr":
            axes[1, 0].plot(t, pe[f"diag_D_hat_{ax_}"], lw=0.6, label=f"D_hat_{ax_}")
        axes[1, 1].plot(t, pe["diag_H_hat"], lw=0.8, label="H_hat")
    titles = ("fault factors zeta_hat (Eq. 45)", "MLP bounds Theta_hat (Eq. 46)",
              "observer D_hat (Eq. 23), m/s^2", "observer H_hat (Eq. 24)")
    for ax, ttl in zip(axes.ravel(), titles, strict=True):
        ax.set_title(ttl, fontsize=9)
        ax.legend(loc=LEGEND_LOC, fontsize=7)
        _mark_onsets(ax, [all_onsets])
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle("Fig. 8 -- adaptive parameters of PEFC")
    return fig


def fig09_thrust(datasets: dict, bound) -> Figure:
    """Fig. 9: thruster commands of PEFC and AOFC."""
    plt = _pyplot()
    ref = _first(datasets)
    t, n, onsets = ref["time"].values, ref.sizes["thruster"], _onsets(ref)
    fig, axes = _thruster_axes(plt, n)
    for i, ax in enumerate(axes):
        for c in ("aofc", "pefc"):
            if c in datasets:
                ax.plot(t, datasets[c]["command"].values[:, i], lw=0.6, label=f"{c.upper()} command",
                        **STYLES.get(c, {}))
        ax.set_ylabel(f"T{i + 1} (N)")
        _mark_onsets(ax, [onsets[i]])
    axes[0].legend(loc=LEGEND_LOC, ncol=2, fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 9 -- thruster commands, PEFC vs AOFC")
    return fig


def fig10_event_thrust(datasets: dict, bound) -> Figure:
    """Fig. 10: PEFC's held (event-triggered) commands and events against PFC's."""
    plt = _pyplot()
    ref = _first(datasets)
    t, n = ref["time"].values, ref.sizes["thruster"]
    pe = datasets.get("pefc")
    fig, axes = _thruster_axes(plt, n)
    for i, ax in enumerate(axes):
        if "pfc" in datasets:
            ax.plot(t, datasets["pfc"]["command"].values[:, i], lw=0.6, alpha=0.7,
                    label="PFC (every sample)", **STYLES["pfc"])
        if pe is not None:
            ax.step(t, pe["command"].values[:, i], where="post", lw=0.9, label="PEFC (held)",
                    **STYLES["pefc"])
            ev = pe[f"diag_event_{i + 1}"].values > 0
            ax.plot(t[ev], pe["command"].values[ev, i], "|", ms=4, color="k", alpha=0.4,
                    label="events")
        ax.set_ylabel(f"T{i + 1} (N)")
    axes[0].legend(loc=LEGEND_LOC, ncol=3, fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 10 -- event-triggered thrust (Eqs. 47-48)")
    return fig


def fig11_intervals(datasets: dict, bound) -> Figure:
    """Fig. 11: PEFC's time between consecutive updates of each thruster."""
    plt = _pyplot()
    ref = _first(datasets)
    t, n = ref["time"].values, ref.sizes["thruster"]
    pe = datasets.get("pefc")
    fig, axes = _thruster_axes(plt, n)
    if pe is not None:
        cmd = pe["command"].values
        for i, ax in enumerate(axes):
            idx = np.flatnonzero(np.diff(cmd[:, i]) != 0) + 1
            times = t[idx]
            if times.size > 1:
                ax.plot(times[1:], np.diff(times), ".", ms=2)
            ax.set(ylabel=f"T{i + 1} (s)", yscale="log")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 11 -- PEFC: time between consecutive updates of each thruster")
    return fig


def fig12_velocities(datasets: dict, bound) -> Figure:
    """Fig. 12: body velocities of every controller against the reference's."""
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True, constrained_layout=True)
    body = getattr(bound, "body_velocity", None)
    for k, (var, lab) in enumerate((("u", "u (m/s)"), ("v", "v (m/s)"), ("r", "r (rad/s)"))):
        if body is not None:
            axes[k].plot(bound.time, body[:, k], "k-", lw=1.5, alpha=0.4, label="reference")
        for c, ds in datasets.items():
            axes[k].plot(ds["time"], ds[var], lw=0.7, label=c.upper(), **STYLES.get(c, {}))
        axes[k].set_ylabel(lab)
    axes[0].legend(loc=LEGEND_LOC, ncol=5, fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 12 -- body velocities")
    return fig


#: file name -> the function that draws it, in the paper's order
BUILDERS: dict[str, Callable[[dict, object], Figure]] = {
    "fig05_faults.png": fig05_faults,
    "fig06_trajectory.png": fig06_trajectory,
    "fig07_errors.png": fig07_errors,
    "fig08_adaptive.png": fig08_adaptive,
    "fig09_thrust.png": fig09_thrust,
    "fig10_event_thrust.png": fig10_event_thrust,
    "fig11_intervals.png": fig11_intervals,
    "fig12_velocities.png": fig12_velocities,
}


def make_figures(datasets: dict, bound, out: Path) -> None:
    """Figures 5-12 of the paper from the seed-0 runs, written into ``out``."""
    plt = _pyplot()
    for name, build in BUILDERS.items():
        fig = build(datasets, bound)
        fig.savefig(out / name, dpi=110)
        plt.close(fig)


# ----------------------------------------------------------------------------- one run

def decimate(ds, max_points: int = 4000):
    """Every k-th sample so that a line has at most ``max_points`` points (figures only)."""
    k = max(1, ds.sizes["time"] // max_points)
    return ds.isel(time=slice(None, None, k)) if k > 1 else ds


def summary_figure_object(ds, title: str = "") -> Figure:
    """The figure of :func:`summary_figure`, not saved: path vs reference, pose errors,
    commanded and applied thrust of one run (at most 4000 points a line, :func:`decimate`).

    Drawn on a bare :class:`~matplotlib.figure.Figure` with fixed margins: no pyplot, no
    figure manager, and no constrained layout (which measures every tick label before the
    figure is drawn and doubled the time ``marine-ftc run`` spent on its figure)."""
    from matplotlib.figure import Figure

    ds = decimate(ds)
    fig = Figure(figsize=(12, 8))
    fig.subplots_adjust(left=0.065, right=0.985, bottom=0.065, top=0.925, wspace=0.19, hspace=0.24)
    axes = fig.subplots(2, 2)
    ax = axes[0, 0]
    ax.plot(ds["x_d"].values, ds["y_d"].values, "k--", lw=1, label="reference")
    ax.plot(ds["x"].values, ds["y"].values, lw=1.2, label="vehicle")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="path")
    ax.axis("equal")
    ax.legend()
    ax = axes[0, 1]
    t = ds["time"].values
    ax.plot(t, ds["e1"].values, label="e1 = x - x_d (m)")
    ax.plot(t, ds["e2"].values, label="e2 = y - y_d (m)")
    ax.plot(t, ds["e3"].values, label="e3 = psi - psi_d (rad)")
    ax.set(xlabel="t (s)", title="pose errors (Eq. 2)")
    ax.legend()
    for k, (var, lab) in enumerate((("command", "thrust command (N)"),
                                    ("thrust_applied", "applied thrust U (N)"))):
        ax = axes[1, k]
        values = ds[var].values
        for i, thr in enumerate(ds["thruster"].values):
            ax.plot(t, values[:, i], lw=0.8, label=f"T{thr}")
        ax.set(xlabel="t (s)", ylabel=lab, title=lab)
        ax.legend(ncol=3, fontsize=8)
    if int(ds.attrs.get("diverged", 0)):
        fig.suptitle(f"{title} -- DIVERGED at t = {ds.attrs['divergence_time']:.2f} s "
                     f"({ds.attrs['divergence_signal']})", color="red")
    else:
        fig.suptitle(title)
    return fig


def summary_figure(ds, path, title: str = "") -> None:
    """Path vs reference, pose errors, commanded and applied thrust of one run, as a PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = summary_figure_object(ds, title)
    FigureCanvasAgg(fig)  # attaches itself to the figure: savefig renders with Agg
    fig.savefig(path, dpi=90)
