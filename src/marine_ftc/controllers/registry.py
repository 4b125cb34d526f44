"""The controller registry: name -> config section, builder, description, variants.

The built-in controllers are declared once, as data, in
:data:`marine_ftc.config.controllers.CATALOGUE` (so that ``marine-ftc check`` knows every name
and checks its gains without loading a kernel); their modules are imported only when a
controller is built. :func:`register` adds a controller at run time, the same way.

A controller from outside the package is named ``"package.module:attr"`` or by the name an
installed package gives it in the ``marine_ftc.controllers`` entry points
(:func:`marine_ftc.config.controllers.external_controller`); its builder receives the
scenario's ``[controller.params]`` table (validated by its ``params_model`` if it has one).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from marine_ftc.config.controllers import (
    CATALOGUE,
    ControllerEntry,
    controller_entry,
    controller_problems,
    known_controllers,
    section_config,
)
from marine_ftc.controllers.base import check_controller
from marine_ftc.errors import ConfigError

#: the live registry (the catalogue itself: one table for built-ins and added controllers)
REGISTRY: dict[str, ControllerEntry] = CATALOGUE


def register(name: str, section: str, builder: str | Callable, doc: str,
             variants: tuple[str, ...] = ("default",), params_model=None) -> None:
    """Add controller ``name``: gains from ``[controller.<section>]`` (``"params"`` for the
    free table, validated by ``params_model`` if given), built by ``builder`` (a callable
    ``(section_config, ctx, variant) -> controller`` or ``"module:function"``)."""
    REGISTRY[name] = ControllerEntry(section, builder, doc, tuple(variants), params_model)


def controller_names() -> list[str]:
    """Every registered controller and every installed one (entry points), sorted."""
    return known_controllers()


def _resolve(builder: str | Callable) -> Callable:
    if callable(builder):
        return builder
    module, _, attr = builder.partition(":")
    return getattr(importlib.import_module(module), attr)


def build_controller(name: str, controller_cfg, ctx, variant: str | None = None):
    """Instantiate registered controller ``name`` from the scenario's controller section.

    Raises :class:`ConfigError` (a ``ValueError``) for an unknown name, an unknown variant or
    gains that do not fit the vehicle -- the same checks ``marine-ftc check`` applies.
    """
    lines = controller_problems(controller_cfg, name, variant, ctx.n_thrusters, ctx.sample_time)
    if lines:
        raise ConfigError.from_lines(lines)
    entry = controller_entry(name)
    variant = variant if variant is not None else entry.variants[0]
    ctrl = _resolve(entry.builder)(section_config(controller_cfg, entry), ctx, variant)
    if name not in REGISTRY:  # from outside the package: what it built must be a controller
        try:
            check_controller(ctrl, ctx.n_thrusters)
        except (TypeError, ValueError) as exc:
            raise ConfigError("controller.name", f"'{name}' built {type(ctrl).__name__}, which "
                              f"is not a controller: {exc}") from None
    return ctrl
