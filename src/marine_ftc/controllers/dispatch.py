"""One entry point for every compiled controller kernel, selected by an integer ``kind``.

The simulation loop calls :func:`controller_step`; numba compiles the branch table once and
caches it.  A new compiled controller adds its kernel here and its ``KIND`` constant.

Note: numba's cache does not notice edits to a callee in another module; after editing a
kernel, delete the ``__pycache__/*.nbi|*.nbc`` files (``make clean-cache``) or touch this file.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from marine_ftc.controllers.aofc import KIND as AOFC
from marine_ftc.controllers.aofc import aofc_step
from marine_ftc.controllers.baseline import KIND as BASELINE
from marine_ftc.controllers.baseline import baseline_step
from marine_ftc.controllers.pefc import KIND as PEFC
from marine_ftc.controllers.pefc import pefc_step

#: every kind the compiled loop knows
KINDS = (BASELINE, PEFC, AOFC)


@njit(cache=True)
def controller_step(kind, p, s, t, x, ref, cmd, diag):
    """Run kernel ``kind`` on parameters ``p`` and state ``s`` (mutated); fill cmd and diag.

    Returns 0, or 1 for an unknown kind (cmd is then NaN: nothing moves silently)."""
    if kind == BASELINE:
        baseline_step(p, s, t, x, ref, cmd, diag)
    elif kind == PEFC:
        pefc_step(p, s, t, x, ref, cmd, diag)
    elif kind == AOFC:
        aofc_step(p, s, t, x, ref, cmd, diag)
    else:
        for i in range(cmd.shape[0]):
            cmd[i] = np.nan
        return 1
    return 0
