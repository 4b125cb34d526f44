"""Helpers shared by the behaviour tests: tiny controllers, scenario builders, a kernel driver.

Imported as ``from support import ...`` (pytest puts ``tests/`` on ``sys.path``).
"""

from __future__ import annotations

import math

import numpy as np

from marine_ftc.disturbance import CurrentTables
from marine_ftc.faults import FaultTables
from marine_ftc.reference import Station
from marine_ftc.scenario import (
    ControllerConfig,
    DisturbanceConfig,
    DivergenceConfig,
    Scenario,
    SimulationConfig,
    VehicleConfig,
    validate_scenario,
)
from marine_ftc.sim.kernels import advance, make_plant, plant_work, tick_buffers
from marine_ftc.thrusters import PAPER_G, PAPER_THETA_MAX

#: the default (CyberShip-scaled) plant of the scenario, PLANT_FIELDS order
PLANT = VehicleConfig().plant()
A = 0.5 * math.sqrt(2.0)
B = 0.4 * math.sqrt(2.0)


class ConstantController:
    """The smallest controller the protocol allows: a constant thrust command, no diagnostics."""

    name = "constant"
    diagnostic_names: tuple[str, ...] = ()

    def __init__(self, command):
        self.command = np.asarray(command, dtype=float)
        self.n_thrusters = self.command.shape[0]

    def reset(self) -> None:
        pass

    def step(self, t, state, reference):
        return self.command.copy(), np.zeros(0)


class FunctionController:
    """Command = ``fn(t)``; used for time-varying or malformed commands."""

    name = "function"

    def __init__(self, fn, n_thrusters=4, diagnostic_names=(), diag_fn=None):
        self.fn = fn
        self.n_thrusters = n_thrusters
        self.diagnostic_names = tuple(diagnostic_names)
        self.diag_fn = diag_fn

    def reset(self) -> None:
        pass

    def step(self, t, state, reference):
        diag = self.diag_fn(t) if self.diag_fn else np.zeros(len(self.diagnostic_names))
        return np.asarray(self.fn(t), dtype=float), np.asarray(diag, dtype=float)


def make_scenario(
    duration=1.0,
    dt=0.001,
    sample_time=0.01,
    *,
    faults=(),
    disturbance=None,
    seed=0,
    x0=None,
    divergence=None,
    **over,
) -> Scenario:
    """A short, validated scenario: station reference, no faults, disturbance off by default."""
    sim = dict(duration=duration, dt=dt, sample_time=sample_time, seed=seed, transient=0.0)
    if divergence is not None:
        sim["divergence"] = DivergenceConfig(**divergence)
    data = dict(
        simulation=SimulationConfig(**sim),
        disturbance=disturbance if disturbance is not None else DisturbanceConfig(enabled=False),
        faults=list(faults),
        reference=Station(),
        # named, not defaulted: the scenario's default controller is a project decision
        controller=ControllerConfig(name="baseline"),
    )
    if x0 is not None:
        data["vehicle"] = VehicleConfig(
            initial_state=dict(zip("x y psi u v r".split(), x0, strict=True))
        )
    data.update(over)
    # through validate_scenario, so that cross-field checks run as for a file
    return validate_scenario(Scenario(**data).model_dump())


def kernel_integrate(
    x0, command, n_steps, dt, plant=PLANT, G=PAPER_G, theta_max=None, d_coef=None, k0=0
):
    """Integrate the plant with the numba kernel ``advance`` (no faults, no noise).

    ``d_coef`` (3 x 4: bias, amplitude, frequency, phase per axis) switches the sinusoidal
    disturbance on.  Returns the final state (6,).
    """
    G = np.ascontiguousarray(G, dtype=np.float64)
    n = G.shape[1]
    x = np.array(x0, dtype=np.float64)
    tm = np.full(n, PAPER_THETA_MAX if theta_max is None else theta_max, dtype=np.float64)
    faults = FaultTables(np.zeros((0, 7), dtype=np.int64), np.zeros((0, 5)), np.zeros(1))
    if d_coef is None:
        current = CurrentTables(np.zeros((3, 4)), np.zeros((1, 3)), 1, 0.0)
    else:
        current = CurrentTables(np.ascontiguousarray(d_coef, dtype=np.float64), np.zeros((1, 3)), 1, 1.0)
    log = tick_buffers(n)
    advance(x, np.asarray(command, dtype=np.float64), k0, n_steps, dt, make_plant(plant, G, tm), faults,
            current, plant_work(n), log)
    return x


def kinetic_energy(x, plant=PLANT) -> float:
    """T = 1/2 (m11 u^2 + m22 v^2 + m33 r^2), J."""
    return 0.5 * (plant[0] * x[3] ** 2 + plant[1] * x[4] ** 2 + plant[2] * x[5] ** 2)


def step_index(t: float, dt: float) -> int:
    """The plant step [k dt, (k+1) dt) containing t (same rounding rule as the core)."""
    return math.floor(t / dt + 1e-9)


def assert_check_and_run_refuse(tmp_path, scenario: dict, first: str, one_line: bool = True) -> str:
    """Write ``scenario`` (a TOML-able dict) and assert that ``marine-ftc check`` and
    ``marine-ftc run`` both refuse it with exit 2 and the same output, starting with
    ``error: first`` (and one line only when ``one_line``), no traceback, nothing written.
    Returns the output."""
    import tomlkit
    from typer.testing import CliRunner

    from marine_ftc.cli import app

    runner = CliRunner()
    f = tmp_path / "s.toml"
    f.write_text(tomlkit.dumps(scenario))
    checked = runner.invoke(app, ["check", str(f)])
    ran = runner.invoke(app, ["run", str(f), "--out", str(tmp_path / "out")])
    assert checked.exit_code == ran.exit_code == 2, (checked.output, ran.output)
    assert checked.output == ran.output
    assert checked.output.startswith(f"error: {first}"), checked.output
    if one_line:
        assert len(checked.output.strip().splitlines()) == 1, checked.output
    assert "Traceback" not in checked.output
    assert not (tmp_path / "out").exists()
    return checked.output


class PythonLoop:
    """A compiled controller seen only through the controller protocol: running it forces the
    Python loop (to hold that loop to the compiled one)."""

    def __init__(self, inner):
        self.inner = inner
        self.name, self.n_thrusters = inner.name, inner.n_thrusters
        self.diagnostic_names = inner.diagnostic_names

    def reset(self):
        self.inner.reset()

    def step(self, t, state, reference):
        return self.inner.step(t, state, reference)


def packed_pefc_fa(**fault_aware):
    """The packed parameters and initial state of pefc-fa on ``paper`` (``fault_aware`` keys
    set), copies a test may edit."""
    from marine_ftc.campaign import set_path
    from marine_ftc.controllers.registry import build_controller
    from marine_ftc.scenario import builtin_scenario
    from marine_ftc.sim.inputs import control_context

    d = builtin_scenario("paper").model_dump(mode="json")
    for k, v in fault_aware.items():
        set_path(d, f"controller.pefc_fa.fault_aware.{k}", v)
    sc = validate_scenario(d)
    c = build_controller("pefc-fa", sc.controller, control_context(sc))
    return c.params.copy(), c.state.copy()


def reference_lead(zeta, latched=(0.0,) * 4, u=1.0) -> float:
    """PEFC-FA's lateral lead from its definition, on paper's G: ``x_i = G[2, i] / G[1, i]``,
    weights ``|G[1, i]| zeta_i`` (a latched thruster none), over the largest ``|x_i|``, signed by ``u``."""
    from marine_ftc.thrusters import PAPER_G

    x = PAPER_G[2] / PAPER_G[1]
    w = np.abs(PAPER_G[1]) * np.clip(zeta, 0.0, 1.0) * (np.asarray(latched) == 0.0)
    return float(np.sign(u) * (w @ x) / (w.sum() * np.abs(x).max()))


def field_start(a, k: int) -> int:
    """Offset of field ``k`` in a packed array (its header holds the offsets)."""
    return int(a[1 + k])


def assert_fault_aware_key_refused(tmp_path, key: str, bad) -> None:
    """A short ``calm`` run of pefc-fa with ``[controller.pefc_fa.fault_aware] key = bad`` is
    refused by ``check`` and ``run`` alike, naming the key."""
    import tomlkit

    from marine_ftc.config.toml_io import to_toml
    from marine_ftc.scenario import builtin_scenario

    d = tomlkit.parse(to_toml(builtin_scenario("calm"))).unwrap()
    d["simulation"].update(duration=2.0, transient=0.0)
    d["controller"]["name"] = "pefc-fa"
    d["controller"]["pefc_fa"]["fault_aware"][key] = bad
    assert_check_and_run_refuse(tmp_path, d, f"controller.pefc_fa.fault_aware.{key}")
