"""Deprecated: import from marine_ftc.report (the figures are :mod:`marine_ftc.report.figures`)."""

from marine_ftc.report.figures import decimate, summary_figure

__all__ = ["decimate", "summary_figure"]
