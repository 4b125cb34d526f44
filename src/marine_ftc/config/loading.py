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


def validate_scenario(data: dict, controller: str | None = None, variant: str | None = None) -> Scenario:
    """Validate a dict (parsed TOML) into a :class:`Scenario` and check it as a run with
    ``controller`` (default: the scenario's own) would be checked
    (:func:`~marine_ftc.config.checks.check_scenario`); raises :class:`ConfigError`."""
    try:
        sc = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ConfigError.from_lines(pydantic_lines(exc)) from None
    return check_scenario(sc, controller, variant)


def load_scenario(path: str | Path, controller: str | None = None, variant: str | None = None) -> Scenario:
    """Read and validate a TOML scenario file, or a built-in name, for a run with ``controller``
    (default: the scenario's own)."""
    p = Path(path)
    if not p.exists():
        if str(path) in BUILTINS:
            return check_scenario(builtin_scenario(str(path)), controller, variant)
        raise ConfigError(str(path), "no such file and no built-in scenario of that name "
                          f"(built-ins: {', '.join(BUILTINS)})")
    return validate_scenario(read_toml(p), controller, variant)
