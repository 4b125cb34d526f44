"""The 3-DOF plant (Eq. 1 / 14), the configuration matrix (Eq. 12) and the RK4 integrator."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import PLANT, A, B, ConstantController, kernel_integrate, kinetic_energy, make_scenario

from marine_ftc.simulate import simulate
from marine_ftc.thrusters import PAPER_G, generalized_force, pseudo_inverse, saturate
from marine_ftc.vehicle import plant_derivative

M11, M22, M33, X_U, X_UU, Y_V, Y_VV, N_R, N_RR = PLANT
GP = pseudo_inverse(PAPER_G)


def drag_balance_speed(force: float, lin: float, quad: float) -> float:
    """s with lin*s + quad*|s|*s + force = 0 (lin, quad <= 0): thrust equals drag."""
    a, b = -quad, -lin
    mag = (-b + math.sqrt(b * b + 4.0 * a * abs(force))) / (2.0 * a) if a > 0 else abs(force) / b
    return math.copysign(mag, force)


# ----------------------------------------------------------------------------- Eq. 12


def test_configuration_matrix_is_eq12():
    s2 = math.sqrt(2.0)
    expected = np.array(
        [
            [0.5 * s2, 0.5 * s2, -0.5 * s2, -0.5 * s2],
            [0.5 * s2, -0.5 * s2, 0.5 * s2, -0.5 * s2],
            [0.4 * s2, -0.4 * s2, -0.4 * s2, 0.4 * s2],
        ]
    )
    np.testing.assert_allclose(PAPER_G, expected, rtol=0, atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-2000, 2000), min_size=4, max_size=4))
def test_generalized_force_is_G_times_U(U):
    U = np.asarray(U)
    out = np.empty(3)
    generalized_force(PAPER_G, U, out)
    np.testing.assert_allclose(out, PAPER_G @ U, rtol=1e-12, atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-5000, 5000), min_size=4, max_size=4))
def test_saturation_clips_to_theta_max(cmd):
    cmd = np.asarray(cmd)
    out = np.empty(4)
    lim = np.array([1000.0, 500.0, 1.0, 3000.0])
    saturate(cmd, lim, out)
    np.testing.assert_array_equal(out, np.clip(cmd, -lim, lim))


# ----------------------------------------------------------------------------- Eq. 1


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.floats(-50, 50), min_size=6, max_size=6),
    st.lists(st.floats(-3000, 3000), min_size=3, max_size=3),
    st.lists(st.floats(-300, 300), min_size=3, max_size=3),
)
def test_plant_derivative_is_eq1(x, tau, d):
    """dx/dt equals Eq. 1 written out from the paper (m - X_udot = m11, ...)."""
    x, tau, d = np.asarray(x), np.asarray(tau), np.asarray(d)
    out, f = np.empty(6), np.empty(3)
    plant_derivative(x, tau, d, PLANT, f, out)
    psi, u, v, r = x[2], x[3], x[4], x[5]
    X_udot, Y_vdot = -M11, -M22  # with m = 0: m11 = m - X_udot, m22 = m - Y_vdot
    F_u = -(0 - Y_vdot) * v * r - (X_U + X_UU * abs(u)) * u
    F_v = (0 - X_udot) * u * r - (Y_V + Y_VV * abs(v)) * v
    F_r = (X_udot - Y_vdot) * u * v - (N_R + N_RR * abs(r)) * r
    expected = [
        u * math.cos(psi) - v * math.sin(psi),
        u * math.sin(psi) + v * math.cos(psi),
        r,
        (tau[0] + d[0] - F_u) / M11,
        (tau[1] + d[1] - F_v) / M22,
        (tau[2] + d[2] - F_r) / M33,
    ]
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-9)


def test_constant_thrust_settles_where_thrust_equals_drag():
    """simulate + a constant-command Python controller: surge speed -> drag-balance speed."""
    c = 500.0
    cmd = c * np.array([1.0, 1.0, -1.0, -1.0])  # pure surge: tau = [4 a c, 0, 0]
    force = 4 * A * c
    sc = make_scenario(duration=60.0, dt=0.01, sample_time=0.05)
    res = simulate(sc, ConstantController(cmd))
    assert not res.diverged
    ds = res.dataset
    u_star = drag_balance_speed(force, X_U, X_UU)
    assert u_star == pytest.approx(3.16, abs=0.01)  # sanity of the hand computation
    np.testing.assert_allclose(
        ds["thrust_applied"].values, np.broadcast_to(cmd, (ds.sizes["time"], 4))
    )
    assert res.final_state[3] == pytest.approx(u_star, rel=1e-6)
    # the speed rises monotonically towards u*, never overshooting (first-order nonlinear system)
    u = ds["u"].values
    assert np.all(np.diff(u) >= 0) and u.max() <= u_star
    # pure surge: sway, yaw and heading stay exactly zero
    for name in ("v", "r", "psi"):
        assert np.all(ds[name].values == 0.0), name
    assert np.all(ds["y"].values == ds["y"].values[0])
    # drag at the final speed balances the thrust
    drag = -(X_U + X_UU * abs(res.final_state[3])) * res.final_state[3]
    assert drag == pytest.approx(force, rel=1e-5)


@settings(max_examples=30, deadline=None)
@given(axis=st.sampled_from([0, 1, 2]), force=st.floats(50, 2000) | st.floats(-2000, -50))
def test_single_axis_force_settles_at_drag_balance(axis, force):
    """Kernel property: a constant force on one axis (others at rest) settles at drag balance."""
    # sign patterns whose G U is exactly zero off-axis (the pseudo-inverse leaves ~1e-15 N m,
    # which the open-loop sway-yaw instability of straight-line motion would amplify)
    pattern = np.array([[1, 1, -1, -1], [1, -1, 1, -1], [1, -1, -1, 1]][axis], dtype=float)
    gain = 4 * (B if axis == 2 else A)
    cmd = pattern * (force / gain)
    tau = np.empty(3)
    generalized_force(PAPER_G, cmd, tau)
    assert tau[axis] == pytest.approx(force) and np.all(tau[np.arange(3) != axis] == 0.0)
    x = kernel_integrate(np.zeros(6), cmd, n_steps=8000, dt=0.05)
    lin, quad = [(X_U, X_UU), (Y_V, Y_VV), (N_R, N_RR)][axis]
    expected = drag_balance_speed(force, lin, quad)
    assert x[3 + axis] == pytest.approx(expected, rel=1e-6)
    others = [a for a in range(3) if a != axis]
    assert np.all(x[[3 + a for a in others]] == 0.0)


# ----------------------------------------------------------------------------- energy


@settings(max_examples=40, deadline=None)
@given(st.floats(-3, 3), st.floats(-1.5, 1.5), st.floats(-1, 1), st.floats(-math.pi, math.pi))
def test_free_decay_loses_kinetic_energy_monotonically(u, v, r, psi):
    x = np.array([0.0, 0.0, psi, u, v, r])
    e0 = kinetic_energy(x)
    energies = [e0]
    for _ in range(200):  # 20 s in 0.1 s chunks of 0.01 s RK4 steps
        x = kernel_integrate(x, np.zeros(4), n_steps=10, dt=0.01)
        energies.append(kinetic_energy(x))
    E = np.array(energies)
    assert np.all(np.diff(E) <= 1e-12 * max(e0, 1e-300))
    if e0 > 1e-6:
        assert E[-1] < 0.5 * e0  # and it really decays


def test_free_decay_through_simulate():
    sc = make_scenario(duration=5.0, dt=0.005, sample_time=0.05, x0=(0, 0, 0.4, 2.0, -0.8, 0.5))
    ds = simulate(sc, ConstantController(np.zeros(4))).dataset
    E = 0.5 * (M11 * ds["u"] ** 2 + M22 * ds["v"] ** 2 + M33 * ds["r"] ** 2).values
    assert np.all(np.diff(E) < 0)
    assert E[-1] < 0.5 * E[0]


def test_coriolis_terms_do_no_work():
    """Without damping the kinetic energy is conserved (to RK4 accuracy): Eq. 1's Coriolis
    terms are skew-symmetric.  A sign error in any of them breaks this."""
    plant = PLANT.copy()
    plant[3:] = 0.0
    x = np.array([0.0, 0.0, 0.0, 1.5, -0.7, 0.4])
    e0 = kinetic_energy(x, plant)
    x = kernel_integrate(x, np.zeros(4), n_steps=1000, dt=0.01, plant=plant)
    assert kinetic_energy(x, plant) == pytest.approx(e0, rel=1e-8)
    assert abs(x[5] - 0.4) > 1e-3  # energy was exchanged between axes, not just frozen


# ----------------------------------------------------------------------------- RK4

_DIST = np.array([[0.0, 300.0, 2.0, 0.0], [0.0, 300.0, 2.0, math.pi / 2], [0.0, 300.0, 1.0, 0.0]])


@pytest.mark.parametrize(
    "disturbance", [False, True], ids=["no-disturbance", "sinusoidal-disturbance"]
)
@pytest.mark.parametrize("smooth", [False, True], ids=["full-plant", "linear-damping"])
def test_rk4_global_error_is_fourth_order(disturbance, smooth):
    """Halving dt divides the global error by ~16 (reference: a 128x finer step).

    The horizon keeps u, v, r away from zero (|u|u terms are not smooth there).  With the
    sinusoidal disturbance this also checks that it is evaluated at the RK4 stage times.
    """
    plant = PLANT.copy()
    if smooth:
        plant[[4, 6, 8]] = 0.0
    x0 = [0.0, 0.0, 0.3, 1.0, 0.4, 0.2]
    cmd = GP @ np.array([1500.0, 800.0, 300.0])
    T = 1.5
    d = _DIST if disturbance else None
    ref = kernel_integrate(x0, cmd, round(T / (0.3 / 256)), 0.3 / 256, plant=plant, d_coef=d)
    hs = [0.3, 0.15, 0.075, 0.0375]
    errs = [
        np.max(np.abs(kernel_integrate(x0, cmd, round(T / h), h, plant=plant, d_coef=d) - ref))
        for h in hs
    ]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.7) & (orders < 4.4)), (errs, orders)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-3, 3), st.floats(-2, 2)), min_size=1, max_size=20))
def test_vectorised_hydrodynamics_equal_the_kernel(velocities):
    """The lower bound's vectorised f(Y) is the plant kernel's f(Y), bit for bit."""
    from marine_ftc.vehicle import hydrodynamic_forces, hydrodynamic_forces_vec

    Y = np.asarray(velocities, dtype=float)
    vec = hydrodynamic_forces_vec(Y[:, 0], Y[:, 1], Y[:, 2], PLANT)
    out = np.empty(3)
    for row, (u, v, r) in zip(vec, Y, strict=True):
        hydrodynamic_forces(u, v, r, PLANT, out)
        np.testing.assert_array_equal(row, out)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=50))
def test_heading_wrap_has_one_formula(angles):
    """The dataset's vectorised wrap is the kernel's, bit for bit, and lands in [-pi, pi)."""
    from marine_ftc.vehicle import wrap_angle, wrap_angle_array

    a = np.asarray(angles)
    vec = wrap_angle_array(a)
    np.testing.assert_array_equal(vec, [wrap_angle(x) for x in a])
    assert np.all(vec >= -math.pi) and np.all(vec < math.pi + 1e-12)
    inside = np.abs(a) < math.pi
    np.testing.assert_array_equal(vec[inside], a[inside])  # an angle already there is unchanged
    np.testing.assert_allclose(np.cos(vec), np.cos(a), atol=1e-9)
