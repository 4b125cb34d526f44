"""Campaigns: a base scenario plus what varies -- random draws (Monte Carlo) and grids (sweeps).

A campaign is a validated, frozen description (:class:`Campaign`, read from TOML by
:func:`load_campaign`).  :class:`CampaignPlan` turns it into runs: run ``i`` is grid point
``g = i % n_grid`` and Monte Carlo draw ``m = i // n_grid``; its random parameters come from
``np.random.SeedSequence([campaign.seed, m])`` only, so

- a run's parameters depend on nothing but the campaign and its index (not on the number of
  workers, the chunking or the order runs finish in);
- every controller and every grid point sees the same draws (common random numbers: a
  comparison between controllers or gains is paired, run by run);
- raising ``runs`` keeps the indices and parameters of the runs already made, so a finished
  campaign can be extended with ``--resume --runs N``.

Each (run, controller) pair is one simulation: the base scenario's dict is modified
(``fixed``, grid point, draws, fault draws, noise seed, controller), validated as a
:class:`~marine_ftc.scenario.Scenario` (an invalid draw is caught and recorded as the run's
``error``) and run by :func:`marine_ftc.simulate.simulate`.  :func:`run_pairs` is the task
function every executor (process pool, Dask) calls; it returns one flat row per pair.

Execution lives in :mod:`marine_ftc.campaign_exec`, the report in
:mod:`marine_ftc.campaign_report`.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from marine_ftc.errors import ConfigError, MarineFTCError
from marine_ftc.faults import FAULT_KINDS

_cfg = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

# child streams of a draw's SeedSequence; a new source gets a new index, so none shifts another
_STREAM_FAULTS, _STREAM_DRAWS, _STREAM_NOISE = 0, 1, 2
#: severity bins of the survival heat map (severity is in [0, 1], see :func:`fault_severity`)
SEVERITY_BINS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)


# ----------------------------------------------------------------------------- the model


class ControllerSpec(BaseModel):
    """One controller to compare: a registered name, an optional variant and a label."""

    model_config = _cfg
    name: str = Field(description="one of `marine-ftc controllers`")
    variant: str | None = Field(
        default=None, description="controller variant, e.g. printed|repaired"
    )
    label: str | None = Field(
        default=None, description="name in the results (default: name or name:variant)"
    )

    @property
    def key(self) -> str:
        if self.label:
            return self.label
        return self.name if self.variant is None else f"{self.name}:{self.variant}"


class FaultDraws(BaseModel):
    """Random thruster faults (Table 1): one kind per thruster, then its parameters.

    Every thruster listed draws a kind (weighted) and, whatever the kind, the same set of
    uniform numbers (onset, zeta, bias, hold), so changing the weights changes only the kinds.
    """

    model_config = _cfg
    thrusters: list[int] | None = Field(default=None, description="1-based; default: all")
    kinds: list[Literal[FAULT_KINDS]] = Field(
        default=list(FAULT_KINDS), min_length=1, description="Table 1 modes drawn from"
    )
    weights: list[float] | None = Field(default=None, description="relative weight of each kind")
    max_faulty: int | None = Field(
        default=None, ge=0, description="at most this many faulty thrusters"
    )
    onset: tuple[float, float] = Field(default=(0.0, 0.0), description="s, uniform")
    zeta: tuple[float, float] = Field(
        default=(0.1, 0.9), description="loss_of_effectiveness: remaining share"
    )
    stuck_bias: tuple[float, float] = Field(
        default=(-100.0, 100.0), description="stuck: theta_s, N"
    )
    poor_contact_hold: tuple[float, float] = Field(
        default=(1.0, 1.0), description="poor_contact: s between redraws"
    )
    poor_contact_zeta: tuple[float, float] = Field(
        default=(0.0, 1.0), description="poor_contact: zeta ~ U(lo, hi) (fixed range)"
    )
    keep_base_faults: bool = Field(
        default=False, description="add to the base's faults instead of replacing them"
    )

    @model_validator(mode="after")
    def _ranges(self):
        for name in ("onset", "zeta", "stuck_bias", "poor_contact_hold", "poor_contact_zeta"):
            lo, hi = getattr(self, name)
            if hi < lo:
                raise _FieldError(name, f"upper bound {hi} is below lower bound {lo}")
        if self.onset[0] < 0:
            raise _FieldError("onset", "must be >= 0 s")
        if not (0.0 < self.zeta[0] and self.zeta[1] < 1.0):
            raise _FieldError("zeta", "must lie strictly between 0 and 1 (Table 1: 0 < zeta < 1)")
        if not (0.0 <= self.poor_contact_zeta[0] and self.poor_contact_zeta[1] <= 1.0):
            raise _FieldError("poor_contact_zeta", "must lie within [0, 1]")
        if self.poor_contact_hold[0] <= 0:
            raise _FieldError("poor_contact_hold", "must be > 0 s")
        if self.weights is not None:
            if len(self.weights) != len(self.kinds):
                raise _FieldError(
                    "weights", f"has {len(self.weights)} entries for {len(self.kinds)} kinds"
                )
            if any(w < 0 for w in self.weights) or sum(self.weights) <= 0:
                raise _FieldError("weights", "must be >= 0 with a positive sum")
        if len(set(self.kinds)) != len(self.kinds):
            raise _FieldError("kinds", "lists a kind twice")
        if self.thrusters is not None:
            if not self.thrusters:
                raise _FieldError("thrusters", "is empty")
            if len(set(self.thrusters)) != len(self.thrusters) or min(self.thrusters) < 1:
                raise _FieldError("thrusters", "must be distinct thruster numbers >= 1")
        return self


class Draw(BaseModel):
    """A random parameter: a dotted path into the scenario and a distribution.

    ``uniform(low, high)``, ``loguniform(low, high)``, ``normal(mean, std)``,
    ``integers(low, high)`` (both inclusive) or ``choice(values)``.  A scalar drawn for a list
    (e.g. ``disturbance.amplitude``) is used for every element; index one with ``path[k]``.
    """

    model_config = _cfg
    path: str
    dist: Literal["uniform", "loguniform", "normal", "integers", "choice"]
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None
    values: list[Any] | None = None

    @model_validator(mode="after")
    def _params(self):
        need = {
            "uniform": ("low", "high"),
            "loguniform": ("low", "high"),
            "integers": ("low", "high"),
            "normal": ("mean", "std"),
            "choice": ("values",),
        }[self.dist]
        for name in ("low", "high", "mean", "std", "values"):
            v = getattr(self, name)
            if name in need and v is None:
                raise _FieldError(name, f"required by dist = '{self.dist}'")
            if name not in need and v is not None:
                raise _FieldError(name, f"not used by dist = '{self.dist}'")
        if self.dist in ("uniform", "loguniform", "integers") and self.high < self.low:
            raise _FieldError("high", f"{self.high} is below low = {self.low}")
        if self.dist == "loguniform" and self.low <= 0:
            raise _FieldError("low", "must be > 0 for a loguniform draw")
        if self.dist == "integers" and (self.low != int(self.low) or self.high != int(self.high)):
            raise _FieldError("low", "integers needs whole-number bounds")
        if self.dist == "normal" and self.std < 0:
            raise _FieldError("std", "must be >= 0")
        if self.dist == "choice" and not self.values:
            raise _FieldError("values", "is empty")
        return self

    def sample(self, rng: np.random.Generator):
        if self.dist == "uniform":
            return float(rng.uniform(self.low, self.high))
        if self.dist == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        if self.dist == "normal":
            return float(rng.normal(self.mean, self.std))
        if self.dist == "integers":
            return int(rng.integers(int(self.low), int(self.high), endpoint=True))
        return copy.deepcopy(self.values[int(rng.integers(len(self.values)))])


class _FieldError(ValueError):
    """A model-validator problem attached to one field (reported as ``<loc>.<field>``)."""

    def __init__(self, field: str, problem: str):
        self.field = field
        super().__init__(f"{field}: {problem}")


def _flatten(d: dict, prefix: str = "") -> dict:
    """Nested tables -> dotted paths (``{'a': {'b': 1}}`` -> ``{'a.b': 1}``)."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


class Campaign(BaseModel):
    """A complete, validated campaign description (see ``docs/campaigns.md``)."""

    model_config = _cfg
    name: str = "campaign"
    description: str = ""
    base: Any = Field(
        description="built-in scenario name, path to a scenario TOML, or an inline table"
    )
    seed: int = Field(ge=0, description="campaign seed; draw m uses SeedSequence([seed, m])")
    runs: int = Field(ge=1, description="Monte Carlo draws (per grid point)")
    controllers: list[ControllerSpec] = Field(min_length=1)
    survival_threshold: float = Field(
        gt=0, description="m: a bounded run survives if rms_position_error_steady is below it"
    )
    vary_noise_seed: bool = Field(default=True, description="draw simulation.seed per draw")
    fixed: dict[str, Any] = Field(
        default_factory=dict, description="dotted path -> value, every run"
    )
    faults: FaultDraws | None = None
    draws: list[Draw] = Field(default_factory=list)
    grid: dict[str, list[Any]] = Field(
        default_factory=dict, description="dotted path -> values (product)"
    )

    @field_validator("base", mode="before")
    @classmethod
    def _base(cls, v):
        if isinstance(v, str):
            if not v:
                raise ValueError("is empty")
            return v
        if isinstance(v, dict):
            return v
        raise ValueError(
            "must be a built-in scenario name, a path to a scenario TOML file, "
            "or an inline [base] table"
        )

    @field_validator("controllers", mode="before")
    @classmethod
    def _controllers(cls, v):
        if isinstance(v, list):
            return [{"name": x} if isinstance(x, str) else x for x in v]
        return v

    @field_validator("fixed", "grid", mode="before")
    @classmethod
    def _paths(cls, v):
        return _flatten(v) if isinstance(v, dict) else v

    @model_validator(mode="after")
    def _consistent(self):
        keys = [c.key for c in self.controllers]
        for j, k in enumerate(keys):
            if keys.index(k) != j:
                raise _FieldError(
                    f"controllers[{j}]", f"'{k}' is listed twice (give a distinct label)"
                )
        for path, values in self.grid.items():
            if not values:
                raise _FieldError(f"grid.{path}", "has no values")
        seen: dict[str, str] = {}
        sources = (
            [("fixed", p) for p in self.fixed]
            + [("grid", p) for p in self.grid]
            + [(f"draws[{j}].path", d.path) for j, d in enumerate(self.draws)]
        )
        for where, path in sources:
            label = where if where.startswith("draws") else f"{where}.{path}"
            try:
                tokens = parse_path(path)
            except ValueError as exc:
                raise _FieldError(label, str(exc)) from None
            if tokens[0] == "controller" and len(tokens) == 2 and tokens[1] in ("name", "variant"):
                raise _FieldError(label, "is set by the campaign's controllers list")
            if tokens == ["simulation", "seed"] and self.vary_noise_seed:
                raise _FieldError(
                    label,
                    "is drawn per run (vary_noise_seed = true); set "
                    "vary_noise_seed = false to control it",
                )
            if (
                tokens[0] == "faults"
                and self.faults is not None
                and not self.faults.keep_base_faults
            ):
                raise _FieldError(label, "the [faults] draws replace the base's faults")
            if path in seen:
                raise _FieldError(label, f"is also set by {seen[path]}")
            seen[path] = label
        return self

    @property
    def n_grid(self) -> int:
        return math.prod(len(v) for v in self.grid.values()) if self.grid else 1

    @property
    def n_runs(self) -> int:
        return self.runs * self.n_grid

    def controller(self, key: str) -> ControllerSpec:
        for c in self.controllers:
            if c.key == key:
                return c
        raise KeyError(key)

    def identity(self) -> str:
        """Hash of what decides each run's parameters and result (not runs, controllers,
        threshold, name): a resumed campaign must have the same identity."""
        d = self.model_dump(
            mode="json",
            exclude={"runs", "controllers", "survival_threshold", "name", "description"},
        )
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


# ----------------------------------------------------------------------------- dotted paths

_PATH_RE = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*|\[\d+\])*$")
_TOKEN_RE = re.compile(r"([A-Za-z_]\w*)|\[(\d+)\]")


def parse_path(path: str) -> list:
    """``'a.b[2].c'`` -> ``['a', 'b', 2, 'c']``."""
    if not isinstance(path, str) or not _PATH_RE.match(path):
        raise ValueError(
            f"'{path}' is not a dotted path like 'controller.kinematic.k1' or "
            "'disturbance.amplitude[0]'"
        )
    return [name if name else int(idx) for name, idx in _TOKEN_RE.findall(path)]


def _locate(root, tokens: list):
    """(container, last token) of a path in nested dicts/lists; KeyError if it does not exist."""
    node = root
    for j, tok in enumerate(tokens):
        where = _join(tokens[:j]) or "the scenario"
        if isinstance(tok, int):
            if not isinstance(node, list) or tok >= len(node):
                raise KeyError(f"{where} has no element [{tok}]")
        elif not isinstance(node, dict) or tok not in node:
            known = ", ".join(node) if isinstance(node, dict) else ""
            raise KeyError(f"{where} has no key '{tok}'" + (f" (keys: {known})" if known else ""))
        if j == len(tokens) - 1:
            return node, tok
        node = node[tok]
    raise KeyError("empty path")


def set_path(root: dict, path: str, value) -> None:
    """Set ``path`` in the nested dict ``root``; the key must exist (typos are errors).

    A scalar set on a list is used for every element."""
    node, last = _locate(root, parse_path(path))
    target = node[last]
    if isinstance(target, list) and not isinstance(value, list | tuple):
        value = [value] * len(target)
    node[last] = list(value) if isinstance(value, tuple) else value


def _join(tokens) -> str:
    out = ""
    for t in tokens:
        out += f"[{t}]" if isinstance(t, int) else ("." if out else "") + t
    return out


# ----------------------------------------------------------------------------- loading


def _campaign_lines(exc: ValidationError) -> list[str]:
    from marine_ftc.scenario import _pydantic_lines

    lines = []
    for line, err in zip(_pydantic_lines(exc), exc.errors(), strict=True):
        ctx_err = (err.get("ctx") or {}).get("error")
        if isinstance(ctx_err, _FieldError):
            loc, _, _ = line.partition(": ")
            loc = "" if loc == "<top>" else loc
            line = f"{loc + '.' if loc else ''}{ctx_err.field}: {str(ctx_err).partition(': ')[2]}"
        lines.append(line)
    return lines


def _config_error(lines: list[str]) -> ConfigError:
    return ConfigError.from_lines(lines)


def validate_campaign(data: dict, root: Path | None = None) -> Campaign:
    """Validate a dict (parsed TOML) into a :class:`Campaign` with its base resolved to an
    inline table and checked (draws, grid points).  Raises :class:`ConfigError` naming the field.

    ``root`` is the directory relative ``base`` paths are read from.  Controller names are
    checked against the registry by :func:`check_controllers` (they may be registered later).
    """
    try:
        camp = Campaign.model_validate(data)
    except ValidationError as exc:
        raise _config_error(_campaign_lines(exc)) from None
    camp = camp.model_copy(update={"base": resolve_base(camp.base, root)})
    CampaignPlan(camp).check()
    return camp


def resolve_base(base, root: Path | None = None) -> dict:
    """Base scenario -> validated scenario dict (JSON-ready)."""
    from marine_ftc.scenario import BUILTINS, builtin_scenario, load_scenario, validate_scenario

    try:
        if isinstance(base, dict):
            sc = validate_scenario(base)
        elif base in BUILTINS:
            sc = builtin_scenario(base)
        else:
            p = Path(base)
            if not p.is_absolute() and root is not None and (root / p).exists():
                p = root / p
            sc = load_scenario(p)
    except ConfigError as exc:
        lines = [
            f"base.{ln}"
            if isinstance(base, dict)
            else (f"base: {ln}" if ln.startswith(str(base)) else f"base ({base}): {ln}")
            for ln in exc.lines
        ]
        raise _config_error(lines) from None
    return sc.model_dump(mode="json")


def load_campaign(path: str | Path, runs: int | None = None) -> Campaign:
    """Read and validate a campaign TOML file; ``runs`` overrides its number of draws."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(str(path), "no such campaign file")
    from marine_ftc.scenario import read_toml

    data = read_toml(p)
    if runs is not None:
        if runs < 1:
            raise ConfigError("--runs", f"must be >= 1, got {runs}")
        data["runs"] = runs
    return validate_campaign(data, root=p.parent)


def check_controllers(camp: Campaign) -> None:
    """Every controller of the campaign is registered, else :class:`ConfigError`."""
    from marine_ftc.controllers import controller_names

    known = controller_names()
    for j, c in enumerate(camp.controllers):
        if c.name not in known:
            raise ConfigError(
                f"controllers[{j}]", f"unknown controller '{c.name}' (known: {', '.join(known)})"
            )


# ----------------------------------------------------------------------------- the plan


def fault_severity(
    kind: str, zeta: float, bias: float, lo: float, hi: float, theta_max: float
) -> float:
    """One number in [0, 1] per fault for the heat map: 0 healthy, 1 no usable thrust.

    loss_of_effectiveness ``1 - zeta``; stuck ``min(1, |bias| / theta_max)``; interruption 1;
    poor_contact ``1 - (lo + hi) / 2`` (one minus the mean effectiveness).
    """
    if kind == "loss_of_effectiveness":
        return 1.0 - zeta
    if kind == "stuck":
        return min(1.0, abs(bias) / theta_max)
    if kind == "interruption":
        return 1.0
    if kind == "poor_contact":
        return 1.0 - 0.5 * (lo + hi)
    return 0.0


class CampaignPlan:
    """The runs of a (validated, base-resolved) campaign: parameters and scenarios by index."""

    def __init__(self, camp: Campaign):
        if not isinstance(camp.base, dict):
            camp = camp.model_copy(update={"base": resolve_base(camp.base)})
        self.campaign = camp
        self.base = camp.base
        self.grid_paths = list(camp.grid)
        self.grid_points = list(itertools.product(*camp.grid.values())) if camp.grid else [()]
        self.n_thrusters = len(self.base["thrusters"]["G"][0])
        tm = self.base["thrusters"]["theta_max"]
        self.theta_max = (
            [float(tm)] * self.n_thrusters if not isinstance(tm, list) else [float(x) for x in tm]
        )
        f = camp.faults
        self.fault_thrusters = (
            list(f.thrusters)
            if f and f.thrusters is not None
            else list(range(1, self.n_thrusters + 1))
        )
        if f is not None:
            w = np.asarray(f.weights if f.weights is not None else [1.0] * len(f.kinds), float)
            self.kind_cdf = np.cumsum(w) / w.sum()

    @property
    def n_runs(self) -> int:
        return self.campaign.n_runs

    def pairs(self) -> list[tuple[int, str]]:
        """Every (run, controller) pair, run-major."""
        keys = [c.key for c in self.campaign.controllers]
        return [(i, k) for i in range(self.n_runs) for k in keys]

    # -- parameters

    def draw_faults(self, rng: np.random.Generator) -> tuple[list[dict], dict]:
        f = self.campaign.faults
        nt = len(self.fault_thrusters)
        u = rng.random((nt, 5))  # kind, onset, zeta, bias, hold: drawn whatever the kind
        priority = rng.random(nt)  # which faults survive a max_faulty cut
        kinds = [
            f.kinds[min(int(np.searchsorted(self.kind_cdf, x, side="right")), len(f.kinds) - 1)]
            for x in u[:, 0]
        ]
        if f.max_faulty is not None:
            faulty = [j for j in range(nt) if kinds[j] != "normal"]
            if len(faulty) > f.max_faulty:
                keep = set(sorted(faulty, key=lambda j: priority[j])[: f.max_faulty])
                kinds = [
                    k if (j in keep or k == "normal") else "normal" for j, k in enumerate(kinds)
                ]

        def lerp(rng_, x):
            return rng_[0] + (rng_[1] - rng_[0]) * float(x)

        records, params = [], {}
        lo, hi = f.poor_contact_zeta
        for j, thr in enumerate(self.fault_thrusters):
            kind = kinds[j]
            onset, zeta = lerp(f.onset, u[j, 1]), lerp(f.zeta, u[j, 2])
            bias, hold = lerp(f.stuck_bias, u[j, 3]), lerp(f.poor_contact_hold, u[j, 4])
            col = f"fault.T{thr}"
            params[f"{col}.kind"] = kind
            nan = float("nan")
            params[f"{col}.onset"] = onset if kind != "normal" else nan
            params[f"{col}.zeta"] = zeta if kind == "loss_of_effectiveness" else nan
            params[f"{col}.bias"] = bias if kind == "stuck" else nan
            params[f"{col}.hold"] = hold if kind == "poor_contact" else nan
            params[f"{col}.severity"] = fault_severity(
                kind, zeta, bias, lo, hi, self.theta_max[thr - 1]
            )
            if kind == "normal":
                continue
            rec: dict = {"kind": kind, "thruster": thr, "start": onset}
            if kind == "loss_of_effectiveness":
                rec["zeta"] = zeta
            elif kind == "stuck":
                rec["bias"] = bias
            elif kind == "poor_contact":
                rec.update(lo=lo, hi=hi, hold=hold)
            records.append(rec)
        return records, params

    def parameters(self, run: int) -> tuple[dict, list[dict] | None, dict]:
        """(path -> value for the scenario, drawn fault records or None, row columns)."""
        camp = self.campaign
        if not 0 <= run < self.n_runs:
            raise IndexError(f"run {run} outside 0..{self.n_runs - 1}")
        g, m = run % camp.n_grid, run // camp.n_grid
        ss = np.random.SeedSequence([camp.seed, m])
        streams = ss.spawn(3)
        values: dict = {}
        row: dict = {"run": run, "draw": m, "grid_point": g}
        for path, v in zip(self.grid_paths, self.grid_points[g], strict=True):
            values[path] = v
        draw_streams = streams[_STREAM_DRAWS].spawn(len(camp.draws)) if camp.draws else []
        for d, s in zip(camp.draws, draw_streams, strict=True):
            values[d.path] = d.sample(np.random.default_rng(s))
        for path, v in values.items():
            if isinstance(v, list | tuple):
                for k, x in enumerate(v):
                    row[f"{path}[{k}]"] = x
            else:
                row[path] = v
        if camp.vary_noise_seed:
            seed = int(streams[_STREAM_NOISE].generate_state(1, np.uint32)[0])
            values["simulation.seed"] = seed
            row["simulation.seed"] = seed
        faults = None
        if camp.faults is not None:
            faults, fparams = self.draw_faults(np.random.default_rng(streams[_STREAM_FAULTS]))
            row.update(fparams)
        return values, faults, row

    def scenario_dict(self, run: int, controller: str) -> tuple[dict, dict]:
        """The modified base dict of a pair (not yet validated) and its row columns."""
        values, faults, row = self.parameters(run)
        data = copy.deepcopy(self.base)
        for path, v in self.campaign.fixed.items():
            set_path(data, path, copy.deepcopy(v))
        for path, v in values.items():
            set_path(data, path, copy.deepcopy(v))
        if faults is not None:
            data["faults"] = (
                data["faults"] if self.campaign.faults.keep_base_faults else []
            ) + faults
        spec = self.campaign.controller(controller)
        data["controller"]["name"] = spec.name
        data["controller"]["variant"] = spec.variant
        return data, row

    def scenario(self, run: int, controller: str):
        """The validated :class:`~marine_ftc.scenario.Scenario` of a pair."""
        from marine_ftc.scenario import validate_scenario

        data, _ = self.scenario_dict(run, controller)
        return validate_scenario(data)

    # -- validation of the plan itself

    def check(self) -> None:
        """Paths exist, and draw 0 of every grid point (first 256) makes a valid scenario."""
        from marine_ftc.scenario import validate_scenario

        camp = self.campaign
        n_thr = self.n_thrusters
        if camp.faults is not None:
            bad = [t for t in self.fault_thrusters if t > n_thr]
            if bad:
                raise ConfigError(
                    "faults.thrusters", f"thruster {bad[0]} does not exist (the base has {n_thr})"
                )
            if camp.faults.max_faulty is not None and camp.faults.max_faulty > len(
                self.fault_thrusters
            ):
                raise ConfigError(
                    "faults.max_faulty",
                    f"{camp.faults.max_faulty} is more than the "
                    f"{len(self.fault_thrusters)} thrusters drawn",
                )
        labels = (
            [(f"fixed.{p}", p) for p in camp.fixed]
            + [(f"grid.{p}", p) for p in camp.grid]
            + [(f"draws[{j}].path", d.path) for j, d in enumerate(camp.draws)]
        )
        for label, path in labels:
            try:
                _locate(self.base, parse_path(path))
            except KeyError as exc:
                raise ConfigError(label, f"'{path}': {exc.args[0]}") from None
        key = camp.controllers[0].key
        base_ctrl = self.base["controller"]
        for g in range(min(camp.n_grid, 256)):
            data, _ = self.scenario_dict(g, key)
            # controller names are checked against the registry apart (check_controllers)
            data["controller"].update(name=base_ctrl["name"], variant=base_ctrl["variant"])
            where = f"grid point {g}" if camp.grid else "run 0"
            if camp.faults is not None:
                dur = float(data["simulation"]["duration"])
                if camp.faults.onset[1] >= dur:
                    raise ConfigError(
                        "faults.onset",
                        f"upper bound {camp.faults.onset[1]} s is not "
                        f"before the end of the run ({dur:g} s, {where})",
                    )
            try:
                validate_scenario(data)
            except ConfigError as exc:
                lines = [
                    f"{where} makes an invalid scenario: {ln}"
                    for ln in exc.lines
                ]
                src = _source_of(exc.field, labels)
                raise _config_error([f"{src}: {ln}" for ln in lines] if src else lines) from None


def _source_of(field: str, labels) -> str | None:
    """The campaign key that sets scenario ``field`` (or a parent/child of it), if any."""
    for label, path in labels:
        if field == path or any(
            field.startswith(path + c) or path.startswith(field + c) for c in ".["
        ):
            return label
    return None


# ----------------------------------------------------------------------------- the task

_PLANS: dict[str, CampaignPlan] = {}


def plan_from_spec(spec: str) -> CampaignPlan:
    """A worker's plan from the campaign's canonical JSON (cached per process)."""
    plan = _PLANS.get(spec)
    if plan is None:
        plan = CampaignPlan(Campaign.model_validate_json(spec))
        _PLANS.clear()
        _PLANS[spec] = plan
    return plan


def campaign_spec(camp: Campaign) -> str:
    """Canonical JSON of a base-resolved campaign: what every worker receives once."""
    return camp.model_dump_json()


def flatten_metrics(metrics: dict) -> dict:
    """Metric lists become columns: per-thruster ``name_T{i}``, other lists ``name_{k}``."""
    from marine_ftc.metrics import REGISTRY

    out = {}
    for name, v in metrics.items():
        if isinstance(v, list):
            per = name in REGISTRY and REGISTRY[name].per_thruster
            for k, x in enumerate(v):
                out[f"{name}_T{k + 1}" if per else f"{name}_{k + 1}"] = (
                    float("nan") if x is None else float(x)
                )
        elif name == "divergence_signal":
            out[name] = v or ""
        elif name == "divergence_time":
            out[name] = float("nan") if v is None else float(v)
        elif isinstance(v, bool | np.bool_):
            out[name] = bool(v)
        elif v is None:
            out[name] = float("nan")
        else:
            out[name] = v
    return out


def run_pair(plan: CampaignPlan, run: int, controller: str) -> dict:
    """Simulate one (run, controller) pair; never raises: a failure is the row's ``error``."""
    from marine_ftc.scenario import validate_scenario
    from marine_ftc.simulate import simulate

    t0, c0 = time.perf_counter(), time.process_time()
    row: dict = {"run": run, "controller": controller}
    try:
        data, params = plan.scenario_dict(run, controller)
        row.update(params)
        sc = validate_scenario(data)
        spec = plan.campaign.controller(controller)
        res = simulate(sc, controller=spec.name, variant=spec.variant, record_scenario=False)
        row.update(flatten_metrics(res.metrics))
        row["error"] = ""
    except MarineFTCError as exc:
        row.update(diverged=False, error=str(exc))
    except Exception as exc:  # a controller bug must not stop the campaign
        row.update(diverged=False, error=f"{type(exc).__name__}: {exc}")
    row["worker_time_s"] = time.perf_counter() - t0
    row["worker_cpu_s"] = time.process_time() - c0
    return row


def run_pairs(spec: str, pairs) -> tuple[list[dict], dict]:
    """Task function of every executor: rows of ``pairs`` and a little about the worker."""
    import os
    import socket

    plan = plan_from_spec(spec)
    warm_up(spec)
    rows = [run_pair(plan, int(r), str(c)) for r, c in pairs]
    return rows, {
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "ready_at": _READY_AT.get(spec),
    }


_READY_AT: dict[str, float] = {}


def warm_up_kernels() -> None:
    """Load the compiled simulation loop (every controller kernel is behind one dispatch) and
    the modules a run imports lazily, with a 4-tick run of the fault-free built-in."""
    from marine_ftc.scenario import builtin_scenario, validate_scenario
    from marine_ftc.simulate import simulate

    data = builtin_scenario("calm").model_dump(mode="json")
    data["simulation"].update(duration=4 * data["simulation"]["sample_time"], transient=0.0)
    data["controller"]["name"] = "baseline"
    simulate(validate_scenario(data), controller="baseline")


def warm_up(spec: str) -> float:
    """Compile/load every kernel of the campaign's controllers with a tiny run; returns the
    wall-clock time (``time.time()``) the process became ready."""
    from marine_ftc.scenario import validate_scenario
    from marine_ftc.simulate import simulate

    if spec in _READY_AT:
        return _READY_AT[spec]
    plan = plan_from_spec(spec)
    for c in plan.campaign.controllers:
        try:
            data, _ = plan.scenario_dict(0, c.key)
            st = data["simulation"]["sample_time"]
            data["simulation"].update(duration=4 * st, transient=0.0)
            data["faults"] = [{"kind": "normal", "thruster": 1, "start": 0.0}]
            simulate(validate_scenario(data), controller=c.name, variant=c.variant)
        except Exception:  # the real run reports it
            pass
    _READY_AT[spec] = time.time()
    return _READY_AT[spec]


# ----------------------------------------------------------------------------- example

EXAMPLE = """\
# marine-ftc campaign: a Monte Carlo over the paper scenario's thruster faults,
# comparing PEFC, PFC and AOFC.   Run it with
#     marine-ftc campaign example > paper-mc.toml
#     marine-ftc campaign paper-mc.toml --out out/paper-mc          # all local cores
#     marine-ftc campaign paper-mc.toml --out out/paper-mc --resume # continue after a stop
#     marine-ftc campaign compare out/paper-mc
# Draw m of the campaign uses np.random.SeedSequence([seed, m]): the same runs, whatever the
# number of workers; every controller sees the same faults (a paired comparison).

name = "paper-monte-carlo"
description = "random Table 1 faults on the paper's trajectory and current"
base = "paper"            # built-in scenario, scenario TOML (relative to this file) or [base] table
seed = 2023               # campaign seed
runs = 200                # Monte Carlo draws (per grid point); `--runs N` overrides
controllers = ["pefc", "pfc", "aofc"]   # or {name = "pefc", variant = "printed", label = "printed"}
survival_threshold = 0.5  # m: survives = stays bounded and rms_position_error_steady < this
vary_noise_seed = true    # each draw its own simulation.seed (current noise, poor-contact draws)

# Keys set for every run (dotted paths into the scenario; tables nest as usual).
[fixed]
"simulation.duration" = 200.0

# One fault kind per thruster, drawn from Table 1's modes; the drawn faults replace the
# paper's (keep_base_faults = true adds them instead).
[faults]
thrusters = [1, 2, 3, 4]
kinds = ["normal", "loss_of_effectiveness", "stuck", "interruption", "poor_contact"]
weights = [0.3, 0.25, 0.2, 0.05, 0.2]
max_faulty = 3                    # four thrusters, three DOF: keep at least one healthy
onset = [0.0, 60.0]               # s, uniform
zeta = [0.2, 0.9]                 # loss_of_effectiveness: remaining share (Table 1: 0 < zeta < 1)
stuck_bias = [-100.0, 100.0]      # stuck: theta_s, N
poor_contact_hold = [0.01, 1.0]   # poor_contact: s between redraws of zeta (paper: 0.01)
poor_contact_zeta = [0.0, 1.0]    # poor_contact: zeta ~ U(lo, hi) (Table 1: 0-1 random)

# Random parameters: a dotted path and a distribution
# (uniform | loguniform: low, high; normal: mean, std; integers: low, high; choice: values).
[[draws]]
path = "disturbance.amplitude"    # a scalar drawn for a list is used for every axis
dist = "uniform"
low = 0.0
high = 60.0                       # N (the paper: 30)

[[draws]]
path = "vehicle.initial_state.y"
dist = "normal"
mean = 9.5
std = 0.5                         # m

# Controller gains by dotted path, e.g.
# [[draws]]
# path = "controller.kinematic.k3"
# dist = "loguniform"
# low = 1.0
# high = 4.0

# A sweep: the cartesian product of these lists, each point with all `runs` draws.
# [grid]
# "controller.kinematic.k1" = [20.0, 40.0, 80.0]
# "disturbance.noise_power" = [0.0, 100.0]
"""
