"""Figures (matplotlib, non-interactive backend)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def decimate(ds, max_points: int = 4000):
    """Every k-th sample so that a line has at most ``max_points`` points (figures only)."""
    k = max(1, ds.sizes["time"] // max_points)
    return ds.isel(time=slice(None, None, k)) if k > 1 else ds


def summary_figure(ds, path, title: str = "") -> None:
    """Path vs reference, pose errors, commanded and applied thrust of one run."""
    ds = decimate(ds)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
    ax = axes[0, 0]
    ax.plot(ds["x_d"], ds["y_d"], "k--", lw=1, label="reference")
    ax.plot(ds["x"], ds["y"], lw=1.2, label="vehicle")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="path")
    ax.axis("equal")
    ax.legend()
    ax = axes[0, 1]
    t = ds["time"].values
    ax.plot(t, ds["e1"], label="e1 = x - x_d (m)")
    ax.plot(t, ds["e2"], label="e2 = y - y_d (m)")
    ax.plot(t, ds["e3"], label="e3 = psi - psi_d (rad)")
    ax.set(xlabel="t (s)", title="pose errors (Eq. 2)")
    ax.legend()
    for k, (var, lab) in enumerate((("command", "thrust command (N)"),
                                    ("thrust_applied", "applied thrust U (N)"))):
        ax = axes[1, k]
        for i, thr in enumerate(ds["thruster"].values):
            ax.plot(t, ds[var].values[:, i], lw=0.8, label=f"T{thr}")
        ax.set(xlabel="t (s)", ylabel=lab, title=lab)
        ax.legend(ncol=3, fontsize=8)
    if int(ds.attrs.get("diverged", 0)):
        fig.suptitle(f"{title} -- DIVERGED at t = {ds.attrs['divergence_time']:.2f} s "
                     f"({ds.attrs['divergence_signal']})", color="red")
    else:
        fig.suptitle(title)
    fig.savefig(path, dpi=90)
    plt.close(fig)


__all__ = ["summary_figure"]
