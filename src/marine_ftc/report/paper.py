"""The paper's side of the study: its Table 2 as published, its claims and the thresholds we
hold them to, and the Markdown of ``table2.md`` and ``report.md``."""

from __future__ import annotations

from marine_ftc.formatting import fmt_number
from marine_ftc.report.figures import FIGURES

#: Table 2 of the paper, as published.
PAPER_TABLE2 = {
    "pefc": {"per_thruster": [14340.16, 3955.78, 784.06, 6720.86], "total": 25800.88,
             "saving_ratio": 0.7105, "update_frequency": 0.25},
    "aofc": {"per_thruster": [11313.94, 8945.63, 3286.18, 12770.23], "total": 36316.00,
             "saving_ratio": 1.00, "update_frequency": 1.00},
}

#: the claims and their thresholds: PEFC's thrust output (command reading) and update
#: frequency as a share of AOFC's are at most the paper's (Table 2); PEFC's steady RMS position
#: error is at most this multiple of PFC's ("event triggering barely changes tracking")
CLAIM_THRUST_SHARE = 0.7105
CLAIM_UPDATE_SHARE = 0.25
CLAIM_PFC_TRACKING_RATIO = 1.2
#: slack of the share comparisons (rounding of the published percentages)
CLAIM_TOLERANCE = 1e-9


def _num(x, nd=2) -> str:
    """A number with thousands separators and ``nd`` decimals; ``n/a`` when missing."""
    return fmt_number(x, f",.{nd}f", missing="n/a")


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
        lines.append(f"| {name.upper()} (paper) | " + " | ".join(_num(v) for v in pt)
                     + f" | {_num(row['total'])} | {row['saving_ratio'] * 100:.2f}% | "
                     f"{row['update_frequency'] * 100:.0f}% |")
    ctrl = result["controllers"]
    aofc = ctrl.get("aofc")
    for reading in ("command", "applied"):
        for name, m in ctrl.items():
            pt = m[f"thrust_{reading}"]
            tot = m[f"thrust_{reading}_total"]
            ratio = tot / aofc[f"thrust_{reading}_total"] if aofc else None
            lines.append(f"| {name.upper()} (ours, {reading}) | " + " | ".join(_num(v) for v in pt)
                         + f" | {_num(tot)} | {_num(ratio * 100 if ratio else None)}% | "
                         f"{m['update_frequency'] * 100:.1f}% |")
    lb = result["lower_bound"]
    for reading in ("command", "applied"):
        pt = lb[f"strict_{reading}_per_thruster"]
        lines.append(f"| lower bound (strict, {reading}) | " + " | ".join(_num(v) for v in pt)
                     + f" | {_num(lb[f'strict_{reading}'])} | | |")
    lines += ["", f"Lower bound: strict applied {_num(lb['strict_applied'])} N s, consistent applied "
              f"{_num(lb['consistent_applied'])} N s; no allocation can produce the required force "
              f"for {_num(lb['infeasible_duration'], 1)} s "
              f"({_num(lb['infeasible_share'] * 100, 1)}% of the run)."]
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
        lines.append(f"| {name} | {_num(m['rms_position_error_steady'], 4)} | "
                     f"{_num(m['rms_heading_error_steady'], 4)} | {_num(m['max_position_error_steady'], 3)} | "
                     f"{_num(m['saturated_share_steady'], 3)} | {_num(m['lower_bound_ratio'], 2)} | "
                     f"{m['diverged']} |")
    lines += ["", "## The paper's claims", ""]
    claims = paper_claims(c)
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
              f"{_num(lb['infeasible_duration'], 1)} s of the run ({_num(lb['infeasible_share'] * 100, 1)}%); "
              f"exact tracking costs at least {_num(lb['strict_applied'], 0)} N s of applied "
              f"thrust (strict bound) or {_num(lb['consistent_applied'], 0)} N s (consistent bound, "
              "which adds the start-up impulse, the reference's velocity jumps and the force "
              "deficits made up later).", ""]
    lines += ["## Figures", ""]
    for fname, title in FIGURES:
        lines.append(f"![{title}]({fname})")
    lines.append("")
    lines.append(f"Wall time of the study: {result['wall_time_s']:.1f} s.")
    return "\n".join(lines) + "\n"
