"""Reports of runs and of the paper's study: number formatting, the figures, the paper's numbers.

- :mod:`~marine_ftc.formatting`: the number formatter and the JSON default for numpy;
- :mod:`~marine_ftc.report.figures`: Figs 5-12 of the study, one function each, and the
  one-run summary figure;
- :mod:`~marine_ftc.report.paper`: the paper's Table 2, its claims and thresholds,
  ``table2.md``, ``report.md`` and the sections of ``report.html``;
- :mod:`~marine_ftc.report.readings`: the report's numbers that are not registry metrics (the
  zeta x command reading, what PEFC's mechanisms do, the scenario's cruise force);
- :mod:`~marine_ftc.report.html`: one self-contained HTML page from sections (also for other
  tools' reports).

The study itself (runs, seeds, lower bound, files) is :mod:`marine_ftc.reproduce`.
"""

from marine_ftc.formatting import fmt_number, json_default
from marine_ftc.report.figures import BUILDERS, FIGURES, STYLES, decimate, make_figures, summary_figure
from marine_ftc.report.paper import (
    CLAIM_PFC_TRACKING_RATIO,
    CLAIM_THRUST_SHARE,
    CLAIM_TOLERANCE,
    CLAIM_UPDATE_SHARE,
    PAPER_TABLE2,
    paper_claims,
    report_markdown,
    table2_markdown,
)

__all__ = [
    "BUILDERS",
    "CLAIM_PFC_TRACKING_RATIO",
    "CLAIM_THRUST_SHARE",
    "CLAIM_TOLERANCE",
    "CLAIM_UPDATE_SHARE",
    "FIGURES",
    "PAPER_TABLE2",
    "STYLES",
    "decimate",
    "fmt_number",
    "json_default",
    "make_figures",
    "paper_claims",
    "report_markdown",
    "summary_figure",
    "table2_markdown",
]
