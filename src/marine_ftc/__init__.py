"""marine-ftc: fault-tolerant control of over-actuated underwater vehicles.

The public API, in the order data flows (see ``docs/architecture.md``):

- :mod:`marine_ftc.config` -- validated scenario files (TOML), their checks and the built-ins;
- :mod:`marine_ftc.vehicle`, :mod:`marine_ftc.thrusters`, :mod:`marine_ftc.faults`,
  :mod:`marine_ftc.disturbance`, :mod:`marine_ftc.reference` -- the plant and its inputs;
- :mod:`marine_ftc.controllers` -- baseline, PEFC/PFC and AOFC controllers;
- :mod:`marine_ftc.simulate` -- the fixed-step loop; its :func:`~marine_ftc.simulate.simulate`
  returns a :class:`SimulationResult` with an :class:`xarray.Dataset` of every signal;
- :mod:`marine_ftc.metrics` -- the KPI registry.
"""

import importlib

from marine_ftc import _numba_cache
from marine_ftc._version import __version__
from marine_ftc.errors import ConfigError, DivergenceError, MarineFTCError

#: numba's cache for this version of the source (None: the user's NUMBA_CACHE_DIR, or none)
NUMBA_CACHE = _numba_cache.configure()

__all__ = ["ConfigError", "DivergenceError", "MarineFTCError", "__version__"]


def __getattr__(name: str):  # lazy: importing numba kernels is not free
    if name == "simulate":  # the submodule: the attribute a package's import system gives it
        return importlib.import_module("marine_ftc.simulate")
    if name == "SimulationResult":
        return importlib.import_module("marine_ftc.simulate").SimulationResult
    if name in ("Scenario", "load_scenario", "builtin_scenario"):
        from marine_ftc import config as _config

        return getattr(_config, name)
    raise AttributeError(name)
