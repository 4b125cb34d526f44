"""The PID of :mod:`marine_ftc_pid.pid` with a box-constrained weighted least-squares allocator:

    min_theta  |W^(1/2) (G theta - tau)|^2 + lambda |theta|^2   s.t.  -theta_max <= theta <= theta_max

solved by ``scipy.optimize.lsq_linear`` (bounded-variable least squares). Unlike clipping
``G^+ tau``, it redistributes what a saturated thruster cannot give over the others and keeps
the yaw moment first (``axis_weight``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import lsq_linear

from marine_ftc_pid.pid import PIDController


class QPController(PIDController):
    """PID + box-constrained weighted least-squares allocation (scipy lsq_linear)"""

    registered_name = "pid-qp"
    diagnostic_names = (*PIDController.diagnostic_names, "allocation_residual")

    def __init__(self, params=None, ctx=None, variant: str = "default"):
        super().__init__(params, ctx, variant)
        w = np.sqrt(np.asarray(self.gains.axis_weight, dtype=float))
        n = self.n_thrusters
        self._w = w
        self._A = np.vstack([w[:, None] * self.G, math.sqrt(self.gains.thrust_weight) * np.eye(n)])
        self._b = np.zeros(3 + n)
        self._bounds = (-self.theta_max, self.theta_max)

    def allocate(self, tau):
        self._b[:3] = self._w * np.asarray(tau)
        sol = lsq_linear(self._A, self._b, bounds=self._bounds, method="bvls")
        theta = np.clip(sol.x, -self.theta_max, self.theta_max)
        residual = float(np.linalg.norm(self.G @ theta - np.asarray(tau)))
        return theta, (residual,)
