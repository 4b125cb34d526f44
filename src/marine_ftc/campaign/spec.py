"""The campaign file as a validated, frozen model: :class:`Campaign` and its parts.

A campaign is a base scenario plus what varies: random draws (Monte Carlo, :class:`Draw` and
:class:`FaultDraws`) and grids (sweeps), compared over a list of controllers
(:class:`ControllerSpec`).  This module checks the file's own content; :func:`resolve_base`
turns its ``base`` into a validated scenario dict and :func:`check_controllers` checks the
controller names against the registry.  Whether the draws make valid scenarios is the plan's
check (:meth:`marine_ftc.campaign.plan.CampaignPlan.check`, run by
:func:`marine_ftc.campaign.load.validate_campaign`).  See ``docs/campaigns.md``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from marine_ftc.campaign.paths import _flatten, get_path, overlaps, parse_path
from marine_ftc.config.controllers import current_path, name_problem
from marine_ftc.config.scenario import Scenario
from marine_ftc.errors import ConfigError
from marine_ftc.faults import FAULT_KINDS
from marine_ftc.scenario import (
    BUILTINS,
    _pydantic_lines,
    builtin_scenario,
    load_scenario,
    validate_scenario,
)

_cfg = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

#: the commented example campaigns (``marine-ftc campaign example [NAME]``), shipped as TOML files
EXAMPLE_FILES = {"paper-monte-carlo": "example.toml", "random-faults": "random_faults.toml",
                 "bluerov2-faults": "bluerov2_faults.toml", "pefc-fa-ablation": "pefc_fa_ablation.toml"}
EXAMPLES: dict[str, str] = {
    name: resources.files(__package__).joinpath(f).read_text(encoding="utf-8")
    for name, f in EXAMPLE_FILES.items()
}
#: the default example (``marine-ftc campaign example``)
EXAMPLE: str = EXAMPLES["paper-monte-carlo"]


class ControllerSpec(BaseModel):
    """One controller to compare: a registered name, an optional variant, a label and keys set
    for its runs only (``set``: a variant of a controller's gains, compared on the same draws)."""

    model_config = _cfg
    name: str = Field(description="one of `marine-ftc controllers`")
    variant: str | None = Field(
        default=None, description="controller variant, e.g. printed|repaired"
    )
    label: str | None = Field(
        default=None, description="name in the results (default: name or name:variant)"
    )
    set: dict[str, Any] = Field(
        default_factory=dict,
        description="dotted path under [controller] -> value, set in this controller's runs only, after "
        "[fixed], the grid and the draws (e.g. a gain of its own section: a variant compared run by run "
        "with the others); a controller listed twice needs a label",
    )

    @field_validator("set", mode="before")
    @classmethod
    def _set_paths(cls, v):
        return {current_path(k): x for k, x in _flatten(v).items()} if isinstance(v, dict) else v

    @property
    def key(self) -> str:
        if self.label:
            return self.label
        return self.name if self.variant is None else f"{self.name}:{self.variant}"


class FaultDraws(BaseModel):
    """Random thruster faults (Table 1): one kind per thruster, then its parameters.

    Every thruster listed draws a kind (weighted) and, whatever the kind, the same set of
    uniform numbers (onset, zeta, bias, hold), so changing the weights changes only the kinds.

    The optional fields (``n_faulty``, ``end_probability``/``fault_duration``,
    ``poor_contact_lo``/``poor_contact_hi``, ``stuck_bias_magnitude``) are off by default and
    then change no draw: they use random numbers drawn after all the others.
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
    n_faulty: tuple[int, int] | None = Field(
        default=None,
        description="draw this many faulty thrusters (uniform integer, inclusive), distinct; "
        "each draws a kind from `kinds` (which then must not list 'normal')",
    )
    end_probability: float = Field(
        default=0.0, ge=0.0, le=1.0, description="probability that a fault ends"
    )
    fault_duration: tuple[float, float] = Field(
        default=(5.0, 60.0), description="s, uniform: how long a fault that ends lasts"
    )
    poor_contact_lo: tuple[float, float] | None = Field(
        default=None, description="poor_contact: lo ~ U(a, b) per fault (instead of a fixed range)"
    )
    poor_contact_hi: tuple[float, float] | None = Field(
        default=None,
        description="poor_contact: [gap, top], hi ~ U(lo + gap, top) per fault (with poor_contact_lo)",
    )
    stuck_bias_magnitude: tuple[float, float] | None = Field(
        default=None,
        description="stuck: |theta_s| ~ U(a, b) N with a random sign (instead of stuck_bias)",
    )

    @model_validator(mode="after")
    def _ranges(self):
        names = ["onset", "zeta", "stuck_bias", "poor_contact_hold", "poor_contact_zeta",
                 "fault_duration"]
        names += [n for n in ("n_faulty", "poor_contact_lo", "stuck_bias_magnitude")
                  if getattr(self, n) is not None]
        for name in names:
            lo, hi = getattr(self, name)
            if hi < lo:
                raise _FieldError(name, f"upper bound {hi} is below lower bound {lo}")
        self._optional_fields()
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

    def _optional_fields(self) -> None:
        # a field set to its default is not "given" (a stored campaign lists every field)
        given = {n for n in ("poor_contact_zeta", "stuck_bias")
                 if getattr(self, n) != type(self).model_fields[n].default}
        if self.n_faulty is not None:
            if self.n_faulty[0] < 1:
                raise _FieldError("n_faulty", "must be >= 1 (set no [faults] for none)")
            if self.max_faulty is not None:
                raise _FieldError("n_faulty", "not with max_faulty (n_faulty sets the number)")
            if "normal" in self.kinds:
                raise _FieldError(
                    "kinds", "must not list 'normal' with n_faulty (the drawn thrusters are faulty)"
                )
            if self.thrusters is not None and self.n_faulty[1] > len(self.thrusters):
                raise _FieldError(
                    "n_faulty", f"{self.n_faulty[1]} is more than the {len(self.thrusters)} "
                    "thrusters listed"
                )
        if self.fault_duration[0] <= 0:
            raise _FieldError("fault_duration", "must be > 0 s")
        if self.poor_contact_lo is not None:
            if "poor_contact_zeta" in given:
                raise _FieldError("poor_contact_lo", "not with poor_contact_zeta (give one)")
            if self.poor_contact_hi is None:
                raise _FieldError("poor_contact_hi", "required with poor_contact_lo")
            gap, top = self.poor_contact_hi
            if not 0.0 <= self.poor_contact_lo[0]:
                raise _FieldError("poor_contact_lo", "must be >= 0")
            if gap < 0 or top > 1.0:
                raise _FieldError("poor_contact_hi", "[gap, top] needs gap >= 0 and top <= 1")
            if self.poor_contact_lo[1] + gap > top:
                raise _FieldError(
                    "poor_contact_hi",
                    f"lo up to {self.poor_contact_lo[1]} plus gap {gap} exceeds top {top}",
                )
        elif self.poor_contact_hi is not None:
            raise _FieldError("poor_contact_hi", "only with poor_contact_lo")
        if self.stuck_bias_magnitude is not None:
            if "stuck_bias" in given:
                raise _FieldError("stuck_bias_magnitude", "not with stuck_bias (give one)")
            if self.stuck_bias_magnitude[0] < 0:
                raise _FieldError("stuck_bias_magnitude", "must be >= 0 N")

    @property
    def extended(self) -> bool:
        """Whether any optional draw is on (they add row columns: end, lo, hi)."""
        return (
            self.n_faulty is not None
            or self.end_probability > 0
            or self.poor_contact_lo is not None
            or self.stuck_bias_magnitude is not None
        )


class Draw(BaseModel):
    """A random parameter: a dotted path into the scenario and a distribution.

    ``uniform(low, high)``, ``loguniform(low, high)``, ``normal(mean, std)``,
    ``integers(low, high)`` (both inclusive) or ``choice(values)``.  A scalar drawn for a list
    (e.g. ``disturbance.amplitude``) is used for every element; index one with ``path[k]``.
    """

    model_config = _cfg
    path: str
    dist: Literal["uniform", "loguniform", "normal", "integers", "choice"]

    @field_validator("path", mode="before")
    @classmethod
    def _current(cls, v):
        return current_path(v) if isinstance(v, str) else v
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
    feasibility_class: bool = Field(
        default=False,
        description="add each row's feasibility class (feasible | infeasible), from its faults",
    )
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
        return {current_path(k): x for k, x in _flatten(v).items()} if isinstance(v, dict) else v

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
        for j, c in enumerate(self.controllers):
            for path in c.set:
                label = f"controllers[{j}].set.{path}"
                try:
                    tokens = parse_path(path)
                except ValueError as exc:
                    raise _FieldError(label, str(exc)) from None
                if tokens[0] != "controller":
                    raise _FieldError(label, "must be a key of [controller]: every controller of a campaign "
                                             "runs on the same vehicle, draws and noise")
                if len(tokens) == 2 and tokens[1] in ("name", "variant"):
                    raise _FieldError(label, "is set by the controller's own name and variant")
                other = next((seen[p] for p in seen if overlaps(p, path)), None)
                if other is not None:
                    raise _FieldError(label, f"is also set by {other} (for every controller)")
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
        # keys added later leave the identity of a campaign that does not use them unchanged
        # (a directory made before they existed still resumes)
        for key, default in _LATER_KEYS.items():
            if d.get(key) == default:
                d.pop(key, None)
        if d.get("faults"):
            for key, default in _LATER_FAULT_KEYS.items():
                if d["faults"].get(key) == default:
                    d["faults"].pop(key, None)
        if isinstance(d.get("base"), dict):
            _drop_later_scenario_keys(d["base"])
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


#: keys added after campaigns were first stored, with their defaults (see Campaign.identity)
_LATER_KEYS = {"feasibility_class": False}
_LATER_FAULT_KEYS = {
    "n_faulty": None,
    "end_probability": 0.0,
    "fault_duration": [5.0, 60.0],
    "poor_contact_lo": None,
    "poor_contact_hi": None,
    "stuck_bias_magnitude": None,
}

#: scenario sections and keys added after campaigns were first stored (dotted paths into the
#: base scenario); at their defaults they leave a campaign's identity unchanged
_LATER_SCENARIO_PATHS = ("thrusters.reverse_limit", "thrusters.dynamics", "water_current",
                         "controller.model", "sensors", "estimator",
                         "controller.kinematic.thruster_lag", "controller.kinematic.thruster_rate_limit",
                         "controller.kinematic.lag_separation")
# PEFC-FA's identification keys for noisy and lagged thrust (docs/pefc_fa.md, item 8, and
# "With the kinematic lag retune")
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("regression_filter", "thruster_lag", "follow_kinematic_lag"))
# PEFC's transient stiffness and the fault-aware allocation's saturation mode (docs/pefc_fa.md)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("transient_delta", "transient_band", "fault_aware.saturation",
                                         "fault_aware.direction_min_scale", "fault_aware.direction_time"))
# PEFC-FA's fallback: trigger bypass and sustained-error start (docs/pefc_fa.md, item 7)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("fallback_every_sample", "fallback_sustained",
                                         "fallback_sustained_level", "fallback_delta",
                                         "fallback_rotation"))
# PEFC-FA's AOFC fallback (docs/pefc_fa.md, "The AOFC fallback", sixth session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("fallback_law", "fallback_aofc", "fallback_after_settling",
                                         "fallback_rotation_cos"))
# PEFC-FA's fallback on the identified capability (docs/pefc_fa.md, seventh session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("fallback_capability", "fallback_capability_time",
                                         "fallback_capability_law"))
# the hand-over from an AOFC fallback to the pefc law (docs/pefc_fa.md, eighth session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("fallback_aofc_escape", "fallback_aofc_escape_rate"))
# the capability fallback's end level and the latch's excitation window (docs/pefc_fa.md, tenth session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("fallback_capability_end", "latch_excitation_window"))
# the AOFC fallback's softer yaw while the lateral thrust leads (docs/pefc_fa.md, "The lateral lead")
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("fallback_aofc_lead_yaw", "fallback_aofc_lead",
                                         "fallback_aofc_lead_heading", "fallback_aofc_lead_speed"))
# the lead's memory (docs/pefc_fa.md, fifteenth session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.fallback_aofc_lead_memory" for c in ("pefc", "pefc_fa"))
# the lag's line of sight (docs/pefc_fa.md, sixteenth session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.fallback_aofc_lag_lookahead" for c in ("pefc", "pefc_fa"))
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.fallback_aofc_lag_turn_max" for c in ("pefc", "pefc_fa"))
# the AOFC fallback's disturbance compensation (docs/pefc_fa.md, sixteenth session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.fallback_aofc_disturbance" for c in ("pefc", "pefc_fa"))
# the AOFC fallback's yaw first on saturation (docs/pefc_fa.md, eighteenth session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.fallback_aofc_yaw_first" for c in ("pefc", "pefc_fa"))
# the infeasibility start of the fallback (docs/pefc_fa.md, "The infeasibility start")
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("fallback_infeasible", "fallback_infeasible_time"))
# the start transient's law and the AOFC fallback's reference (docs/pefc_fa.md, fourteenth session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("fallback_aofc_escape_transient", "fallback_aofc_without_preview"))
# the reference preview (docs/pefc_fa.md, "Reference preview", ninth session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.reference_preview"
                               for c in ("pefc", "pefc_fa", "aofc", "baseline"))
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.fallback_aofc.reference_preview"
                               for c in ("pefc", "pefc_fa"))
# the escape back to AOFC's law (docs/pefc_fa.md, twenty-first session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.fallback_aofc_escape_back" for c in ("pefc", "pefc_fa"))
# the probing re-test (docs/pefc_fa.md, twenty-second session)
_LATER_SCENARIO_PATHS += tuple(f"controller.{c}.fault_aware.{k}" for c in ("pefc", "pefc_fa")
                               for k in ("retest_probe", "retest_probe_time", "retest_probe_level"))


def _default_scenario_dump() -> dict:
    return Scenario(disturbance={"enabled": False}).model_dump(mode="json")


def _before_key(path: str, defaults: dict) -> tuple[bool, Any]:
    """(found, value): what the later key at ``path`` was, in effect, before it existed -- its
    model default. Under ``controller.pefc_fa`` that is PEFC's own default (the same model
    without pefc-fa's defaults), since every later key was added off and turned on in
    pefc-fa's defaults only afterwards."""
    parts = path.split(".")
    if parts[:2] == ["controller", "pefc_fa"]:
        parts = ["controller", "pefc", *parts[2:]]
    missing = object()
    value = get_path(defaults, ".".join(parts), missing)
    return (False, None) if value is missing else (True, value)


def later_keys_as_before(base: dict) -> dict:
    """A stored base scenario (a copy) with each :data:`_LATER_SCENARIO_PATHS` key of pefc-fa's
    section that it lacks set to what it was before the key existed (:func:`_before_key`), not
    to pefc-fa's current default: a directory made before a key was added, then turned on,
    resumes and reproduces its runs with the code its rows were made with (other sections'
    later keys have no controller-specific default and are completed as validated)."""
    out = copy.deepcopy(base)
    defaults = _default_scenario_dump()
    for path in _LATER_SCENARIO_PATHS:
        if not path.startswith("controller.pefc_fa."):
            continue
        parent, _, leaf = path.rpartition(".")
        node = get_path(out, parent)
        if isinstance(node, dict) and leaf not in node:
            found, value = _before_key(path, defaults)
            if found:
                node[leaf] = copy.deepcopy(value)
    return out


def _drop_later_scenario_keys(base: dict) -> None:
    """Remove from a dumped base scenario every :data:`_LATER_SCENARIO_PATHS` entry that equals
    the default, or what it was before the key existed (:func:`_before_key`) (in place)."""
    defaults = _default_scenario_dump()
    for path in _LATER_SCENARIO_PATHS:
        *parents, leaf = path.split(".")
        node, ref = base, defaults
        for key in parents:
            node, ref = node.get(key), ref.get(key)
            if not isinstance(node, dict) or not isinstance(ref, dict):
                break
        else:
            if leaf in node and leaf in ref and node[leaf] == ref[leaf]:
                del node[leaf]
            elif leaf in node:
                found, value = _before_key(path, defaults)
                if found and node[leaf] == value:
                    del node[leaf]


# ----------------------------------------------------------------------------- loading


def _campaign_lines(exc: ValidationError) -> list[str]:
    lines = []
    for line, err in zip(_pydantic_lines(exc), exc.errors(), strict=True):
        ctx_err = (err.get("ctx") or {}).get("error")
        if isinstance(ctx_err, _FieldError):
            loc, _, _ = line.partition(": ")
            loc = "" if loc == "<top>" else loc
            line = f"{loc + '.' if loc else ''}{ctx_err.field}: {str(ctx_err).partition(': ')[2]}"
        lines.append(line)
    return lines


def resolve_base(base, root: Path | None = None) -> dict:
    """Base scenario -> validated scenario dict (JSON-ready)."""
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
        raise ConfigError.from_lines(lines) from None
    data = sc.model_dump(mode="json")
    if not data["controller"].get("params"):
        # an empty [controller.params] (outside controllers' gains) is left out, as in the
        # exported TOML: the base, and so every campaign's identity, is what it was before
        data["controller"].pop("params", None)
    return data


def check_controllers(camp: Campaign) -> None:
    """Every controller of the campaign is registered, installed or importable
    (``package.module:attr``), else :class:`ConfigError` naming ``controllers[j]``."""
    for j, c in enumerate(camp.controllers):
        problem = name_problem(c.name)
        if problem is not None:
            raise ConfigError(f"controllers[{j}]", problem)
