"""The parameter header every compiled controller shares, and helpers to read it in kernels.

Layout of the flat parameter array ``p`` (n = number of thrusters)::

    p[0]            n
    p[1]            controller sample time Ts (s)
    p[2:6]          k1, k3, k5, cos_guard          (kinematic laws, Eqs. 5-7)
    p[6:15]         nominal plant (vehicle.PLANT_FIELDS)
    p[15:15+n]      theta_max per thruster (N)
    p[15+n:15+4n]   G^+ (n x 3, row major)
    p[15+4n:15+7n]  G (3 x n, row major)
    p[15+7n:19+7n]  saturation limits of the e1, e2, e3 terms of Eqs. 5-7 (0: off), then the
                    kinematic law (0: Eqs. 5-6 as printed, 1: rotation form)
    p[19+7n:]       the controller's own parameters
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from marine_ftc.thrusters import pseudo_inverse


@dataclass(frozen=True)
class ControlContext:
    """What a controller may know about the vehicle: its nominal model, not the faults."""

    plant: np.ndarray  # nominal hydrodynamic parameters (PLANT_FIELDS order)
    G: np.ndarray  # 3 x n
    theta_max: np.ndarray  # n
    sample_time: float
    k1: float
    k3: float
    k5: float
    cos_guard: float
    error_limits: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation_law: bool = False

    @property
    def n_thrusters(self) -> int:
        return int(self.G.shape[1])


@njit(cache=True)
def header_size(n: int) -> int:
    """Length of the shared header for ``n`` thrusters."""
    return 19 + 7 * n


def pack_header(ctx: ControlContext) -> np.ndarray:
    n = ctx.n_thrusters
    return np.concatenate(
        [
            [float(n), ctx.sample_time, ctx.k1, ctx.k3, ctx.k5, ctx.cos_guard],
            np.asarray(ctx.plant, float),
            np.asarray(ctx.theta_max, float),
            pseudo_inverse(ctx.G).ravel(),
            np.asarray(ctx.G, float).ravel(),
            np.asarray(ctx.error_limits, float),
            [1.0 if ctx.rotation_law else 0.0],
        ]
    )


@njit(cache=True)
def gpinv(p: np.ndarray, n: int, i: int, a: int) -> float:
    """(G^+)[i, a] from the header."""
    return p[15 + n + 3 * i + a]


@njit(cache=True)
def kinematic_options(p: np.ndarray, n: int) -> np.ndarray:
    """The kinematic options from the header: error-saturation limits (3), law flag."""
    return p[15 + 7 * n:19 + 7 * n]


@njit(cache=True)
def gmat(p: np.ndarray, n: int, a: int, i: int) -> float:
    """G[a, i] from the header."""
    return p[15 + 4 * n + n * a + i]
