"""Redo the paper's simulation study (Section 5): Table 2, Figures 5-12, the lower bound.

:func:`reproduce` runs each controller on the paper scenario for ``seeds`` noise seeds, computes
the physical lower bound of :mod:`marine_ftc.lower_bound` for the same seeds, and writes

- ``metrics.json``: ``{"controllers": {name: {<run metrics>, share_of_aofc, lower_bound_ratio,
  ...}}, "lower_bound": {...}, "paper": {...}}``; with several seeds each metric is the mean
  and ``std`` holds the standard deviations;
- ``table2.md``: Table 2 as in the paper, our rows beside the published ones;
- ``fig05_faults.png`` ... ``fig12_velocities.png``;
- ``report.md``: the table, the figures and which of the paper's claims we reproduce.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

#: Table 2 of the paper, as published.
PAPER_TABLE2 = {
    "pefc": {"per_thruster": [14340.16, 3955.78, 784.06, 6720.86], "total": 25800.88,
             "saving_ratio": 0.7105, "update_frequency": 0.25},
    "aofc": {"per_thruster": [11313.94, 8945.63, 3286.18, 12770.23], "total": 36316.00,
             "saving_ratio": 1.00, "update_frequency": 1.00},
}

DEFAULT_CONTROLLERS = ("pefc", "pfc", "aofc", "pefc-fa")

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


def _with_seed(sc, seed: int):
    return sc.model_copy(update={"simulation": sc.simulation.model_copy(update={"seed": seed})})


def _scalar_keys(m: dict) -> list[str]:
    return [k for k, v in m.items() if isinstance(v, int | float) and not isinstance(v, bool)]


def _aggregate(per_seed: list[dict]) -> tuple[dict, dict]:
    """Mean (for numbers and per-thruster lists) and std over seeds; flags: any; others: first."""
    first = per_seed[0]
    mean, std = {}, {}
    for k, v in first.items():
        vals = [m[k] for m in per_seed]
        if isinstance(v, bool):
            mean[k] = any(vals)
        elif isinstance(v, int | float):
            arr = np.array([np.nan if x is None else x for x in vals], dtype=float)
            mean[k] = float(np.nanmean(arr)) if np.isfinite(arr).any() else None
            std[k] = float(np.nanstd(arr)) if np.isfinite(arr).any() else None
        elif isinstance(v, list):
            arr = np.array([[np.nan if x is None else x for x in m[k]] for m in per_seed], dtype=float)
            with np.errstate(all="ignore"):
                mean[k] = [None if not np.isfinite(x) else float(x) for x in np.nanmean(arr, axis=0)]
                std[k] = [None if not np.isfinite(x) else float(x) for x in np.nanstd(arr, axis=0)]
        else:
            mean[k] = v if len({json.dumps(x, default=str) for x in vals}) == 1 else vals
    return mean, std


def reproduce(out: str | Path = "out/reproduce", seeds: int = 1, scenario=None,
              controllers=DEFAULT_CONTROLLERS, progress=None) -> dict:
    """Run the study and write everything into ``out``; returns the metrics.json content.

    ``progress(advance: int, description: str)`` is called as work proceeds (one unit per
    simulation and per lower-bound evaluation).
    """
    from marine_ftc.lower_bound import lower_bound
    from marine_ftc.scenario import builtin_scenario
    from marine_ftc.simulate import simulate

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = scenario if scenario is not None else builtin_scenario("paper")
    controllers = list(controllers)
    t0 = time.perf_counter()
    runs: dict[str, list[dict]] = {c: [] for c in controllers}
    datasets: dict[str, object] = {}
    bounds = []
    for seed in range(seeds):
        sc = _with_seed(base, seed)
        for c in controllers:
            res = simulate(sc, controller=c)
            runs[c].append(dict(res.metrics))
            if seed == 0:
                datasets[c] = res.dataset
            if progress:
                progress(1, f"seed {seed}: {c}")
        bounds.append(lower_bound(sc))
        if progress:
            progress(1, f"seed {seed}: lower bound")

    lb_totals = [b.totals() for b in bounds]
    lb_mean, lb_std = _aggregate(lb_totals)
    result = {"scenario": base.name, "seeds": seeds, "controllers": {}, "lower_bound": lb_mean,
              "lower_bound_std": lb_std, "paper": PAPER_TABLE2,
              "lower_bound_infeasible_intervals_seed0": bounds[0].infeasible_intervals}
    for c in controllers:
        per_seed = runs[c]
        for m, b, aofc in zip(per_seed, lb_totals,
                              runs.get("aofc", [None] * seeds), strict=True):
            m["share_of_aofc"] = (m["thrust_applied_total"] / aofc["thrust_applied_total"]
                                  if aofc else None)
            m["share_of_aofc_command"] = (m["thrust_command_total"] / aofc["thrust_command_total"]
                                          if aofc else None)
            m["lower_bound_ratio"] = m["thrust_applied_total"] / b["strict_applied"]
            m["lower_bound_ratio_consistent"] = m["thrust_applied_total"] / b["consistent_applied"]
            m["lower_bound_ratio_command"] = m["thrust_command_total"] / b["strict_command"]
            m["update_frequency_share_of_aofc"] = (
                m["update_frequency"] / aofc["update_frequency"] if aofc else None)
        mean, std = _aggregate(per_seed)
        mean["std"] = std
        result["controllers"][c] = mean
    result["wall_time_s"] = time.perf_counter() - t0

    (out / "metrics.json").write_text(json.dumps(result, indent=2, default=_json_default))
    (out / "table2.md").write_text(table2_markdown(result))
    make_figures(datasets, bounds[0], out)
    (out / "report.md").write_text(report_markdown(result))
    return result


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def _fmt(x, nd=2):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:,.{nd}f}"


def table2_markdown(result: dict) -> str:
    """Table 2 laid out as in the paper, ours beside the published rows."""
    seeds = result["seeds"]
    lines = [
        f"# Table 2: system simulation thrust output (scenario '{result['scenario']}', "
        f"{seeds} seed{'s' if seeds > 1 else ''}{', means' if seeds > 1 else ''})",
        "",
        "Thrust output in N s. *Command* = integral of |thrust command| dt (the reading that "
        "matches the paper: its 784.06 for the stuck thruster 3 is impossible for applied thrust, "
        "at least 50 N x 160 s = 8000 N s); *applied* = integral of |U| dt with U of Eq. 13. "
        "Saving ratio = total / AOFC total of the same reading. Update frequency = share of "
        "controller samples at which the held command changes (pooled over thrusters).",
        "",
        "| row | No. 1 | No. 2 | No. 3 | No. 4 | Total | Saving ratio | Update frequency |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, row in PAPER_TABLE2.items():
        pt = row["per_thruster"]
        lines.append(f"| {name.upper()} (paper) | " + " | ".join(_fmt(v) for v in pt)
                     + f" | {_fmt(row['total'])} | {row['saving_ratio'] * 100:.2f}% | "
                     f"{row['update_frequency'] * 100:.0f}% |")
    ctrl = result["controllers"]
    aofc = ctrl.get("aofc")
    for reading in ("command", "applied"):
        for name, m in ctrl.items():
            pt = m[f"thrust_{reading}"]
            tot = m[f"thrust_{reading}_total"]
            ratio = tot / aofc[f"thrust_{reading}_total"] if aofc else None
            lines.append(f"| {name.upper()} (ours, {reading}) | " + " | ".join(_fmt(v) for v in pt)
                         + f" | {_fmt(tot)} | {_fmt(ratio * 100 if ratio else None)}% | "
                         f"{m['update_frequency'] * 100:.1f}% |")
    lb = result["lower_bound"]
    for reading in ("command", "applied"):
        pt = lb[f"strict_{reading}_per_thruster"]
        lines.append(f"| lower bound (strict, {reading}) | " + " | ".join(_fmt(v) for v in pt)
                     + f" | {_fmt(lb[f'strict_{reading}'])} | | |")
    lines += ["", f"Lower bound: strict applied {_fmt(lb['strict_applied'])} N s, consistent applied "
              f"{_fmt(lb['consistent_applied'])} N s; no allocation can produce the required force "
              f"for {_fmt(lb['infeasible_duration'], 1)} s "
              f"({_fmt(lb['infeasible_share'] * 100, 1)}% of the run)."]
    return "\n".join(lines) + "\n"


def report_markdown(result: dict) -> str:
    """Plain statement of what we reproduce and what not, with the table and figures."""
    c = result["controllers"]
    lines = ["# Reproduction of the paper's simulation study", "",
             f"Scenario `{result['scenario']}`, {result['seeds']} noise seed(s), generated by "
             "`marine-ftc reproduce`. Every number below comes from this run. "
             "See `docs/interpretation.md` for each reading of the paper.", ""]
    lines.append(table2_markdown(result).split("\n", 2)[2])
    lines += ["## Tracking and effort", "",
              "| controller | RMS pos. err. steady (m) | RMS heading err. steady (rad) | max pos. err. steady (m) | "
              "saturated share steady | thrust applied / strict bound | diverged |",
              "|---|---|---|---|---|---|---|"]
    for name, m in c.items():
        lines.append(f"| {name} | {_fmt(m['rms_position_error_steady'], 4)} | "
                     f"{_fmt(m['rms_heading_error_steady'], 4)} | {_fmt(m['max_position_error_steady'], 3)} | "
                     f"{_fmt(m['saturated_share_steady'], 3)} | {_fmt(m['lower_bound_ratio'], 2)} | "
                     f"{m['diverged']} |")
    lines += ["", "## The paper's claims", ""]
    claims = []
    if "pefc" in c and "aofc" in c:
        pe, ao = c["pefc"], c["aofc"]
        share = pe["thrust_command_total"] / ao["thrust_command_total"]
        claims.append(("PEFC needs 71.05% of AOFC's thrust output (command reading)",
                       f"ours: {share * 100:.1f}%", share <= 0.7105 + 1e-9))
        upd = pe["update_frequency"] / max(ao["update_frequency"], 1e-12)
        claims.append(("PEFC updates at 25% of AOFC's frequency",
                       f"ours: {upd * 100:.1f}%", upd <= 0.25 + 1e-9))
        better = (pe["rms_position_error_steady"] <= ao["rms_position_error_steady"]
                  and pe["rms_heading_error_steady"] <= ao["rms_heading_error_steady"])
        claims.append(("PEFC tracks more accurately than AOFC (steady-state RMS errors)",
                       f"ours: position {pe['rms_position_error_steady']:.4f} vs "
                       f"{ao['rms_position_error_steady']:.4f} m, heading "
                       f"{pe['rms_heading_error_steady']:.4f} vs {ao['rms_heading_error_steady']:.4f} rad",
                       better))
        t3 = pe["thrust_command"][2] / ao["thrust_command"][2] if ao["thrust_command"][2] else None
        paper_t3 = PAPER_TABLE2["pefc"]["per_thruster"][2] / PAPER_TABLE2["aofc"]["per_thruster"][2]
        claims.append((f"PEFC cuts the stuck thruster 3's command to {paper_t3:.0%} of AOFC's "
                       "(784 vs 3286 N s)",
                       f"ours: {_fmt(pe['thrust_command'][2])} vs {_fmt(ao['thrust_command'][2])} N s "
                       f"({_fmt(t3 * 100 if t3 is not None else None, 0)}%)",
                       t3 is not None and t3 <= paper_t3))
    if "pfc" in c and "pefc" in c:
        r = c["pefc"]["rms_position_error_steady"] / max(c["pfc"]["rms_position_error_steady"], 1e-12)
        claims.append(("event triggering barely changes tracking (PEFC vs PFC)",
                       f"ours: PEFC/PFC steady RMS position error = {r:.2f}", r <= 1.2))
    lines += ["| claim | ours | reproduced |", "|---|---|---|"]
    for text, ours, ok in claims:
        lines.append(f"| {text} | {ours} | {'yes' if ok else 'no'} |")
    lb = result["lower_bound"]
    lines += ["", "## Why the numbers differ", "",
              "- The paper's damping, initial state, RBF centres, poor-contact redraw rate, AOFC "
              "gains and trigger constants are unpublished; ours are documented choices "
              "(docs/interpretation.md, docs/aofc.md).",
              "- Absolute thrust cannot be compared, only ratios: the paper's PEFC total, 25,800 N s "
              "over 200 s, is an average of 129 N for all four thrusters together, while with our "
              "damping defaults (CyberShip II scaled) cruising at the reference's 1 m/s alone needs "
              "186 N of surge force, i.e. at least 263 N of summed thrust through G; the paper's "
              "unpublished damping must be several times lower (or its 'thrust output' is another "
              "quantity).",
              "- The printed equations do not form a working controller; the PEFC here is the "
              "*repaired* variant (14 independent repairs); `--variant printed` runs the equations "
              "as printed.",
              "- PEFC and AOFC allocate through the fixed pseudo-inverse, whose rows sum to zero "
              "(G [1,1,1,1]^T = 0): the stuck thruster 3 is commanded as hard as the others, so "
              "its command cannot fall to the paper's 784 N s.",
              f"- Physics: with thruster 3 stuck, no allocation produces the required force for "
              f"{_fmt(lb['infeasible_duration'], 1)} s of the run ({_fmt(lb['infeasible_share'] * 100, 1)}%); "
              f"exact tracking costs at least {_fmt(lb['strict_applied'], 0)} N s of applied "
              f"thrust (strict bound) or {_fmt(lb['consistent_applied'], 0)} N s (consistent bound, "
              "which adds the start-up impulse, the reference's velocity jumps and the force "
              "deficits made up later).", ""]
    lines += ["## Figures", ""]
    for fname, title in FIGURES:
        lines.append(f"![{title}]({fname})")
    lines.append("")
    lines.append(f"Wall time of the study: {result['wall_time_s']:.1f} s.")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- figures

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


def make_figures(datasets: dict, bound, out: Path) -> None:
    """Figures 5-12 of the paper from the seed-0 runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ref = next(iter(datasets.values()))
    t = ref["time"].values
    n = ref.sizes["thruster"]
    onsets = _onsets(ref)
    all_onsets = sorted({x for ts in onsets for x in ts})
    styles = {"pefc": dict(color="C0"), "pfc": dict(color="C2", ls="--"),
              "aofc": dict(color="C3"), "baseline": dict(color="C4", ls="-."),
              "pefc-fa": dict(color="C1", ls="-.")}

    def save(fig, name):
        fig.savefig(out / name, dpi=110)
        plt.close(fig)

    # Fig 5: fault profile
    fig, axes = plt.subplots(n, 1, figsize=(10, 2.0 * n), sharex=True, constrained_layout=True)
    for i, ax in enumerate(np.atleast_1d(axes)):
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
    np.atleast_1d(axes)[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 5 -- fault profile per thruster (Eq. 13, Table 1)")
    save(fig, "fig05_faults.png")

    # Fig 6: trajectory
    fig, ax = plt.subplots(figsize=(10, 5), constrained_layout=True)
    ax.plot(ref["x_d"], ref["y_d"], "k-", lw=2, alpha=0.4, label="reference (Eqs. 58-60)")
    for c, ds in datasets.items():
        ax.plot(ds["x"], ds["y"], lw=1, label=c.upper(), **styles.get(c, {}))
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Fig. 6 -- trajectory tracking")
    ax.legend()
    save(fig, "fig06_trajectory.png")

    # Fig 7: errors
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True, constrained_layout=True)
    for k, (var, lab) in enumerate((("e1", "x_e (m)"), ("e2", "y_e (m)"), ("e3", "psi_e (rad)"))):
        for c, ds in datasets.items():
            axes[k].plot(ds["time"], ds[var], lw=0.8, label=c.upper(), **styles.get(c, {}))
        axes[k].set_ylabel(lab)
        _mark_onsets(axes[k], [all_onsets])
    axes[0].legend(ncol=4)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 7 -- pose errors (Eq. 2); dotted: fault onsets")
    save(fig, "fig07_errors.png")

    # Fig 8: adaptive parameters of PEFC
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
        ax.legend(fontsize=7)
        _mark_onsets(ax, [all_onsets])
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle("Fig. 8 -- adaptive parameters of PEFC")
    save(fig, "fig08_adaptive.png")

    # Fig 9: thruster outputs PEFC vs AOFC
    fig, axes = plt.subplots(n, 1, figsize=(10, 2.0 * n), sharex=True, constrained_layout=True)
    for i, ax in enumerate(np.atleast_1d(axes)):
        for c in ("aofc", "pefc"):
            if c in datasets:
                ax.plot(t, datasets[c]["command"].values[:, i], lw=0.6, label=f"{c.upper()} command",
                        **styles.get(c, {}))
        ax.set_ylabel(f"T{i + 1} (N)")
        _mark_onsets(ax, [onsets[i]])
    np.atleast_1d(axes)[0].legend(ncol=2, fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 9 -- thruster commands, PEFC vs AOFC")
    save(fig, "fig09_thrust.png")

    # Fig 10: event-triggered thrust
    fig, axes = plt.subplots(n, 1, figsize=(10, 2.0 * n), sharex=True, constrained_layout=True)
    for i, ax in enumerate(np.atleast_1d(axes)):
        if "pfc" in datasets:
            ax.plot(t, datasets["pfc"]["command"].values[:, i], lw=0.6, alpha=0.7,
                    label="PFC (every sample)", **styles["pfc"])
        if pe is not None:
            ax.step(t, pe["command"].values[:, i], where="post", lw=0.9, label="PEFC (held)",
                    **styles["pefc"])
            ev = pe[f"diag_event_{i + 1}"].values > 0
            ax.plot(t[ev], pe["command"].values[ev, i], "|", ms=4, color="k", alpha=0.4,
                    label="events")
        ax.set_ylabel(f"T{i + 1} (N)")
    np.atleast_1d(axes)[0].legend(ncol=3, fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 10 -- event-triggered thrust (Eqs. 47-48)")
    save(fig, "fig10_event_thrust.png")

    # Fig 11: time between thruster updates
    fig, axes = plt.subplots(n, 1, figsize=(10, 2.0 * n), sharex=True, constrained_layout=True)
    if pe is not None:
        cmd = pe["command"].values
        for i, ax in enumerate(np.atleast_1d(axes)):
            idx = np.flatnonzero(np.diff(cmd[:, i]) != 0) + 1
            times = t[idx]
            if times.size > 1:
                ax.plot(times[1:], np.diff(times), ".", ms=2)
            ax.set(ylabel=f"T{i + 1} (s)", yscale="log")
    np.atleast_1d(axes)[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 11 -- PEFC: time between consecutive updates of each thruster")
    save(fig, "fig11_intervals.png")

    # Fig 12: velocities
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True, constrained_layout=True)
    body = getattr(bound, "body_velocity", None)
    for k, (var, lab) in enumerate((("u", "u (m/s)"), ("v", "v (m/s)"), ("r", "r (rad/s)"))):
        if body is not None:
            axes[k].plot(bound.time, body[:, k], "k-", lw=1.5, alpha=0.4, label="reference")
        for c, ds in datasets.items():
            axes[k].plot(ds["time"], ds[var], lw=0.7, label=c.upper(), **styles.get(c, {}))
        axes[k].set_ylabel(lab)
    axes[0].legend(ncol=5, fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 12 -- body velocities")
    save(fig, "fig12_velocities.png")
