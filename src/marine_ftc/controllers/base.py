"""The controller protocol, and compiled controllers that the simulation loop runs natively.

A controller is anything with::

    name: str
    n_thrusters: int
    diagnostic_names: tuple[str, ...]
    reset() -> None
    step(t, state, reference) -> (thrust_command (n,), diagnostics (len(diagnostic_names),))

``state`` is ``[x, y, psi, u, v, r]`` measured at the sample instant ``t`` and ``reference`` the
9-vector of :mod:`marine_ftc.reference`.  The command is held until the next sample.
A controller may also have ``reference_preview: float`` (s, default 0): it is then handed the
reference smoothed by a window that wide centred on ``t`` (:mod:`marine_ftc.preview`); with
``reference_itself: bool`` (default False) as well, an 18-vector: that smoothed reference, then
the reference itself (PEFC-FA's ``fallback_aofc_without_preview``).
Parameters live in the constructor, learned state is cleared by ``reset`` (scikit-learn style).

:class:`CompiledController` keeps parameters and state in flat float arrays and steps through its
numba kernel (selected by ``kind`` inside the compiled loop); :func:`marine_ftc.simulate.simulate`
then runs the whole loop compiled.  Any other object that satisfies the protocol runs through a
Python loop.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Controller(Protocol):
    """The controller protocol (see the module docstring); :func:`check_controller` checks it."""

    name: str
    n_thrusters: int
    diagnostic_names: tuple[str, ...]

    def reset(self) -> None: ...

    def step(self, t: float, state: np.ndarray,
             reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


class CompiledController:
    """A controller whose step is a numba kernel: ``kernel(p, s, t, x, ref, cmd, diag) -> status``
    on the flat parameter and state arrays. The compiled loop reaches the same kernel through
    :func:`marine_ftc.controllers.dispatch.controller_step` by ``kind`` (a KIND constant the
    controller's module exports and dispatch imports)."""

    kind: int = -1
    kernel = None  # the step kernel, as staticmethod(<njit function>)

    def __init__(self, name: str, params: np.ndarray, state0: np.ndarray, n_thrusters: int,
                 diagnostic_names: tuple[str, ...], config=None):
        if not isinstance(self.kind, int) or self.kind < 0 or self.kernel is None:
            raise ValueError(f"{type(self).__name__}: a compiled controller names its KIND and its "
                             "step kernel (class attributes `kind` and `kernel`)")
        self.name = name
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self._state0 = np.ascontiguousarray(state0, dtype=np.float64)
        self.n_thrusters = n_thrusters
        self.diagnostic_names = tuple(diagnostic_names)
        self.config = config
        #: s, the window of the reference this controller sees (its config's reference_preview)
        self.reference_preview = float(getattr(config, "reference_preview", 0.0))
        #: with a preview, whether it is also handed the reference itself (module docstring)
        self.reference_itself = False
        self.state = self._state0.copy()
        self._cmd = np.zeros(n_thrusters)
        self._diag = np.zeros(max(len(self.diagnostic_names), 1))

    def reset(self) -> None:
        self.state = self._state0.copy()

    def initial_state(self) -> np.ndarray:
        return self._state0.copy()

    def step(self, t: float, state: np.ndarray, reference: np.ndarray):
        """One sample through the class's own kernel (the compiled loop dispatches on ``kind``
        to the same function); a non-zero status (arrays not packed for the kernel's layout)
        gives a NaN command, as in the compiled loop."""
        status = self.kernel(self.params, self.state, float(t),
                             np.ascontiguousarray(state, dtype=np.float64),
                             np.ascontiguousarray(reference, dtype=np.float64), self._cmd, self._diag)
        if status != 0:
            self._cmd[:] = np.nan
        return self._cmd.copy(), self._diag[: len(self.diagnostic_names)].copy()


class KernelController:
    """A controller from outside the package whose step is its own numba kernel,
    ``kernel(p, s, t, x, ref, cmd, diag) -> status`` on flat parameter and state arrays (the
    signature of the built-in kernels). The compiled loop cannot reach it (it dispatches on
    the built-in ``KIND`` constants), so it runs in the Python loop, which calls ``kernel``
    once per tick straight into its buffers (no Python ``step`` in between); a non-zero
    status gives a NaN command (the run stops, signal ``command``).

    Subclass with ``kernel = staticmethod(<njit function>)``, or pass ``kernel=``.
    """

    kernel = None

    def __init__(self, name: str, params: np.ndarray, state0: np.ndarray, n_thrusters: int,
                 diagnostic_names: tuple[str, ...] = (), kernel=None):
        if kernel is not None:
            self.kernel = kernel
        if self.kernel is None:
            raise ValueError(f"{type(self).__name__}: give the step kernel (class attribute "
                             "`kernel` or the `kernel=` argument)")
        self.name = name
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self._state0 = np.ascontiguousarray(state0, dtype=np.float64)
        self.n_thrusters = int(n_thrusters)
        self.diagnostic_names = tuple(diagnostic_names)
        self.state = self._state0.copy()

    def reset(self) -> None:
        self.state = self._state0.copy()

    def step(self, t: float, state: np.ndarray, reference: np.ndarray):
        cmd = np.zeros(self.n_thrusters)
        diag = np.zeros(len(self.diagnostic_names))
        status = self.kernel(self.params, self.state, float(t),
                             np.ascontiguousarray(state, dtype=np.float64),
                             np.ascontiguousarray(reference, dtype=np.float64), cmd, diag)
        if status != 0:
            cmd[:] = np.nan
        return cmd, diag


def check_controller(controller, n_thrusters: int | None = None) -> None:
    """Verify an object against the controller protocol (like Gymnasium's env checker).

    Raises ``TypeError`` or ``ValueError`` naming what is wrong.
    """
    for attr in ("name", "n_thrusters", "diagnostic_names", "reset", "step"):
        if not hasattr(controller, attr):
            raise TypeError(f"controller lacks '{attr}'")
    if n_thrusters is not None and controller.n_thrusters != n_thrusters:
        raise ValueError(
            f"controller drives {controller.n_thrusters} thrusters, the vehicle has {n_thrusters}")
    controller.reset()
    x = np.zeros(6)
    ref = np.zeros(9)
    out = controller.step(0.0, x, ref)
    if not (isinstance(out, tuple) and len(out) == 2):
        raise TypeError("step must return (thrust_command, diagnostics)")
    cmd, diag = (np.asarray(o, dtype=float) for o in out)
    if cmd.shape != (controller.n_thrusters,):
        raise ValueError(f"command has shape {cmd.shape}, expected ({controller.n_thrusters},)")
    if diag.shape != (len(controller.diagnostic_names),):
        raise ValueError(
            f"diagnostics have shape {diag.shape}, expected ({len(controller.diagnostic_names)},)")
    if not all(math.isfinite(c) for c in cmd):
        raise ValueError("command is not finite at rest")
    controller.reset()
