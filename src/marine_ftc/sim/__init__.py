"""The simulation layer: a scenario compiled to tables (:mod:`.inputs`), the compiled loop over
small named bundles (:mod:`.kernels`), running and results (:mod:`.run`), the dataset
(:mod:`.dataset`)."""

from marine_ftc.sim.dataset import build_dataset
from marine_ftc.sim.inputs import RunTables, SimulationInputs, compile_scenario, compile_tables, control_context
from marine_ftc.sim.kernels import Plant, PlantWork, RunLogs, TickLog, advance, check_state, run_loop
from marine_ftc.sim.run import SimulationResult, run_inputs, simulate

__all__ = ["Plant", "PlantWork", "RunLogs", "RunTables", "SimulationInputs", "SimulationResult", "TickLog",
           "advance", "build_dataset", "check_state", "compile_scenario", "compile_tables", "control_context",
           "run_inputs", "run_loop", "simulate"]
