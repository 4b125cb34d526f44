"""The gains of every controller of this package: the scenario's ``[controller.params]``."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

Triple = tuple[float, float, float]


class PIDGains(BaseModel):
    """PID gains per axis (x, y in the earth frame, heading), as accelerations: the command is
    ``M (a_d + kp e + ki int e + kd de) + f(x)`` rotated into the body frame."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    kp: Triple = Field(default=(0.25, 0.25, 0.5), description="1/s^2, per axis")
    ki: Triple = Field(default=(0.01, 0.01, 0.02), description="1/s^3, per axis; 0 disables")
    kd: Triple = Field(default=(1.0, 1.0, 1.4), description="1/s, per axis")
    integral_limit: float = Field(default=2.0, gt=0, description="clamp on |int e dt|, m s (rad s)")
    model_compensation: bool = Field(default=True, description="add the nominal f(x) and M a_d")
    # QP allocation (pid-qp only)
    axis_weight: Triple = Field(default=(1.0, 1.0, 4.0),
                                description="weights of the surge, sway, yaw force residuals")
    thrust_weight: float = Field(default=1e-4, ge=0, description="weight of |theta|^2 (regularisation)")

    @model_validator(mode="after")
    def _signs(self):
        for name in ("kp", "kd", "axis_weight"):
            for j, g in enumerate(getattr(self, name)):
                if g <= 0:
                    raise ValueError(f"{name}[{j}] must be > 0")
        if any(g < 0 for g in self.ki):
            raise ValueError("ki must be >= 0")
        return self

    def problems(self, n_thrusters: int, sample_time: float) -> list[tuple[str, str]]:
        """Checks that need the sample time: the explicit Euler of the derivative term is
        stable only for kd * sample_time < 2."""
        return [(f"kd[{j}]", f"kd[{j}] * sample_time = {g * sample_time:.3g} >= 2: the "
                 "discretised derivative term is unstable")
                for j, g in enumerate(self.kd) if g * sample_time >= 2.0]
