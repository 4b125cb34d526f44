"""Reference trajectories: trapezoid (Eqs. 58-60), line, circle, lawnmower, station."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from marine_ftc.reference import Circle, Lawnmower, Line, Station, Trapezoid

BREAKPOINTS = np.array([47.0, 53.0, 62.0, 68.0, 112.0, 118.0, 127.0, 133.0])


def eq58(t: float) -> float:
    """y_d of Eq. 58, transcribed literally from the paper."""
    if t <= 47:
        return 10.0
    if t <= 53:
        return math.sqrt(100 - (t - 47) ** 2)
    if t <= 62:
        return (65 - t) / 1.5
    if t <= 68:
        return 10 - math.sqrt(100 - (t - 68) ** 2)
    if t <= 112:
        return 0.0
    if t <= 118:
        return 10 - math.sqrt(100 - (t - 112) ** 2)
    if t <= 127:
        return (t - 115) / 1.5
    if t <= 133:
        return math.sqrt(100 - (t - 133) ** 2)
    return 10.0


def finite_difference_errors(ref, t, h1=1e-5, h2=1e-3):
    """Max |analytic - finite difference| of (first derivatives, second derivatives)."""
    t = np.asarray(t, float)
    R = ref.evaluate(t)
    p, m = ref.evaluate(t + h1), ref.evaluate(t - h1)
    d1 = (p[:, :3] - m[:, :3]) / (2 * h1)
    dd_from_d = (p[:, 3:6] - m[:, 3:6]) / (2 * h1)
    P, Mn = ref.evaluate(t + h2), ref.evaluate(t - h2)
    d2 = (P[:, :3] - 2 * R[:, :3] + Mn[:, :3]) / h2**2
    e1 = np.abs(d1 - R[:, 3:6]).max()
    e2 = max(np.abs(dd_from_d - R[:, 6:9]).max(), np.abs(d2 - R[:, 6:9]).max())
    return e1, e2


def away_from(t, points, margin):
    t = np.asarray(t, float)
    if len(points) == 0:
        return t
    return t[np.min(np.abs(t[:, None] - np.asarray(points)[None, :]), axis=1) > margin]


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# ----------------------------------------------------------------------------- trapezoid


def test_trapezoid_matches_eqs_58_to_60():
    t = np.concatenate([np.linspace(-5, 205, 4201), BREAKPOINTS])
    R = Trapezoid().evaluate(t)
    assert R.shape == (t.size, 9)
    np.testing.assert_allclose(R[:, 1], [eq58(s) for s in t], rtol=0, atol=1e-12)  # Eq. 58
    np.testing.assert_array_equal(R[:, 0], t)  # Eq. 59
    np.testing.assert_array_equal(R[:, 3], 1.0)
    np.testing.assert_array_equal(R[:, 6], 0.0)
    np.testing.assert_allclose(R[:, 2], np.arctan(R[:, 4] / R[:, 3]), atol=1e-15)  # Eq. 60


@pytest.mark.parametrize("bp", BREAKPOINTS)
def test_trapezoid_is_continuous_at_every_breakpoint(bp):
    eps = 1e-9
    left, at, right = Trapezoid().evaluate(np.array([bp - eps, bp, bp + eps]))
    assert abs(left[1] - right[1]) < 1e-6
    assert abs(at[1] - right[1]) < 1e-6
    assert at[1] == pytest.approx(eq58(bp), abs=1e-12)


def test_trapezoid_derivatives_match_finite_differences_away_from_breakpoints():
    t = away_from(np.linspace(0.0, 200.0, 40001), BREAKPOINTS, 2e-3)
    e1, e2 = finite_difference_errors(Trapezoid(), t)
    assert e1 < 1e-7 and e2 < 1e-5


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 200.0))
def test_trapezoid_derivatives_property(t):
    assume(np.min(np.abs(BREAKPOINTS - t)) > 2e-3)
    e1, e2 = finite_difference_errors(Trapezoid(), [t])
    assert e1 < 1e-7 and e2 < 1e-5


# ----------------------------------------------------------------------------- line


@settings(max_examples=30, deadline=None)
@given(
    x0=st.floats(-100, 100),
    y0=st.floats(-100, 100),
    heading=st.floats(-4, 4),
    speed=st.floats(0.05, 5),
)
def test_line(x0, y0, heading, speed):
    ref = Line(start=(x0, y0), heading=heading, speed=speed)
    t = np.linspace(0, 50, 501)
    R = ref.evaluate(t)
    assert tuple(R[0, :3]) == pytest.approx((x0, y0, heading))
    np.testing.assert_allclose(np.hypot(R[:, 3], R[:, 4]), speed, rtol=1e-12)
    np.testing.assert_allclose(
        np.hypot(R[:, 0] - x0, R[:, 1] - y0), speed * t, rtol=1e-9, atol=1e-9
    )
    np.testing.assert_allclose(wrap(np.arctan2(R[:, 4], R[:, 3]) - R[:, 2]), 0.0, atol=1e-9)
    e1, e2 = finite_difference_errors(ref, t[1:])
    assert e1 < 1e-6 and e2 < 1e-4


# ----------------------------------------------------------------------------- circle


@settings(max_examples=30, deadline=None)
@given(
    cx=st.floats(-50, 50),
    cy=st.floats(-50, 50),
    radius=st.floats(2, 50),
    speed=st.floats(0.1, 3),
    ccw=st.booleans(),
)
def test_circle(cx, cy, radius, speed, ccw):
    ref = Circle(center=(cx, cy), radius=radius, speed=speed, ccw=ccw)
    t = np.linspace(0, 2.5 * 2 * math.pi * radius / speed, 2001)
    R = ref.evaluate(t)
    np.testing.assert_allclose(np.hypot(R[:, 0] - cx, R[:, 1] - cy), radius, rtol=1e-12)
    np.testing.assert_allclose(np.hypot(R[:, 3], R[:, 4]), speed, rtol=1e-12)
    # heading is the (unwrapped) tangent direction, 0 at t = 0, turning at speed / radius
    np.testing.assert_allclose(wrap(np.arctan2(R[:, 4], R[:, 3]) - R[:, 2]), 0.0, atol=1e-9)
    assert R[0, 2] == 0.0
    np.testing.assert_allclose(R[:, 5], (1 if ccw else -1) * speed / radius, rtol=1e-12)
    assert np.all(np.abs(np.diff(R[:, 2])) < 2 * speed / radius * (t[1] - t[0]))  # continuous
    e1, e2 = finite_difference_errors(ref, t[1:])
    assert e1 < 1e-6 and e2 < 1e-4


# ----------------------------------------------------------------------------- lawnmower


def lawnmower_checks(ref: Lawnmower):
    seg = ref._build()
    V = ref.speed
    T_end = seg.total / V
    breaks = np.array([p[0] for p in seg.pieces[1:]]) / V
    t = np.linspace(0.0, T_end, 20001)
    R = ref.evaluate(t)
    P = np.asarray(ref.waypoints, float)
    # starts at the first waypoint, ends at the last
    np.testing.assert_allclose(R[0, :2], P[0], atol=1e-9)
    np.testing.assert_allclose(R[-1, :2], P[-1], atol=1e-7)
    # speed equals the configured speed all along the path (the final instant may read as stopped)
    np.testing.assert_allclose(np.hypot(R[:-1, 3], R[:-1, 4]), V, rtol=1e-12)
    # continuous position: no step longer than the distance travelled
    h = t[1] - t[0]
    assert np.hypot(np.diff(R[:, 0]), np.diff(R[:, 1])).max() <= V * h * (1 + 1e-6) + 1e-9
    # continuous, unwrapped heading equal to the direction of travel
    assert np.abs(np.diff(R[:, 2])).max() <= V / ref.turn_radius * h * (1 + 1e-6) + 1e-9
    np.testing.assert_allclose(wrap(np.arctan2(R[:-1, 4], R[:-1, 3]) - R[:-1, 2]), 0.0, atol=1e-9)
    # exactly continuous across every piece boundary (position and heading)
    if breaks.size:
        eps = 1e-9
        a, b = ref.evaluate(breaks - eps), ref.evaluate(breaks + eps)
        assert np.abs(a[:, :3] - b[:, :3]).max() < 10 * V * eps + 1e-9
    # each interior corner is rounded by a fillet of turn_radius:
    # closest approach R (1/cos(phi/2) - 1)
    for i in range(1, len(P) - 1):
        d1, d2 = P[i] - P[i - 1], P[i + 1] - P[i]
        phi = math.atan2(d1[0] * d2[1] - d1[1] * d2[0], float(d1 @ d2))
        gap = ref.turn_radius * (1 / math.cos(phi / 2) - 1)
        if abs(phi) < 1e-9:
            continue
        # the fillet of corner i: the arc piece that starts a tangent length before P[i] (the
        # whole path may pass closer to P[i] elsewhere, e.g. on a later leg)
        T = ref.turn_radius * math.tan(abs(phi) / 2)
        start = P[i] - d1 / np.linalg.norm(d1) * T
        arc = [pc for pc in seg.pieces if pc[5] != 0.0 and math.hypot(pc[2] - start[0], pc[3] - start[1]) < 1e-6]
        assert arc, f"no fillet at corner {i}"
        s0, length = arc[0][0], arc[0][1]
        ta = np.linspace(s0 / V, (s0 + length) / V, 2001)
        Ra = ref.evaluate(ta)
        closest = np.hypot(Ra[:, 0] - P[i][0], Ra[:, 1] - P[i][1]).min()
        assert closest == pytest.approx(gap, abs=V * (ta[1] - ta[0]) + 1e-6)
    # derivatives match finite differences away from the piece boundaries and the stop
    tt = away_from(np.linspace(0.01, T_end - 0.01, 4001), breaks, 2e-3)
    e1, e2 = finite_difference_errors(ref, tt)
    assert e1 < 1e-6 and e2 < 1e-4
    # after the last waypoint it stops there
    after = ref.evaluate(np.array([T_end + 1.0, T_end + 50.0]))
    np.testing.assert_allclose(after[:, :2], P[[-1, -1]], atol=1e-7)
    np.testing.assert_array_equal(after[:, 3:5], 0.0)


def test_default_lawnmower():
    lawnmower_checks(Lawnmower())


@settings(max_examples=25, deadline=None)
@given(
    start=st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    legs=st.lists(st.tuples(st.floats(15, 60), st.floats(-2.6, 2.6)), min_size=1, max_size=5),
    radius=st.floats(0.5, 6),
    speed=st.floats(0.2, 3),
)
def test_random_lawnmower(start, legs, radius, speed):
    pts = [start]
    heading = 0.0
    for length, turn in legs:
        heading += turn
        pts.append(
            (pts[-1][0] + length * math.cos(heading), pts[-1][1] + length * math.sin(heading))
        )
    try:
        ref = Lawnmower(waypoints=pts, turn_radius=radius, speed=speed)
    except ValueError:
        assume(False)
    lawnmower_checks(ref)


def test_lawnmower_refuses_a_turn_radius_too_large_for_a_leg():
    with pytest.raises(ValueError, match="turn_radius"):
        Lawnmower(waypoints=[(0, 0), (10, 0), (10, 2), (0, 2)], turn_radius=5.0)


# ----------------------------------------------------------------------------- station


@settings(max_examples=20, deadline=None)
@given(st.tuples(st.floats(-100, 100), st.floats(-100, 100), st.floats(-4, 4)))
def test_station(pose):
    R = Station(pose=pose).evaluate(np.linspace(0, 100, 101))
    np.testing.assert_array_equal(R[:, :3], np.broadcast_to(pose, (101, 3)))
    np.testing.assert_array_equal(R[:, 3:], 0.0)
