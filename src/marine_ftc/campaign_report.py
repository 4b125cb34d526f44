"""Deprecated: import from marine_ftc.campaign.

The campaign report now lives in :mod:`marine_ftc.campaign.report` (survival, distributions,
Markdown, the rich table), :mod:`marine_ftc.campaign.plots` (the plots) and
:func:`marine_ftc.campaign.runner.write_report`; this module re-exports their public names.
"""

from marine_ftc.campaign.plots import write_plots
from marine_ftc.campaign.report import (
    CONTROLLER_HEADER,
    DISTRIBUTIONS,
    QUANTILES,
    SHORT_HEADER,
    Z95,
    compare_table,
    console,
    controller_rows,
    fault_columns,
    summarize,
    summary_markdown,
    survived,
    wilson_interval,
)
from marine_ftc.campaign.runner import write_report

__all__ = [
    "CONTROLLER_HEADER",
    "DISTRIBUTIONS",
    "QUANTILES",
    "SHORT_HEADER",
    "Z95",
    "compare_table",
    "console",
    "controller_rows",
    "fault_columns",
    "summarize",
    "summary_markdown",
    "survived",
    "wilson_interval",
    "write_plots",
    "write_report",
]
