"""Example controllers for marine-ftc, from outside the package.

- ``marine_ftc_pid.pid:PIDController`` (entry point ``pid``): PID on the pose error with the
  nominal model, pseudo-inverse allocation, clipped to the thrust limits (plain Python);
- ``marine_ftc_pid.qp:QPController`` (``pid-qp``): the same law, box-constrained weighted
  least-squares allocation (``scipy.optimize.lsq_linear``);
- ``marine_ftc_pid.compiled:build`` (``pid-numba``): the PID as a numba kernel stepped by
  marine-ftc's loop (:class:`marine_ftc.controllers.base.KernelController`).

Their gains are ``[controller.params]`` of the scenario, validated by :class:`PIDGains`.
Nothing is imported here, so naming one controller loads only its own module.
"""

__version__ = "0.1.0"
