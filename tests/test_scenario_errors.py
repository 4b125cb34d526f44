"""Every bad input is refused: one line naming the field, exit code 2, no traceback."""

from __future__ import annotations

import functools
import math
import subprocess
import sys
import tomllib

import pytest
import tomlkit
from typer.testing import CliRunner

from marine_ftc.cli import app
from marine_ftc.errors import ConfigError
from marine_ftc.scenario import builtin_scenario, to_toml, validate_scenario

runner = CliRunner()


@functools.cache
def exported(name: str) -> str:
    return to_toml(builtin_scenario(name))


def base_dict() -> dict:
    """The exported 'calm' scenario, shortened to 2 s: a valid starting point."""
    d = tomllib.loads(exported("calm"))
    d["simulation"]["duration"] = 2.0
    d["simulation"]["transient"] = 0.0
    return d


def write(tmp_path, data, name="scenario.toml"):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else tomlkit.dumps(data))
    return p


def assert_refused(result, field: str):
    """Exit 2, exactly one line on stderr, 'error: <field>...', nothing like a traceback."""
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert isinstance(result.exception, SystemExit)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"error: {field}"), lines[0]
    assert "Traceback" not in result.output and "Traceback" not in result.stderr


def fault(**kw):
    return {"kind": "interruption", "thruster": 1, "start": 0.5} | kw


def _set(path, value):
    def mutate(d):
        node = d
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = value

    return mutate


def _delete(path):
    def mutate(d):
        node = d
        for p in path[:-1]:
            node = node[p]
        del node[path[-1]]

    return mutate


def _faults(*records):
    def mutate(d):
        d["faults"] = list(records)

    return mutate


# (id, mutation of the valid dict, field the single error line must name)
CASES = [
    ("unknown-key-top", _set(("bogus",), 1), "bogus"),
    ("unknown-key-nested", _set(("simulation", "bogus"), 1), "simulation.bogus"),
    (
        "unknown-key-deep",
        _set(("simulation", "divergence", "bogus"), 1),
        "simulation.divergence.bogus",
    ),
    ("unknown-key-in-fault", _faults(fault(bogus=1)), "faults[0].bogus"),
    ("unknown-key-in-reference", _set(("reference", "radius"), 3.0), "reference.radius"),
    ("wrong-type-duration", _set(("simulation", "duration"), "long"), "simulation.duration"),
    ("wrong-type-seed", _set(("simulation", "seed"), 1.5), "simulation.seed"),
    ("wrong-type-enabled", _set(("disturbance", "enabled"), "maybe"), "disturbance.enabled"),
    ("wrong-type-G", _set(("thrusters", "G"), "identity"), "thrusters.G"),
    ("wrong-type-fault-thruster", _faults(fault(thruster="one")), "faults[0].thruster"),
    ("negative-mass", _set(("vehicle", "m11"), -5.0), "vehicle.m11"),
    ("zero-inertia", _set(("vehicle", "m33"), 0.0), "vehicle.m33"),
    ("positive-damping", _set(("vehicle", "X_u"), 10.0), "vehicle.X_u"),
    ("negative-duration", _set(("simulation", "duration"), -2.0), "simulation.duration"),
    ("negative-dt", _set(("simulation", "dt"), -0.001), "simulation.dt"),
    ("negative-transient", _set(("simulation", "transient"), -1.0), "simulation.transient"),
    ("negative-fault-start", _faults(fault(start=-1.0)), "faults[0].start"),
    (
        "negative-noise-interval",
        _set(("disturbance", "noise_interval"), -1.0),
        "disturbance.noise_interval",
    ),
    ("fault-on-thruster-7-of-4", _faults(fault(thruster=7)), "faults[0].thruster"),
    ("fault-on-thruster-0", _faults(fault(thruster=0)), "faults[0].thruster"),
    ("nan-mass", _set(("vehicle", "m22"), math.nan), "vehicle.m22"),
    (
        "inf-bound",
        _set(("simulation", "divergence", "max_position"), math.inf),
        "simulation.divergence.max_position",
    ),
    ("nan-in-G", lambda d: d["thrusters"]["G"][0].__setitem__(0, math.nan), "thrusters.G[0][0]"),
    (
        "inf-in-amplitude",
        _set(("disturbance", "amplitude"), [30.0, math.inf, 30.0]),
        "disturbance.amplitude[1]",
    ),
    ("nan-fault-bias", _faults(fault(kind="stuck", bias=math.nan)), "faults[0].bias"),
    ("inf-fault-end", _faults(fault(end=math.inf)), "faults[0].end"),
    (
        "-inf-initial-state",
        _set(("vehicle", "initial_state", "x"), -math.inf),
        "vehicle.initial_state.x",
    ),
    ("sample-time-below-dt", _set(("simulation", "sample_time"), 0.0005), "simulation.sample_time"),
    (
        "sample-time-not-multiple",
        _set(("simulation", "sample_time"), 0.0105),
        "simulation.sample_time",
    ),
    ("fault-end-before-start", _faults(fault(start=1.0, end=0.5)), "faults[0]"),
    ("fault-end-equals-start", _faults(fault(start=1.0, end=1.0)), "faults[0]"),
    ("fault-after-run", _faults(fault(start=5.0)), "faults[0].start"),
    ("missing-disturbance-enabled", _delete(("disturbance", "enabled")), "disturbance.enabled"),
    ("missing-disturbance", _delete(("disturbance",)), "disturbance"),
    ("unknown-fault-kind", _faults(fault(kind="melted")), "faults[0]"),
    (
        "loe-zeta-out-of-range",
        _faults(fault(kind="loss_of_effectiveness", zeta=1.5)),
        "faults[0].zeta",
    ),
    ("poor-contact-hi-below-lo", _faults(fault(kind="poor_contact", lo=0.8, hi=0.2)), "faults[0]"),
    ("transient-not-shorter", _set(("simulation", "transient"), 2.0), "simulation.transient"),
    (
        "rank-deficient-G",
        _set(("thrusters", "G"), [[1.0, 1.0], [1.0, 1.0], [0.0, 0.0]]),
        "thrusters.G",
    ),
    (
        "theta-max-wrong-length",
        _set(("thrusters", "theta_max"), [1000.0, 1000.0]),
        "thrusters.theta_max",
    ),
    ("theta-max-negative", _set(("thrusters", "theta_max"), -1.0), "thrusters.theta_max"),
    ("unknown-controller", _set(("controller", "name"), "magic"), "controller.name"),
    (
        "lawnmower-radius-too-large",
        _set(("reference",), {"kind": "lawnmower", "turn_radius": 40.0}),
        "reference",
    ),
]


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize("mutate, field", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_scenario_is_refused_by_the_cli(tmp_path, command, mutate, field):
    d = base_dict()
    mutate(d)
    path = write(tmp_path, d)
    args = [command, str(path)] + (["--out", str(tmp_path / "out")] if command == "run" else [])
    result = runner.invoke(app, args)
    assert_refused(result, field)
    assert not (tmp_path / "out").exists()  # nothing was run


def test_the_unmodified_base_scenario_is_accepted(tmp_path):
    """The cases above differ from a valid file only by their mutation."""
    result = runner.invoke(app, ["check", str(write(tmp_path, base_dict()))])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("ok: scenario 'calm'")


@pytest.mark.parametrize("command", ["check", "run"])
def test_invalid_toml_is_refused(tmp_path, command):
    text = to_toml(builtin_scenario("calm")).replace("seed = 0", "seed = = 0")
    path = write(tmp_path, text, "broken.toml")
    result = runner.invoke(app, [command, str(path)])
    assert_refused(result, str(path))
    assert "not valid TOML" in result.stderr and "line" in result.stderr


@pytest.mark.parametrize("command", ["check", "run"])
def test_missing_file_is_refused(tmp_path, command):
    path = tmp_path / "nowhere.toml"
    result = runner.invoke(app, [command, str(path)])
    assert_refused(result, str(path))
    assert "no such file" in result.stderr


@pytest.mark.parametrize("command", ["check", "run"])
def test_binary_file_is_refused(tmp_path, command):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00\x81 not text")
    assert_refused(runner.invoke(app, [command, str(path)]), str(path))


def test_real_entry_point_refuses_with_exit_2_and_no_traceback(tmp_path):
    """The same through a real process (the console script's main)."""
    d = base_dict()
    d["vehicle"]["m11"] = -1.0
    path = write(tmp_path, d)
    for cmd in ("check", "run"):
        proc = subprocess.run(
            [sys.executable, "-m", "marine_ftc.cli", cmd, str(path)],
            capture_output=True,
            text=True,
            timeout=60,
            cwd=tmp_path,
        )
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.strip().splitlines() == [
            "error: vehicle.m11: Input should be greater than 0"
        ]
        assert proc.stdout == ""


# ----------------------------------------------------------------------------- union fields


@pytest.mark.parametrize(
    "path, value",
    [
        (("thrusters", "theta_max"), "x"),
        (("thrusters", "theta_max"), math.nan),
        (("disturbance", "noise_power"), "x"),
        (("disturbance", "noise_power"), math.inf),
    ],
    ids=["theta_max-str", "theta_max-nan", "noise_power-str", "noise_power-inf"],
)
def test_wrong_value_in_a_union_field_gives_one_line(tmp_path, path, value):
    d = base_dict()
    _set(path, value)(d)
    assert_refused(runner.invoke(app, ["check", str(write(tmp_path, d))]), ".".join(path))
    result = runner.invoke(app, ["check", str(write(tmp_path, d))])
    assert ".float" not in result.stderr


@pytest.mark.parametrize(
    "powers, ok",
    [([1.0, 50.0, 900.0], True), ([1.0, -50.0, 900.0], False)],
    ids=["valid-per-axis", "negative-per-axis"],
)
def test_per_axis_noise_power(tmp_path, powers, ok):
    d = base_dict()
    d["disturbance"]["noise_power"] = powers
    result = runner.invoke(app, ["check", str(write(tmp_path, d))])
    if ok:
        assert result.exit_code == 0, result.output
    else:
        assert_refused(result, "disturbance.noise_power")


# ----------------------------------------------------------------------------- every leaf


def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list) and node and isinstance(node[0], dict):
        for i, v in enumerate(node):
            yield from _leaves(v, (*path, i))
    else:
        yield path, node


def _fmt(path):
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else ("." if out else "") + p
    return out


_CORE_CONTROLLER_KEYS = {"name", "variant", "kinematic", "baseline"}
_LEAF_CASES = []
for _name, _section in (("paper", None), ("lawnmower", "reference")):
    _sc = builtin_scenario(_name)
    for _path, _v in _leaves(tomllib.loads(exported(_name))):
        if _section is not None and _path[0] != _section:
            continue
        if _path[0] == "controller" and _path[1] not in _CORE_CONTROLLER_KEYS:
            continue  # the PEFC/AOFC gain tables belong to their controllers' own tests
        if isinstance(_v, bool) or not isinstance(_v, float):
            bads = [3] if isinstance(_v, str) else ["x"]
        else:
            bads = [math.nan, math.inf, -math.inf, "x"]
        marks = ()
        for _bad in bads:
            _LEAF_CASES.append(
                pytest.param(_name, _path, _bad, marks=marks, id=f"{_name}:{_fmt(_path)}={_bad!r}")
            )


@pytest.mark.parametrize("name, path, bad", _LEAF_CASES)
def test_every_field_refuses_non_finite_and_wrong_type(name, path, bad):
    """Replace one leaf of an exported built-in: exactly one problem, naming that field."""
    d = tomllib.loads(exported(name))
    _set(path, bad)(d)
    with pytest.raises(ConfigError) as info:
        validate_scenario(d)
    lines = getattr(info.value, "lines", [str(info.value)])
    assert len(lines) == 1, lines
    # a bad discriminator ('kind') is reported on the record it selects
    expected = _fmt(path[:-1]) if path[-1] == "kind" else _fmt(path)
    assert lines[0].startswith(expected), lines[0]
    assert info.value.field.startswith(expected)
