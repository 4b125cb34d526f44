"""PEFC / PFC (placeholder being written; see issue 3). KIND = 1."""

from __future__ import annotations

from numba import njit
from pydantic import BaseModel, ConfigDict

KIND = 1


class PEFCConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


@njit(cache=True)
def pefc_step(p, s, t, x, ref, cmd, diag):
    for i in range(cmd.shape[0]):
        cmd[i] = 0.0
