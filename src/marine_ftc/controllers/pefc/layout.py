"""The named layouts of PEFC's flat arrays (parameters, state, diagnostics); see
:mod:`marine_ftc.controllers.layout` for the rules."""

from __future__ import annotations

from marine_ftc.controllers.layout import Field, controller_layouts

#: repair switches in RepairsConfig, packed as fields ``sw_<name>`` (docs/interpretation.md)
PEFC_SWITCHES = ("up_sign", "delta_force_domain", "leakage_sign", "fault_drive_sign",
                 "zeta_hat_bounds", "robust_term_sign", "observer_applied_input",
                 "observer_lumped_f", "observer_substeps", "observer_antiwindup",
                 "virtual_input_clip", "exact_projection_inverse", "observer_h_bound",
                 "compensation_filter")
PEFC_PARAMS, PEFC_STATE, PEFC_DIAG = controller_layouts(
    "PEFC",
    params=(
        # observer (Eqs. 22-24) and Levant's differentiator (Lemma 1)
        Field("obs_b", 3, "E = diag(b), Eq. 22"), Field("obs_eps", 3, "eps_i, Eq. 23"),
        Field("obs_switching_gain", 3, "switching gains, Eq. 23"), Field("obs_eta", 1, "Eq. 22"),
        Field("obs_h_rate", 1, "H_hat rate, Eq. 24"), Field("obs_substeps", 1, "sub-steps (R9)"),
        Field("lev_L", 1), Field("lev_lambda1", 1), Field("lev_lambda0", 1),
        # control law (Eq. 44) and MLP (Eq. 46)
        Field("delta", 3, "delta_1..3, Eq. 44"), Field("mlp_a", 3, "a_i, Eq. 46"),
        Field("mlp_leakage", 3, "chi_i, Eq. 46"),
        Field("transient_delta", 3, "extra force gain beyond the band (0: off)"),
        Field("transient_band", 3, "|Y_e| below which only delta acts"),
        # event trigger (Eqs. 47-48)
        Field("trig_enabled"), Field("trig_d"), Field("trig_m"), Field("trig_vector"),
        Field("trig_relative_to_held"),
        *(Field(f"sw_{name}") for name in PEFC_SWITCHES),
        Field("fault_compensation", 1, "keep the -G+ G zeta_hat / sigma term of Eq. 44"),
        Field("d_hat_limit", 3, "R10"), Field("lev_implicit", 1, "implicit differentiator"),
        Field("h_leakage", 1, "R13 (0 as printed)"), Field("h_max", 1, "R13 (inf as printed)"),
        Field("filter_time_constant", 1, "R14, s"),
        # RBF (Eq. 40)
        Field("rbf_n_centres"), Field("rbf_width"), Field("rbf_centres", "3 * nc"),
        # per thruster
        Field("sigma", "n", "Eqs. 17, 44"), Field("fault_rate", "n", "gamma_i, Eq. 45"),
        Field("fault_leakage", "n", "psi_i, Eq. 45"),
        # PEFC-FA (docs/pefc_fa.md)
        Field("fa_identification"), Field("fa_allocation"), Field("fa_dead_latch"),
        Field("fa_observer_uses_identified"), Field("fa_forgetting"), Field("fa_p0"),
        Field("fa_p_max"), Field("fa_bias_scale"), Field("fa_zeta_dead"),
        Field("fa_latch_samples"), Field("fa_commanded_min"),
        Field("fa_latch_excitation_samples", 1, "samples after a thruster's own command change in which its "
              "latch samples count (0: all)"),
        Field("fa_priority", 3, "axes 0 surge, 1 sway, 2 yaw, highest first"),
        Field("fa_zeta_floor"), Field("fa_l2_weight"), Field("fa_bias_limit"),
        Field("fa_excitation_min"),
        Field("fa_latch_retest"), Field("fa_retest_samples"), Field("fa_fallback"),
        Field("fa_fallback_position"), Field("fa_fallback_heading"), Field("fa_fallback_hold_samples"),
        Field("fa_reg_filter", 1, "1 with the filtered regression"),
        Field("fa_reg_a", 1, "exp(-Ts / regression_filter)"),
        Field("fa_lag_b", 1, "exp(-Ts / thruster_lag), 0 without lag"),
        Field("fa_excitation_window", 1, "samples a command change keeps the update on"),
        Field("fa_direction", 1, "1: an infeasible demand keeps its direction (saturation)"),
        Field("fa_direction_min", 1, "scale below which the priority order takes over"),
        Field("fa_direction_samples", 1, "infeasible samples in a row that keep the direction (0: all)"),
        Field("fa_fb_every_sample", 1, "1: no trigger while the fallback runs with a large error"),
        Field("fa_fb_sustained", 1, "1: low-passed errors start the fallback too"),
        Field("fa_fb_sustained_a", 1, "1 - exp(-Ts / fallback_sustained)"),
        Field("fa_fb_sustained_level", 1, "share of the thresholds the low-passed errors start it at"),
        Field("fa_fallback_delta", 3, "force gains while the fallback runs (0: delta)"),
        Field("fa_fb_rotation", 1, "1: the rotation form of the kinematic law while the fallback runs"),
        Field("fa_fb_rotation_cos", 1, "|cos psi| at or below which fa_fb_rotation applies"),
        Field("fa_fb_after_settling", 1, "1: the fallback waits until the errors first settle"),
        Field("fa_fb_capability", 1, "identified effectiveness three thrusters must keep (0: no such start)"),
        Field("fa_fb_capability_end", 1, "identified effectiveness three thrusters must regain before a fallback "
              "ends (the larger of the key and fa_fb_capability)"),
        Field("fa_fb_capability_samples", 1, "samples the capability must stay short to start the fallback"),
        Field("fa_fb_infeasible", 1, "share of the thresholds that starts the fallback while the allocation "
              "is infeasible (1: off)"),
        Field("fa_fb_infeasible_samples", 1, "infeasible allocation samples in a row before fa_fb_infeasible "
              "applies"),
        Field("fa_fb_capability_aofc", 1, "1: AOFC's law in a fallback the capability started"),
        Field("fa_fb_aofc", 1, "1: AOFC's law while the fallback runs (fallback_law = aofc)"),
        Field("fa_fb_aofc_escape", 1, "x the fallback thresholds at which an AOFC fallback turns to the pefc "
              "law (0: never)"),
        Field("fa_fb_aofc_escape_rate", 1, "|r - r_d|, rad/s, at which an AOFC fallback turns to the pefc law "
              "(0: never)"),
        Field("fa_retest_probe", 1, "N, a probing re-test's square-wave amplitude (0: re-admission on trust)"),
        Field("fa_retest_probe_samples", 1, "samples of a probing re-test"),
        Field("fa_retest_probe_level", 1, "identified effectiveness that re-admits a probed thruster"),
        Field("fa_fb_aofc_escape_back", 1, "x the fallback thresholds at which a fallback handed to the pefc "
              "law hands back to AOFC's law for good (0: never)"),
        Field("fa_fb_aofc_escape_transient", 1, "1: with an escape, a fallback started in the start transient "
              "runs the pefc law from its start"),
        Field("fa_aofc_without_preview", 1, "1: the fallback's AOFC law tracks the reference itself (entries "
              "9-17 of ref, when the simulation hands them), not the preview"),
        Field("fa_aofc_surface_gain", 3, "fallback AOFC: K, 1/s"),
        Field("fa_aofc_rho0", 1, "fallback AOFC: rho0"),
        Field("fa_aofc_boundary_layer", 1, "fallback AOFC: eps, m/s"),
        Field("fa_aofc_adaptation_rate", 4, "fallback AOFC: gamma_j"),
        Field("fa_aofc_leakage", 4, "fallback AOFC: sigma_j"),
        Field("fa_aofc_model_compensation", 1, "fallback AOFC: add the nominal f_hat(Y)"),
        Field("fa_aofc_lead_yaw", 1, "fallback AOFC: share of the yaw surface gain while the lateral thrust "
              "leads (1: off)"),
        Field("fa_aofc_lead", 2, "fallback AOFC: lateral lead from which the yaw gain softens, and at which "
              "it is all soft"),
        Field("fa_aofc_lead_heading", 1, "fallback AOFC: |e3|, rad, at which the full yaw gain is back "
              "(soft below half)"),
        Field("fa_aofc_lead_speed", 1, "fallback AOFC: |u|, m/s, below which there is no lead"),
        Field("fa_aofc_lead_decay", 1, "fallback AOFC: fall of the lead's peak-held effectiveness per sample "
              "(Ts / lead_memory; 0: no memory)"),
        Field("fa_aofc_lag_lookahead", 1, "fallback AOFC: m, line-of-sight lookahead of the heading reference "
              "while the lateral thrust lags (0: off)"),
        Field("fa_aofc_lag_turn_max", 1, "fallback AOFC: rad, the line of sight's largest turn (0: no limit)"),
        Field("fa_aofc_disturbance", 1, "fallback AOFC: share of the observer's D_hat subtracted from the "
              "acceleration demand (0: off)"),
        Field("fa_aofc_yaw_first", 2, "fallback AOFC: rad, |e3| from which the yaw goes first on saturation, "
              "and from which in full ([0, 0]: off)"),
    ),
    state=(
        Field("y_hat", 3, "observer's Y_hat (Eq. 21)", default=0.0),
        Field("d_hat", 3, "D_hat (Eq. 23)", default=0.0),
        Field("h_hat", 1, "H_hat (Eq. 24)", default=0.0),
        Field("lev_z0", 3, "differentiator z0 per axis", default=0.0),
        Field("lev_z1", 3, "differentiator z1 per axis", default=0.0),
        Field("theta_hat", 3, "MLP Theta_hat (Eq. 46)"),
        Field("d_mean", 3, "mean D_hat over the previous sample", default=0.0),
        Field("d_filt", 3, "low-passed D_hat (R14)", default=0.0),
        Field("zeta_hat", "n", "fault factors (Eq. 45)"),
        Field("theta_held", "n", "virtual input held by the trigger", default=0.0),
        Field("applied", "n", "applied (saturated) command", default=0.0),
        Field("rls_theta", "m", "PEFC-FA: effectiveness (n) and bias (3)"),
        Field("rls_P", "m * m", "PEFC-FA: RLS covariance"),
        Field("latch_count", "n", "PEFC-FA: samples below zeta_dead", default=0.0),
        Field("latched", "n", "PEFC-FA: 1 for a thruster dropped as dead", default=0.0),
        Field("applied_before", "n", "PEFC-FA: applied command one sample earlier", default=0.0),
        Field("latch_age", "n", "PEFC-FA: samples since the latch", default=0.0),
        Field("probe_left", "n", "PEFC-FA: samples left in a probing re-test (0: none)", default=0.0),
        Field("own_change_age", "n", "PEFC-FA: samples since the thruster's own command changed by "
              "excitation_min", default=0.0),
        Field("fb_active", 1, "PEFC-FA: 1 while the pseudo-inverse fallback runs", default=0.0),
        Field("fb_calm", 1, "PEFC-FA: fallback samples below half the thresholds", default=0.0),
        Field("fb_err_f", 2, "PEFC-FA: low-passed position and heading errors (fallback_sustained)",
              default=0.0),
        Field("reg_w", 3, "PEFC-FA: filtered velocity (regression filter)", default=0.0),
        Field("reg_f", 3, "PEFC-FA: filtered nominal hydrodynamics", default=0.0),
        Field("reg_u", "n", "PEFC-FA: filtered predicted thrust", default=0.0),
        Field("reg_d", "n", "PEFC-FA: predicted delivered thrust (thruster lag model)", default=0.0),
        Field("sat_run", 1, "PEFC-FA: infeasible allocations in a row", default=0.0),
        Field("fb_settled", 1, "PEFC-FA: 1 once both errors have been below half the fallback thresholds",
              default=0.0),
        Field("aofc_k_hat", 4, "PEFC-FA: the fallback AOFC's adaptive gains k_hat_j, N"),
        Field("lead_peak", "n", "PEFC-FA: the lead's peak-held identified effectiveness (lead_memory)", default=1.0),
        Field("lead_hold", "n", "PEFC-FA: samples a re-admitted thruster's peak stays as it was", default=0.0),
        Field("fb_cause", 1, "PEFC-FA: what started the last fallback: 1 the capability, 0 the errors",
              default=0.0),
        Field("fb_lack", 1, "PEFC-FA: samples in a row with fewer than three capable thrusters", default=0.0),
        Field("fb_escaped", 1, "PEFC-FA: 1 once the running fallback has passed an escape, or started in the "
              "start transient with one set (it then runs the pefc law); 2 once it has passed the escape "
              "back (AOFC's law again, for the rest of it)", default=0.0),
        Field("reg_since", 1, "PEFC-FA: samples since the last exciting command change", default=1e9),
    ),
    diagnostics=(
        Field("D_hat", 3, labels=("D_hat_u", "D_hat_v", "D_hat_r")), Field("H_hat"),
        Field("Theta_hat", 3), Field("phi"), Field("n_events"), Field("allocation_status"),
        Field("zeta_hat", "n"), Field("theta_virtual", "n"), Field("law", "n"),
        Field("event", "n"), Field("zeta_id", "n"), Field("latched", "n"),
    ),
)
