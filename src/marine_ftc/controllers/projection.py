"""Proportional logarithmic projection, paper Eq. 15-17 and Lemma 3.

``P(theta) = theta_max * sig(theta) * ln(|theta| + 1) / ln(theta_max + 1)`` maps the virtual
input ``theta`` to a physical thrust command: odd, strictly increasing, ``P(0) = 0``,
``P(+-theta_max) = +-theta_max`` (it is *not* bounded beyond: ``P(1e4) = 1333`` N, so the
thruster's own saturation still applies).  Near ``|theta| = 1`` it is close to the
linearisation ``sigma * theta_max * theta`` with ``sigma = 0.1``; the remainder is the
projection error ``e_theta = P(theta)/theta_max - sigma*theta`` of Eq. 17.

Inequality (11)/(16): for ``zeta`` in [0, 1] and ``p = P(theta)/theta_max`` in [-1, 1],
``zeta * p >= p + zeta - 1`` -- i.e. the multiplicative loss is bounded by an additive one.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def log_projection(theta: float, theta_max: float) -> float:
    """P(theta) of Eq. 15 (N)."""
    a = np.log1p(abs(theta)) / np.log1p(theta_max) * theta_max
    return a if theta >= 0.0 else -a


@njit(cache=True)
def log_projection_inverse(thrust: float, theta_max: float) -> float:
    """P^{-1}: the virtual input whose projection is ``thrust``."""
    a = np.expm1(abs(thrust) * np.log1p(theta_max) / theta_max)
    return a if thrust >= 0.0 else -a


@njit(cache=True)
def projection_error(theta: float, theta_max: float, sigma: float) -> float:
    """e_theta = P(theta)/theta_max - sigma*theta (Eq. 17)."""
    return log_projection(theta, theta_max) / theta_max - sigma * theta


def log_projection_vec(theta, theta_max: float):
    """Vectorised P for analysis and plots."""
    theta = np.asarray(theta, dtype=float)
    return theta_max * np.sign(theta) * np.log1p(np.abs(theta)) / np.log1p(theta_max)
