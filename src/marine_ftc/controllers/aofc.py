"""AOFC baseline (placeholder being written; see issue 5). KIND = 2."""

from __future__ import annotations

from numba import njit
from pydantic import BaseModel, ConfigDict

KIND = 2


class AOFCConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


@njit(cache=True)
def aofc_step(p, s, t, x, ref, cmd, diag):
    for i in range(cmd.shape[0]):
        cmd[i] = 0.0
