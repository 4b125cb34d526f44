"""The gain-scaling rule: a controller's gains (and a scenario's forces) carried from one
vehicle to another by physical ratios (docs/realism.md, "BlueROV2 Heavy").

Every gain has units made of a time, a speed, an axis inertia and a thrust; the rule rescales
each unit by the ratio of the two vehicles' (or the caller's) scales, so that every term of
every control law keeps its size relative to the vehicle (a gain in 1/s is divided by the time
ratio, a force gain is multiplied by the axis inertia ratio over the time ratio, a threshold in
N by the thrust-limit ratio, ...). The scales, target over source:

- ``time_scale`` ``s_t`` (given): the ratio of closed-loop time constants; 1 keeps the
  bandwidth (and the sample time, which is never scaled: it is the computer's, not the plant's);
- ``speed_scale`` ``s_v`` (given): the ratio of the linear speeds (m/s); lengths scale by
  ``s_t s_v``; angles never scale, so an angular rate scales by ``1/s_t``;
- ``r_m`` per axis: ``m_ii`` ratio (kg, kg, kg m^2), from the vehicles;
- ``r_theta``: the thrust-limit ratio (mean theta_max), from the vehicles; quantities read in
  the virtual-input domain of the projection (Eq. 15) map through the fraction of
  ``theta_max`` they stand for;
- ``A_a`` per axis: the thrust-authority ratio (largest acceleration the thrusters give,
  ``sum_i |G_ai| theta_max_i / m_ii``), from the vehicles: the scale of the disturbances a
  vehicle meets (:func:`scale_scenario` scales the disturbance forces by the capacity ratio),
  so bounds on a disturbance acceleration (the observer's clamps, the baseline's integral
  clamp) follow it, not ``s_v / s_t`` (the motion's acceleration).

:data:`RULES` states, per config model and field, the units and the rule, and holds the
function that applies it; a test holds it complete (every field of every controller model).
With equal vehicles and unit scales the rule is the identity. Pure Python/NumPy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel

from marine_ftc.config.checks import check_scenario
from marine_ftc.config.controllers import (
    AOFCConfig,
    BaselineConfig,
    ControllerConfig,
    FaultAwareConfig,
    ObserverConfig,
    PEFCConfig,
    RBFConfig,
    RepairsConfig,
    TriggerConfig,
)
from marine_ftc.config.faults import Stuck
from marine_ftc.config.scenario import Scenario
from marine_ftc.config.sections import (
    DisturbanceConfig,
    DivergenceConfig,
    InitialState,
    KinematicConfig,
    SimulationConfig,
    WaterCurrentConfig,
)
from marine_ftc.config.sensing import ModelConfig
from marine_ftc.config.vehicles import VEHICLES, Vehicle, vehicle_of
from marine_ftc.errors import ConfigError


@dataclass(frozen=True)
class Scales:
    """Target-over-source ratios of the two vehicles and the caller's time and speed scales."""

    time: float  # s_t
    speed: float  # s_v
    inertia: tuple[float, float, float]  # r_m per axis
    thrust: float  # r_theta (mean theta_max)
    theta_from: np.ndarray  # per-thruster limits, N
    theta_to: np.ndarray
    drive_from: np.ndarray  # ||G_i|| theta_max_i / min m_ii (Eq. 45's drive), per thruster
    drive_to: np.ndarray
    capacity: tuple[float, float, float]  # per-axis force capacity ratio (sum |G_ai| theta_i)

    @property
    def authority(self) -> tuple[float, float, float]:
        """Ratio of the largest acceleration the thrusters can give, per axis (capacity over
        inertia): the scale of the disturbances a vehicle is built to meet."""
        return tuple(c / m for c, m in zip(self.capacity, self.inertia, strict=True))

    @property
    def authority_linear(self) -> float:
        """:attr:`authority` of surge and sway (their geometric mean: the inverse of the
        reverse scaling's), for bounds shared by the axes."""
        return math.sqrt(self.authority[0] * self.authority[1])

    @property
    def length(self) -> float:
        return self.time * self.speed

    @property
    def axis_speed(self) -> tuple[float, float, float]:
        """Velocity scale per axis: surge and sway m/s, yaw rad/s."""
        return (self.speed, self.speed, 1.0 / self.time)


def scales(from_vehicle: Vehicle, to_vehicle: Vehicle, time_scale: float = 1.0,
           speed_scale: float = 1.0) -> Scales:
    """The ratios the rule uses (``ValueError`` if a scale is not positive)."""
    for name, v in (("time_scale", time_scale), ("speed_scale", speed_scale)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number (got {v})")

    def drive(v: Vehicle) -> np.ndarray:
        return np.linalg.norm(v.G, axis=0) * v.theta_max / v.inertia.min()

    return Scales(
        time=float(time_scale), speed=float(speed_scale),
        inertia=tuple(float(x) for x in to_vehicle.inertia / from_vehicle.inertia),
        thrust=float(to_vehicle.theta_max.mean() / from_vehicle.theta_max.mean()),
        theta_from=from_vehicle.theta_max, theta_to=to_vehicle.theta_max,
        drive_from=drive(from_vehicle), drive_to=drive(to_vehicle),
        capacity=tuple(float(x) for x in to_vehicle.axis_capacity() / from_vehicle.axis_capacity()))


# ----------------------------------------------------------------------------- helpers

def _axes(value, factors):
    return tuple(float(v) * float(f) for v, f in zip(value, factors, strict=True))


def _per_thruster(value, factors: np.ndarray, name: str):
    """A gain given once or per thruster, times per-thruster ``factors``; a scalar stays a
    scalar when the factors agree."""
    f = np.asarray(factors, dtype=float)
    if isinstance(value, float | int):
        out = float(value) * f
        return float(out[0]) if np.allclose(out, out[0], rtol=1e-12, atol=0.0) else out.tolist()
    if len(value) != len(f):
        raise ValueError(f"{name} has {len(value)} entries; the vehicles have {len(f)} thrusters "
                         "(give it once, for all thrusters, to scale it)")
    return (np.asarray(value, dtype=float) * f).tolist()


def _require_same_count(sc: Scales, value) -> None:
    """A per-thruster list names thrusters of the source: it has no counterpart on a target
    with another number of thrusters (a scalar does)."""
    if len(sc.theta_from) != len(sc.theta_to) and not isinstance(value, float | int):
        raise ValueError("per-thruster gains cannot be carried between vehicles with different "
                         "numbers of thrusters")


def _virtual(m: float, theta_from: float, theta_to: float) -> float:
    """A virtual-input magnitude (Eq. 15's domain) standing for the same fraction of
    theta_max on the target: ``P_to(m') / theta_to = P_from(m) / theta_from``."""
    fraction = math.log1p(m) / math.log1p(theta_from)
    return math.expm1(fraction * math.log1p(theta_to))


def _sigma(value, sc: Scales):
    """Eq. 17's linearisation slope near |theta| = 1: sigma ~ 1 / ln(1 + theta_max)."""
    _require_same_count(sc, value)
    if len(sc.theta_from) != len(sc.theta_to):
        f = np.full(len(sc.theta_to), math.log1p(sc.theta_from.mean())) / np.log1p(sc.theta_to)
    else:
        f = np.log1p(sc.theta_from) / np.log1p(sc.theta_to)
    return _per_thruster(value, f, "sigma")


def _model_override(value, sc: Scales):
    """An explicit ``[controller.model]`` coefficient describes the source vehicle's model
    error: it has no counterpart on another vehicle (the relative factors do)."""
    if value is not None:
        raise ValueError("[controller.model] gives explicit coefficients of the source vehicle; "
                         "express the model error as mass_scale/damping_scale to scale it")
    return value


def _fault_rate(value, sc: Scales):
    """Eq. 45's drive gamma ||Y_e|| ||M^-1|| ||G_i|| theta_max_i must keep its rate (1/s)."""
    _require_same_count(sc, value)
    d_from = sc.drive_from if len(sc.drive_from) == len(sc.drive_to) else sc.drive_from.mean()
    return _per_thruster(value, d_from / sc.drive_to / (sc.time * sc.speed), "fault_rate")


# Each rule: field -> (units, how it scales, function (value, scales) -> value). "same": the
# field is dimensionless, a switch or numerical (sub-steps, discretisation); nested models
# are scaled by their own table.
Rule = tuple[str, str, Callable]
_SAME = ("-", "same", lambda v, sc: v)
_nested = ("section", "its own table", None)

#: AOFC regressor phi_j = [1, |Y|, |Y|^2, |sat(G^+ tau_n)|/|theta_max|]: powers of speed
_PHI_POWER = (0, 1, 2, 0)

RULES: dict[type[BaseModel], dict[str, Rule]] = {
    KinematicConfig: {
        "k1": ("1/s", "/ s_t", lambda v, sc: v / sc.time),
        "k3": ("1/s", "/ s_t", lambda v, sc: v / sc.time),
        "k5": ("1/s", "/ s_t", lambda v, sc: v / sc.time),
        "cos_guard": _SAME,
        "law": _SAME,
        "error_limits": ("m, m, rad", "lengths x s_t s_v, angle same",
                         lambda v, sc: _axes(v, (sc.length, sc.length, 1.0))),
        "thruster_lag": ("s", "x s_t", lambda v, sc: v * sc.time),
        "thruster_rate_limit": ("N/s", "x r_theta / s_t", lambda v, sc: v * sc.thrust / sc.time),
        "lag_separation": _SAME,
    },
    BaselineConfig: {
        "velocity_gain": ("1/s", "/ s_t", lambda v, sc: _axes(v, [1 / sc.time] * 3)),
        "integral_gain": ("1/s^2", "/ s_t^2", lambda v, sc: _axes(v, [1 / sc.time**2] * 3)),
        "integral_limit": ("m (rad in yaw)", "x A s_t^2 (holds K_i int = a disturbance acceleration)",
                           lambda v, sc: v * sc.authority_linear * sc.time**2),
        "freeze_when_saturated": _SAME,
        "model_compensation": _SAME,
        "reference_preview": ("s", "x s_t", lambda v, sc: v * sc.time),
    },
    AOFCConfig: {
        "surface_gain": ("1/s", "/ s_t", lambda v, sc: _axes(v, [1 / sc.time] * 3)),
        "rho0": ("-", "same (a fraction of the thrust-domain unit-vector term)", lambda v, sc: v),
        "boundary_layer": ("m/s", "x s_v", lambda v, sc: v * sc.speed),
        "adaptation_rate": ("N / (s (m/s)^(1+2 p_j))", "x r_theta / (s_t s_v^(1+2 p_j))",
                            lambda v, sc: _axes(v, [sc.thrust / (sc.time * sc.speed ** (1 + 2 * p))
                                                    for p in _PHI_POWER])),
        "leakage": ("(m/s)^(1+2 p_j) / N", "x s_v^(1+2 p_j) / r_theta",
                    lambda v, sc: _axes(v, [sc.speed ** (1 + 2 * p) / sc.thrust for p in _PHI_POWER])),
        "initial_gain": ("N / (m/s)^p_j", "x r_theta / s_v^p_j",
                         lambda v, sc: _axes(v, [sc.thrust / sc.speed**p for p in _PHI_POWER])),
        "model_compensation": _SAME,
        "reference_preview": ("s", "x s_t", lambda v, sc: v * sc.time),
    },
    ObserverConfig: {
        "b": ("v^(1-eta) s^eta per axis", "x v_a^(1-eta) s_t^eta",
              None),  # needs eta: applied in _observer
        "epsilon": ("1/s^2", "/ s_t^2", lambda v, sc: _axes(v, [1 / sc.time**2] * 3)),
        "switching_gain": ("m/s^2 (rad/s^2 yaw)", "x v_a / s_t",
                           lambda v, sc: _axes(v, [a / sc.time for a in sc.axis_speed])),
        "eta": _SAME,
        "h_rate": ("1/s^4", "/ s_t^4", lambda v, sc: v / sc.time**4),
        "substeps": _SAME,
        "differentiator_L": ("m/s^3", "x s_v / s_t^2", lambda v, sc: v * sc.speed / sc.time**2),
        "differentiator_lambda1": _SAME,
        "differentiator_lambda0": _SAME,
        "differentiator_discretization": _SAME,
        "filter_time_constant": ("s", "x s_t", lambda v, sc: v * sc.time),
        "h_leakage": ("1/s", "/ s_t", lambda v, sc: v / sc.time),
        "h_max": ("m/s^2", "x A (a disturbance bound)", lambda v, sc: v * sc.authority_linear),
        # every axis by the translational ratio: the yaw axis' own (40 for the BlueROV2, whose
        # yaw inertia is tiny) lets the clamped observer chatter at the sample rate
        # (docs/realism.md: heading RMS 0.07 rad instead of 0.03)
        "d_hat_limit": ("m/s^2 (rad/s^2 yaw)", "x A (a disturbance bound)",
                        lambda v, sc: _axes(v, [sc.authority_linear] * 3)),
    },
    RBFConfig: {
        "centers_u": ("m/s", "x s_v", lambda v, sc: [x * sc.speed for x in v]),
        "centers_v": ("m/s", "x s_v", lambda v, sc: [x * sc.speed for x in v]),
        "centers_r": ("rad/s", "/ s_t", lambda v, sc: [x / sc.time for x in v]),
        "width": ("m/s", "x s_v", lambda v, sc: v * sc.speed),
    },
    TriggerConfig: {
        "enabled": _SAME,
        "d": _SAME,
        "m": ("virtual input", "the same fraction of theta_max through Eq. 15",
              lambda v, sc: _virtual(v, float(sc.theta_from.mean()), float(sc.theta_to.mean()))),
        "mode": _SAME,
        "relative_to": _SAME,
    },
    RepairsConfig: {name: _SAME for name in RepairsConfig.model_fields},
    FaultAwareConfig: {
        "identification": _SAME,
        "allocation": _SAME,
        "dead_latch": _SAME,
        "observer_uses_identified": _SAME,
        "forgetting": ("per sample", "memory ts/(1-lambda) x s_t",
                       lambda v, sc: 1.0 - (1.0 - v) / sc.time),
        "p0": ("1/N^2", "/ r_theta^2", lambda v, sc: v / sc.thrust**2),
        "p_max": ("1/N^2", "/ r_theta^2", lambda v, sc: v / sc.thrust**2),
        "bias_scale": ("N", "x r_theta", lambda v, sc: v * sc.thrust),
        "zeta_dead": _SAME,
        "l2_weight": ("1/N", "/ r_theta", lambda v, sc: v / sc.thrust),
        "excitation_min": ("N", "x r_theta", lambda v, sc: v * sc.thrust),
        "bias_limit": _SAME,
        "zeta_floor": _SAME,
        "latch_time": ("s", "x s_t", lambda v, sc: v * sc.time),
        "commanded_min": ("N", "x r_theta", lambda v, sc: v * sc.thrust),
        "priority": _SAME,
        "latch_retest": _SAME,
        "retest_period": ("s", "x s_t", lambda v, sc: v * sc.time),
        "retest_probe": ("N", "x r_theta", lambda v, sc: v * sc.thrust),
        "retest_probe_time": ("s", "x s_t", lambda v, sc: v * sc.time),
        "retest_probe_level": _SAME,
        "fallback": _SAME,
        "fallback_position": ("m", "x s_t s_v", lambda v, sc: v * sc.length),
        "fallback_heading": ("rad", "same", lambda v, sc: v),
        "fallback_hold": ("s", "x s_t", lambda v, sc: v * sc.time),
        "fallback_every_sample": _SAME,
        "fallback_sustained": ("s", "x s_t", lambda v, sc: v * sc.time),
        "fallback_sustained_level": _SAME,
        "fallback_rotation": _SAME,
        "fallback_law": _SAME,
        "fallback_rotation_cos": _SAME,
        "fallback_after_settling": _SAME,
        "fallback_capability": _SAME,
        "fallback_capability_end": _SAME,
        "latch_excitation_window": ("s", "x s_t", lambda v, sc: v * sc.time),
        "fallback_capability_time": ("s", "x s_t", lambda v, sc: v * sc.time),
        "fallback_capability_law": _SAME,
        "fallback_infeasible": _SAME,
        "fallback_infeasible_time": ("s", "x s_t", lambda v, sc: v * sc.time),
        "fallback_aofc_escape": _SAME,
        "fallback_aofc_escape_rate": ("rad/s", "/ s_t", lambda v, sc: v / sc.time),
        "fallback_aofc_escape_back": _SAME,
        "fallback_aofc_escape_transient": _SAME,
        "fallback_aofc_without_preview": _SAME,
        "fallback_aofc_lead_yaw": _SAME,
        "fallback_aofc_lead": _SAME,
        "fallback_aofc_lead_heading": ("rad", "same", lambda v, sc: v),
        "fallback_aofc_lead_speed": ("m/s", "x s_v", lambda v, sc: v * sc.speed),
        "fallback_aofc_lead_memory": ("s", "x s_t", lambda v, sc: v * sc.time),
        "fallback_aofc_lag_lookahead": ("m", "x s_t s_v", lambda v, sc: v * sc.length),
        "fallback_aofc_lag_turn_max": ("rad", "same", lambda v, sc: v),
        "fallback_aofc_disturbance": _SAME,
        "fallback_aofc_yaw_first": ("rad", "same", lambda v, sc: v),
        "fallback_aofc": _nested,
        "fallback_delta": ("N s/m (N m s yaw)", "x r_m / s_t",
                           lambda v, sc: _axes(v, [r / sc.time for r in sc.inertia])),
        "regression_filter": ("s", "x s_t", lambda v, sc: v * sc.time),
        "thruster_lag": ("s", "x s_t", lambda v, sc: v * sc.time),
        "follow_kinematic_lag": _SAME,
        "saturation": _SAME,
        "direction_min_scale": _SAME,
        "direction_time": ("s", "x s_t", lambda v, sc: v * sc.time),
    },
    PEFCConfig: {
        "delta": ("N s/m (N m s yaw)", "x r_m / s_t",
                  lambda v, sc: _axes(v, [r / sc.time for r in sc.inertia])),
        "transient_delta": ("N s/m (N m s yaw)", "x r_m / s_t",
                            lambda v, sc: _axes(v, [r / sc.time for r in sc.inertia])),
        "transient_band": ("m/s (rad/s yaw)", "x v_a (s_v; 1/s_t yaw)",
                           lambda v, sc: _axes(v, list(sc.axis_speed))),
        "sigma": ("-", "x ln(1+theta_max) / ln(1+theta_max') (Eq. 17's slope)", _sigma),
        "a": ("1/(v_a s)", "/ (s_t v_a)", lambda v, sc: _axes(v, [1 / (sc.time * a) for a in sc.axis_speed])),
        "mlp_leakage": ("1/s", "/ s_t", lambda v, sc: _axes(v, [1 / sc.time] * 3)),
        "fault_rate": ("1/(s (m/s) (m/s^2))", "keeps Eq. 45's drive: x drive / drive' / (s_t s_v)",
                       _fault_rate),
        "fault_leakage": ("1/s", "/ s_t", lambda v, sc: (_require_same_count(sc, v), _per_thruster(
            v, np.full(len(sc.theta_to), 1 / sc.time), "fault_leakage"))[1]),
        "zeta_hat0": _SAME,
        "theta_hat0": ("m/s", "x s_v", lambda v, sc: v * sc.speed),
        "fault_compensation": _SAME,
        "observer": _nested,
        "rbf": _nested,
        "trigger": _nested,
        "repairs": _nested,
        "fault_aware": _nested,
        "reference_preview": ("s", "x s_t", lambda v, sc: v * sc.time),
    },
    ModelConfig: {
        **{f: ("kg, kg m^2, N s/m, ...", "not carried (an override of the source vehicle)",
               _model_override) for f in ("m11", "m22", "m33", "X_u", "X_uu", "Y_v", "Y_vv", "N_r", "N_rr")},
        "mass_scale": _SAME,
        "damping_scale": _SAME,
    },
    ControllerConfig: {
        "name": _SAME,
        "variant": _SAME,
        "kinematic": _nested,
        "baseline": _nested,
        "pefc": _nested,
        "pefc_fa": _nested,
        "aofc": _nested,
        "params": ("outside controller", "same (its units are not declared)", lambda v, sc: v),
        "model": _nested,
    },
}


def _scale_model(model: BaseModel, sc: Scales) -> BaseModel:
    table = RULES[type(model)]
    update = {}
    for name, (_units, _how, fn) in table.items():
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            update[name] = _scale_model(value, sc)
        elif type(model) is ObserverConfig and name == "b":
            update[name] = _axes(value, [a ** (1.0 - model.eta) * sc.time**model.eta
                                         for a in sc.axis_speed])
        else:
            update[name] = fn(value, sc)
    return type(model).model_validate({**model.model_dump(), **{
        k: (v.model_dump() if isinstance(v, BaseModel) else v) for k, v in update.items()}})


def scale_controller(controller: ControllerConfig, from_vehicle: Vehicle, to_vehicle: Vehicle,
                     time_scale: float = 1.0, speed_scale: float = 1.0) -> ControllerConfig:
    """Every controller's gains of ``controller`` carried from ``from_vehicle`` to
    ``to_vehicle`` by :data:`RULES` (``ValueError`` with the reason if they cannot be: a
    per-thruster gain between vehicles of different thruster counts, a bad scale)."""
    return _scale_model(controller, scales(from_vehicle, to_vehicle, time_scale, speed_scale))


def scale_scenario(scenario: Scenario, to_vehicle: Vehicle, time_scale: float = 1.0,
                   speed_scale: float = 1.0) -> Scenario:
    """``scenario`` on ``to_vehicle``: its vehicle and thrusters replaced, every controller's
    gains scaled (:func:`scale_controller`), and the forces and times of the task scaled with
    them -- the disturbance per axis by the force-capacity ratio (its noise power by the
    square), stuck biases by the thrust ratio, fault times, frequencies and the run's duration by
    the time scale, the initial state, the water current and the divergence bounds by the
    length and speed scales. The thrusters' limits and dynamics are the target's. The reference
    (the mission) and the sample times (the computer) are kept."""
    sc = scales(vehicle_of(scenario), to_vehicle, time_scale, speed_scale)
    t, ln, v, cap = sc.time, sc.length, sc.axis_speed, sc.capacity
    d = scenario.disturbance
    power = d.noise_power
    power = tuple(float(p) for p in power) if isinstance(power, tuple) else (float(power),) * 3
    power = tuple(p * c * c for p, c in zip(power, cap, strict=True))
    disturbance = DisturbanceConfig(
        enabled=d.enabled, amplitude=_axes(d.amplitude, cap), frequency=_axes(d.frequency, [1 / t] * 3),
        phase=d.phase, bias=_axes(d.bias, cap),
        noise_power=power[0] if power[0] == power[1] == power[2] else power,
        noise_interval=d.noise_interval * t)
    faults = []
    for f in scenario.faults:
        upd = {"start": f.start * t, "end": None if f.end is None else f.end * t}
        if isinstance(f, Stuck):
            upd.update(bias=f.bias * sc.thrust, amplitude=f.amplitude * sc.thrust,
                       frequency=f.frequency / t)
        if hasattr(f, "hold"):
            upd["hold"] = f.hold * t
        faults.append(type(f).model_validate({**f.model_dump(), **upd}))
    s0 = scenario.vehicle.initial_state
    initial = InitialState(x=s0.x * ln, y=s0.y * ln, psi=s0.psi, u=s0.u * v[0], v=s0.v * v[1],
                           r=s0.r * v[2])
    div = scenario.simulation.divergence
    sim = scenario.simulation.model_copy(update=dict(
        duration=scenario.simulation.duration * t, transient=scenario.simulation.transient * t,
        divergence=DivergenceConfig(max_position=div.max_position * ln, max_heading=div.max_heading,
                                    max_speed=div.max_speed * sc.speed,
                                    max_yaw_rate=div.max_yaw_rate / t)))
    wc = scenario.water_current
    water = WaterCurrentConfig(enabled=wc.enabled, velocity=_axes(wc.velocity, [sc.speed] * 2),
                               time_constant=wc.time_constant * t, sigma=wc.sigma * sc.speed)
    return scenario.model_copy(update=dict(
        water_current=water,
        vehicle=to_vehicle.vehicle.model_copy(update=dict(initial_state=initial)),
        thrusters=to_vehicle.thrusters, disturbance=disturbance, faults=faults,
        simulation=SimulationConfig.model_validate(sim.model_dump()),
        controller=_scale_model(scenario.controller, sc)))


def rule_table() -> list[tuple[str, str, str, str]]:
    """(model, field, units, rule) for every field the rule covers (the docs' table)."""
    return [(model.__name__, name, units, how) for model, table in RULES.items()
            for name, (units, how, _fn) in table.items()]


def scale_to(scenario: Scenario, to: str, time_scale: float = 1.0,
             speed_scale: float = 1.0) -> Scenario:
    """:func:`scale_scenario` onto the vehicle named ``to`` (one of :data:`VEHICLES`), checked
    as a run would check it; every reason it cannot be done is a :class:`ConfigError`."""
    lines = [] if to in VEHICLES else [f"--to: unknown vehicle '{to}' (known: {', '.join(VEHICLES)})"]
    lines += [f"{name}: must be a positive number (got {v:g})"
              for name, v in (("--time-scale", time_scale), ("--speed-scale", speed_scale))
              if not (math.isfinite(v) and v > 0)]
    if lines:
        raise ConfigError.from_lines(lines)
    try:
        out = scale_scenario(scenario, VEHICLES[to], time_scale, speed_scale)
    except ValueError as exc:
        raise ConfigError("controller", str(exc)) from None
    return check_scenario(out.model_copy(update=dict(
        name=f"{scenario.name}-on-{to}",
        description=f"{scenario.name} carried to {to} by the gain-scaling rule (time scale "
        f"{time_scale:g}, speed scale {speed_scale:g}); {scenario.description}")))


def rules_markdown() -> str:
    """The rule as a markdown table (docs/realism.md holds it; a test keeps it current)."""
    lines = ["| model | field | units | scaling |", "|---|---|---|---|"]
    lines += [f"| `{m}` | `{f}` | {u} | {h} |" for m, f, u, h in rule_table()]
    return "\n".join(lines) + "\n"
