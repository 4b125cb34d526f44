"""Scenarios: validated (pydantic) descriptions of a run, TOML load/export and the built-ins.

A scenario holds everything a run needs -- vehicle, thrusters, faults, disturbance, reference,
controller gains and simulation settings -- and nothing is defaulted silently: the
disturbance must say ``enabled = true`` or ``false``; every other default is echoed by
``marine-ftc scenario export`` and stored with the results.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from marine_ftc.controllers.aofc import AOFCConfig
from marine_ftc.controllers.baseline import BaselineConfig
from marine_ftc.controllers.pefc import PEFCConfig, pefc_fa_defaults
from marine_ftc.errors import ConfigError
from marine_ftc.faults import Fault, LossOfEffectiveness, PoorContact, Stuck, compile_faults, paper_faults
from marine_ftc.reference import Circle, Lawnmower, Line, Reference, Station, Trapezoid
from marine_ftc.thrusters import PAPER_G, PAPER_THETA_MAX

_cfg = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
Triple = tuple[float, float, float]
NonNegative = Annotated[float, Field(ge=0)]

# seed-stream indices: one child stream per random source, so adding one changes no other
_STREAM_DISTURBANCE, _STREAM_FAULTS = 0, 1


class DivergenceConfig(BaseModel):
    """Bounds beyond which a run is declared diverged (stops, reports, keeps what it has)."""

    model_config = _cfg
    max_position: float = Field(default=1.0e4, gt=0, description="m, |x| and |y|")
    max_heading: float = Field(default=1.0e3, gt=0, description="rad, |psi| (unwrapped)")
    max_speed: float = Field(default=50.0, gt=0, description="m/s, |u| and |v|")
    max_yaw_rate: float = Field(default=20.0, gt=0, description="rad/s, |r|")


class SimulationConfig(BaseModel):
    """Time grid, seed and metric window."""

    model_config = _cfg
    duration: float = Field(default=200.0, gt=0, description="s")
    dt: float = Field(default=0.001, gt=0, description="plant RK4 step, s")
    sample_time: float = Field(default=0.01, gt=0, description="controller sample time, s (multiple of dt)")
    seed: int = Field(default=0, ge=0, description="seeds the noise and the poor-contact draws")
    transient: float = Field(default=10.0, ge=0, description="s excluded from '_steady' metrics")
    divergence: DivergenceConfig = DivergenceConfig()


class InitialState(BaseModel):
    """Initial pose and body velocities."""

    model_config = _cfg
    x: float = 0.0
    y: float = 9.5
    psi: float = 0.0
    u: float = 0.0
    v: float = 0.0
    r: float = 0.0

    def array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.psi, self.u, self.v, self.r])


class VehicleConfig(BaseModel):
    """Rigid-body plus added mass (published) and damping (not published; our defaults).

    Damping follows the Fossen convention: derivatives are negative (see docs/interpretation.md).
    Defaults: CyberShip II diagonal damping scaled by the m_ii ratios.
    """

    model_config = _cfg
    m11: float = Field(default=2345.31, gt=0, description="m - X_udot, kg")
    m22: float = Field(default=2900.8, gt=0, description="m - Y_vdot, kg")
    m33: float = Field(default=1373.916, gt=0, description="I_z - N_rdot, kg m^2")
    X_u: float = Field(default=-65.5, le=0, description="linear surge damping, N s/m")
    X_uu: float = Field(default=-120.9, le=0, description="quadratic surge damping X_|u|u, N s^2/m^2")
    Y_v: float = Field(default=-76.3, le=0, description="linear sway damping, N s/m")
    Y_vv: float = Field(default=-3132.0, le=0, description="quadratic sway damping Y_|v|v, N s^2/m^2")
    N_r: float = Field(default=-945.8, le=0, description="linear yaw damping, N m s")
    N_rr: float = Field(default=-373.3, le=0, description="quadratic yaw damping N_|r|r, N m s^2")
    initial_state: InitialState = InitialState()

    def plant(self) -> np.ndarray:
        from marine_ftc.vehicle import pack_plant

        return pack_plant(self.m11, self.m22, self.m33, self.X_u, self.X_uu, self.Y_v, self.Y_vv,
                          self.N_r, self.N_rr)


class ThrusterConfig(BaseModel):
    """Configuration matrix G (3 x n, Eq. 12) and saturation theta_max (N, scalar or per thruster)."""

    model_config = _cfg
    G: list[list[float]] = Field(default=PAPER_G.tolist(), description="rows: surge, sway, yaw")
    theta_max: float | list[float] = Field(default=PAPER_THETA_MAX, description="N")

    @property
    def n(self) -> int:
        return len(self.G[0])

    def theta_max_array(self) -> np.ndarray:
        tm = self.theta_max
        return np.full(self.n, float(tm)) if isinstance(tm, float | int) else np.asarray(tm, float)


class DisturbanceConfig(BaseModel):
    """d(t) = bias + amplitude sin(frequency t + phase) + band-limited white noise, per axis."""

    model_config = _cfg
    enabled: bool = Field(description="required: the disturbance is never silently off")
    amplitude: tuple[float, float, float] = Field(default=(30.0, 30.0, 30.0), description="N, N, N m")
    frequency: tuple[float, float, float] = Field(default=(2.0, 2.0, 1.0), description="rad/s")
    phase: tuple[float, float, float] = Field(default=(0.0, math.pi / 2, 0.0), description="rad")
    bias: tuple[float, float, float] = Field(default=(0.0, 0.0, 0.0), description="N, N, N m")
    noise_power: NonNegative | tuple[NonNegative, NonNegative, NonNegative] = Field(
        default=100.0, description="'intensity' (Simulink noise power); sigma = sqrt(power/interval)")
    noise_interval: float = Field(default=1.0, gt=0, description="s each noise sample is held")


class KinematicConfig(BaseModel):
    """Gains of the kinematic virtual laws, Eqs. 5-7, shared by every controller."""

    model_config = _cfg
    k1: float = Field(default=40.0, gt=0, description="surge position gain, 1/s")
    k3: float = Field(default=2.0, gt=0, description="sway position gain, 1/s")
    k5: float = Field(default=10.0, gt=0, description="heading gain, 1/s")
    cos_guard: float = Field(default=0.1, gt=0, le=1, description="floor on |cos psi| in Eqs. 5-6")
    law: Literal["paper", "rotation"] = Field(
        default="paper", description="paper: Eqs. 5-6 (singular at psi = +-90 deg); rotation: R(psi)^T form")
    error_limits: Triple = Field(
        default=(0.0, 0.0, 0.0), description="m, m, rad: k e -> k l tanh(e/l) in Eqs. 5-7; 0 = off (as printed)")


class ControllerConfig(BaseModel):
    """Which controller runs, the shared kinematic gains and each controller's own gains."""

    model_config = _cfg
    name: str = Field(default="pefc", description="one of `marine-ftc controllers`")
    variant: str | None = Field(default=None, description="controller variant (pefc: printed|repaired)")
    kinematic: KinematicConfig = KinematicConfig()
    baseline: BaselineConfig = BaselineConfig()
    pefc: PEFCConfig = PEFCConfig()
    pefc_fa: PEFCConfig = Field(default_factory=pefc_fa_defaults,
                                description="gains of pefc-fa (docs/pefc_fa.md)")
    aofc: AOFCConfig = AOFCConfig()


class Scenario(BaseModel):
    """A complete, validated run description."""

    model_config = _cfg
    name: str = "custom"
    description: str = ""
    simulation: SimulationConfig = SimulationConfig()
    vehicle: VehicleConfig = VehicleConfig()
    thrusters: ThrusterConfig = ThrusterConfig()
    faults: list[Fault] = Field(default_factory=list)
    disturbance: DisturbanceConfig
    reference: Reference = Trapezoid()
    controller: ControllerConfig = ControllerConfig()


# ----------------------------------------------------------------------------- validation

def _format_loc(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _is_member_tag(part) -> bool:
    """Union-member labels pydantic puts in error paths: 'float', 'list[float]', 'function-after'."""
    if not isinstance(part, str):
        return False
    return (part in _TAGS or part in ("function-after", "tagged-union", "float", "int", "str", "bool")
            or "[" in part or part.startswith(("function-", "constrained-")))


def _pydantic_lines(exc: ValidationError) -> list[str]:
    found: dict[tuple, str] = {}
    for err in exc.errors():
        # drop union/discriminator labels, e.g. faults[0].stuck.bias -> faults[0].bias and
        # thrusters.theta_max.list[float] -> thrusters.theta_max; one line per field
        loc = tuple(p for p in err["loc"] if not _is_member_tag(p))
        if loc in found:
            continue
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        elif err["type"] == "missing":
            msg = "required key is missing"
        found[loc] = msg
    # a union reports each member; keep the most specific path (noise_power[1] over noise_power)
    keep = [loc for loc in found
            if not any(other != loc and other[:len(loc)] == loc for other in found)]
    return [f"{_format_loc(loc) or '<top>'}: {found[loc]}" for loc in keep]


_TAGS = {"normal", "loss_of_effectiveness", "stuck", "interruption", "poor_contact",
         "trapezoid", "line", "circle", "lawnmower", "station"}


def check_semantics(sc: Scenario) -> Scenario:
    """Cross-field checks pydantic cannot express per field. Raises :class:`ConfigError`."""
    s = sc.simulation
    ratio = s.sample_time / s.dt
    if s.sample_time < s.dt:
        raise ConfigError("simulation.sample_time", f"{s.sample_time} is smaller than dt = {s.dt}")
    if abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise ConfigError("simulation.sample_time", f"{s.sample_time} is not a multiple of dt = {s.dt}")
    if s.transient >= s.duration:
        raise ConfigError("simulation.transient", f"{s.transient} s is not shorter than the run ({s.duration} s)")
    G = sc.thrusters.G
    if len(G) != 3:
        raise ConfigError("thrusters.G", f"needs 3 rows (surge, sway, yaw), got {len(G)}")
    n = len(G[0])
    if n < 1 or any(len(row) != n for row in G):
        raise ConfigError("thrusters.G", "rows must have the same, non-zero length")
    if np.linalg.matrix_rank(np.asarray(G)) < 3:
        raise ConfigError("thrusters.G", "has rank < 3: the vehicle is not fully actuated")
    tm = sc.thrusters.theta_max
    if isinstance(tm, list) and len(tm) != n:
        raise ConfigError("thrusters.theta_max", f"has {len(tm)} entries for {n} thrusters")
    if np.any(sc.thrusters.theta_max_array() <= 0):
        raise ConfigError("thrusters.theta_max", "must be > 0")
    for j, f in enumerate(sc.faults):
        if f.thruster > n:
            raise ConfigError(f"faults[{j}].thruster", f"thruster {f.thruster} does not exist (the vehicle has {n})")
        if f.start >= s.duration:
            raise ConfigError(f"faults[{j}].start", f"{f.start} s is after the end of the run ({s.duration} s)")
    from marine_ftc.controllers import controller_names

    if sc.controller.name not in controller_names():
        raise ConfigError("controller.name", f"unknown controller '{sc.controller.name}' "
                          f"(known: {', '.join(controller_names())})")
    return sc


def validate_scenario(data: dict) -> Scenario:
    """Validate a dict (parsed TOML) into a :class:`Scenario`; raises :class:`ConfigError`."""
    try:
        sc = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ConfigError.from_lines(_pydantic_lines(exc)) from None
    return check_semantics(sc)


def read_toml(path: Path) -> dict:
    """Parse a TOML file; a syntax or encoding problem is a :class:`ConfigError` naming it."""
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), f"not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(str(path), "not a text file") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file, or a built-in name."""
    p = Path(path)
    if not p.exists():
        if str(path) in BUILTINS:
            return builtin_scenario(str(path))
        raise ConfigError(str(path), "no such file and no built-in scenario of that name "
                          f"(built-ins: {', '.join(BUILTINS)})")
    return validate_scenario(read_toml(p))


# ----------------------------------------------------------------------------- built-ins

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
    from marine_ftc.controllers.pefc import pefc_fa_defaults

    gamma = [10.0, 150.0, 20.0, 100.0, 10.0, 10.0]  # the paper's four, then the added two
    ctrl = ControllerConfig(pefc=PEFCConfig(gamma=gamma),
                            pefc_fa=pefc_fa_defaults().model_copy(update={"gamma": gamma}))
    return _paper(name="six-thrusters", description="the paper's vehicle with a surge and a sway "
                  "thruster added; the paper's faults", thrusters=ThrusterConfig(G=G),
                  controller=ctrl)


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
}


def builtin_scenario(name: str) -> Scenario:
    if name not in BUILTINS:
        raise ConfigError("scenario", f"unknown built-in '{name}' (known: {', '.join(BUILTINS)})")
    return check_semantics(BUILTINS[name]())


# ----------------------------------------------------------------------------- compile

def control_context(sc: Scenario):
    from marine_ftc.controllers.common import ControlContext

    k = sc.controller.kinematic
    return ControlContext(plant=sc.vehicle.plant(), G=np.asarray(sc.thrusters.G, float),
                          theta_max=sc.thrusters.theta_max_array(),
                          sample_time=sc.simulation.sample_time, k1=k.k1, k3=k.k3, k5=k.k5,
                          cos_guard=k.cos_guard, error_limits=tuple(k.error_limits),
                          rotation_law=k.law == "rotation")


def compile_scenario(sc: Scenario, controller=None, variant: str | None = None,
                     record_scenario: bool = True):
    """Scenario -> :class:`~marine_ftc.simulate.SimulationInputs` (flat arrays, seeded draws).

    ``record_scenario`` stores the scenario as TOML in the dataset's attributes (about 5 ms;
    campaigns, which keep the varied parameters themselves, switch it off).
    """
    from marine_ftc.controllers import build_controller
    from marine_ftc.disturbance import compile_disturbance
    from marine_ftc.simulate import SimulationInputs

    s = sc.simulation
    n_sub = round(s.sample_time / s.dt)
    n_ticks = round(s.duration / s.sample_time)
    ts = n_sub * s.dt
    G = np.ascontiguousarray(sc.thrusters.G, dtype=np.float64)
    theta_max = sc.thrusters.theta_max_array()
    streams = np.random.SeedSequence(s.seed).spawn(2)
    faults = compile_faults(sc.faults, G.shape[1], s.dt, s.duration,
                            np.random.default_rng(streams[_STREAM_FAULTS]))
    dist = compile_disturbance(sc.disturbance, s.dt, s.duration,
                               np.random.default_rng(streams[_STREAM_DISTURBANCE]))
    ref_tab = np.ascontiguousarray(sc.reference.evaluate(np.arange(n_ticks) * ts))
    name = variant_name = None
    if controller is None or isinstance(controller, str):
        name = controller or sc.controller.name
        variant_name = variant if variant is not None else sc.controller.variant
        from marine_ftc.controllers import controller_names

        if name not in controller_names():
            raise ConfigError("controller", f"unknown controller '{name}' (known: {', '.join(controller_names())})")
        try:
            ctrl = build_controller(name, sc.controller, control_context(sc), variant_name)
        except ValueError as exc:
            raise ConfigError(f"controller.{name}", str(exc)) from None
    else:
        ctrl = controller
    d = s.divergence
    bounds = np.array([d.max_position, d.max_position, d.max_heading, d.max_speed, d.max_speed,
                       d.max_yaw_rate])
    meta = {"scenario_name": sc.name, "scenario_toml": to_toml(sc) if record_scenario else "",
            "seed": s.seed,
            "controller_variant": variant_name or "", "marine_ftc_version": _version()}
    return SimulationInputs(
        scenario=sc, controller=ctrl, dt=s.dt, n_sub=n_sub, n_ticks=n_ticks,
        x0=sc.vehicle.initial_state.array(), ref_tab=ref_tab, plant=sc.vehicle.plant(), G=G,
        theta_max=theta_max, faults=faults, dist=dist, bounds=bounds, transient=s.transient,
        meta=meta)


def _version() -> str:
    from marine_ftc import __version__

    return __version__


# ----------------------------------------------------------------------------- export

def to_toml(sc: Scenario, comments: bool = True) -> str:
    """A complete, commented TOML rendering that :func:`load_scenario` reads back identically."""
    import tomlkit

    doc = tomlkit.document()
    if comments:
        doc.add(tomlkit.comment(f"marine-ftc scenario '{sc.name}'. Every key is shown; edit freely."))
        doc.add(tomlkit.comment("Validate with `marine-ftc check FILE`, run with `marine-ftc run FILE`."))
        doc.add(tomlkit.nl())
    _fill(doc, sc, comments)
    return tomlkit.dumps(doc)


def _plain(v):
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    return v


def _fill(container, model: BaseModel, comments: bool) -> None:
    import tomlkit

    fields = type(model).model_fields
    tables = []
    for name, info in fields.items():
        v = getattr(model, name)
        if isinstance(v, BaseModel):
            tables.append((name, info, v))
            continue
        if isinstance(v, list) and v and isinstance(v[0], BaseModel):
            tables.append((name, info, v))
            continue
        if v is None:
            if comments:
                container.add(tomlkit.comment(f"{name} = ...  ({info.description or 'optional'}; unset)"))
            continue
        if isinstance(v, list) and not v and name == "faults":
            tables.append((name, info, v))
            continue
        item = tomlkit.item(_plain(v))
        if comments and info.description:
            item.comment(info.description)
        container.add(name, item)
    for name, _info, v in tables:
        if isinstance(v, list):
            if not v:
                if comments:
                    container.add(tomlkit.comment(f"no [[{name}]] entries"))
                continue
            aot = tomlkit.aot()
            for rec in v:
                t = tomlkit.table()
                _fill(t, rec, comments)
                aot.append(t)
            container.add(name, aot)
        else:
            t = tomlkit.table()
            if comments and (v.__doc__ or "").strip():
                t.add(tomlkit.comment((v.__doc__ or "").strip().splitlines()[0]))
            _fill(t, v, comments)
            container.add(name, t)
