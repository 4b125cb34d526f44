"""Kinematic virtual laws, paper Eqs. 2-8, shared by every controller.

Pose errors (Eq. 2, ``e = pose - pose_d``; the heading error is wrapped to (-pi, pi]) and the
desired body velocities::

    u_d = (v sin psi + dx_d - k1 e1) / cos psi          (Eq. 5)
    v_d = (dy_d - u sin psi - k3 e2) / cos psi          (Eq. 6)
    r_d = dpsi_d - k5 e3                                (Eq. 7)

so that ``dV/dt = -k1 e1^2 - k3 e2^2 - k5 e3^2 + Y_e^T u_p`` (Eq. 8) with
``u_p = [e1 cos psi, e2 cos psi, e3]`` and ``Y_e = Y - Y_d`` (Eq. 2 convention).
``|cos psi|`` is floored at ``cos_guard`` (the paper's laws are singular at psi = +-pi/2).
The time derivative ``dY_d/dt`` is analytic; the unknown body accelerations it contains are
taken from a backward difference of the measured velocity supplied by the caller.

Optionally (``limits`` > 0, per axis) the position-error terms are saturated smoothly,
``k e -> k l tanh(e / l)``, so that a large error asks for at most ``k l`` of extra velocity;
``e l tanh(e / l) >= 0`` keeps Eq. 8's negative terms negative. Off (0) as printed.

``law = "rotation"`` replaces Eqs. 5-6 by ``[u_d, v_d] = R(psi)^T ([dx_d, dy_d] - K e)``: the
same Lyapunov function (Eq. 3) gives ``dV/dt = -e^T K e + Y_e^T u_p`` with ``u_p = R^T e``, and
nothing is singular; needed for references that turn through +-90 deg (circle, lawnmower).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import njit

from marine_ftc.controllers.layout import HP, KS, at, value, view
from marine_ftc.vehicle import wrap_angle


class Kin(IntEnum):
    """Offsets in the kinematic outputs ``out`` / ``kin`` (3 values each)."""

    e = 0  # pose error, Eq. 2
    y_d = 3  # desired body velocity Y_d, Eqs. 5-7
    dy_d = 6  # dY_d/dt
    u_p = 9  # cross term of Eq. 8
    y_e = 12  # Y - Y_d


KIN_SIZE = 15


@njit(cache=True)
def _sat(e: float, lim: float):
    """(lim tanh(e/lim), its derivative with respect to e); identity when lim <= 0."""
    if lim <= 0.0:
        return e, 1.0
    th = np.tanh(e / lim)
    return lim * th, 1.0 - th * th


@njit(cache=True)
def _fill(out, x, e1, e2, e3, u_d, v_d, r_d, du_d, dv_d, dr_d, up1, up2):
    """Write the layout of ``out``: e, Y_d, dY_d/dt, u_p (third entry e3), Y_e = Y - Y_d."""
    out[Kin.e] = e1
    out[Kin.e + 1] = e2
    out[Kin.e + 2] = e3
    out[Kin.y_d] = u_d
    out[Kin.y_d + 1] = v_d
    out[Kin.y_d + 2] = r_d
    out[Kin.dy_d] = du_d
    out[Kin.dy_d + 1] = dv_d
    out[Kin.dy_d + 2] = dr_d
    out[Kin.u_p] = up1
    out[Kin.u_p + 1] = up2
    out[Kin.u_p + 2] = e3
    out[Kin.y_e] = x[3] - u_d
    out[Kin.y_e + 1] = x[4] - v_d
    out[Kin.y_e + 2] = x[5] - r_d


@njit(cache=True)
def _rotation_law(x, ref, gain_e1, gain_e2, gain_e3, s1, g1, s2, g2, s3, g3, e1, e2, e3, out):
    """Y_d = R(psi)^T (dp_d/dt - K e): non-singular for every heading; u_p = R^T e."""
    psi, u, v, r = x[2], x[3], x[4], x[5]
    c = np.cos(psi)
    s = np.sin(psi)
    w1 = ref[3] - gain_e1 * s1
    w2 = ref[4] - gain_e2 * s2
    de1 = u * c - v * s - ref[3]
    de2 = u * s + v * c - ref[4]
    dw1 = ref[6] - gain_e1 * g1 * de1
    dw2 = ref[7] - gain_e2 * g2 * de2
    _fill(out, x, e1, e2, e3, c * w1 + s * w2, -s * w1 + c * w2, ref[5] - gain_e3 * s3,
          r * (-s * w1 + c * w2) + c * dw1 + s * dw2, r * (-c * w1 - s * w2) - s * dw1 + c * dw2,
          ref[8] - gain_e3 * g3 * (r - ref[5]), c * e1 + s * e2, -s * e1 + c * e2)


@njit(cache=True)
def kinematic_law(
    x: np.ndarray, ref: np.ndarray, gain_e1: float, gain_e2: float, gain_e3: float,
    cos_guard: float, acc: np.ndarray, out: np.ndarray, limits: np.ndarray,
) -> None:
    """Fill ``out`` (layout above) from state ``x``, reference row ``ref`` and accelerations.

    ``limits`` (4,): saturation of the e1, e2, e3 terms (0: off, as printed), then the law:
    0 = Eqs. 5-6 as printed (singular at psi = +-pi/2), 1 = rotation form (see module doc).
    """
    psi, u, v, r = x[2], x[3], x[4], x[5]
    e1 = x[0] - ref[0]
    e2 = x[1] - ref[1]
    e3 = wrap_angle(psi - ref[2])
    c_true = np.cos(psi)
    s = np.sin(psi)
    c = c_true
    guarded = False
    if abs(c) < cos_guard:
        c = cos_guard if c >= 0.0 else -cos_guard
        guarded = True
    s1, g1 = _sat(e1, limits[0])
    s2, g2 = _sat(e2, limits[1])
    s3, g3 = _sat(e3, limits[2])
    if limits[3] > 0.0:
        _rotation_law(x, ref, gain_e1, gain_e2, gain_e3, s1, g1, s2, g2, s3, g3, e1, e2, e3, out)
        return
    # Eq. 5-7
    n1 = v * s + ref[3] - gain_e1 * s1
    n2 = ref[4] - u * s - gain_e2 * s2
    u_d = n1 / c
    v_d = n2 / c
    r_d = ref[5] - gain_e3 * s3
    # derivatives (chain rule); de = d(pose)/dt - d(pose_d)/dt
    de1 = u * c_true - v * s - ref[3]
    de2 = u * s + v * c_true - ref[4]
    de3 = r - ref[5]
    dn1 = acc[1] * s + v * c_true * r + ref[6] - gain_e1 * g1 * de1
    dn2 = ref[7] - acc[0] * s - u * c_true * r - gain_e2 * g2 * de2
    dinv = 0.0 if guarded else s * r / (c * c)  # d(1/cos psi)/dt
    _fill(out, x, e1, e2, e3, u_d, v_d, r_d, dn1 / c + n1 * dinv, dn2 / c + n2 * dinv,
          ref[8] - gain_e3 * g3 * de3, e1 * c_true, e2 * c_true)


@njit(cache=True)
def kinematic_step(p: np.ndarray, s: np.ndarray, x: np.ndarray, ref: np.ndarray,
                   acc: np.ndarray, kin: np.ndarray) -> None:
    """The shared first block of every compiled controller, on the common header ``p``.

    Owns the state fields of :data:`.layout.KINEMATIC_STATE` (``prev_velocity``,
    ``has_prev``): ``acc`` gets the backward difference of the measured velocity (0 at the
    first sample), the state the current velocity, ``kin`` (:class:`Kin`) Eqs. 2, 5-7.
    """
    ts = value(p, HP.sample_time)
    i_prev = at(s, KS.prev_velocity)
    i_has_prev = at(s, KS.has_prev)
    for a in range(3):
        acc[a] = (x[3 + a] - s[i_prev + a]) / ts if s[i_has_prev] > 0.0 else 0.0
        s[i_prev + a] = x[3 + a]
    s[i_has_prev] = 1.0
    i_gains = at(p, HP.kinematic_gains)
    kinematic_law(x, ref, p[i_gains], p[i_gains + 1], p[i_gains + 2], value(p, HP.cos_guard), acc,
                  kin, view(p, HP.kinematic_options))


@njit(cache=True)
def kinematic_law_again(p: np.ndarray, x: np.ndarray, ref: np.ndarray, acc: np.ndarray,
                        kin: np.ndarray, options: np.ndarray) -> None:
    """``kin`` (Eqs. 2, 5-7) again, for a reference ``ref`` and law ``options``, with the header's
    gains and error limits and the accelerations :func:`kinematic_step` computed; the kinematic
    state is not touched (PEFC-FA's ``fallback_rotation`` and ``fallback_aofc_without_preview``)."""
    i_gains = at(p, HP.kinematic_gains)
    kinematic_law(x, ref, p[i_gains], p[i_gains + 1], p[i_gains + 2], value(p, HP.cos_guard), acc,
                  kin, options)


@njit(cache=True)
def kinematic_rotation(p: np.ndarray, x: np.ndarray, ref: np.ndarray, acc: np.ndarray,
                       kin: np.ndarray) -> None:
    """``kin`` again from the rotation form of the law (non-singular at psi = +-pi/2), with the
    header's gains and error limits and the accelerations :func:`kinematic_step` computed;
    the kinematic state is not touched (PEFC-FA's ``fallback_rotation``)."""
    options = view(p, HP.kinematic_options).copy()
    options[3] = 1.0
    kinematic_law_again(p, x, ref, acc, kin, options)
