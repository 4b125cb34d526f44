"""Thruster configuration (paper Eq. 12) and saturation.

``tau = G U`` with ``tau = [tau_u, tau_v, tau_r]`` (the paper's "tau_v, tau_v" is a typo) and
``U`` the applied thrust of each thruster (N).  Any number of thrusters works: ``G`` is 3 x n.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from marine_ftc.config.sections import PAPER_G, PAPER_THETA_MAX

__all__ = ["PAPER_G", "PAPER_THETA_MAX", "generalized_force", "pseudo_inverse", "saturate"]


@njit(cache=True)
def saturate(cmd: np.ndarray, theta_max: np.ndarray, out: np.ndarray) -> None:
    """Clip each thruster command to [-theta_max_i, theta_max_i] (N)."""
    for i in range(cmd.shape[0]):
        c = cmd[i]
        lim = theta_max[i]
        if c > lim:
            c = lim
        elif c < -lim:
            c = -lim
        out[i] = c


@njit(cache=True)
def generalized_force(G: np.ndarray, U: np.ndarray, out: np.ndarray) -> None:
    """tau = G U (Eq. 12)."""
    for a in range(3):
        acc = 0.0
        for i in range(U.shape[0]):
            acc += G[a, i] * U[i]
        out[a] = acc


def pseudo_inverse(G: np.ndarray) -> np.ndarray:
    """Moore-Penrose pseudo-inverse G^+ (n x 3)."""
    return np.ascontiguousarray(np.linalg.pinv(np.asarray(G, dtype=np.float64)))
