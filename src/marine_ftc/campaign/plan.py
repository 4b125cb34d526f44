"""The runs of a campaign: :class:`CampaignPlan` turns a :class:`Campaign` into runs.

Run ``i`` is grid point ``g = i % n_grid`` and Monte Carlo draw ``m = i // n_grid``; its random
parameters come from ``np.random.SeedSequence([campaign.seed, m])`` only, so

- a run's parameters depend on nothing but the campaign and its index (not on the number of
  workers, the chunking or the order runs finish in);
- every controller and every grid point sees the same draws (common random numbers: a
  comparison between controllers or gains is paired, run by run);
- raising ``runs`` keeps the indices and parameters of the runs already made, so a finished
  campaign can be extended with ``--resume --runs N``.

Each (run, controller) pair is the base scenario's dict modified by ``fixed``, the grid point,
the draws, the fault draws, the noise seed and the controller (:meth:`CampaignPlan.scenario_dict`).
A worker receives the campaign once, as canonical JSON (:func:`campaign_spec`,
:func:`plan_from_spec`).
"""

from __future__ import annotations

import copy
import itertools

import numpy as np

from marine_ftc.campaign.paths import _locate, overlaps, parse_path, set_path
from marine_ftc.campaign.spec import Campaign, resolve_base
from marine_ftc.config.controllers import name_problem
from marine_ftc.errors import ConfigError
from marine_ftc.scenario import validate_scenario

# child streams of a draw's SeedSequence; a new source gets a new index, so none shifts another
_STREAM_FAULTS, _STREAM_DRAWS, _STREAM_NOISE = 0, 1, 2
#: severity bins of the survival heat map (severity is in [0, 1], see :func:`fault_severity`)
SEVERITY_BINS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)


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
        """Fault records and row columns of one draw (see :class:`FaultDraws`).

        The optional draws (``n_faulty``, ends, poor-contact ranges, bias magnitude and sign)
        use random numbers drawn after every other one, so when they are off the records are
        those of a campaign that never had them."""
        f = self.campaign.faults
        nt = len(self.fault_thrusters)
        u = rng.random((nt, 5))  # kind, onset, zeta, bias, hold: drawn whatever the kind
        priority = rng.random(nt)  # which faults survive a max_faulty cut
        extra = rng.random((nt, 5))  # end?, duration, lo, hi, sign: drawn whatever the kind
        n_draw = rng.random()  # how many faulty thrusters (n_faulty)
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
        if f.n_faulty is not None:
            lo_n, hi_n = f.n_faulty
            k = min(lo_n + int(n_draw * (hi_n - lo_n + 1)), hi_n)
            keep = set(sorted(range(nt), key=lambda j: priority[j])[:k])
            kinds = [kd if j in keep else "normal" for j, kd in enumerate(kinds)]

        def lerp(rng_, x):
            return rng_[0] + (rng_[1] - rng_[0]) * float(x)

        records, params = [], {}
        for j, thr in enumerate(self.fault_thrusters):
            kind = kinds[j]
            onset, zeta = lerp(f.onset, u[j, 1]), lerp(f.zeta, u[j, 2])
            bias, hold = lerp(f.stuck_bias, u[j, 3]), lerp(f.poor_contact_hold, u[j, 4])
            if f.stuck_bias_magnitude is not None:
                bias = lerp(f.stuck_bias_magnitude, u[j, 3]) * (1.0 if extra[j, 4] < 0.5 else -1.0)
            lo, hi = f.poor_contact_zeta
            if f.poor_contact_lo is not None:
                lo = lerp(f.poor_contact_lo, extra[j, 2])
                hi = lerp((lo + f.poor_contact_hi[0], f.poor_contact_hi[1]), extra[j, 3])
            end = (
                onset + lerp(f.fault_duration, extra[j, 1])
                if extra[j, 0] < f.end_probability
                else None
            )
            col = f"fault.T{thr}"
            params[f"{col}.kind"] = kind
            nan = float("nan")
            params[f"{col}.onset"] = onset if kind != "normal" else nan
            params[f"{col}.zeta"] = zeta if kind == "loss_of_effectiveness" else nan
            params[f"{col}.bias"] = bias if kind == "stuck" else nan
            params[f"{col}.hold"] = hold if kind == "poor_contact" else nan
            if f.extended:
                params[f"{col}.end"] = end if (kind != "normal" and end is not None) else nan
                params[f"{col}.lo"] = lo if kind == "poor_contact" else nan
                params[f"{col}.hi"] = hi if kind == "poor_contact" else nan
            params[f"{col}.severity"] = fault_severity(
                kind, zeta, bias, lo, hi, self.theta_max[thr - 1]
            )
            if kind == "normal":
                continue
            rec: dict = {"kind": kind, "thruster": thr, "start": onset}
            if end is not None:
                rec["end"] = end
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
        data, row = self._draw_dict(run)
        spec = self.campaign.controller(controller)
        data["controller"]["name"] = spec.name
        data["controller"]["variant"] = spec.variant
        _set_own_keys(data, spec.set)
        return data, row

    def _draw_dict(self, run: int) -> tuple[dict, dict]:
        """The base dict with run ``run``'s fixed, gridded and drawn values, before any
        controller's own (its name, variant and ``set``), and its row columns."""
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
        return data, row

    def scenario(self, run: int, controller: str):
        """The validated :class:`~marine_ftc.scenario.Scenario` of a pair."""
        data, _ = self.scenario_dict(run, controller)
        return validate_scenario(data)

    # -- validation of the plan itself

    def check(self) -> None:
        """Paths exist, and draw 0 of every grid point (first 256) makes a valid scenario for
        every controller of the campaign (its name and variant set, so the scenario check sees
        that controller's gains), before any run starts."""
        camp = self.campaign
        n_thr = self.n_thrusters
        if camp.faults is not None:
            bad = [t for t in self.fault_thrusters if t > n_thr]
            if bad:
                raise ConfigError(
                    "faults.thrusters", f"thruster {bad[0]} does not exist (the base has {n_thr})"
                )
            if camp.faults.n_faulty is not None and camp.faults.n_faulty[1] > len(
                self.fault_thrusters
            ):
                raise ConfigError(
                    "faults.n_faulty",
                    f"{camp.faults.n_faulty[1]} is more than the "
                    f"{len(self.fault_thrusters)} thrusters drawn",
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
        own = [(f"controllers[{j}].set.{p}", p) for j, c in enumerate(camp.controllers) for p in c.set]
        for label, path in labels + own:
            try:
                _locate(self.base, parse_path(path))
            except KeyError as exc:
                raise ConfigError(label, f"'{path}': {exc.args[0]}") from None
        base_ctrl = self.base["controller"]
        missing = {j: name_problem(c.name) for j, c in enumerate(camp.controllers)}
        for j, c in enumerate(camp.controllers):
            # an outside controller (package.module:attr) cannot be registered later
            if ":" in c.name and missing[j] is not None:
                raise ConfigError(f"controllers[{j}]", missing[j])
        for g in range(min(camp.n_grid, 256)):
            data, _ = self._draw_dict(g)
            where = f"grid point {g}" if camp.grid else "run 0"
            if camp.faults is not None:
                dur = float(data["simulation"]["duration"])
                if camp.faults.onset[1] >= dur:
                    raise ConfigError(
                        "faults.onset",
                        f"upper bound {camp.faults.onset[1]} s is not "
                        f"before the end of the run ({dur:g} s, {where})",
                    )
            problems: dict[int, ConfigError] = {}
            for j, c in enumerate(camp.controllers):
                # a name not (yet) registered is reported by check_controllers; its scenario is
                # checked with the base's controller, so the draws are checked all the same
                ctrl = (c.name, c.variant) if missing[j] is None else (base_ctrl["name"], base_ctrl["variant"])
                mine = copy.deepcopy(data) if c.set else data
                _set_own_keys(mine, c.set)
                mine["controller"].update(name=ctrl[0], variant=ctrl[1])
                try:
                    validate_scenario(mine)
                except ConfigError as exc:
                    problems[j] = exc
            if problems:
                raise _invalid_scenario(where, problems, camp, labels)


def _set_own_keys(data: dict, keys: dict) -> None:
    """Apply a controller's own ``set`` keys to a scenario dict (in place)."""
    for path, v in keys.items():
        set_path(data, path, copy.deepcopy(v))


def _invalid_scenario(where: str, problems: dict[int, ConfigError], camp: Campaign, labels) -> ConfigError:
    """The error of the first controller whose scenario is invalid at ``where``: each line
    ``<campaign key>: <where> makes an invalid scenario: <field>: <problem>``.

    The campaign key is the one that sets the field (``fixed.*``, ``grid.*``, ``draws[j].path``);
    a problem that depends on the controller (in the scenario's ``[controller]`` table, or not
    shared by every controller of the campaign) names the controller, and is
    ``controllers[j]``'s when no other key sets the field."""
    j, exc = next(iter(problems.items()))
    depends = exc.field.split(".")[0].split("[")[0] == "controller" or any(
        k not in problems or problems[k].lines != exc.lines for k in range(len(camp.controllers))
    )
    own = [(f"controllers[{j}].set.{p}", p) for p in camp.controllers[j].set]
    src = _source_of(exc.field, own + labels)
    suffix = ""
    if depends:
        src = src or f"controllers[{j}]"
        suffix = f" (controller '{camp.controllers[j].key}')"
    lines = [f"{where} makes an invalid scenario: {ln}{suffix}" for ln in exc.lines]
    return ConfigError.from_lines([f"{src}: {ln}" for ln in lines] if src else lines)


def _source_of(field: str, labels) -> str | None:
    """The campaign key that sets scenario ``field`` (or a parent/child of it), if any."""
    for label, path in labels:
        if overlaps(field, path):
            return label
    return None


# ----------------------------------------------------------------------------- what a worker receives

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
