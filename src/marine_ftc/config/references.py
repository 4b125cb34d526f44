"""Reference trajectories: pose and its first two time derivatives.

Every reference evaluates, for an array of times, an array ``(n, 9)``::

    [x_d, y_d, psi_d, dx_d, dy_d, dpsi_d, ddx_d, ddy_d, ddpsi_d]

- ``trapezoid``: the paper's search trajectory, Eqs. 58-60, with analytic derivatives and
  ``psi_d = atan2(dy_d/dt, dx_d/dt)``;
- ``line``: straight line at constant speed;
- ``circle``: constant-speed circle;
- ``lawnmower``: straight legs through waypoints joined by circular arcs (smooth turns);
- ``station``: station keeping at a fixed pose.

A reference is a closed-form, parameterised description: its record and its geometry live
together (validating a lawnmower needs the geometry: a turn radius must fit its legs), in
NumPy only, so the config layer can evaluate and check it without the numba kernels.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from marine_ftc.config.base import FROZEN as _cfg

#: the least reference-preview window, in sample times (``marine_ftc.preview``): below it the
#: discrete derivative weights of the window lose accuracy
PREVIEW_MIN_SAMPLES = 10

REF_NAMES = ("x_d", "y_d", "psi_d", "dx_d", "dy_d", "dpsi_d", "ddx_d", "ddy_d", "ddpsi_d")


def _heading_block(dx, dy, ddx, ddy, dddx, dddy):
    """psi = atan2(dy, dx) and its first two derivatives from path derivatives."""
    psi = np.arctan2(dy, dx)
    n2 = dx * dx + dy * dy
    num = dx * ddy - dy * ddx
    dpsi = num / n2
    dnum = dx * dddy - dy * dddx
    dn2 = 2.0 * (dx * ddx + dy * ddy)
    ddpsi = (dnum * n2 - num * dn2) / (n2 * n2)
    return psi, dpsi, ddpsi


# Eq. 58 as (kind, t0, t1, data) pieces of y_d(t) on (t0, t1]: "const" (value), "arc"
# (sqrt(100 - (t-c)^2)), "arc_c" (10 - sqrt(100 - (t-c)^2)), "line" ((crossing, slope sign)).
_TRAPEZOID = (
    ("const", -math.inf, 47.0, 10.0),
    ("arc", 47.0, 53.0, 47.0),  # sqrt(100 - (t-47)^2)
    ("line", 53.0, 62.0, (65.0, -1.0)),  # (65 - t)/1.5
    ("arc_c", 62.0, 68.0, 68.0),  # 10 - sqrt(100 - (t-68)^2)
    ("const", 68.0, 112.0, 0.0),
    ("arc_c", 112.0, 118.0, 112.0),
    ("line", 118.0, 127.0, (115.0, 1.0)),  # (t - 115)/1.5
    ("arc", 127.0, 133.0, 133.0),
    ("const", 133.0, math.inf, 10.0),
)


def trapezoid_y(t: np.ndarray):
    """y_d of Eq. 58 and its first three derivatives (arrays like ``t``)."""
    t = np.asarray(t, dtype=float)
    y = np.zeros_like(t)
    dy = np.zeros_like(t)
    ddy = np.zeros_like(t)
    dddy = np.zeros_like(t)
    R2 = 100.0
    for kind, t0, t1, c in _TRAPEZOID:
        m = (t > t0) & (t <= t1) if math.isfinite(t0) else (t <= t1)
        if not m.any():
            continue
        tm = t[m]
        if kind == "const":
            y[m] = c
        elif kind == "line":
            crossing, sgn = c  # y = sgn (t - crossing) / 1.5
            y[m] = sgn * (tm - crossing) / 1.5
            dy[m] = sgn / 1.5
        else:
            s = tm - c
            q = np.sqrt(np.maximum(R2 - s * s, 1e-12))
            sign = 1.0 if kind == "arc" else -1.0
            base = 0.0 if kind == "arc" else 10.0
            y[m] = base + sign * q
            dy[m] = sign * (-s / q)
            ddy[m] = sign * (-R2 / q**3)
            dddy[m] = sign * (-3.0 * R2 * s / q**5)
    return y, dy, ddy, dddy


class Trapezoid(BaseModel):
    """The paper's trapezoidal search trajectory (Eqs. 58-60): x_d = t, y_d piecewise."""

    model_config = _cfg
    kind: Literal["trapezoid"] = "trapezoid"

    def evaluate(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        y, dy, ddy, dddy = trapezoid_y(t)
        one = np.ones_like(t)
        zero = np.zeros_like(t)
        psi, dpsi, ddpsi = _heading_block(one, dy, zero, ddy, zero, dddy)
        return np.stack([t, y, psi, one, dy, dpsi, zero, ddy, ddpsi], axis=-1)


class Line(BaseModel):
    """Straight line from ``start`` along ``heading`` (rad) at ``speed`` (m/s)."""

    model_config = _cfg
    kind: Literal["line"] = "line"
    start: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    speed: float = Field(default=1.0, gt=0.0)

    def evaluate(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        c, s = math.cos(self.heading), math.sin(self.heading)
        z = np.zeros_like(t)
        v = self.speed
        return np.stack([self.start[0] + v * c * t, self.start[1] + v * s * t, z + self.heading,
                         z + v * c, z + v * s, z, z, z, z], axis=-1)


class Station(BaseModel):
    """Station keeping at a fixed pose."""

    model_config = _cfg
    kind: Literal["station"] = "station"
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def evaluate(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        out = np.zeros((*t.shape, 9))
        out[..., :3] = self.pose
        return out


class _Segments:
    """A constant-speed path of line and arc segments, parametrised by arc length."""

    def __init__(self, pieces, speed):
        # pieces: (s0, length, x0, y0, chi0, kappa)
        self.pieces = pieces
        self.speed = speed
        self.total = sum(p[1] for p in pieces)

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        V = self.speed
        s = np.clip(V * t, 0.0, self.total)
        moving = (V * t >= 0.0) & (V * t <= self.total)
        out = np.zeros((*t.shape, 9))
        for s0, length, x0, y0, chi0, kappa in self.pieces:
            m = (s >= s0) & (s <= s0 + length)
            if not m.any():
                continue
            ds = s[m] - s0
            if kappa == 0.0:
                x = x0 + ds * math.cos(chi0)
                y = y0 + ds * math.sin(chi0)
                chi = np.full_like(ds, chi0)
            else:
                chi = chi0 + kappa * ds
                x = x0 + (np.sin(chi) - math.sin(chi0)) / kappa
                y = y0 - (np.cos(chi) - math.cos(chi0)) / kappa
            k = np.where(moving[m], kappa, 0.0)
            vv = np.where(moving[m], V, 0.0)
            out[m, 0], out[m, 1], out[m, 2] = x, y, chi
            out[m, 3], out[m, 4], out[m, 5] = vv * np.cos(chi), vv * np.sin(chi), vv * k
            out[m, 6] = -vv * vv * k * np.sin(chi)
            out[m, 7] = vv * vv * k * np.cos(chi)
        return out


class Circle(BaseModel):
    """Circle of ``radius`` about ``center`` at ``speed``, counter-clockwise if ``ccw``."""

    model_config = _cfg
    kind: Literal["circle"] = "circle"
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = Field(default=20.0, gt=0.0)
    speed: float = Field(default=1.0, gt=0.0)
    ccw: bool = True

    def evaluate(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        sgn = 1.0 if self.ccw else -1.0
        w = sgn * self.speed / self.radius
        ang = w * t - sgn * math.pi / 2  # start below the centre, heading +x
        R = self.radius
        x = self.center[0] + R * np.cos(ang)
        y = self.center[1] + R * np.sin(ang)
        dx, dy = -R * w * np.sin(ang), R * w * np.cos(ang)
        ddx, ddy = -R * w * w * np.cos(ang), -R * w * w * np.sin(ang)
        psi = w * t  # unwrapped tangent heading (0 at t = 0)
        z = np.zeros_like(t)
        return np.stack([x, y, psi, dx, dy, z + w, ddx, ddy, z], axis=-1)


class Lawnmower(BaseModel):
    """Straight legs through ``waypoints`` joined by arcs of ``turn_radius``, at ``speed``."""

    model_config = _cfg
    kind: Literal["lawnmower"] = "lawnmower"
    waypoints: list[tuple[float, float]] = Field(
        default=[(0.0, 0.0), (60.0, 0.0), (60.0, 20.0), (0.0, 20.0), (0.0, 40.0), (60.0, 40.0)],
        min_length=2,
    )
    turn_radius: float = Field(default=5.0, gt=0.0)
    speed: float = Field(default=1.0, gt=0.0)

    @model_validator(mode="after")
    def _fits(self):
        self._build()
        return self

    def _build(self) -> _Segments:
        P = np.asarray(self.waypoints, dtype=float)
        legs = np.diff(P, axis=0)
        lengths = np.linalg.norm(legs, axis=1)
        if np.any(lengths <= 0):
            raise ValueError("consecutive waypoints must differ")
        dirs = legs / lengths[:, None]
        R = self.turn_radius
        trims = [0.0]
        turns = []
        for i in range(1, len(P) - 1):
            d1, d2 = dirs[i - 1], dirs[i]
            cross = d1[0] * d2[1] - d1[1] * d2[0]
            phi = math.atan2(cross, float(d1 @ d2))
            T = R * math.tan(abs(phi) / 2)
            turns.append((phi, T))
            trims.append(T)
        trims.append(0.0)
        for i, L in enumerate(lengths):
            if trims[i] + trims[i + 1] > L + 1e-9:
                raise ValueError(
                    f"turn_radius {R} too large for leg {i + 1} (length {L:.3g} m) between waypoints"
                )
        pieces = []
        s = 0.0
        for i, L in enumerate(lengths):
            start = P[i] + dirs[i] * trims[i]
            chi = math.atan2(dirs[i][1], dirs[i][0])
            if pieces:  # keep heading continuous (unwrapped)
                prev_end = pieces[-1][4] + pieces[-1][5] * pieces[-1][1]
                chi = prev_end + (chi - prev_end + math.pi) % (2 * math.pi) - math.pi
            ll = L - trims[i] - trims[i + 1]
            pieces.append((s, ll, start[0], start[1], chi, 0.0))
            s += ll
            if i < len(turns):
                phi, T = turns[i]
                if abs(phi) > 1e-12:
                    a0 = P[i + 1] - dirs[i] * T
                    arc_len = R * abs(phi)
                    pieces.append((s, arc_len, a0[0], a0[1], chi, math.copysign(1.0 / R, phi)))
                    s += arc_len
        return _Segments(pieces, self.speed)

    def evaluate(self, t) -> np.ndarray:
        return self._build().evaluate(t)


Reference = Annotated[Trapezoid | Line | Circle | Lawnmower | Station, Field(discriminator="kind")]
