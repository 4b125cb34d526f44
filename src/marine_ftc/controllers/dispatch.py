"""One entry point for every compiled controller kernel, selected by an integer ``kind``.

The simulation loop calls :func:`controller_step`; numba compiles the branch table once and
caches it.  A new compiled controller exports a ``KIND`` constant from its module, adds it to
:data:`KINDS` and adds its branch here; its fields are declared in :mod:`.layout`.

Note: numba's cache does not notice edits to a callee in another module; after editing a
kernel, delete the ``__pycache__/*.nbi|*.nbc`` files (``make clean-cache``) or touch this file.
A kernel compiled against an older layout declaration refuses the arrays packed for the new
one (status ``STATUS_BAD_LAYOUT``) instead of reading the wrong fields.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from marine_ftc.controllers.aofc import KIND as AOFC_KIND
from marine_ftc.controllers.aofc import aofc_step
from marine_ftc.controllers.baseline import KIND as BASELINE_KIND
from marine_ftc.controllers.baseline import baseline_step
from marine_ftc.controllers.layout import STATUS_OK, STATUS_UNKNOWN_KIND
from marine_ftc.controllers.pefc import KIND as PEFC_KIND
from marine_ftc.controllers.pefc import pefc_step

#: every kind :func:`controller_step` runs
KINDS = frozenset((BASELINE_KIND, PEFC_KIND, AOFC_KIND))
assert len(KINDS) == 3, "two compiled controllers share a KIND"


@njit(cache=True)
def controller_step(kind, p, s, t, x, ref, cmd, diag):
    """Run kernel ``kind`` on parameters ``p`` and state ``s`` (mutated); fill cmd and diag.

    Returns ``STATUS_OK`` (0); ``STATUS_UNKNOWN_KIND`` (1) for a kind no kernel has, and
    ``STATUS_BAD_LAYOUT`` (2) for arrays not packed for the kernel's layout: then ``cmd`` is
    NaN, so that nothing moves silently (the loop reports a non-finite command).
    """
    if kind == BASELINE_KIND:
        status = baseline_step(p, s, t, x, ref, cmd, diag)
    elif kind == PEFC_KIND:
        status = pefc_step(p, s, t, x, ref, cmd, diag)
    elif kind == AOFC_KIND:
        status = aofc_step(p, s, t, x, ref, cmd, diag)
    else:
        status = STATUS_UNKNOWN_KIND
    if status != STATUS_OK:
        for i in range(cmd.shape[0]):
            cmd[i] = np.nan
    return status
