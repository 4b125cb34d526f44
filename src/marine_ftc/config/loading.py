"""From a dict, a file or a built-in name to a checked :class:`Scenario`."""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from marine_ftc.config.builtins import BUILTINS, builtin_scenario
from marine_ftc.config.checks import check_scenario
from marine_ftc.config.messages import pydantic_lines
from marine_ftc.config.scenario import Scenario
from marine_ftc.config.toml_io import read_toml
from marine_ftc.errors import ConfigError


def validate_scenario(data: dict) -> Scenario:
    """Validate a dict (parsed TOML) into a :class:`Scenario` and check it as a run would
    (:func:`~marine_ftc.config.checks.check_scenario`); raises :class:`ConfigError`."""
    try:
        sc = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ConfigError.from_lines(pydantic_lines(exc)) from None
    return check_scenario(sc)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file, or a built-in name."""
    p = Path(path)
    if not p.exists():
        if str(path) in BUILTINS:
            return builtin_scenario(str(path))
        raise ConfigError(str(path), "no such file and no built-in scenario of that name "
                          f"(built-ins: {', '.join(BUILTINS)})")
    return validate_scenario(read_toml(p))
