"""PEFC, PFC and PEFC-FA: the Python class and builders (:mod:`.controller`), the stage
kernels (:mod:`.stages`, :mod:`.fault_aware_stages`) and the loop that runs them
(:mod:`.kernel`)."""

from __future__ import annotations

from marine_ftc.config.controllers import (
    FaultAwareConfig,
    ObserverConfig,
    PEFCConfig,
    RBFConfig,
    RepairsConfig,
    TriggerConfig,
    pefc_fa_defaults,
    printed_config,
)
from marine_ftc.controllers.pefc.controller import (
    PEFCController,
    build_pefc,
    build_pefc_fa,
    build_pfc,
    diagnostic_names,
)
from marine_ftc.controllers.pefc.kernel import KIND, pefc_step

__all__ = ["KIND", "FaultAwareConfig", "ObserverConfig", "PEFCConfig", "PEFCController", "RBFConfig",
           "RepairsConfig", "TriggerConfig", "build_pefc", "build_pefc_fa", "build_pfc", "diagnostic_names",
           "pefc_fa_defaults", "pefc_step", "printed_config"]
