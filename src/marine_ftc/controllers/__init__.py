"""Controllers: the registry (:mod:`.registry`), the protocol and its checker (:mod:`.base`),
and one module per controller and per block of the paper's loop.

Every registered controller shares the kinematic loop (Eqs. 5-7) and what the vehicle's
model tells it; its own gains come from the scenario's ``[controller.<section>]`` table.
"""

from __future__ import annotations

from marine_ftc.controllers.base import CompiledController, check_controller
from marine_ftc.controllers.common import ControlContext
from marine_ftc.controllers.registry import REGISTRY, build_controller, controller_names, register

__all__ = ["REGISTRY", "CompiledController", "ControlContext", "build_controller",
           "check_controller", "controller_names", "register"]
