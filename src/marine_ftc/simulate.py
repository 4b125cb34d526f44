"""Simulate a scenario: ``simulate(scenario, controller) -> SimulationResult``.

The public entry point of the simulation layer, which lives in :mod:`marine_ftc.sim`
(inputs, the compiled loop, results, the dataset); this module re-exports it.
"""

from marine_ftc.sim import (
    Plant,
    PlantWork,
    RunLogs,
    RunTables,
    SimulationInputs,
    SimulationResult,
    TickLog,
    advance,
    build_dataset,
    check_state,
    compile_scenario,
    compile_tables,
    control_context,
    run_inputs,
    run_loop,
    simulate,
)
from marine_ftc.sim.kernels import DIV_COMMAND, DIV_DIAG0, DIV_UNKNOWN_CONTROLLER, plant_work, tick_log

__all__ = ["DIV_COMMAND", "DIV_DIAG0", "DIV_UNKNOWN_CONTROLLER", "Plant", "PlantWork", "RunLogs", "RunTables",
           "SimulationInputs", "SimulationResult", "TickLog", "advance", "build_dataset", "check_state",
           "compile_scenario", "compile_tables", "control_context", "plant_work", "run_inputs", "run_loop",
           "simulate", "tick_log"]
