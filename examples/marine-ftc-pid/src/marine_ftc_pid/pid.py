"""PID with the nominal model and pseudo-inverse allocation: a plain-Python marine-ftc controller.

The class is itself the builder marine-ftc calls: ``PIDController(params, ctx, variant)``,
``params`` the validated ``[controller.params]`` (:class:`~marine_ftc_pid.gains.PIDGains`).
"""

from __future__ import annotations

import math

import numpy as np

from marine_ftc_pid.gains import PIDGains


class PIDController:
    """PID on the pose error + nominal model + pseudo-inverse allocation, clipped to the limits"""

    params_model = PIDGains
    variants = ("default",)
    diagnostic_names = ("int_ex", "int_ey", "int_epsi")

    def __init__(self, params: PIDGains | None = None, ctx=None, variant: str = "default"):
        self.gains = params if params is not None else PIDGains()
        self.name = type(self).registered_name
        self.G = np.asarray(ctx.G, dtype=float)
        self.theta_max = np.asarray(ctx.theta_max, dtype=float) * np.ones(self.G.shape[1])
        self.n_thrusters = self.G.shape[1]
        self.sample_time = float(ctx.sample_time)
        self.plant = np.asarray(ctx.plant, dtype=float)
        self.g_pinv = np.linalg.pinv(self.G)
        self._rows = self.g_pinv.tolist()  # per-tick arithmetic on floats, not NumPy scalars
        self._limits = self.theta_max.tolist()
        self.integral = [0.0, 0.0, 0.0]

    registered_name = "pid"

    def reset(self) -> None:
        self.integral = [0.0, 0.0, 0.0]

    def force(self, state, ref) -> tuple[float, float, float]:
        """The generalized force (body frame) the PID asks for; updates the integral."""
        g = self.gains
        x, y, psi, u, v, r = state.tolist()
        ref = ref.tolist()
        c, s = math.cos(psi), math.sin(psi)
        e = (ref[0] - x, ref[1] - y, math.remainder(ref[2] - psi, 2.0 * math.pi))
        de = (ref[3] - (u * c - v * s), ref[4] - (u * s + v * c), ref[5] - r)
        lim = g.integral_limit
        acc = [0.0, 0.0, 0.0]
        for a in range(3):
            self.integral[a] = min(max(self.integral[a] + e[a] * self.sample_time, -lim), lim)
            acc[a] = g.kp[a] * e[a] + g.ki[a] * self.integral[a] + g.kd[a] * de[a]
            if g.model_compensation:
                acc[a] += ref[6 + a]
        # earth -> body: nu_dot = R^T eta_ddot - r S nu (S nu = (-v, u, 0))
        bu = c * acc[0] + s * acc[1] + r * v
        bv = -s * acc[0] + c * acc[1] - r * u
        p = self.plant
        tau = [p[0] * bu, p[1] * bv, p[2] * acc[2]]
        if g.model_compensation:  # M nu_dot = tau + d - f(nu)  ->  tau = M nu_dot + f(nu)
            tau[0] += -p[1] * v * r - (p[3] + p[4] * abs(u)) * u
            tau[1] += p[0] * u * r - (p[5] + p[6] * abs(v)) * v
            tau[2] += (p[1] - p[0]) * u * v - (p[7] + p[8] * abs(r)) * r
        return tau[0], tau[1], tau[2]

    def allocate(self, tau) -> tuple[np.ndarray, tuple[float, ...]]:
        """Thrust for ``tau``: G^+ tau, clipped to +-theta_max; no extra diagnostics."""
        t0, t1, t2 = tau
        out = [min(max(a * t0 + b * t1 + c * t2, -lim), lim)
               for (a, b, c), lim in zip(self._rows, self._limits, strict=True)]
        return np.array(out), ()

    def step(self, t: float, state: np.ndarray, reference: np.ndarray):
        theta, extra = self.allocate(self.force(state, reference))
        return theta, np.array([*self.integral, *extra])
