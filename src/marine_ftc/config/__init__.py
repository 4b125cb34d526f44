"""The config layer: pure pydantic descriptions of everything a run needs, their cross-field
checks, error messages, TOML in and out, and the built-in scenarios. It never imports numba
(``marine-ftc check`` and every schema test stay fast)."""

from marine_ftc.config.builtins import BUILTINS, builtin_scenario
from marine_ftc.config.checks import check_scenario, check_semantics
from marine_ftc.config.controllers import (
    CATALOGUE,
    AOFCConfig,
    BaselineConfig,
    ControllerConfig,
    ControllerEntry,
    FaultAwareConfig,
    ObserverConfig,
    PEFCConfig,
    RBFConfig,
    RepairsConfig,
    TriggerConfig,
    controller_problems,
    pefc_fa_defaults,
    printed_config,
    resolve_variant,
)
from marine_ftc.config.faults import (
    FAULT_KINDS,
    Fault,
    Interruption,
    LossOfEffectiveness,
    Normal,
    PoorContact,
    Stuck,
    paper_faults,
)
from marine_ftc.config.loading import load_scenario, validate_scenario
from marine_ftc.config.messages import pydantic_lines
from marine_ftc.config.references import REF_NAMES, Circle, Lawnmower, Line, Reference, Station, Trapezoid
from marine_ftc.config.scenario import Scenario
from marine_ftc.config.sections import (
    PAPER_G,
    PAPER_THETA_MAX,
    PLANT_FIELDS,
    DisturbanceConfig,
    DivergenceConfig,
    InitialState,
    KinematicConfig,
    SimulationConfig,
    ThrusterConfig,
    VehicleConfig,
)
from marine_ftc.config.toml_io import read_toml, to_toml

__all__ = [
    "BUILTINS",
    "CATALOGUE",
    "FAULT_KINDS",
    "PAPER_G",
    "PAPER_THETA_MAX",
    "PLANT_FIELDS",
    "REF_NAMES",
    "AOFCConfig",
    "BaselineConfig",
    "Circle",
    "ControllerConfig",
    "ControllerEntry",
    "DisturbanceConfig",
    "DivergenceConfig",
    "Fault",
    "FaultAwareConfig",
    "InitialState",
    "Interruption",
    "KinematicConfig",
    "Lawnmower",
    "Line",
    "LossOfEffectiveness",
    "Normal",
    "ObserverConfig",
    "PEFCConfig",
    "PoorContact",
    "RBFConfig",
    "Reference",
    "RepairsConfig",
    "Scenario",
    "SimulationConfig",
    "Station",
    "Stuck",
    "ThrusterConfig",
    "Trapezoid",
    "TriggerConfig",
    "VehicleConfig",
    "builtin_scenario",
    "check_scenario",
    "check_semantics",
    "controller_problems",
    "load_scenario",
    "paper_faults",
    "pefc_fa_defaults",
    "printed_config",
    "pydantic_lines",
    "read_toml",
    "resolve_variant",
    "to_toml",
    "validate_scenario",
]
