"""A scenario compiled to what the kernels read: time grid, reference table, the true plant,
fault and current tables (seeded draws), divergence bounds -- and, for a run, the controller.

:func:`compile_tables` needs no controller (the lower bound and the Gymnasium environment use
it); :func:`compile_scenario` adds the controller, built from the scenario's gains after the
same checks ``marine-ftc check`` applies.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from marine_ftc._version import __version__
from marine_ftc.config.checks import check_scenario, check_semantics
from marine_ftc.config.scenario import Scenario
from marine_ftc.config.toml_io import to_toml
from marine_ftc.controllers.base import Controller
from marine_ftc.controllers.common import ControlContext
from marine_ftc.controllers.registry import build_controller
from marine_ftc.disturbance import CurrentTables, WaterCurrent, compile_disturbance, compile_water_current
from marine_ftc.estimation import estimator_off, make_estimator
from marine_ftc.faults import FaultTables, compile_faults
from marine_ftc.preview import preview_table
from marine_ftc.sensors import compile_sensors
from marine_ftc.sim.kernels import Plant, Sensing, make_plant
from marine_ftc.thrusters import ThrusterDynamics, compile_dynamics

# seed-stream indices: one child stream per random source, so adding one changes no other
# (SeedSequence children depend only on their index: spawning more leaves 0..k unchanged)
_STREAM_DISTURBANCE, _STREAM_FAULTS, _STREAM_WATER, _STREAM_SENSORS = 0, 1, 2, 3
_N_STREAMS = 4


@dataclass(frozen=True)
class RunTables:
    """Everything a run of a scenario needs except the controller, as flat arrays."""

    scenario: Scenario
    dt: float  # plant step, s
    n_sub: int  # plant steps per control sample
    n_ticks: int  # control samples in the run
    x0: np.ndarray  # initial state (6,)
    ref_tab: np.ndarray  # reference at every sample (n_ticks, 9)
    plant: np.ndarray  # true hydrodynamic parameters (PLANT_FIELDS order)
    G: np.ndarray  # 3 x n
    theta_max: np.ndarray  # (n,), N
    faults: FaultTables
    dist: CurrentTables
    bounds: np.ndarray  # divergence bounds on |x|, |y|, |psi|, |u|, |v|, |r|
    transient: float = 10.0
    reverse_limit: np.ndarray | None = None  # (n,), N, magnitude; None: theta_max
    dynamics: ThrusterDynamics | None = None  # None: instantaneous thrusters
    water: WaterCurrent | None = None  # None: still water
    sensing: Sensing | None = None  # sensors and estimator (compile_tables always sets it)

    @property
    def sample_time(self) -> float:
        return self.n_sub * self.dt

    @property
    def current(self) -> CurrentTables:
        return self.dist

    @property
    def plant_bundle(self) -> Plant:
        return make_plant(self.plant, self.G, self.theta_max, self.reverse_limit, self.dynamics, self.water)

    @property
    def reverse_limit_array(self) -> np.ndarray:
        """Magnitude of each thruster's reverse limit (N; theta_max when symmetric)."""
        return self.theta_max if self.reverse_limit is None else self.reverse_limit


@dataclass(frozen=True)
class SimulationInputs(RunTables):
    """The tables plus the controller that runs on them and the metadata stored with the result."""

    controller: Controller | None = None
    meta: dict = field(default_factory=dict)
    #: the reference the controller sees (its preview, :mod:`marine_ftc.preview`, followed by
    #: ``ref_tab`` when it asks for the reference itself too); None: ref_tab
    controller_ref_tab: np.ndarray | None = None

    @property
    def controller_reference(self) -> np.ndarray:
        """The table handed to the controller: ``ref_tab`` smoothed by its reference preview
        (``(n_ticks, 18)`` with ``ref_tab`` in columns 9-17 when the controller has
        ``reference_itself``), or ``ref_tab`` itself (every metric measures against ``ref_tab``)."""
        return self.ref_tab if self.controller_ref_tab is None else self.controller_ref_tab


def compile_tables(sc: Scenario) -> RunTables:
    """Scenario -> :class:`RunTables` (seeded fault and current draws); checks its cross-field
    consistency first."""
    check_semantics(sc)
    s = sc.simulation
    n_sub = round(s.sample_time / s.dt)
    n_ticks = round(s.duration / s.sample_time)
    ts = n_sub * s.dt
    G = np.ascontiguousarray(sc.thrusters.G, dtype=np.float64)
    streams = np.random.SeedSequence(s.seed).spawn(_N_STREAMS)
    faults = compile_faults(sc.faults, G.shape[1], s.dt, s.duration,
                            np.random.default_rng(streams[_STREAM_FAULTS]))
    dist = compile_disturbance(sc.disturbance, s.dt, s.duration,
                               np.random.default_rng(streams[_STREAM_DISTURBANCE]))
    water = compile_water_current(sc.water_current, s.dt, n_sub, s.duration,
                                  np.random.default_rng(streams[_STREAM_WATER]))
    th = sc.thrusters
    d = s.divergence
    return RunTables(
        sensing=compile_sensing(sc, G, n_ticks, np.random.default_rng(streams[_STREAM_SENSORS])),
        scenario=sc, dt=s.dt, n_sub=n_sub, n_ticks=n_ticks, x0=sc.vehicle.initial_state.array(),
        ref_tab=np.ascontiguousarray(sc.reference.evaluate(np.arange(n_ticks) * ts)),
        plant=sc.vehicle.plant(), G=G, theta_max=sc.thrusters.theta_max_array(), faults=faults,
        dist=dist, transient=s.transient, reverse_limit=th.reverse_limit_array(),
        dynamics=compile_dynamics(th.dynamics, G.shape[1], s.dt), water=water,
        bounds=np.array([d.max_position, d.max_position, d.max_heading, d.max_speed, d.max_speed,
                         d.max_yaw_rate]))


def controller_model(sc: Scenario) -> np.ndarray:
    """The vehicle model the controllers and the estimator use: ``[controller.model]`` over
    ``[vehicle]`` (``PLANT_FIELDS`` order)."""
    return sc.controller.model.resolve(sc.vehicle.plant())


def compile_sensing(sc: Scenario, G: np.ndarray, n_ticks: int, rng: np.random.Generator) -> Sensing:
    """``[sensors]`` and ``[estimator]`` as the kernels read them (sensors drawn from ``rng``)."""
    ts = sc.simulation.sample_time
    sensors = compile_sensors(sc.sensors, ts, n_ticks, rng)
    e = sc.estimator
    if not sc.sensors.enabled or e.kind == "none":
        return Sensing(sensors, estimator_off(G.shape[1]))
    est = make_estimator(e.kind, controller_model(sc), G, sc.thrusters.theta_max_array(), e.process_noise,
                         sc.sensors.sigmas(), e.initial_std, ts, e.substeps, e.bias_noise,
                         e.bias_initial_std, sc.sensors.ticks(ts)[1], e.latency_compensation)
    return Sensing(sensors, est)


def control_context(sc: Scenario) -> ControlContext:
    """What a controller may know of the vehicle: its model (``[controller.model]``, by default
    ``[vehicle]``), thrusters, gains."""
    k = sc.controller.kinematic
    theta_max = sc.thrusters.theta_max_array()
    k1, k3, k5 = k.gains(float(np.max(theta_max)))  # the lag retune, when set
    return ControlContext(plant=controller_model(sc), G=np.asarray(sc.thrusters.G, float),
                          theta_max=theta_max,
                          sample_time=sc.simulation.sample_time, k1=k1, k3=k3, k5=k5,
                          cos_guard=k.cos_guard, error_limits=tuple(k.error_limits),
                          rotation_law=k.law == "rotation", thruster_lag=k.thruster_lag)


def compile_scenario(sc: Scenario, controller: str | Controller | None = None,
                     variant: str | None = None, record_scenario: bool = True) -> SimulationInputs:
    """Scenario -> :class:`SimulationInputs`: the tables and the controller.

    ``controller`` is a registered name (default: the scenario's) or any object satisfying the
    controller protocol; a name is checked with the scenario exactly as ``marine-ftc check``
    does (:func:`~marine_ftc.config.check_scenario`). ``record_scenario`` stores the scenario
    as TOML in the dataset's attributes (about 5 ms; campaigns, which keep the varied
    parameters themselves, switch it off).
    """
    variant_name = None
    if controller is None or isinstance(controller, str):
        name = controller or sc.controller.name
        variant_name = variant if variant is not None else sc.controller.variant
        check_scenario(sc, name, variant_name)
        ctrl = build_controller(name, sc.controller, control_context(sc), variant_name)
    else:
        ctrl = controller
    tables = compile_tables(sc)
    meta = {"scenario_name": sc.name, "scenario_toml": to_toml(sc) if record_scenario else "",
            "seed": sc.simulation.seed, "controller_variant": variant_name or "",
            "marine_ftc_version": __version__}
    fields = {f: getattr(tables, f) for f in RunTables.__dataclass_fields__}
    window = reference_preview_of(ctrl)
    ctrl_ref = None
    if window > 0:
        ctrl_ref = preview_table(sc.reference, tables.n_ticks, tables.sample_time, window)
        if getattr(ctrl, "reference_itself", False):  # and the reference itself, in entries 9-17
            ctrl_ref = np.ascontiguousarray(np.hstack([ctrl_ref, tables.ref_tab]))
        meta["reference_preview"] = window
    return SimulationInputs(**fields, controller=ctrl, meta=meta, controller_ref_tab=ctrl_ref)


def reference_preview_of(ctrl) -> float:
    """A controller's ``reference_preview`` (s; 0 when it has none), checked: a finite number,
    0 or at least :data:`~marine_ftc.config.references.PREVIEW_MIN_SAMPLES` sample times (checked with the
    scenario for the built-ins, whose config carries it)."""
    w = getattr(ctrl, "reference_preview", 0.0)
    try:
        w = float(w)
    except (TypeError, ValueError):
        raise ValueError(f"controller {getattr(ctrl, 'name', ctrl)!r}: reference_preview must be a "
                         f"number of seconds (got {w!r})") from None
    if not np.isfinite(w) or w < 0:
        raise ValueError(f"controller {getattr(ctrl, 'name', ctrl)!r}: reference_preview must be 0 "
                         f"or a positive number of seconds (got {w})")
    return w
