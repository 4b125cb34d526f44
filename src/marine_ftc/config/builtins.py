"""The built-in scenarios (``marine-ftc scenario list``): the paper's Section 5 and variations."""

from __future__ import annotations

import math

from marine_ftc.config.checks import check_scenario
from marine_ftc.config.controllers import ControllerConfig, PEFCConfig, pefc_fa_defaults
from marine_ftc.config.faults import LossOfEffectiveness, PoorContact, Stuck, paper_faults
from marine_ftc.config.references import Circle, Lawnmower, Line, Station, Trapezoid
from marine_ftc.config.scaling import scale_scenario
from marine_ftc.config.scenario import Scenario
from marine_ftc.config.sections import (
    DisturbanceConfig,
    DivergenceConfig,
    InitialState,
    KinematicConfig,
    SimulationConfig,
    ThrusterConfig,
    VehicleConfig,
    WaterCurrentConfig,
)
from marine_ftc.config.sensing import BiasedSensorConfig, EstimatorConfig, SensorConfig, SensorsConfig
from marine_ftc.config.vehicles import BLUEROV2
from marine_ftc.errors import ConfigError


def _paper(**over) -> Scenario:
    base = dict(
        name="paper",
        description="Section 5 of the paper: trapezoidal search, ocean current, T1 poor contact "
        "from 0 s, T2 50% from 2 s, T3 stuck at 50 N from 40 s, T4 healthy",
        faults=paper_faults(),
        disturbance=DisturbanceConfig(enabled=True),
        reference=Trapezoid(),
    )
    base.update(over)
    return Scenario(**base)


def _rotation() -> ControllerConfig:
    """Kinematics in rotation form: the reference turns through +-90 deg, where Eqs. 5-6 are
    singular."""
    return ControllerConfig(kinematic=KinematicConfig(law="rotation"))


def _six_thrusters() -> Scenario:
    a, b = 0.5 * math.sqrt(2), 0.4 * math.sqrt(2)
    G = [[a, a, -a, -a, 1.0, 0.0], [a, -a, a, -a, 0.0, 1.0], [b, -b, -b, b, 0.0, 0.3]]
    gamma = [10.0, 150.0, 20.0, 100.0, 10.0, 10.0]  # the paper's four, then the added two
    ctrl = ControllerConfig(pefc=PEFCConfig(fault_rate=gamma),
                            pefc_fa=pefc_fa_defaults().model_copy(update={"fault_rate": gamma}))
    return _paper(name="six-thrusters", description="the paper's vehicle with a surge and a sway "
                  "thruster added; the paper's faults", thrusters=ThrusterConfig(G=G),
                  controller=ctrl)


def _paper_sensors() -> Scenario:
    """Navigation-grade sensors of an ROV of this size and an EKF (figures: docs/realism.md)."""
    sensors = SensorsConfig(
        enabled=True,
        position=SensorConfig(sigma=0.1, rate=2.0, latency=0.1),  # USBL, short range
        heading=BiasedSensorConfig(sigma=0.01, rate=20.0, bias_drift=1e-4),  # AHRS / fluxgate
        velocity=SensorConfig(sigma=0.01, rate=5.0),  # DVL bottom track
        yaw_rate=BiasedSensorConfig(sigma=0.002, bias_drift=1e-5))  # gyro, every sample
    # the EKF with bias states and latency compensation: the plain EKF mispredicts between DVL
    # updates (unknown current and faults) and doubles the thrust (issue 11, docs/realism.md)
    estimator = EstimatorConfig(kind="ekf-bias", latency_compensation=True)
    return _paper(name="paper-sensors", sensors=sensors, estimator=estimator,
                  description="the paper's scenario seen through USBL, AHRS, DVL and gyro "
                  "(docs/realism.md) and an EKF with bias states on the controller's model")


#: the BlueROV2 built-ins' scales of the gain-scaling rule (docs/realism.md, "BlueROV2 Heavy")
BLUEROV2_TIME_SCALE = 1.0
BLUEROV2_SPEED_SCALE = 0.25
#: PEFC-FA's compensation filter on the BlueROV2 built-ins, s (the rule would give 0.05 s)
BLUEROV2_PEFC_FA_FILTER = 0.5
#: PEFC-FA's fallback law on the BlueROV2 built-ins, whose T200s lag (docs/pefc_fa.md, "The
#: escape"): with the eighth session's defaults AOFC's law (the paper's default, then at 20 1/s
#: in yaw) held 58 of the 100 bluerov2-faults draws, G^+ 68 (67 with the ninth session's preview)
BLUEROV2_PEFC_FA_FALLBACK_LAW = "pefc"
#: ... and its infeasibility start (docs/pefc_fa.md, "The infeasibility start"), off: it was
#: measured with AOFC's law in the fallback, which takes the vehicle over before it is far off;
#: with the G^+ law on the paper's lagging thrusters it can lose a vehicle the errors' start holds
BLUEROV2_PEFC_FA_INFEASIBLE = 1.0

#: the corners of the paper's trapezoidal search (Eqs. 58-60: x_d = t, y_d between 10 and 0 m,
#: slopes of 1/1.5) and the radius of its arcs, m
_TRAPEZOID_CORNERS = ((0.0, 10.0), (50.0, 10.0), (65.0, 0.0), (115.0, 0.0), (130.0, 10.0), (200.0, 10.0))
_TRAPEZOID_RADIUS = 10.0


def scaled_search(length_scale: float, speed: float) -> Lawnmower:
    """The paper's trapezoidal search as straight legs through its corners joined by its arcs,
    every length times ``length_scale``, flown at ``speed`` (m/s)."""
    return Lawnmower(waypoints=[(x * length_scale, y * length_scale) for x, y in _TRAPEZOID_CORNERS],
                     turn_radius=_TRAPEZOID_RADIUS * length_scale, speed=speed)


#: the station's water current, m/s (towards 45 deg in the earth frame): a modest tidal current
#: for a vehicle cruising at 0.25-1 m/s
BLUEROV2_CURRENT = 0.2
#: divergence bounds ~3x what the vehicle can do (1.5 m/s; yaw rates of a few rad/s)
BLUEROV2_DIVERGENCE = DivergenceConfig(max_position=500.0, max_speed=5.0, max_yaw_rate=10.0)


def _bluerov2(name: str, description: str, **over) -> Scenario:
    """The paper's scenario (its faults and current) carried to the BlueROV2 by the scaling
    rule, then given the vehicle's own task."""
    sc = scale_scenario(_paper(**over), BLUEROV2, BLUEROV2_TIME_SCALE, BLUEROV2_SPEED_SCALE)
    sim = sc.simulation.model_copy(update=dict(divergence=BLUEROV2_DIVERGENCE))
    # the two PEFC-FA settings not taken from the rule: its compensation filter (docs/pefc_fa.md,
    # "Under realistic conditions": at the scaled 0.05 s its fallback never ends on this vehicle)
    # and its fallback's law (G^+: the T200s lag, and AOFC's law holds fewer of the lagging
    # vehicle's random faults; "The escape"), with the infeasibility start off
    fa = sc.controller.pefc_fa
    fa = fa.model_copy(update=dict(
        observer=fa.observer.model_copy(update=dict(filter_time_constant=BLUEROV2_PEFC_FA_FILTER)),
        fault_aware=fa.fault_aware.model_copy(update=dict(fallback_law=BLUEROV2_PEFC_FA_FALLBACK_LAW,
                                                          fallback_infeasible=BLUEROV2_PEFC_FA_INFEASIBLE))))
    ctrl = sc.controller.model_copy(update=dict(pefc_fa=fa))
    return sc.model_copy(update=dict(name=name, description=description, simulation=sim,
                                     controller=ctrl))


def _bluerov2_search() -> Scenario:
    length = BLUEROV2_TIME_SCALE * BLUEROV2_SPEED_SCALE
    sc = _bluerov2("bluerov2", "", reference=scaled_search(length, BLUEROV2_SPEED_SCALE))
    stuck = next(f for f in sc.faults if isinstance(f, Stuck))
    return sc.model_copy(update=dict(description=(
        f"BlueROV2 Heavy (T200s, 16 V): the paper's trapezoidal search at {length:g} size and "
        f"{BLUEROV2_SPEED_SCALE:g} m/s, its current and faults scaled to the T200 (T1 poor contact, "
        f"T2 50% from 2 s, T3 stuck at {stuck.bias:.2g} N from {stuck.start:g} s); gains by the "
        "scaling rule")))


def _bluerov2_station() -> Scenario:
    sc = _bluerov2(
        "bluerov2-station", f"BlueROV2 Heavy station keeping at the origin in a {BLUEROV2_CURRENT:g} m/s water "
        "current (45 deg) plus the paper's scaled force current and faults; gains by the scaling rule",
        reference=Station(pose=(0.0, 0.0, 0.0)),
        vehicle=VehicleConfig(initial_state=InitialState(x=1.0, y=-1.0, psi=0.2)),
        simulation=SimulationConfig(duration=100.0))
    v = BLUEROV2_CURRENT / math.sqrt(2.0)  # towards 45 deg
    return sc.model_copy(update=dict(water_current=WaterCurrentConfig(enabled=True, velocity=(v, v))))


BUILTINS = {
    "paper": lambda: _paper(),
    "paper-slow-contact": lambda: _paper(
        name="paper-slow-contact", faults=paper_faults(hold=1.0),
        description="the paper's scenario with T1's poor-contact factor held 1 s per draw "
        "(long stretches below 0.2: tracking is physically impossible at times)"),
    "paper-fault-free": lambda: _paper(name="paper-fault-free", faults=[],
                                       description="the paper's trajectory and current, no faults"),
    "calm": lambda: _paper(name="calm", faults=[], disturbance=DisturbanceConfig(enabled=False),
                           description="the paper's trajectory, no faults, no current"),
    "line": lambda: _paper(name="line", reference=Line(start=(0.0, 0.0)), faults=[
        LossOfEffectiveness(thruster=2, start=20.0, zeta=0.5)], vehicle=VehicleConfig(
        initial_state=InitialState(y=-0.5)), simulation=SimulationConfig(duration=100.0),
        description="straight line at 1 m/s, T2 loses half its effectiveness at 20 s"),
    "circle": lambda: _paper(name="circle", reference=Circle(), controller=_rotation(), vehicle=VehicleConfig(
        initial_state=InitialState(y=-20.5)), faults=[Stuck(thruster=3, start=30.0, bias=50.0)],
        simulation=SimulationConfig(duration=150.0),
        description="20 m circle at 1 m/s, T3 stuck at 50 N from 30 s"),
    "lawnmower": lambda: _paper(name="lawnmower", reference=Lawnmower(), controller=_rotation(),
                                vehicle=VehicleConfig(
        initial_state=InitialState(y=-0.5)), faults=[PoorContact(thruster=1, start=0.0, hold=1.0)],
        simulation=SimulationConfig(duration=260.0),
        description="lawnmower survey through six waypoints, T1 poor contact"),
    "station": lambda: _paper(name="station", reference=Station(pose=(0.0, 0.0, 0.0)),
                              vehicle=VehicleConfig(initial_state=InitialState(x=1.0, y=-1.0, psi=0.2)),
                              simulation=SimulationConfig(duration=100.0),
                              description="station keeping at the origin with the paper's faults"),
    "six-thrusters": _six_thrusters,
    "paper-sensors": _paper_sensors,
    "bluerov2": _bluerov2_search,
    "bluerov2-station": _bluerov2_station,
}


def builtin_scenario(name: str) -> Scenario:
    if name not in BUILTINS:
        raise ConfigError("scenario", f"unknown built-in '{name}' (known: {', '.join(BUILTINS)})")
    return check_scenario(BUILTINS[name]())
