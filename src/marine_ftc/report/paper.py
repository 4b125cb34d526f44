"""The paper's side of the study: its Table 2 as published, its claims and the thresholds we
hold them to, and the content of ``table2.md``, ``report.md`` and ``report.html``.

:func:`report_sections` builds the report once (sections of text, :class:`~marine_ftc.report.html.Table`
and :class:`~marine_ftc.report.html.Figure`); :func:`report_markdown` and
:func:`marine_ftc.report.html.render_html` lay it out. Every number in it comes from the
``result`` (``metrics.json``) of the run, except the paper's own published values below."""

from __future__ import annotations

from pathlib import Path

from marine_ftc.formatting import fmt_number
from marine_ftc.report.figures import FIGURES
from marine_ftc.report.html import Figure, Section, Table

#: Table 2 of the paper, as published.
PAPER_TABLE2 = {
    "pefc": {"per_thruster": [14340.16, 3955.78, 784.06, 6720.86], "total": 25800.88,
             "saving_ratio": 0.7105, "update_frequency": 0.25},
    "aofc": {"per_thruster": [11313.94, 8945.63, 3286.18, 12770.23], "total": 36316.00,
             "saving_ratio": 1.00, "update_frequency": 1.00},
}

#: the paper's run (Section 5, Table 1): 200 s, thruster 3 stuck at 50 N from t = 40 s on
PAPER_DURATION = 200.0
PAPER_STUCK = {"thruster": 3, "bias": 50.0, "start": 40.0}

#: the claims and their thresholds: PEFC's thrust output (command reading) and update
#: frequency as a share of AOFC's are at most the paper's (Table 2); PEFC's steady RMS position
#: error is at most this multiple of PFC's ("event triggering barely changes tracking")
CLAIM_THRUST_SHARE = 0.7105
CLAIM_UPDATE_SHARE = 0.25
CLAIM_PFC_TRACKING_RATIO = 1.2
#: slack of the share comparisons (rounding of the published percentages)
CLAIM_TOLERANCE = 1e-9



#: the three readings of "thrust output" (metric key prefix, label, definition)
READINGS = (
    ("thrust_command", "command", "integral of |sat(command)| dt: what each thruster is asked for"),
    ("thrust_applied", "applied", "integral of |U| dt with U = zeta sat(command) + chi theta_s (Eq. 13): "
     "what the water receives, a stuck thruster's bias included"),
    ("thrust_effective", "zeta x command", "integral of |zeta sat(command)| dt (zeta of Eq. 13): the "
     "thrust the command itself produces; 0 while a thruster is stuck"),
)


def _num(x, nd=2) -> str:
    """A number with thousands separators and ``nd`` decimals; ``n/a`` when missing."""
    return fmt_number(x, f",.{nd}f", missing="n/a")


def _readings(ctrl: dict) -> list[tuple[str, str, str]]:
    """The readings every controller of the result carries (older results lack the third)."""
    return [r for r in READINGS if all(f"{r[0]}_total" in m for m in ctrl.values())]


def table2_table(result: dict) -> Table:
    """Table 2 as a :class:`Table`: the paper's rows, ours in each reading, the lower bound."""
    header = ["row", "No. 1", "No. 2", "No. 3", "No. 4", "Total", "Saving ratio", "Update frequency"]
    rows = []
    for name, row in PAPER_TABLE2.items():
        rows.append([f"{name.upper()} (paper)", *(_num(v) for v in row["per_thruster"]), _num(row["total"]),
                     f"{row['saving_ratio'] * 100:.2f}%", f"{row['update_frequency'] * 100:.0f}%"])
    ctrl = result["controllers"]
    aofc = ctrl.get("aofc")
    for key, label, _ in _readings(ctrl):
        for name, m in ctrl.items():
            tot = m[f"{key}_total"]
            ratio = tot / aofc[f"{key}_total"] if aofc else None
            rows.append([f"{name.upper()} (ours, {label})", *(_num(v) for v in m[key]), _num(tot),
                         f"{_num(ratio * 100 if ratio else None)}%", f"{m['update_frequency'] * 100:.1f}%"])
    lb = result["lower_bound"]
    for reading in ("command", "applied"):
        rows.append([f"lower bound (strict, {reading})", *(_num(v) for v in lb[f"strict_{reading}_per_thruster"]),
                     _num(lb[f"strict_{reading}"]), "", ""])
    return Table(header, rows)


def _table_md(t: Table) -> list[str]:
    def cell(v):
        return "" if v is None else str(v).replace("|", "\\|")

    lines = ["| " + " | ".join(cell(h) for h in t.header) + " |", "|" + "---|" * len(t.header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in t.rows]
    return lines


def _table2_intro(result: dict) -> str:
    readings = _readings(result["controllers"])
    stuck_min = PAPER_STUCK["bias"] * (PAPER_DURATION - PAPER_STUCK["start"])
    text = ("Thrust output in N s, in three readings (the paper never defines it): "
            + "; ".join(f"*{label}* = {d}" for _, label, d in readings)
            + ". Saving ratio = total / AOFC total of the same reading. Update frequency = share of "
            "controller samples at which the held command changes (pooled over thrusters). "
            f"The paper's {_num(PAPER_TABLE2['pefc']['per_thruster'][2])} N s for the stuck thruster "
            f"{PAPER_STUCK['thruster']} rules out the *applied* reading: a thruster stuck at "
            f"{_num(PAPER_STUCK['bias'], 0)} N from t = {_num(PAPER_STUCK['start'], 0)} s of a "
            f"{_num(PAPER_DURATION, 0)} s run delivers at least {_num(stuck_min, 0)} N s. "
            "Comparisons use the *command* reading; the *zeta x command* reading is as consistent "
            "with the paper (see below).")
    return text


def _lower_bound_text(lb: dict) -> str:
    return (f"Lower bound: strict applied {_num(lb['strict_applied'])} N s, consistent applied "
            f"{_num(lb['consistent_applied'])} N s; no allocation can produce the required force "
            f"for {_num(lb['infeasible_duration'], 1)} s "
            f"({_num(lb['infeasible_share'] * 100, 1)}% of the run). The per-thruster split of a "
            "lower-bound row is *not unique*: the L1 optimum is degenerate (where the cost, piecewise "
            "linear along the null space of G, is flat between two breakpoints, every point between "
            "them is optimal), so only the totals are the bound; the split shown is the solver's pick.")


def table2_markdown(result: dict) -> str:
    """Table 2 laid out as in the paper, ours beside the published rows."""
    seeds = result["seeds"]
    lines = [
        f"# Table 2: system simulation thrust output (scenario '{result['scenario']}', "
        f"{seeds} seed{'s' if seeds > 1 else ''}{', means' if seeds > 1 else ''})",
        "",
        _table2_intro(result),
        "",
        *_table_md(table2_table(result)),
        "",
        _lower_bound_text(result["lower_bound"]),
    ]
    return "\n".join(lines) + "\n"


def paper_claims(c: dict) -> list[tuple[str, str, bool]]:
    """(claim, our figure, reproduced?) for each of the paper's claims our controllers allow."""
    claims = []
    if "pefc" in c and "aofc" in c:
        pe, ao = c["pefc"], c["aofc"]
        share = pe["thrust_command_total"] / ao["thrust_command_total"]
        claims.append(("PEFC needs 71.05% of AOFC's thrust output (command reading)",
                       f"ours: {share * 100:.1f}%", share <= CLAIM_THRUST_SHARE + CLAIM_TOLERANCE))
        upd = pe["update_frequency"] / max(ao["update_frequency"], 1e-12)
        claims.append(("PEFC updates at 25% of AOFC's frequency",
                       f"ours: {upd * 100:.1f}%", upd <= CLAIM_UPDATE_SHARE + CLAIM_TOLERANCE))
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
                       f"ours: {_num(pe['thrust_command'][2])} vs {_num(ao['thrust_command'][2])} N s "
                       f"({_num(t3 * 100 if t3 is not None else None, 0)}%)",
                       t3 is not None and t3 <= paper_t3))
    if "pfc" in c and "pefc" in c:
        r = c["pefc"]["rms_position_error_steady"] / max(c["pfc"]["rms_position_error_steady"], 1e-12)
        claims.append(("event triggering barely changes tracking (PEFC vs PFC)",
                       f"ours: PEFC/PFC steady RMS position error = {r:.2f}", r <= CLAIM_PFC_TRACKING_RATIO))
    return claims


def _stuck_reading_text(c: dict) -> str:
    """Which readings the paper's stuck-thruster figure allows, with our T3 in each."""
    k = PAPER_STUCK["thruster"] - 1
    p_pe, p_ao = PAPER_TABLE2["pefc"]["per_thruster"][k], PAPER_TABLE2["aofc"]["per_thruster"][k]
    stuck_min = PAPER_STUCK["bias"] * (PAPER_DURATION - PAPER_STUCK["start"])
    ours = []
    for name in ("pefc", "aofc"):
        if name in c and "thrust_effective" in c[name]:
            m = c[name]
            ours.append(f"{name.upper()} command {_num(m['thrust_command'][k], 0)}, applied "
                        f"{_num(m['thrust_applied'][k], 0)}, zeta x command {_num(m['thrust_effective'][k], 0)} N s")
    lines = [
        f"The paper's thruster {k + 1} (stuck) has {_num(p_pe)} N s under PEFC and {_num(p_ao)} N s "
        "under AOFC. A stuck thruster's *applied* thrust is its stuck value whatever it is asked, its "
        "*command* is whatever the controller asks, and zeta sat(command) is 0 while it is stuck.",
        "",
        f"- *applied*: ruled out (at least {_num(stuck_min, 0)} N s from the stuck bias alone, for "
        "either controller);",
        "- *command*: allowed only if the controller stops asking the stuck thruster for thrust "
        "(neither PEFC nor AOFC as printed knows which thruster is stuck);",
        f"- *zeta x command*: allowed for any controller: only the {_num(PAPER_STUCK['start'], 0)} s "
        f"before the thruster sticks count ({_num(p_pe / PAPER_STUCK['start'], 1)} N and "
        f"{_num(p_ao / PAPER_STUCK['start'], 1)} N on average over them).",
    ]
    if ours:
        lines += ["", f"Ours, thruster {k + 1}: " + "; ".join(ours) + "."]
    return "\n".join(lines)


def _mechanisms_text(mech: dict) -> str:
    """What the repaired PEFC's mechanisms do in the run (seed 0), measured."""
    ev = mech["events"]
    share = mech["events_total"] / max(mech["samples"] * len(ev), 1)
    return "\n".join([
        "With repair R12 the virtual input is theta = P^-1(u_dem) for the demanded thrust u_dem, so "
        "the command is P(P^-1(u_dem)) = u_dem: the logarithmic projection no longer changes the "
        "thrust; it only shapes the trigger's dead band (the trigger compares virtual inputs). "
        "Measured on seed 0 of PEFC:",
        "",
        f"- projection: max |command - P(theta_virtual)| = {mech['projection_gap_max_N']:.1e} N (round-off);",
        f"- fault factors: zeta_hat stays in [{mech['zeta_hat_min']:.5f}, {mech['zeta_hat_max']:.5f}] "
        f"over the run (largest spread between thrusters {mech['zeta_hat_spread_max']:.1e}); since "
        f"G 1 = 0 only the spread acts, and the -G^+ G zeta_hat term of Eq. 44 adds at most "
        f"{_num(mech['fault_compensation_max_N'], 2)} N to any thruster's demand;",
        f"- event trigger: {mech['events_total']} events over {mech['samples']} samples x {len(ev)} "
        f"thrusters ({share * 100:.1f}%; per thruster {', '.join(str(x) for x in ev)}); the held "
        f"command is on average {_num(mech['deadband_mean_N'], 1)} N (at most "
        f"{_num(mech['deadband_max_N'], 1)} N) from what the law asks;",
        "- disturbance observer: |D_hat| up to " + ", ".join(_num(x, 2) for x in mech["d_hat_max"])
        + " (u, v in m/s^2, r in rad/s^2), RMS M D_hat = "
        + ", ".join(_num(x, 0) for x in mech["d_hat_force_rms_N"]) + " N, N, N m: the observer's "
        "estimate of the faults' and the current's effect, which the control law cancels "
        "(low-passed, R14);",
        f"- MLP: Theta_hat up to {_num(mech['theta_hat_max'], 2)}.",
    ])


def _scale_text(result: dict) -> str:
    f = result.get("scenario_facts")
    pe = PAPER_TABLE2["pefc"]["total"]
    text = (f"- Absolute thrust cannot be compared, only ratios: the paper's PEFC total, {_num(pe)} N s "
            f"over its {_num(PAPER_DURATION, 0)} s, is an average of {_num(pe / PAPER_DURATION, 0)} N for "
            "all four thrusters together")
    if f is None:
        return text + "."
    ours = result["controllers"].get("pefc")
    if ours:
        text += (f" (our PEFC: {_num(ours['thrust_command_total'], 0)} N s command over "
                 f"{_num(f['duration_s'], 0)} s, {_num(ours['thrust_command_total'] / f['duration_s'], 0)} N)")
    text += (f", while with this scenario's damping cruising at the reference's median surge speed of "
             f"{_num(f['cruise_speed'], 2)} m/s alone needs {_num(f['surge_drag_N'], 0)} N of surge force, "
             f"i.e. at least {_num(f['cruise_thrust_N'], 0)} N of summed thrust through G; the paper's "
             "unpublished damping must be several times lower (or its 'thrust output' is another quantity).")
    return text


def _aofc_text(result: dict) -> str:
    f = result.get("scenario_facts") or {}
    gains = ""
    if f.get("aofc_surface_gain") and f.get("pefc_velocity_gain"):
        gains = (f", and a yaw gain of {_num(f['aofc_surface_gain'][2], 1)} 1/s against PEFC's "
                 f"{_num(f['pefc_velocity_gain'][2], 1)} 1/s (delta_3 / m33; surge, sway "
                 f"{_num(f['aofc_surface_gain'][0], 1)}, {_num(f['aofc_surface_gain'][1], 1)} vs "
                 f"{_num(f['pefc_velocity_gain'][0], 1)}, {_num(f['pefc_velocity_gain'][1], 1)} 1/s)")
    return ("- AOFC is our reconstruction and it has advantages PEFC lacks in this comparison: the "
            "exact nominal model term f_hat(Y) (the plant's own damping), gains tuned on the "
            f"comparison scenarios{gains} (docs/aofc.md).")


def _interpretation_table(result: dict) -> Table:
    f = result.get("scenario_facts") or {}
    ts, dt = f.get("sample_time"), f.get("dt")
    x0 = f.get("initial_state")
    rows = [
        ["thrust output", "undefined", "three readings; comparisons use the command one",
         "docs/interpretation.md, docs/metrics.md"],
        ["update frequency", "undefined", "share of samples at which the held command changes",
         "docs/metrics.md"],
        ["timing", "not given", f"controller sample {_num(ts * 1000 if ts else None, 0)} ms (command held), "
         f"plant RK4 step {_num(dt * 1000 if dt else None, 0)} ms; repair R2's reasoning (delta as a loop "
         "gain per sample) depends on the sample time", "docs/interpretation.md (the plant)"],
        ["initial state", "not given", "(x, y, psi, u, v, r) = " + (
            "(" + ", ".join(_num(v, 2) for v in x0) + ")" if x0 else "n/a"),
         "docs/interpretation.md (the plant)"],
        ["PEFC", "printed equations do not form a working controller",
         "the repaired variant (14 switches); R12 makes the command equal the demanded thrust",
         "docs/interpretation.md (the repairs)"],
        ["PFC", "never defined", "PEFC with the trigger off", "docs/interpretation.md (event trigger)"],
        ["AOFC", "Hao et al. (2020), law not printed",
         "a reconstruction with the exact model term and gains tuned on this comparison's scenarios",
         "docs/aofc.md"],
        ["lower bound", "-", "oracle exact tracking; totals are bounds, the per-thruster split is not unique",
         "docs/lower_bound.md"],
    ]
    return Table(["what", "paper", "our reading", "where"], rows)


def report_sections(result: dict, figures_dir: str | Path | None = None) -> list[Section]:
    """The reproduction report as sections; figures are read from ``figures_dir`` when given
    (for the HTML page), otherwise they stay file names (for ``report.md``)."""
    c = result["controllers"]
    lb = result["lower_bound"]
    secs = [Section("Table 2", [_table2_intro(result), table2_table(result), _lower_bound_text(lb)],
                    anchor="table-2")]
    if "pefc" in c and "thrust_effective" in c["pefc"]:
        secs.append(Section("Which reading of thrust output", [_stuck_reading_text(c)], anchor="readings"))
    track = Table(["controller", "RMS pos. err. steady (m)", "RMS heading err. steady (rad)",
                   "max pos. err. steady (m)", "saturated share steady", "thrust applied / strict bound",
                   "diverged"],
                  [[name, _num(m["rms_position_error_steady"], 4), _num(m["rms_heading_error_steady"], 4),
                    _num(m["max_position_error_steady"], 3), _num(m["saturated_share_steady"], 3),
                    _num(m["lower_bound_ratio"], 2), str(m["diverged"])] for name, m in c.items()])
    secs.append(Section("Tracking and effort", [track], anchor="tracking"))
    claims = Table(["claim", "ours", "reproduced"],
                   [[text, ours, "yes" if ok else "no"] for text, ours, ok in paper_claims(c)])
    secs.append(Section("The paper's claims", [claims], anchor="claims"))
    mech = (result.get("mechanisms") or {}).get("pefc")
    if mech:
        secs.append(Section("What the repaired PEFC's mechanisms do", [_mechanisms_text(mech)],
                            anchor="mechanisms"))
    why = "\n".join([
        "- The paper's damping, initial state, RBF centres, poor-contact redraw rate, AOFC "
        "gains and trigger constants are unpublished; ours are documented choices "
        "(docs/interpretation.md, docs/aofc.md).",
        _scale_text(result),
        "- The printed equations do not form a working controller; the PEFC here is the "
        "*repaired* variant (14 independent repairs); `--variant printed` runs the equations "
        "as printed.",
        "- PEFC and AOFC allocate through the fixed pseudo-inverse, whose rows sum to zero "
        "(G [1,1,1,1]^T = 0): the stuck thruster 3 is commanded as hard as the others, so "
        f"its command cannot fall to the paper's {_num(PAPER_TABLE2['pefc']['per_thruster'][2], 0)} N s.",
        _aofc_text(result),
        f"- Physics: with thruster 3 stuck, no allocation produces the required force for "
        f"{_num(lb['infeasible_duration'], 1)} s of the run ({_num(lb['infeasible_share'] * 100, 1)}%); "
        f"exact tracking costs at least {_num(lb['strict_applied'], 0)} N s of applied "
        f"thrust (strict bound) or {_num(lb['consistent_applied'], 0)} N s (consistent bound, "
        "which adds the start-up impulse, the reference's velocity jumps and the force "
        "deficits made up later).",
    ])
    secs.append(Section("Why the numbers differ", [why], anchor="why"))
    secs.append(Section("How we read the paper", [
        "The readings this report depends on; each is argued in the document named "
        "(docs/ of the source tree).", _interpretation_table(result)], anchor="interpretation"))
    figs = [Figure(Path(figures_dir) / fname if figures_dir is not None else fname, caption=title)
            for fname, title in FIGURES]
    secs.append(Section("Figures", [*figs, f"Wall time of the study: {result['wall_time_s']:.1f} s."],
                        anchor="figures"))
    return secs


def report_title(result: dict) -> str:
    return "Reproduction of the paper's simulation study"


def report_intro(result: dict) -> str:
    return (f"Scenario `{result['scenario']}`, {result['seeds']} noise seed(s), generated by "
            "`marine-ftc reproduce`. Every number below comes from this run, except the paper's "
            "published values (marked *paper*). See `docs/interpretation.md` for each reading of the paper.")


def report_markdown(result: dict) -> str:
    """Plain statement of what we reproduce and what not, with the table and figures."""
    lines = [f"# {report_title(result)}", "", report_intro(result), ""]
    for sec in report_sections(result):
        lines += [f"## {sec.title}", ""]
        for b in sec.blocks:
            if isinstance(b, Figure):
                lines.append(f"![{b.caption}]({Path(b.image).name})")
                continue
            if lines[-1] != "":
                lines.append("")
            lines += _table_md(b) if isinstance(b, Table) else [b]
            lines.append("")
        if lines[-1] != "":
            lines.append("")
    return "\n".join(lines) + "\n"
