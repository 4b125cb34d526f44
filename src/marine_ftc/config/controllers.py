"""Controller configuration: each built-in controller's gains, the controller section of a
scenario, and the catalogue of controllers (name -> config section, variants, builder).

Everything here is pure pydantic (no numba): ``marine-ftc check`` validates a scenario -- the
named controller's gains per thruster included -- with exactly the checks ``run`` applies,
because both call :func:`controller_problems`.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable
from importlib import metadata
from typing import Any, Literal, NamedTuple

from pydantic import BaseModel, Field, ValidationError, field_validator, model_validator

from marine_ftc.config.base import FROZEN as _cfg
from marine_ftc.config.base import Triple
from marine_ftc.config.messages import pydantic_lines
from marine_ftc.config.references import PREVIEW_MIN_SAMPLES
from marine_ftc.config.sections import KinematicConfig
from marine_ftc.config.sensing import ModelConfig

Problems = list[tuple[str, str]]  # (field relative to the controller's section, problem)


#: keys renamed because they reused one of the paper's symbols for something else (zeta, chi,
#: psi and three gammas): old key -> new key, per model; the old keys are read, with a warning
RENAMED = {
    "ObserverConfig": {"gamma": "switching_gain", "zeta": "h_rate"},
    "PEFCConfig": {"gamma": "fault_rate", "psi": "fault_leakage", "chi": "mlp_leakage"},
}


#: the controller sections whose gains are a PEFCConfig
_PEFC_SECTIONS = ("pefc", "pefc_fa")


def current_path(path: str) -> str:
    """A dotted scenario path with any renamed PEFC key replaced by its new name (campaign
    files may still say ``controller.pefc.gamma``); a warning says the new name."""
    parts = path.split(".")
    if len(parts) >= 3 and parts[0] == "controller" and parts[1] in _PEFC_SECTIONS:
        key, rest = (parts[2], 3) if parts[2] != "observer" else (parts[3] if len(parts) > 3 else "", 4)
        model = "PEFCConfig" if parts[2] != "observer" else "ObserverConfig"
        name, bracket, index = key.partition("[")
        new = RENAMED[model].get(name)
        if new is not None:
            warnings.warn(f"campaign path '{path}' uses a deprecated key: '{name}' is now '{new}'",
                          FutureWarning, stacklevel=2)
            parts[rest - 1] = new + bracket + index
            return ".".join(parts)
    return path


class _RenamedKeys(BaseModel):
    """A config model whose keys in :data:`RENAMED` (under its class name) are still read under
    their old names (deprecated: a FutureWarning names the new key)."""

    @model_validator(mode="before")
    @classmethod
    def _old_keys(cls, data):
        if not isinstance(data, dict):
            return data
        data = dict(data)
        for old, new in RENAMED.get(cls.__name__, {}).items():
            if old in data:
                if new in data:
                    raise ValueError(f"'{old}' is the old name of '{new}': give only '{new}'")
                warnings.warn(f"[{cls.__name__}] key '{old}' is deprecated, use '{new}'",
                              FutureWarning, stacklevel=2)
                data[new] = data.pop(old)
        return data


def _positive(value, name: str) -> list[tuple[str, str]]:
    return [(f"{name}[{j}]" if len(value) > 1 else name, "must be > 0")
            for j, x in enumerate(value) if x <= 0][:1]


def _per_thruster_problems(value, n: int, name: str) -> Problems:
    """A gain given once (all thrusters) or once per thruster, every entry > 0."""
    if isinstance(value, float | int):
        return [] if value > 0 else [(name, "must be > 0")]
    if len(value) != n:
        return [(name, f"has {len(value)} entries for {n} thrusters")]
    bad = [j for j, x in enumerate(value) if x <= 0]
    return [(f"{name}[{bad[0]}]", "must be > 0")] if bad else []


# ----------------------------------------------------------------------------- reference preview

def _preview_field():
    return Field(default=0.0, ge=0,
                 description="s: the controller sees the reference smoothed by a Hann window this "
                 "wide, centred on now (it looks half of it ahead; 0: the reference itself; "
                 "docs/pefc_fa.md, 'Reference preview')")


def _preview_problems(window: float, sample_time: float) -> Problems:
    """0, or a window of at least :data:`~marine_ftc.config.references.PREVIEW_MIN_SAMPLES`
    samples."""
    least = PREVIEW_MIN_SAMPLES * sample_time
    if 0 < window < least * (1 - 1e-9):
        return [("reference_preview", f"must be 0 (off) or >= {PREVIEW_MIN_SAMPLES} sample times "
                 f"({least:.6g} s here; got {window})")]
    return []


# ----------------------------------------------------------------------------- baseline

class BaselineConfig(BaseModel):
    """Gains of the baseline controller."""

    model_config = _cfg
    velocity_gain: tuple[float, float, float] = Field(
        default=(2.0, 2.0, 4.0), description="K_v, 1/s, per axis (surge, sway, yaw)")
    integral_gain: tuple[float, float, float] = Field(
        default=(0.5, 0.5, 1.0), description="K_i, 1/s^2, per axis; 0 disables")
    integral_limit: float = Field(default=2.0, gt=0, description="clamp on |int Y_e dt|, m")
    freeze_when_saturated: bool = Field(
        default=True, description="anti-windup: hold the integral while a thruster saturates")
    model_compensation: bool = Field(
        default=True, description="add the nominal hydrodynamic forces f(x)")
    reference_preview: float = _preview_field()

    def problems(self, n_thrusters: int, sample_time: float) -> Problems:
        """Checks that need the sample time: the reference preview's window."""
        return _preview_problems(self.reference_preview, sample_time)

    @model_validator(mode="after")
    def _signs(self):
        for a, g in enumerate(self.velocity_gain):
            if g <= 0:
                raise ValueError(f"velocity_gain[{a}] must be > 0")
        if any(g < 0 for g in self.integral_gain):
            raise ValueError("integral_gain must be >= 0")
        return self


# ----------------------------------------------------------------------------- AOFC

class AOFCConfig(BaseModel):
    """Gains of the AOFC reconstruction (adaptive unit-vector sliding-mode FTC after Hao et al.
    2020). Defaults are the tuned values of ``docs/aofc.md``."""

    model_config = _cfg
    surface_gain: tuple[float, float, float] = Field(
        default=(2.0, 2.0, 40.0),
        description="K = diag(k_s), 1/s (surge, sway, yaw): rate at which the nominal force "
        "drives the sliding variable s = Y - Y_d to zero")
    rho0: float = Field(
        default=0.5, gt=0,
        description="rho0, dimensionless: assumed lower bound of lambda_min(G zeta G^T) over "
        "the admissible fault patterns (the unit-vector term is divided by it)")
    boundary_layer: float = Field(
        default=0.1, gt=0,
        description="eps, m/s (|s| mixes m/s and rad/s): boundary layer of the unit vector "
        "s / (|s| + eps); smaller is closer to the discontinuous law and chatters sooner")
    adaptation_rate: tuple[float, float, float, float] = Field(
        default=(10.0, 10.0, 10.0, 10.0),
        description="gamma_j, N/m (N per (m/s) per s): learning rates of k_hat_j for the "
        "dimensionless regressor phi = [1, |Y|, |Y|^2, |sat(G^+ tau_n)|/|theta_max|]")
    leakage: tuple[float, float, float, float] = Field(
        default=(0.001, 0.001, 0.001, 0.001),
        description="sigma_j, (m/s)/N: sigma-modification leakage; k_hat_j settles near "
        "|s| phi_j / sigma_j, so it also caps the adapted gains")
    initial_gain: tuple[float, float, float, float] = Field(
        default=(0.0, 0.0, 0.0, 0.0),
        description="k_hat_j(0), N (all four gains are in N: phi is dimensionless)")
    model_compensation: bool = Field(
        default=True,
        description="add the nominal hydrodynamic forces f_hat(Y) to tau_n (Hao's design is "
        "model-based: the ship model is known); off, f(x) joins the lumped uncertainty")
    reference_preview: float = _preview_field()

    @model_validator(mode="after")
    def _signs(self):
        for name in ("surface_gain", "adaptation_rate"):
            for j, g in enumerate(getattr(self, name)):
                if g <= 0:
                    raise ValueError(f"{name}[{j}] must be > 0")
        for name in ("leakage", "initial_gain"):
            for j, g in enumerate(getattr(self, name)):
                if g < 0:
                    raise ValueError(f"{name}[{j}] must be >= 0")
        return self

    def problems(self, n_thrusters: int, sample_time: float) -> Problems:
        """gamma_j sigma_j Ts < 1, else the Euler-discretised leakage overshoots; the reference
        preview's window."""
        out: Problems = _preview_problems(self.reference_preview, sample_time)
        for j, (g, sg) in enumerate(zip(self.adaptation_rate, self.leakage, strict=True)):
            if g * sg * sample_time >= 1.0:
                out.append((f"adaptation_rate[{j}]",
                            f"adaptation_rate[{j}] * leakage[{j}] * sample_time = "
                            f"{g * sg * sample_time:.3g} >= 1: the Euler-discretised leakage "
                            "would overshoot"))
        return out


# ----------------------------------------------------------------------------- PEFC

class ObserverConfig(_RenamedKeys):
    """Terminal sliding-mode observer (paper's observer table) and its differentiator."""

    model_config = _cfg

    b: Triple = Field(default=(1.13, 1.52, 1.52), description="E = diag(b_1..b_3), Eq. 22")
    epsilon: Triple = Field(default=(100.0, 112.0, 120.0), description="eps_i, Eq. 23")
    switching_gain: Triple = Field(default=(0.2, 0.8, 0.8),
                                   description="switching gains (the paper's gamma_i), Eq. 23")
    eta: float = Field(default=1.36, gt=1.0, lt=2.0, description="exponent, 1 < eta < 2 (Eq. 22)")
    h_rate: float = Field(default=0.1, gt=0, description="H_hat adaptation rate (the table's zeta), Eq. 24")
    substeps: int = Field(default=10, ge=1, le=1000, description="observer sub-steps per sample (repair)")
    differentiator_L: float = Field(default=100.0, gt=0, description="Levant: bound on |d2 Delta/dt2|, m/s^3")
    differentiator_lambda1: float = Field(default=1.5, gt=0, description="Levant sqrt gain factor")
    differentiator_lambda0: float = Field(default=1.1, gt=0, description="Levant sign gain factor")
    differentiator_discretization: Literal["implicit", "explicit"] = Field(
        default="implicit", description="implicit Euler is chattering-free at the sample rate")
    filter_time_constant: float = Field(default=1.0, gt=0, description="R14: s")
    h_leakage: float = Field(default=1.0, ge=0, description="R13: H_hat leakage, 1/s")
    h_max: float = Field(default=0.5, gt=0, description="R13: cap on H_hat, m/s^2")
    d_hat_limit: Triple = Field(default=(1.5, 1.5, 2.0), description="R10 clamp on |D_hat|, m/s^2, rad/s^2")


class RBFConfig(BaseModel):
    """Gaussian RBF nodes on the body velocity (a grid of the per-axis centre lists)."""

    model_config = _cfg
    centers_u: list[float] = Field(default=[-1.0, 0.0, 1.0, 2.0], min_length=1, description="m/s")
    centers_v: list[float] = Field(default=[-1.0, 0.0, 1.0], min_length=1, description="m/s")
    centers_r: list[float] = Field(default=[-0.5, 0.0, 0.5], min_length=1, description="rad/s")
    width: float = Field(default=1.0, gt=0, description="Gaussian width")


class TriggerConfig(BaseModel):
    """Event trigger (Eqs. 47-48): fire when |L - theta_held| >= d |ref| + m."""

    model_config = _cfg
    enabled: bool = Field(default=True, description="false: PFC (update at every sample)")
    d: float = Field(default=0.3, ge=0, description="relative threshold")
    m: float = Field(default=0.5, ge=0, description="absolute threshold, virtual-input units")
    mode: Literal["per_thruster", "vector"] = "per_thruster"
    relative_to: Literal["law", "held"] = Field(default="law", description="|ref| = |L| or |theta_held|")


class RepairsConfig(BaseModel):
    """Each repair of the printed equations, an independent switch (docs/interpretation.md)."""

    model_config = _cfg
    up_sign: bool = Field(default=True, description="R1: -u_p in Eq. 44 (cancels Eq. 8's cross term)")
    delta_force_domain: bool = Field(default=True, description="R2: delta is a force gain (outside M)")
    leakage_sign: bool = Field(default=True, description="R3: -psi zeta_hat, -chi Theta_hat in Eqs. 45-46")
    fault_drive_sign: bool = Field(default=True, description="R4: positive driving term in Eq. 45")
    zeta_hat_bounds: bool = Field(default=True, description="R5: project zeta_hat onto [0, 1]")
    robust_term_sign: bool = Field(default=True, description="R6: a Theta phi^2 Y_e, signed (Eq. 44)")
    observer_applied_input: bool = Field(default=True, description="R7: observer sees sat(P(theta_held))")
    observer_lumped_f: bool = Field(default=True, description="R8: no -F(x) in Eq. 21 (as Eq. 19)")
    observer_substeps: bool = Field(default=True, description="R9: predictive observer sub-steps")
    observer_antiwindup: bool = Field(default=True, description="R10: clamp |D_hat| to observer.d_hat_limit")
    virtual_input_clip: bool = Field(default=True, description="R11: clip theta to +-P^-1(theta_max)")
    compensation_filter: bool = Field(
        default=True, description="R14: low-pass D_hat before the control law uses it")
    observer_h_bound: bool = Field(default=True, description="R13: leakage and cap on H_hat (Eq. 24)")
    exact_projection_inverse: bool = Field(
        default=True, description="R12: theta = P^-1(demanded thrust), not demanded/(sigma theta_max)")


class FaultAwareConfig(BaseModel):
    """PEFC-FA additions (docs/pefc_fa.md), each a switch; all off in plain PEFC."""

    model_config = _cfg
    identification: bool = Field(default=False, description="RLS estimate of each thruster's zeta")
    allocation: bool = Field(default=False, description="least-|command| allocation on G diag(zeta)")
    dead_latch: bool = Field(default=False, description="drop a thruster whose zeta stays ~0 while commanded")
    observer_uses_identified: bool = Field(default=False, description="observer model uses G diag(zeta_id)")
    forgetting: float = Field(default=0.99, gt=0.5, le=1.0, description="RLS forgetting factor per sample")
    p0: float = Field(default=0.01, gt=0, description="initial RLS covariance")
    p_max: float = Field(default=0.1, gt=0, description="bound on the RLS covariance diagonal")
    bias_scale: float = Field(default=100.0, gt=0, description="N, regressor scale of the bias terms")
    zeta_dead: float = Field(default=0.05, ge=0, lt=1, description="zeta below which a thruster counts as dead")
    l2_weight: float = Field(default=0.01, ge=0, description="1/N: cost sum|theta| + l2/2 sum theta^2")
    excitation_min: float = Field(default=5.0, ge=0, description="N: update after a command change this large")
    bias_limit: float = Field(default=5.0, gt=0, description="bound on |bias|, in bias_scale units")
    zeta_floor: float = Field(
        default=0.1, gt=0, le=1,
        description="allocation uses max(zeta_id, floor) until a latch: keeps a weak thruster excited")
    latch_time: float = Field(default=3.0, gt=0, description="s of commanded samples below zeta_dead before the latch")
    commanded_min: float = Field(default=20.0, ge=0, description="N, |command| above which a sample counts")
    latch_excitation_window: float = Field(
        default=0.0, ge=0,
        description="s, > 0: a sample counts toward the latch only within this long after the thruster's own "
        "held command last changed by excitation_min; a thruster held at one command cannot be told from the "
        "bias, so its identified effectiveness is no evidence that it is dead (0: every commanded sample)")
    priority: tuple[Literal["surge", "sway", "yaw"], Literal["surge", "sway", "yaw"],
                    Literal["surge", "sway", "yaw"]] = Field(
        default=("surge", "yaw", "sway"), description="axes kept first when the demand is infeasible")
    saturation: Literal["priority", "direction"] = Field(
        default="priority",
        description="an infeasible demand: scale the lowest-priority axis first (priority) or the "
        "whole demand, keeping its direction (direction)")
    direction_time: float = Field(
        default=0.0, ge=0,
        description="s, with saturation = direction: the longest shortfall (infeasible samples in a row) "
        "that keeps the demand's direction; the priority order after it (0: no limit)")
    direction_min_scale: float = Field(
        default=0.0, ge=0, le=1,
        description="with saturation = direction: the share of the demand below which the priority "
        "order takes over (a demand far outside what the thrusters give keeps surge first)")
    latch_retest: bool = Field(
        default=False, description="re-admit a latched thruster every retest_period s (it re-latches if still dead)")
    retest_period: float = Field(default=10.0, gt=0, description="s a thruster stays latched before a re-test")
    retest_probe: float = Field(
        default=0.0, ge=0,
        description="N, > 0: a re-test probes the latched thruster instead of re-admitting it on trust: for "
        "retest_probe_time it is commanded +-this (a square wave) while the other thrusters make up the force "
        "it would give if healthy, and it is re-admitted only if its identified effectiveness has reached "
        "retest_probe_level by the end; how a re-test tests, so it acts only with latch_retest (and the "
        "fault-aware allocation) on (docs/pefc_fa.md, \"The probing re-test\") (0: re-admitted on trust, "
        "zeta 1)")
    retest_probe_time: float = Field(
        default=1.0, gt=0, description="s, how long a probing re-test commands the latched thruster")
    retest_probe_level: float = Field(
        default=0.3, gt=0, le=1,
        description="identified effectiveness at the end of a probing re-test from which the thruster is "
        "re-admitted (with that estimate, not 1)")
    fallback: bool = Field(
        default=False,
        description="pseudo-inverse allocation (PEFC's) while the tracking error says the model is wrong")
    fallback_position: float = Field(default=1.0, gt=0, description="m, position error that starts the fallback")
    fallback_heading: float = Field(default=0.2, gt=0, description="rad, heading error that starts the fallback")
    fallback_hold: float = Field(
        default=5.0, gt=0, description="s below half the thresholds before the fault-aware allocation returns")
    fallback_every_sample: bool = Field(
        default=False,
        description="while the fallback runs and an error is above half its threshold, the event trigger is "
        "bypassed: every sample updates the commands")
    fallback_sustained: float = Field(
        default=0.0, ge=0,
        description="s, time constant of a low-pass of the tracking errors; > 0: the fallback also starts "
        "when a low-passed error exceeds fallback_sustained_level x its threshold (0: off)")
    fallback_sustained_level: float = Field(
        default=0.5, gt=0, le=1,
        description="share of fallback_position / fallback_heading at which the low-passed errors start it")
    fallback_delta: tuple[float, float, float] = Field(
        default=(0.0, 0.0, 0.0),
        description="N s/m, N s/m, N m s: the force gains of Eq. 44 while the fallback runs, per axis "
        "(0: the controller's own delta)")
    fallback_rotation: bool = Field(
        default=False,
        description="while the fallback runs, the kinematic law is the rotation form (Y_d = R^T (dp_d/dt - K e), "
        "not singular at psi = +-90 deg) instead of Eqs. 5-6")
    fallback_rotation_cos: float = Field(
        default=1.0, gt=0, le=1,
        description="with fallback_rotation: the rotation form only while |cos psi| <= this (1: all the "
        "fallback; 0.5: |psi| >= 60 deg, near the singularity of Eqs. 5-6 at +-90 deg)")
    fallback_law: Literal["pefc", "aofc"] = Field(
        default="pefc",
        description="the law while the fallback runs: pefc (Eq. 44 on G^+, fallback_delta's gains) or aofc "
        "(AOFC's law with fallback_aofc's gains, a command update every sample; its adaptive gains learn "
        "all along)")
    fallback_after_settling: bool = Field(
        default=False,
        description="the fallback starts only once both tracking errors have first settled below half its "
        "thresholds: the start transient (the initial offset) is not a fault")
    fallback_capability: float = Field(
        default=0.0, ge=0, le=1,
        description="> 0: the fallback also starts when fewer than three thrusters keep an identified "
        "effectiveness >= this (a latched one counts as none): the identified model says the demand may be "
        "out of reach, so it is not trusted; the identification is kept (not restarted), and the fallback ends "
        "only after fallback_hold with three such thrusters and both errors below half the thresholds (0: off). "
        "Not before the errors have first settled below half the thresholds (the start transient)")
    fallback_capability_time: float = Field(
        default=1.0, ge=0,
        description="s, with fallback_capability: how long the identified capability must stay short before "
        "the fallback starts (a brief dip of an estimate is not a lost thruster)")
    fallback_capability_end: float = Field(
        default=0.0, ge=0, le=1,
        description="with fallback_capability: the identified effectiveness three thrusters must regain before "
        "any fallback ends (a hysteresis: an estimate that recovers to just above the start level is no "
        "evidence of a usable thruster); the larger of this and fallback_capability applies (0: "
        "fallback_capability itself)")
    fallback_capability_law: Literal["same", "pefc", "aofc"] = Field(
        default="same",
        description="the law of a fallback the capability started (same: fallback_law); the one the errors "
        "started keeps fallback_law")
    fallback_infeasible: float = Field(
        default=1.0, gt=0, le=1,
        description="< 1: once the fault-aware allocation has found the demand out of reach of the identified "
        "thrusters for fallback_infeasible_time in a row, the fallback starts at this share of "
        "fallback_position / fallback_heading: the identified model says the vehicle cannot follow, so the "
        "errors are not waited for (docs/pefc_fa.md, \"The infeasibility start\"). Not before the errors have "
        "first settled below half the thresholds (the start transient) (1: off)")
    fallback_infeasible_time: float = Field(
        default=0.3, gt=0,
        description="s, with fallback_infeasible: how long the demand must stay out of reach (infeasible "
        "allocation samples in a row) before the lower thresholds apply")
    fallback_aofc_escape: float = Field(
        default=0.0, ge=0,
        description="> 0: a fallback running AOFC's law hands over to the pefc law (G^+, fallback_delta's gains) "
        "for the rest of that fallback once the position or heading error exceeds this x its fallback "
        "threshold: AOFC's law is not holding the vehicle (e.g. thrusters slower than its yaw loop) "
        "(0: never; must be >= 1). With it (or fallback_aofc_escape_rate) and fallback_aofc_escape_transient, a "
        "fallback that starts before the errors have first settled below half the thresholds (the start "
        "transient) runs the pefc law from its start")
    fallback_aofc_escape_rate: float = Field(
        default=0.0, ge=0,
        description="rad/s, > 0: a fallback running AOFC's law also hands over to the pefc law once the yaw-rate "
        "error |r - r_d| exceeds this: AOFC's yaw loop ringing against slower thrusters (0: never)")
    fallback_aofc_escape_back: float = Field(
        default=0.0, ge=0,
        description="> 0: once a fallback has handed over to the pefc law (an escape, or a start-transient "
        "start), it hands back to AOFC's law for the rest of that fallback when the position or heading error "
        "exceeds this x its fallback threshold: the pefc law is not holding the vehicle either, and AOFC's "
        "law recovers some draws through larger errors (docs/pefc_fa.md, \"The escape back\") (0: never; "
        "must be >= 1 and above fallback_aofc_escape)")
    fallback_aofc_escape_transient: bool = Field(
        default=True,
        description="with an escape (fallback_aofc_escape or fallback_aofc_escape_rate > 0): a fallback that "
        "starts in the start transient (before the errors have first settled below half the thresholds) "
        "runs the pefc law from its start; false: AOFC's law, as after settling, until an escape fires "
        "(docs/pefc_fa.md, \"The start transient's law\")")
    fallback_aofc_without_preview: bool = Field(
        default=False,
        description="true: the fallback's AOFC law tracks the reference itself, as AOFC does, not the "
        "controller's reference_preview (the rest of the controller, the fallback's start and end included, "
        "keeps the preview; no effect without one) (docs/pefc_fa.md, \"The AOFC fallback's reference\")")
    fallback_aofc_lead_yaw: float = Field(
        default=1.0, gt=0, le=1,
        description="< 1: while the identified lateral thrust acts ahead of the centre in the direction of "
        "travel (the lateral lead, e.g. only the front thrusters left), a fallback running AOFC's law scales "
        "its yaw surface gain to this share: sway and yaw then share the one input those thrusters give, and "
        "a heading given away turns the vehicle the way it must go, so the position is kept rather than the "
        "heading; behind the centre the heading loop stays stiff (docs/pefc_fa.md, \"The lateral lead\") "
        "(1: off)")
    fallback_aofc_lead: tuple[float, float] = Field(
        default=(0.35, 0.6),
        description="with fallback_aofc_lead_yaw: the lateral lead (-1: all lateral thrust behind the centre, "
        "+1: all ahead) from which the yaw gain softens, and at which it reaches the share")
    fallback_aofc_lead_heading: float = Field(
        default=0.4, gt=0,
        description="rad, with fallback_aofc_lead_yaw: the heading error at which the full yaw gain is back "
        "(softened only below half of it), so that the heading given away stays bounded")
    fallback_aofc_lead_speed: float = Field(
        default=0.1, gt=0,
        description="m/s, with fallback_aofc_lead_yaw: the surge speed below which there is no lead (no "
        "direction of travel)")
    fallback_aofc_lead_memory: float = Field(
        default=0.0, ge=0,
        description="s, with fallback_aofc_lead_yaw: > 0: the lead weighs each thruster by the largest "
        "effectiveness identified within about that long (a peak that falls at 1/memory per second; a latched "
        "thruster by its peak too; a thruster re-admitted by the re-test adds nothing for latch_time), so an "
        "alive thruster read as dead for a few seconds does not soften the yaw (docs/pefc_fa.md, \"The lead's "
        "memory\"); 0: the identification of the sample, a latched thruster as none")
    fallback_aofc_lag_lookahead: float = Field(
        default=0.0, ge=0,
        description="m, > 0: while the identified lateral thrust acts behind the centre in the direction of "
        "travel (a lateral lead at or below -fallback_aofc_lead[0], in full from -fallback_aofc_lead[1]; e.g. "
        "only the rear thrusters left), a fallback running AOFC's law turns its heading reference towards the "
        "reference position by atan(the position error across the reference heading / this) (line-of-sight "
        "guidance): a sway push from behind turns the bow away, so travel, steered by the heading, is what "
        "brings the vehicle back sideways (docs/pefc_fa.md, \"The lag's line of sight\"); 0: off")
    fallback_aofc_lag_turn_max: float = Field(
        default=0.0, ge=0, lt=1.5707963267948966,
        description="rad, > 0: with fallback_aofc_lag_lookahead, the line of sight turns the heading reference "
        "by at most this much, so that a large offset (atan -> 90 deg) cannot steer the vehicle towards the "
        "singular psi = +-90 deg of Eqs. 5-6 (docs/pefc_fa.md, \"A shorter line of sight with a turn limit\"); "
        "0: no limit")
    fallback_aofc_disturbance: float = Field(
        default=0.0, ge=0, le=1,
        description="> 0: a fallback running AOFC's law also subtracts this share of the observer's lumped "
        "disturbance estimate D_hat (Eqs. 20-24, low-passed as the control law uses it) from the acceleration "
        "its force demand is built on, as PEFC's Eq. 44 does: a stuck thrust, a lost effectiveness and the "
        "current are compensated, not only dominated by AOFC's robust term (docs/pefc_fa.md, \"The AOFC "
        "fallback's disturbance compensation\"); 0: AOFC's own law")
    fallback_aofc_yaw_first: tuple[float, float] = Field(
        default=(0.0, 0.0),
        description="rad, [from, full]: while the heading error |e3| is past `from`, a fallback running AOFC's "
        "law that saturates a thruster gives the yaw its share of the command first and scales its surge and sway "
        "share down to what fits beside it (all of the way from `full` on), so a heading on its way to the "
        "singular +-90 deg of Eqs. 5-6 is brought back before the position (docs/pefc_fa.md, \"Yaw first\"); "
        "[0, 0]: off, the thrusters clipped one by one as in AOFC")
    fallback_aofc: AOFCConfig = Field(
        default_factory=AOFCConfig, description="AOFC's gains for fallback_law = aofc ([controller.aofc]'s defaults)")
    regression_filter: float = Field(
        default=0.0, ge=0,
        description="s, low-pass applied to both sides of the identification's regression (0: one-sample differences)")
    thruster_lag: float = Field(
        default=0.0, ge=0, description="s, first-order thruster lag the identification's regressor models (0: instant)")
    follow_kinematic_lag: bool = Field(
        default=False,
        description="with [controller.kinematic] thruster_lag > 0 and both keys above at 0, the identification "
        "models that lag and filters its regression with it (for a lag without sensor noise; docs/pefc_fa.md)")


class PEFCConfig(_RenamedKeys):
    """PEFC gains (paper's controller table) and options."""

    model_config = _cfg

    delta: Triple = Field(default=(12000.0, 10000.0, 16000.0), description="delta_1..3, Eq. 44")
    transient_delta: tuple[float, float, float] = Field(
        default=(0.0, 0.0, 0.0),
        description="N s/m, N s/m, N m s: extra force gain on the part of |Y_e| beyond "
        "transient_band (0: off; docs/pefc_fa.md, 'Heading')")
    transient_band: tuple[float, float, float] = Field(
        default=(0.05, 0.05, 0.01),
        description="m/s, m/s, rad/s: velocity error below which only delta acts")
    sigma: float | list[float] = Field(default=0.1, description="sigma_i (per thruster), Eqs. 17, 44")
    a: Triple = Field(default=(0.005, 0.0005, 0.05), description="MLP gains a_i, Eqs. 42, 46")
    mlp_leakage: Triple = Field(default=(0.02, 0.02, 0.02),
                                description="Theta_hat leakage (the paper's chi_i), Eq. 46")
    fault_rate: float | list[float] = Field(default=[10.0, 150.0, 20.0, 100.0],
                                            description="zeta_hat rates (the paper's gamma_i, 'y_i'), Eq. 45")
    fault_leakage: float | list[float] = Field(default=0.01,
                                               description="zeta_hat leakage (the paper's psi_i), Eq. 45")
    zeta_hat0: float = Field(default=1.0, ge=0, le=1, description="initial zeta_hat (healthy)")
    theta_hat0: float = Field(default=0.0, ge=0, description="initial Theta_hat")
    fault_compensation: bool = Field(default=True, description="keep the -G+ G zeta_hat / sigma term")
    observer: ObserverConfig = ObserverConfig()
    rbf: RBFConfig = RBFConfig()
    trigger: TriggerConfig = TriggerConfig()
    repairs: RepairsConfig = RepairsConfig()
    fault_aware: FaultAwareConfig = FaultAwareConfig()
    reference_preview: float = _preview_field()

    def problems(self, n_thrusters: int, sample_time: float) -> Problems:
        """Per-thruster gains match the vehicle; every gain the law divides by is > 0; the
        reference preview's window."""
        out: Problems = _preview_problems(self.reference_preview, sample_time)
        if self.fault_aware.fallback_aofc.reference_preview != 0:
            out.append(("fault_aware.fallback_aofc.reference_preview",
                        "must be 0: a fallback sees the controller's own reference (set "
                        "reference_preview of this controller instead)"))
        for name in ("sigma", "fault_rate", "fault_leakage"):
            out += _per_thruster_problems(getattr(self, name), n_thrusters, name)
        for name, arr in (("observer.b", self.observer.b), ("observer.epsilon", self.observer.epsilon),
                          ("observer.switching_gain", self.observer.switching_gain),
                          ("delta", self.delta), ("a", self.a), ("mlp_leakage", self.mlp_leakage)):
            out += _positive(arr, name)
        for j, (g, b) in enumerate(zip(self.transient_delta, self.transient_band, strict=True)):
            if g < 0:
                out.append((f"transient_delta[{j}]", f"must be >= 0 (got {g})"))
            if b <= 0:
                out.append((f"transient_band[{j}]", f"must be > 0 (got {b})"))
        for j, g in enumerate(self.fault_aware.fallback_delta):
            if g < 0:
                out.append((f"fault_aware.fallback_delta[{j}]", f"must be >= 0 (got {g})"))
        out += [(f"fault_aware.fallback_aofc.{field}", problem) for field, problem
                in self.fault_aware.fallback_aofc.problems(n_thrusters, sample_time)
                if field != "reference_preview"]  # refused above whatever its value
        escape = self.fault_aware.fallback_aofc_escape
        if 0 < escape < 1:
            out.append(("fault_aware.fallback_aofc_escape",
                        f"must be 0 (off) or >= 1: below 1 x the thresholds the fallback would not have started "
                        f"(got {escape})"))
        fa = self.fault_aware
        if fa.retest_probe > 0 and fa.retest_probe_time < 4.0 * sample_time:
            out.append(("fault_aware.retest_probe_time",
                        f"must be at least four controller samples ({4.0 * sample_time:g} s): the probe is a "
                        f"square wave of four half periods (got {fa.retest_probe_time})"))
        if fa.retest_probe > 0 and fa.retest_probe_level <= fa.zeta_dead:
            out.append(("fault_aware.retest_probe_level",
                        f"must be above zeta_dead ({fa.zeta_dead}): a thruster re-admitted below it is latched "
                        f"again at once (got {fa.retest_probe_level})"))
        back = self.fault_aware.fallback_aofc_escape_back
        if back > 0 and (back < 1 or back <= escape):
            out.append(("fault_aware.fallback_aofc_escape_back",
                        f"must be 0 (off), or >= 1 and above fallback_aofc_escape ({escape}): the pefc law "
                        f"would be handed back the vehicle it was just given (got {back})"))
        if len(set(self.fault_aware.priority)) != 3:
            out.append(("fault_aware.priority", "must name surge, sway and yaw once each"))
        lo, hi = self.fault_aware.fallback_aofc_lead
        if not -1.0 <= lo < hi <= 1.0:
            out.append(("fault_aware.fallback_aofc_lead",
                        f"must be [from, full] with -1 <= from < full <= 1 (got [{lo}, {hi}])"))
        lo, hi = self.fault_aware.fallback_aofc_yaw_first
        if (lo, hi) != (0.0, 0.0) and not 0.0 <= lo < hi:
            out.append(("fault_aware.fallback_aofc_yaw_first",
                        f"must be [0, 0] (off) or [from, full] with 0 <= from < full (got [{lo}, {hi}])"))
        return out


def printed_config(cfg: PEFCConfig) -> PEFCConfig:
    """The printed variant: every repair off, observer one step per sample, trigger literal."""
    off = RepairsConfig(**{k: False for k in RepairsConfig.model_fields})
    trig = cfg.trigger.model_copy(update=dict(d=1.0, m=0.0, relative_to="held"))
    if not cfg.trigger.enabled:
        trig = cfg.trigger
    return cfg.model_copy(update=dict(repairs=off, trigger=trig))


#: the config class of each nested PEFCConfig table (for its renamed keys)
_PEFC_TABLES = {"observer": "ObserverConfig"}


def _on_defaults(defaults: dict, given: dict, cls_name: str) -> dict:
    """``given`` merged into ``defaults``, table by table; a renamed key (:data:`RENAMED`) given
    under its old name replaces the default of its new name (the model then reads and warns)."""
    out = dict(defaults)
    for old, new in RENAMED.get(cls_name, {}).items():
        if old in given and new not in given:
            out.pop(new, None)
    for key, v in given.items():
        if isinstance(v, dict) and isinstance(out.get(key), dict):
            out[key] = _on_defaults(out[key], v, _PEFC_TABLES.get(key, ""))
        else:
            out[key] = v
    return out


def pefc_fa_defaults() -> PEFCConfig:
    """PEFC-FA's defaults: PEFC's, with every fault-aware part on, the paper's zeta_hat term off
    (the allocation carries the faults), a quarter of the paper's surge and sway delta and half
    its yaw delta, the trigger's absolute threshold 0.5, a 0.05 s compensation filter and an
    infeasible demand met in its own direction, and a fallback that also starts on the identified
    capability (0.2) and runs AOFC's law on AOFC's gains and on the same reference preview as the
    rest of the controller, also in the start transient (docs/pefc_fa.md, "The start transient's
    law", "The AOFC fallback on the preview again"), handed over to the pefc law when the yaw rate rings (1 rad/s;
    docs/pefc_fa.md, "The escape"), and
    ends only once three thrusters are back at 0.4, its AOFC law's yaw softer while the lateral
    thrust leads (docs/pefc_fa.md, "The lateral lead"), a lead that remembers a thruster's
    effectiveness for 4 s ("The lead's memory"), its heading steered back to the path over a 3 m
    lookahead, by at most 0.3 rad, while the lateral thrust lags ("The lag's line of sight", "A
    shorter line of sight with a turn limit"), and starting at half its
    error thresholds once the allocation has been out of reach for 0.3 s ("The infeasibility
    start"); a 1.2 s preview of the reference (docs/pefc_fa.md, "Reference preview"); a latch
    that counts only samples within 2 s of a thruster's own command change (docs/pefc_fa.md, "The
    capability fallback's end level"), whose re-test probes the latched thruster with +-30 N
    before re-admitting it (docs/pefc_fa.md, "The probing re-test")."""
    return PEFCConfig(
        delta=(3000.0, 2500.0, 8000.0),
        reference_preview=1.2,
        trigger=TriggerConfig(d=0.5, m=0.5),
        observer=ObserverConfig(filter_time_constant=0.05),
        fault_compensation=False,
        fault_aware=FaultAwareConfig(identification=True, allocation=True, dead_latch=True,
                                     observer_uses_identified=True, latch_retest=True,
                                     fallback=True, saturation="direction",
                                     fallback_capability=0.2, fallback_law="aofc",
                                     fallback_aofc_escape_rate=1.0, fallback_capability_end=0.4,
                                     latch_excitation_window=2.0, fallback_aofc_lead_yaw=0.25,
                                     fallback_infeasible=0.5, fallback_aofc_escape_transient=False,
                                     fallback_aofc_without_preview=False, fallback_aofc_lead_memory=4.0,
                                     fallback_aofc_lag_lookahead=3.0,
                                     fallback_aofc_lag_turn_max=0.3, retest_probe=30.0))


# ----------------------------------------------------------------------------- the section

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
    params: dict[str, Any] = Field(
        default_factory=dict,
        description="gains of a controller from outside the package (`package.module:attr` or "
        "an entry point of `marine_ftc.controllers`), handed to its builder; checked against "
        "its `params_model` when it declares one")
    model: ModelConfig = Field(default_factory=ModelConfig,
                               description="the vehicle model the controllers use (default: [vehicle])")

    @field_validator("pefc_fa", mode="before")
    @classmethod
    def _pefc_fa_on_its_own_defaults(cls, value):
        """A partial ``[controller.pefc_fa]`` table is read on top of pefc-fa's defaults, not
        PEFC's: a table that names only ``delta`` keeps every fault-aware part on."""
        if not isinstance(value, dict):
            return value
        return _on_defaults(pefc_fa_defaults().model_dump(mode="json"), value, "PEFCConfig")


# ----------------------------------------------------------------------------- catalogue

class ControllerEntry(NamedTuple):
    """A controller the tool can build: its config section (``[controller.<section>]``), the
    builder (``"module:function"``, imported only when the controller is built, or a
    callable), a one-line description and its variants (the first is the default)."""

    section: str
    builder: str | Callable
    doc: str
    variants: tuple[str, ...] = ("default",)
    params_model: type[BaseModel] | None = None  # validates the section (outside controllers)


#: name -> entry; the built-ins, plus whatever :func:`marine_ftc.controllers.register` adds
CATALOGUE: dict[str, ControllerEntry] = {
    "baseline": ControllerEntry(
        "baseline", "marine_ftc.controllers.baseline:build",
        "backstepping on Eqs. 5-7 + nominal model + pseudo-inverse allocation (not from the paper)"),
    "pefc": ControllerEntry(
        "pefc", "marine_ftc.controllers.pefc:build_pefc",
        "the paper's PEFC: log projection, TSM observer, RBF-MLP, fault factors, event trigger",
        ("repaired", "printed")),
    "pfc": ControllerEntry(
        "pefc", "marine_ftc.controllers.pefc:build_pfc",
        "PEFC without the event trigger ([controller.pefc] gains)", ("repaired", "printed")),
    "pefc-fa": ControllerEntry(
        "pefc_fa", "marine_ftc.controllers.pefc:build_pefc_fa",
        "fault-aware PEFC: RLS effectiveness, least-|command| null-space allocation, dead-thruster latch",
        ("repaired", "printed")),
    "aofc": ControllerEntry(
        "aofc", "marine_ftc.controllers.aofc:build",
        "AOFC reconstruction (Hao 2020): sliding surface + G^+ allocation + sigma-modified "
        "adaptive unit-vector term; every sample"),
}


# ----------------------------------------------------------------------------- outside controllers

#: the entry-point group in which an installed package declares its controllers
#: (``name = "package.module:attr"``); listed by reading package metadata, imported when used
ENTRY_POINT_GROUP = "marine_ftc.controllers"

#: the section of the scenario whose free table an outside controller's builder receives
EXTERNAL_SECTION = "params"


def installed_controllers() -> dict[str, str]:
    """name -> ``"package.module:attr"`` of every controller an installed package declares in
    the :data:`ENTRY_POINT_GROUP` entry points (package metadata only: nothing is imported)."""
    return {ep.name: ep.value for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def known_controllers() -> list[str]:
    """Every controller that can be named: the catalogue's and the installed ones, sorted."""
    return sorted(set(CATALOGUE) | set(installed_controllers()))


def external_controller(name: str) -> ControllerEntry:
    """The entry of a controller from outside the package: ``name`` is
    ``"package.module:attr"`` or an installed entry point's name. ``attr`` is a builder
    ``(params, ctx, variant) -> controller`` or a class with that constructor; it may declare
    ``params_model`` (a pydantic model of ``[controller.params]``, whose ``problems(n_thrusters,
    sample_time)`` method, if any, is called as the built-ins' is) and ``variants``.
    Raises :class:`ValueError` with a one-line reason (not importable, no such attribute, ...)."""
    ref = name if ":" in name else installed_controllers().get(name)
    if ref is None:
        raise ValueError(f"unknown controller '{name}' (known: {', '.join(known_controllers())}; "
                         "or 'package.module:attr')")
    module, _, attr = ref.partition(":")
    if not module.strip() or not attr.strip():
        raise ValueError(f"'{ref}' is not of the form 'package.module:attr'")
    try:
        obj = importlib.import_module(module)
    except Exception as exc:  # any failure of a plugin's import is the user's input problem
        raise ValueError(f"cannot import module '{module}' of '{ref}' ({type(exc).__name__}: {exc})") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"module '{module}' has no attribute '{attr}'")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"'{ref}' is not callable: give a builder (params, ctx, variant) -> "
                         "controller, or a controller class with that constructor")
    model = getattr(obj, "params_model", None)
    if model is not None and not (isinstance(model, type) and issubclass(model, BaseModel)):
        raise ValueError(f"'{ref}'.params_model is not a pydantic model class")
    variants = tuple(getattr(obj, "variants", ("default",)))
    if not variants or not all(isinstance(v, str) for v in variants):
        raise ValueError(f"'{ref}'.variants must be a non-empty sequence of names")
    doc = ((getattr(obj, "__doc__", None) or "").strip().splitlines() or [ref])[0]
    return ControllerEntry(EXTERNAL_SECTION, obj, doc, variants, model)


def controller_entry(name: str) -> ControllerEntry:
    """The entry of controller ``name``: a catalogue name, an installed entry point or
    ``"package.module:attr"`` (:func:`external_controller`); :class:`ValueError` if none."""
    entry = CATALOGUE.get(name)
    return entry if entry is not None else external_controller(name)


def name_problem(name: str) -> str | None:
    """Why ``name`` names no controller (``None`` if it names one): unknown, or an outside
    controller that cannot be imported. Package metadata is read only for a name the catalogue
    does not hold (``check`` of a built-in controller stays as fast as before)."""
    if name in CATALOGUE:
        return None
    if ":" not in name and name not in installed_controllers():
        return f"unknown controller '{name}' (known: {', '.join(known_controllers())})"
    try:
        controller_entry(name)
    except ValueError as exc:
        return str(exc)
    return None


def section_config(controller: ControllerConfig, entry: ControllerEntry):
    """What the builder of ``entry`` receives: its ``[controller.<section>]`` gains, validated
    by its ``params_model`` if it declares one (:class:`ValidationError` otherwise)."""
    section = getattr(controller, entry.section, None)
    if entry.params_model is not None:
        return entry.params_model.model_validate(section or {})
    return section


def resolve_variant(name: str, variant: str | None) -> str:
    """The variant a controller runs (its default if ``None``); :class:`ValueError` if unknown."""
    entry = controller_entry(name)
    if variant is None:
        return entry.variants[0]
    if variant not in entry.variants:
        if entry.variants == ("default",):
            raise ValueError(f"controller '{name}' has no variant '{variant}'")
        raise ValueError(f"unknown variant '{variant}' ({'|'.join(entry.variants)})")
    return variant


def controller_problems(controller: ControllerConfig, name: str, variant: str | None,
                        n_thrusters: int, sample_time: float) -> list[str]:
    """Every reason the controller ``name`` (variant) cannot be built for this vehicle, as
    ``"field: problem"`` lines; empty if it can. ``check`` and ``run`` both call this."""
    problem = name_problem(name)
    if problem is not None:
        return [f"controller.name: {problem}"]
    entry = controller_entry(name)
    try:
        resolve_variant(name, variant)
    except ValueError as exc:
        return [f"controller.variant: {exc}"]
    try:
        section = section_config(controller, entry)
    except ValidationError as exc:
        return [f"controller.{entry.section}" + ("" if line.startswith("<top>:") else ".")
                + line.removeprefix("<top>") for line in pydantic_lines(exc)]
    problems = getattr(section, "problems", None)
    if problems is None:
        return []
    return [f"controller.{entry.section}.{field}: {problem}"
            for field, problem in problems(n_thrusters, sample_time)]
