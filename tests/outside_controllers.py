"""Controllers "from outside the package" the tests name as ``outside_controllers:<attr>``
(this directory is on ``sys.path`` under pytest): a builder that takes a free gains table, and
a module-level attribute that is not callable."""

from __future__ import annotations

import numpy as np


class _Hold:
    """Holds a constant thrust on every thruster (gains: ``thrust``, N)."""

    diagnostic_names = ()

    def __init__(self, thrust: float, n: int):
        self.name = "hold"
        self.n_thrusters = n
        self._cmd = np.full(n, thrust)

    def reset(self) -> None:
        pass

    def step(self, t, state, reference):
        return self._cmd, np.zeros(0)


def hold(params: dict, ctx, variant: str):
    """Constant thrust from a free [controller.params] table (no params_model)"""
    return _Hold(float(params.get("thrust", 0.0)), ctx.n_thrusters)


NOT_CALLABLE = 3


def wrong_size(params: dict, ctx, variant: str):
    """Builds a controller for one thruster too many"""
    return _Hold(0.0, ctx.n_thrusters + 1)
