"""Number formatting and JSON conversion shared by every report: the campaign report, the
study (:mod:`marine_ftc.reproduce`) and the command line.  No dependency beyond numpy, so any
layer may use it."""

from __future__ import annotations

import math

import numpy as np


def fmt_number(x, spec: str = ".4g", missing: str = "-") -> str:
    """``format(x, spec)``, or ``missing`` for ``None`` and a non-finite float."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return missing
    return format(x, spec)


def json_default(o):
    """``json.dumps(..., default=json_default)``: numpy scalars as Python numbers, arrays as lists."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


__all__ = ["fmt_number", "json_default"]
