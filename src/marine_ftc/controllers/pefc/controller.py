"""PEFC and PFC: the paper's controller (Eqs. 5-7, 15-24, 34-48), as printed and as repaired.

``variant = "printed"`` uses the equations exactly as printed (with the unavoidable readings of
typos listed in docs/interpretation.md); ``"repaired"`` (default) applies each repair whose
switch in ``[controller.pefc.repairs]`` is on.  PFC is PEFC with the trigger off; PEFC-FA is
PEFC with its fault-aware stages on (docs/pefc_fa.md).

The repaired control law, with ``Y_e = Y - Y_d`` (Eq. 2), in the force domain::

    tau   = M (dY_d/dt - D_hat - a Theta_hat phi^2 Y_e) - delta Y_e - u_p
    theta = diag(1/(sigma theta_max)) G^+ tau - diag(1/sigma) G^+ G zeta_hat      (Eq. 44)
    command = P(theta_held)                                                       (Eq. 15)

This module packs the gains into the fields of :data:`marine_ftc.controllers.layout.PEFC_PARAMS`
and the initial state into ``PEFC_STATE``; the kernel is :func:`.kernel.pefc_step`.
"""

from __future__ import annotations

import numpy as np

from marine_ftc.config.controllers import FaultAwareConfig, PEFCConfig, printed_config
from marine_ftc.controllers.aofc import aofc_gain_values
from marine_ftc.controllers.base import CompiledController
from marine_ftc.controllers.common import ControlContext, controller_dims, pack_controller
from marine_ftc.controllers.pefc.kernel import KIND, pefc_step
from marine_ftc.controllers.pefc.layout import PEFC_DIAG, PEFC_PARAMS, PEFC_STATE, PEFC_SWITCHES
from marine_ftc.controllers.rbf import grid_centers

LAYOUTS = (PEFC_PARAMS, PEFC_STATE, PEFC_DIAG)
_AXES = {"surge": 0, "sway": 1, "yaw": 2}


def _flag(on: bool) -> float:
    return 1.0 if on else 0.0


def _per_thruster(value, n: int) -> np.ndarray:
    """A gain given once or per thruster (checked by the config layer) as an (n,) array."""
    arr = np.full(n, float(value)) if isinstance(value, float | int) else np.asarray(value, float)
    assert arr.shape == (n,), "per-thruster gains are checked by config.controller_problems"
    return arr


def pefc_dims(cfg: PEFCConfig, ctx: ControlContext) -> dict[str, int]:
    """Dimensions of PEFC's layouts: n, nd, nc (RBF centres), m (PEFC-FA unknowns, n + 3)."""
    r = cfg.rbf
    nc = len(r.centers_u) * len(r.centers_v) * len(r.centers_r)
    return controller_dims(ctx, PEFC_DIAG, nc=nc, m=ctx.n_thrusters + 3)


def diagnostic_names(n: int) -> tuple[str, ...]:
    return PEFC_DIAG.names({"n": n})


def _fault_aware_values(fa: FaultAwareConfig, ts: float) -> dict[str, object]:
    return {
        "fa_identification": _flag(fa.identification), "fa_allocation": _flag(fa.allocation),
        "fa_dead_latch": _flag(fa.dead_latch),
        "fa_observer_uses_identified": _flag(fa.observer_uses_identified),
        "fa_forgetting": fa.forgetting, "fa_p0": fa.p0, "fa_p_max": fa.p_max,
        "fa_bias_scale": fa.bias_scale, "fa_zeta_dead": fa.zeta_dead,
        "fa_latch_samples": max(1.0, round(fa.latch_time / ts)),
        "fa_commanded_min": fa.commanded_min,
        "fa_latch_excitation_samples": float(round(fa.latch_excitation_window / ts)),
        "fa_priority": [float(_AXES[a]) for a in fa.priority],
        "fa_zeta_floor": fa.zeta_floor, "fa_l2_weight": fa.l2_weight,
        "fa_bias_limit": fa.bias_limit, "fa_excitation_min": fa.excitation_min,
        "fa_latch_retest": _flag(fa.latch_retest),
        "fa_retest_samples": max(1.0, round(fa.retest_period / ts)),
        "fa_fallback": _flag(fa.fallback), "fa_fallback_position": fa.fallback_position,
        "fa_fallback_heading": fa.fallback_heading,
        "fa_fallback_hold_samples": max(1.0, round(fa.fallback_hold / ts)),
        "fa_reg_filter": _flag(fa.regression_filter > 0.0),
        "fa_reg_a": float(np.exp(-ts / fa.regression_filter)) if fa.regression_filter > 0.0 else 0.0,
        "fa_lag_b": float(np.exp(-ts / fa.thruster_lag)) if fa.thruster_lag > 0.0 else 0.0,
        "fa_excitation_window": max(1.0, round((fa.regression_filter + fa.thruster_lag) / ts)),
        "fa_direction": _flag(fa.saturation == "direction"),
        "fa_direction_min": fa.direction_min_scale,
        "fa_direction_samples": float(round(fa.direction_time / ts)),
        "fa_fb_every_sample": _flag(fa.fallback_every_sample),
        "fa_fb_sustained": _flag(fa.fallback_sustained > 0.0),
        "fa_fb_sustained_a": float(-np.expm1(-ts / fa.fallback_sustained)) if fa.fallback_sustained > 0.0 else 0.0,
        "fa_fb_sustained_level": fa.fallback_sustained_level,
        "fa_fallback_delta": fa.fallback_delta,
        "fa_fb_rotation": _flag(fa.fallback_rotation),
        "fa_fb_rotation_cos": fa.fallback_rotation_cos,
        "fa_fb_after_settling": _flag(fa.fallback_after_settling),
        "fa_fb_capability": fa.fallback_capability,
        "fa_fb_capability_end": max(fa.fallback_capability_end, fa.fallback_capability),
        "fa_fb_capability_samples": float(round(fa.fallback_capability_time / ts)),
        "fa_fb_infeasible": fa.fallback_infeasible,
        "fa_fb_infeasible_samples": float(max(round(fa.fallback_infeasible_time / ts), 1)),
        "fa_fb_aofc": _flag(fa.fallback_law == "aofc"),
        "fa_fb_aofc_escape": fa.fallback_aofc_escape,
        "fa_fb_aofc_escape_rate": fa.fallback_aofc_escape_rate,
        "fa_fb_aofc_escape_back": fa.fallback_aofc_escape_back,
        "fa_retest_probe": fa.retest_probe,
        "fa_retest_probe_samples": max(4.0, float(round(fa.retest_probe_time / ts))),
        "fa_retest_probe_level": fa.retest_probe_level,
        "fa_fb_aofc_escape_transient": _flag(fa.fallback_aofc_escape_transient),
        "fa_aofc_without_preview": _flag(fa.fallback_aofc_without_preview),
        "fa_fb_capability_aofc": _flag((fa.fallback_law if fa.fallback_capability_law == "same"
                                        else fa.fallback_capability_law) == "aofc"),
        **aofc_gain_values(fa.fallback_aofc, prefix="fa_aofc_"),
        "fa_aofc_lead_yaw": fa.fallback_aofc_lead_yaw, "fa_aofc_lead": fa.fallback_aofc_lead,
        "fa_aofc_lead_heading": fa.fallback_aofc_lead_heading, "fa_aofc_lead_speed": fa.fallback_aofc_lead_speed,
        "fa_aofc_lead_decay": ts / fa.fallback_aofc_lead_memory if fa.fallback_aofc_lead_memory > 0 else 0.0,
        "fa_aofc_lag_lookahead": fa.fallback_aofc_lag_lookahead,
        "fa_aofc_lag_turn_max": fa.fallback_aofc_lag_turn_max,
        "fa_aofc_disturbance": fa.fallback_aofc_disturbance,
        "fa_aofc_yaw_first": fa.fallback_aofc_yaw_first,
    }


def pefc_params(cfg: PEFCConfig, ctx: ControlContext) -> dict[str, object]:
    """PEFC's own parameter fields (after the shared header) from its configuration."""
    n = ctx.n_thrusters
    o, r, t, rp = cfg.observer, cfg.rbf, cfg.trigger, cfg.repairs
    centres = grid_centers(r.centers_u, r.centers_v, r.centers_r)
    return {
        "obs_b": o.b, "obs_eps": o.epsilon, "obs_switching_gain": o.switching_gain, "obs_eta": o.eta,
        "obs_h_rate": o.h_rate, "obs_substeps": float(o.substeps if rp.observer_substeps else 1),
        "lev_L": o.differentiator_L, "lev_lambda1": o.differentiator_lambda1,
        "lev_lambda0": o.differentiator_lambda0,
        "delta": cfg.delta, "transient_delta": cfg.transient_delta,
        "transient_band": cfg.transient_band, "mlp_a": cfg.a, "mlp_leakage": cfg.mlp_leakage,
        "trig_enabled": _flag(t.enabled), "trig_d": t.d, "trig_m": t.m,
        "trig_vector": _flag(t.mode == "vector"), "trig_relative_to_held": _flag(t.relative_to == "held"),
        **{f"sw_{name}": _flag(getattr(rp, name)) for name in PEFC_SWITCHES},
        "fault_compensation": _flag(cfg.fault_compensation),
        "d_hat_limit": o.d_hat_limit,
        "lev_implicit": _flag(o.differentiator_discretization == "implicit"),
        "h_leakage": o.h_leakage if rp.observer_h_bound else 0.0,
        "h_max": o.h_max if rp.observer_h_bound else np.inf,
        "filter_time_constant": o.filter_time_constant,
        "rbf_n_centres": float(centres.shape[0]), "rbf_width": r.width, "rbf_centres": centres,
        "sigma": _per_thruster(cfg.sigma, n), "fault_rate": _per_thruster(cfg.fault_rate, n),
        "fault_leakage": _per_thruster(cfg.fault_leakage, n),
        **_fault_aware_values(cfg.fault_aware, ctx.sample_time),
    }


def pefc_state0(cfg: PEFCConfig, ctx: ControlContext) -> dict[str, object]:
    """PEFC's initial state fields (the others start at their declared defaults)."""
    n = ctx.n_thrusters
    m = n + 3
    rls_theta = np.zeros(m)
    rls_theta[:n] = 1.0  # identified effectiveness starts healthy, no bias
    return {"theta_hat": np.full(3, float(cfg.theta_hat0)), "zeta_hat": np.full(n, float(cfg.zeta_hat0)),
            "rls_theta": rls_theta, "rls_P": np.eye(m) * cfg.fault_aware.p0,
            "aofc_k_hat": cfg.fault_aware.fallback_aofc.initial_gain}


class PEFCController(CompiledController):
    kind = KIND
    kernel = staticmethod(pefc_step)

    def __init__(self, cfg: PEFCConfig, ctx: ControlContext, name: str = "pefc",
                 variant: str = "repaired"):
        if variant == "printed":
            cfg = printed_config(cfg)
        p, s0, names = pack_controller(ctx, LAYOUTS, pefc_dims(cfg, ctx), pefc_params(cfg, ctx),
                                       pefc_state0(cfg, ctx))
        super().__init__(name, p, s0, ctx.n_thrusters, names, cfg)
        self.variant = variant
        # the fallback's AOFC law tracks the reference itself: the simulation appends it
        self.reference_itself = bool(cfg.fault_aware.fallback_aofc_without_preview)


def _build(cfg: PEFCConfig, ctx: ControlContext, name: str, variant: str | None, trigger: bool):
    if not trigger:
        cfg = cfg.model_copy(update={"trigger": cfg.trigger.model_copy(update={"enabled": False})})
    return PEFCController(cfg, ctx, name=name, variant=variant or "repaired")


def build_pefc(cfg: PEFCConfig, ctx: ControlContext, variant: str | None = None) -> PEFCController:
    """The paper's PEFC from ``[controller.pefc]``."""
    return _build(cfg, ctx, "pefc", variant, trigger=True)


def build_pfc(cfg: PEFCConfig, ctx: ControlContext, variant: str | None = None) -> PEFCController:
    """PFC: PEFC with the event trigger off (``[controller.pefc]`` gains)."""
    return _build(cfg, ctx, "pfc", variant, trigger=False)


def lag_aware(cfg: PEFCConfig, ctx: ControlContext) -> PEFCConfig:
    """PEFC-FA's gains with the identification told the kinematic lag retune's thruster lag.

    With ``[controller.kinematic] thruster_lag`` T > 0, ``fault_aware.follow_kinematic_lag`` on
    and neither ``fault_aware.regression_filter`` nor ``fault_aware.thruster_lag`` set, both
    become T: the regressor models the lag and both sides of the regression are low-passed
    with it (docs/pefc_fa.md, "Under realistic conditions": it holds the lagged paper but
    costs it with sensor noise, hence off by default).  Otherwise ``cfg`` unchanged.
    """
    fa = cfg.fault_aware
    if (ctx.thruster_lag <= 0.0 or not fa.follow_kinematic_lag or not fa.identification
            or fa.regression_filter > 0.0 or fa.thruster_lag > 0.0):
        return cfg
    fa = fa.model_copy(update={"regression_filter": ctx.thruster_lag, "thruster_lag": ctx.thruster_lag})
    return cfg.model_copy(update={"fault_aware": fa})


def build_pefc_fa(cfg: PEFCConfig, ctx: ControlContext, variant: str | None = None) -> PEFCController:
    """PEFC-FA from ``[controller.pefc_fa]`` (docs/pefc_fa.md), made lag-aware by :func:`lag_aware`."""
    cfg = lag_aware(cfg, ctx)
    return _build(cfg, ctx, "pefc-fa", variant, trigger=True)
