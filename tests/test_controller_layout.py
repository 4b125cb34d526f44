"""Named layouts of the compiled controllers (marine_ftc.controllers.layout): packed sizes,
round trips, diagnostics written exactly, dispatch status."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from marine_ftc.config.controllers import AOFCConfig, BaselineConfig, PEFCConfig, pefc_fa_defaults
from marine_ftc.controllers.aofc import AOFC_DIAG, AOFC_PARAMS, AOFC_STATE, AOFCController
from marine_ftc.controllers.base import CompiledController
from marine_ftc.controllers.baseline import BASELINE_DIAG, BASELINE_PARAMS, BASELINE_STATE, BaselineController
from marine_ftc.controllers.dispatch import KINDS, controller_step
from marine_ftc.controllers.layout import (
    HEADER,
    KINEMATIC_STATE,
    STATUS_BAD_LAYOUT,
    STATUS_OK,
    STATUS_UNKNOWN_KIND,
    Field,
    Layout,
)
from marine_ftc.controllers.pefc import build_pefc, build_pefc_fa, build_pfc
from marine_ftc.controllers.pefc.controller import pefc_dims
from marine_ftc.controllers.pefc.layout import PEFC_DIAG, PEFC_PARAMS, PEFC_STATE
from marine_ftc.controllers.registry import build_controller
from marine_ftc.scenario import builtin_scenario, control_context

G_BY_N = {
    3: np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.0], [0.3, -0.4, 1.0]]),
    4: None,  # the paper's
    6: np.array([[1.0, 1.0, 0.0, 0.0, 0.7, 0.7], [0.0, 0.0, 1.0, 1.0, 0.7, -0.7],
                 [0.5, -0.5, 0.6, -0.6, 0.2, -0.2]]),
}


def context(n: int):
    ctx = control_context(builtin_scenario("paper"))
    if G_BY_N[n] is None:
        return ctx
    return dataclasses.replace(ctx, G=G_BY_N[n], theta_max=np.linspace(400.0, 600.0, n))


def _per_thruster(cfg: PEFCConfig, n: int) -> PEFCConfig:
    return cfg.model_copy(update={"fault_rate": list(np.linspace(10.0, 150.0, n))})


def controllers(n: int):
    ctx = context(n)
    pefc_cfg = _per_thruster(PEFCConfig(), n)
    fa_cfg = _per_thruster(pefc_fa_defaults(), n)
    yield "baseline", BaselineController(BaselineConfig(), ctx), (BASELINE_PARAMS, BASELINE_STATE,
                                                                    BASELINE_DIAG), {"n": n}
    yield "aofc", AOFCController(AOFCConfig(), ctx), (AOFC_PARAMS, AOFC_STATE, AOFC_DIAG), {"n": n}
    pefc_layouts = (PEFC_PARAMS, PEFC_STATE, PEFC_DIAG)
    for name, ctrl, cfg in (("pefc", build_pefc(pefc_cfg, ctx), pefc_cfg),
                            ("pefc:printed", build_pefc(pefc_cfg, ctx, "printed"), pefc_cfg),
                            ("pfc", build_pfc(pefc_cfg, ctx), pefc_cfg),
                            ("pefc-fa", build_pefc_fa(fa_cfg, ctx), fa_cfg)):
        yield name, ctrl, pefc_layouts, pefc_dims(cfg, ctx)


CASES = [(n, name) for n in (3, 4, 6) for name in ("baseline", "aofc", "pefc", "pefc:printed", "pfc",
                                                     "pefc-fa")]


def get(n: int, name: str):
    for found, ctrl, layouts, dims in controllers(n):
        if found == name:
            return ctrl, layouts, {"nd": len(layouts[2]), **dims}
    raise KeyError(name)


@pytest.mark.parametrize(("n", "name"), CASES)
def test_packed_sizes_are_the_declared_ones(n, name):
    ctrl, (pl, sl, dl), dims = get(n, name)
    assert ctrl.params.size == pl.size(dims)
    assert ctrl.state.size == sl.size(dims)
    assert len(ctrl.diagnostic_names) == dl.size(dims)
    pl.check(ctrl.params, dims)
    sl.check(ctrl.state, dims)
    # the shared header and the kinematic state come first, with the same indices
    assert [f.name for f in pl.fields[:len(HEADER)]] == [f.name for f in HEADER]
    assert [f.name for f in sl.fields[:len(KINEMATIC_STATE)]] == [f.name for f in KINEMATIC_STATE]
    head = pl.unpack(ctrl.params, dims)
    assert head["n"][0] == n and head["theta_max"].size == n and head["g"].size == 3 * n
    np.testing.assert_array_equal(head["diag_offsets"], dl.offsets(dims))


@pytest.mark.parametrize(("n", "name"), CASES)
def test_every_field_round_trips(n, name):
    _, layouts, dims = get(n, name)
    rng = np.random.default_rng(n)
    for layout in layouts:
        sizes = layout.sizes(dims)
        values = {f: rng.normal(size=k) for f, k in sizes.items()}
        if layout.table:
            packed = layout.pack(dims, values)
            back = layout.unpack(packed, dims)
        else:
            packed = np.concatenate([values[f] for f in sizes])
            back = layout.unpack(packed, dims)
        assert list(back) == list(sizes)
        for f in sizes:
            np.testing.assert_array_equal(back[f], values[f], err_msg=f"{layout.name}.{f}")


@pytest.mark.parametrize(("n", "name"), CASES)
def test_a_step_writes_exactly_the_named_diagnostics(n, name):
    ctrl, _, _ = get(n, name)
    nd = len(ctrl.diagnostic_names)
    diag = np.full(nd + 7, np.nan)
    cmd = np.full(n, np.nan)
    x = np.array([0.5, -0.3, 0.2, 0.4, 0.1, 0.02])
    ref = np.array([1.0, 0.0, 0.0, 0.5, 0.1, 0.0, 0.0, 0.0, 0.0])
    s = ctrl.initial_state()
    for k in range(3):
        diag[:nd] = np.nan
        status = controller_step(ctrl.kind, ctrl.params, s, 0.1 * k, x, ref, cmd, diag)
        assert status == STATUS_OK
        assert np.all(np.isfinite(diag[:nd])), [m for m, v in zip(ctrl.diagnostic_names, diag, strict=False)
                                                if not np.isfinite(v)]
        assert np.all(np.isnan(diag[nd:])), "a kernel wrote past its diagnostics"
        assert np.all(np.isfinite(cmd))


def test_diagnostic_names_are_unchanged():
    n = 4
    per = ("zeta_hat", "theta_virtual", "law", "event", "zeta_id", "latched")
    assert PEFC_DIAG.names({"n": n}) == (
        "D_hat_u", "D_hat_v", "D_hat_r", "H_hat", "Theta_hat_1", "Theta_hat_2", "Theta_hat_3",
        "phi", "n_events", "allocation_status", *(f"{m}_{i + 1}" for m in per for i in range(n)))
    assert AOFC_DIAG.names({}) == ("k_hat_0", "k_hat_1", "k_hat_2", "k_hat_3", "kappa_hat",
                                   "s_norm", "tau_u", "tau_v", "tau_r")
    assert BASELINE_DIAG.names({}) == ("tau_u", "tau_v", "tau_r", "u_d", "v_d", "r_d")


def test_packer_asserts_every_size():
    layout = Layout("Demo", (Field("a", 3), Field("b", "n"), Field("c", 1, default=0.0)))
    ok = layout.pack({"n": 2}, {"a": [1, 2, 3], "b": [4, 5]})
    assert layout.unpack(ok)["c"][0] == 0.0
    with pytest.raises(AssertionError, match=r"Demo\.b: 3 values, the layout declares 'n' = 2"):
        layout.pack({"n": 2}, {"a": [1, 2, 3], "b": [4, 5, 6]})
    with pytest.raises(AssertionError, match="no value for field 'a'"):
        layout.pack({"n": 2}, {"b": [4, 5]})
    with pytest.raises(AssertionError, match="unknown fields"):
        layout.pack({"n": 2}, {"a": [1, 2, 3], "b": [4, 5], "z": 1.0})
    with pytest.raises(ValueError, match="not packed for layout Other"):
        Layout("Other", layout.fields).check(ok)
    with pytest.raises(ValueError, match="duplicate"):
        Layout("Dup", (Field("a"), Field("a")))


def test_unknown_kind_returns_1_and_a_nan_command():
    ctrl, _, _ = get(4, "baseline")
    unknown = max(KINDS) + 1
    cmd = np.zeros(4)
    diag = np.zeros(len(ctrl.diagnostic_names))
    status = controller_step(unknown, ctrl.params, ctrl.initial_state(), 0.0, np.zeros(6), np.zeros(9),
                             cmd, diag)
    assert status == STATUS_UNKNOWN_KIND
    assert np.all(np.isnan(cmd))


@pytest.mark.parametrize("name", ["baseline", "aofc", "pefc"])
def test_arrays_of_another_layout_are_refused(name):
    ctrl, _, _ = get(4, name)
    other, _, _ = get(4, "aofc" if name != "aofc" else "baseline")
    cmd = np.zeros(4)
    diag = np.zeros(64)
    status = controller_step(ctrl.kind, other.params, other.initial_state(), 0.0, np.zeros(6),
                             np.zeros(9), cmd, diag)
    assert status == STATUS_BAD_LAYOUT
    assert np.all(np.isnan(cmd))


def test_a_compiled_controller_of_unknown_kind_is_refused():
    """Without a kernel it cannot be built; with a kernel but a KIND dispatch does not know,
    the compiled loop refuses it by name before any tick (never zero thrust)."""
    from marine_ftc.controllers.baseline import baseline_step
    from marine_ftc.simulate import simulate

    class Kernelless(CompiledController):
        kind = 5

    with pytest.raises(ValueError, match="Kernelless: a compiled controller names its KIND and its step kernel"):
        Kernelless("stray", np.zeros(1), np.zeros(1), 4, ())

    class Stray(CompiledController):
        kind = 99
        kernel = staticmethod(baseline_step)

    sc = builtin_scenario("calm")
    good = build_controller("baseline", sc.controller, control_context(sc))
    stray = Stray("stray", good.params, good.initial_state(), 4, good.diagnostic_names)
    with pytest.raises(ValueError, match="Stray: kind 99 has no kernel"):
        simulate(sc, stray)
