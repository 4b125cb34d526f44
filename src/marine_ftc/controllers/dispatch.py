"""One entry point for every compiled controller kernel, selected by an integer ``kind``.

The simulation loop calls :func:`controller_step`; numba compiles the branch table once and
caches it.  A new compiled controller adds its kernel here and its ``KIND`` constant.

Note: numba's cache does not notice edits to a callee in another module; after editing a
kernel, delete the ``__pycache__/*.nbi|*.nbc`` files (``make clean-cache``) or touch this file.
"""

from __future__ import annotations

from numba import njit

from marine_ftc.controllers.aofc import aofc_step
from marine_ftc.controllers.baseline import baseline_step
from marine_ftc.controllers.pefc import pefc_step


@njit(cache=True)
def controller_step(kind, p, s, t, x, ref, cmd, diag):
    """Run kernel ``kind`` on parameters ``p`` and state ``s`` (mutated); fill cmd and diag."""
    if kind == 0:
        baseline_step(p, s, t, x, ref, cmd, diag)
    elif kind == 1:
        pefc_step(p, s, t, x, ref, cmd, diag)
    elif kind == 2:
        aofc_step(p, s, t, x, ref, cmd, diag)
    else:
        for i in range(cmd.shape[0]):
            cmd[i] = 0.0
