"""Error types. The CLI maps each to its own exit code and prints one line."""

from __future__ import annotations


class MarineFTCError(Exception):
    """Base class of every error the tool reports to a user."""

    exit_code = 1


class ConfigError(MarineFTCError):
    """A scenario or campaign file is invalid. ``field`` names the offending key."""

    exit_code = 2

    def __init__(self, field: str, problem: str):
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}" if field else problem)


class DivergenceError(MarineFTCError):
    """A simulation left its bounds. The partial result is kept in ``result``."""

    exit_code = 3

    def __init__(self, time: float, signal: str, result=None):
        self.time = time
        self.signal = signal
        self.result = result
        super().__init__(f"simulation diverged at t = {time:.3f} s: signal '{signal}' blew up")
