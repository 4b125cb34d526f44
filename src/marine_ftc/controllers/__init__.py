"""Controllers: a registry of names -> builders, and the protocol in :mod:`.base`.

Every registered controller shares the kinematic loop (Eqs. 5-7) and the vehicle's nominal
model; its own gains come from the scenario's ``[controller.<name>]`` table.
"""

from __future__ import annotations

from collections.abc import Callable

from marine_ftc.controllers.base import CompiledController, check_controller
from marine_ftc.controllers.common import ControlContext

#: name -> (config attribute on ControllerConfig, builder(config_section, ctx, variant), doc)
REGISTRY: dict[str, tuple[str, Callable, str]] = {}


def register(name: str, section: str, builder: Callable, doc: str) -> None:
    REGISTRY[name] = (section, builder, doc)


def _baseline(cfg, ctx, variant):
    from marine_ftc.controllers.baseline import BaselineController

    if variant not in (None, "default"):
        raise ValueError(f"controller 'baseline' has no variant '{variant}'")
    return BaselineController(cfg, ctx)


register("baseline", "baseline", _baseline,
         "backstepping on Eqs. 5-7 + nominal model + pseudo-inverse allocation (not from the paper)")


def build_controller(name: str, controller_cfg, ctx: ControlContext, variant: str | None = None):
    """Instantiate registered controller ``name`` from the scenario's controller section."""
    _load_optional()
    if name not in REGISTRY:
        raise KeyError(name)
    section, builder, _ = REGISTRY[name]
    return builder(getattr(controller_cfg, section), ctx, variant)


def _load_optional() -> None:
    """Import controller modules that register themselves (kept lazy for start-up time)."""
    import importlib

    for mod in ("marine_ftc.controllers.pefc", "marine_ftc.controllers.aofc"):
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:  # not written yet
            if exc.name != mod:
                raise


def controller_names() -> list[str]:
    _load_optional()
    return sorted(REGISTRY)


__all__ = ["REGISTRY", "CompiledController", "ControlContext", "build_controller",
           "check_controller", "controller_names", "register"]
