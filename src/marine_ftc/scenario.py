"""Deprecated import path, kept for one release: scenarios live in :mod:`marine_ftc.config`
(schema, checks, TOML, built-ins) and their compilation to run inputs in
:mod:`marine_ftc.simulate`."""

from marine_ftc.config import (
    BUILTINS,
    AOFCConfig,
    BaselineConfig,
    ControllerConfig,
    DisturbanceConfig,
    DivergenceConfig,
    InitialState,
    KinematicConfig,
    PEFCConfig,
    Scenario,
    SimulationConfig,
    ThrusterConfig,
    VehicleConfig,
    builtin_scenario,
    check_scenario,
    check_semantics,
    load_scenario,
    pydantic_lines,
    read_toml,
    to_toml,
    validate_scenario,
)
from marine_ftc.simulate import compile_scenario, control_context

_pydantic_lines = pydantic_lines

__all__ = [
    "BUILTINS", "AOFCConfig", "BaselineConfig", "ControllerConfig", "DisturbanceConfig", "DivergenceConfig",
    "InitialState", "KinematicConfig", "PEFCConfig", "Scenario", "SimulationConfig", "ThrusterConfig",
    "VehicleConfig", "builtin_scenario", "check_scenario", "check_semantics", "compile_scenario",
    "control_context", "load_scenario", "read_toml", "to_toml", "validate_scenario",
]
