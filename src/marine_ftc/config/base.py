"""Shared pieces of every config model: frozen, strict, finite; small typed aliases."""

from __future__ import annotations

from typing import Annotated

from pydantic import ConfigDict, Field

#: every config model: unknown keys are errors, values are frozen and finite
FROZEN = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

Triple = tuple[float, float, float]
NonNegative = Annotated[float, Field(ge=0)]
