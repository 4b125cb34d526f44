"""Every error type the tool reports to a user. The CLI maps each to its exit code and prints
one line per problem, never a traceback.

Errors are constructed whole: a :class:`ConfigError` carries every problem it found in
``lines`` (``"field: problem"`` each), the first of which is also its ``field`` and ``problem``.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence


class MarineFTCError(Exception):
    """Base class of every error the tool reports to a user."""

    exit_code = 1

    @property
    def lines(self) -> tuple[str, ...]:
        """One line per problem (the message, unless a subclass knows more)."""
        return (str(self),)


class ConfigError(MarineFTCError, ValueError):
    """A scenario, campaign file or option is invalid; ``field`` names the offending key.

    ``lines`` lists every problem found (``"field: problem"``); by default the one given.
    """

    exit_code = 2

    def __init__(self, field: str, problem: str, lines: Sequence[str] = ()):
        self.field = field
        self.problem = problem
        first = f"{field}: {problem}" if field else problem
        self._lines = tuple(lines) or (first,)
        super().__init__(first)

    @property
    def lines(self) -> tuple[str, ...]:
        return self._lines

    @classmethod
    def from_lines(cls, lines: Sequence[str]) -> ConfigError:
        """An error from ``"field: problem"`` lines; the first names the field."""
        if not lines:
            raise ValueError("from_lines needs at least one line")
        field, _, problem = lines[0].partition(": ")
        return cls(field, problem, lines)


class DivergenceError(MarineFTCError):
    """A simulation left its bounds. The partial result is kept in ``result``."""

    exit_code = 3

    def __init__(self, time: float, signal: str, result=None):
        self.time = time
        self.signal = signal
        self.result = result
        super().__init__(f"simulation diverged at t = {time:.3f} s: signal '{signal}' blew up")


class CampaignError(MarineFTCError):
    """Campaign runs could not be executed (workers lost for good, cluster unreachable)."""

    exit_code = 1


class MissingDependency(MarineFTCError, ImportError):
    """An optional dependency a feature needs is not installed; the message says which extra
    of ``marine-ftc`` provides it."""

    exit_code = 1

    def __init__(self, feature: str, module: str, extra: str):
        self.module = module
        self.extra = extra
        super().__init__(f"{feature} needs '{module}', which is not installed: "
                         f"pip install 'marine-ftc[{extra}]'")


def require(module: str, feature: str, extra: str):
    """Import optional ``module`` or raise :class:`MissingDependency` naming ``extra``."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependency(feature, module, extra) from None
