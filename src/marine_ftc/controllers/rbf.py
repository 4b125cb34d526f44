"""RBF network with the minimal-learning-parameter (MLP) bound, paper Eqs. 34, 40, 42, 46.

Gaussian nodes ``psi_k(z) = exp(-||z - c_k||^2 / (2 w^2))`` on the body velocity ``z = Y``;
MLP replaces the weight matrix by one scalar per axis, ``Theta_i >= max(||W_i*||, |eps_i|)``,
so that ``||W^T psi + eps|| <= Theta * phi(z)`` with ``phi(z) = ||psi(z)|| + 1`` (Eq. 40).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def rbf_phi(z: np.ndarray, centers: np.ndarray, width: float) -> float:
    """phi(z) = ||psi(z)|| + 1 (Eq. 40) for ``centers`` of shape (n_nodes, 3)."""
    acc = 0.0
    inv = 1.0 / (2.0 * width * width)
    for k in range(centers.shape[0]):
        d2 = 0.0
        for a in range(3):
            dz = z[a] - centers[k, a]
            d2 += dz * dz
        g = np.exp(-d2 * inv)
        acc += g * g
    return np.sqrt(acc) + 1.0


@njit(cache=True)
def mlp_rate(a_i: float, phi: float, ye_i: float, chi_i: float, theta_i: float,
             leakage_sign: float) -> float:
    """dTheta_i/dt = a_i phi^2 Y_ei^2 + leakage_sign * chi_i Theta_i (Eq. 46).

    Printed: ``leakage_sign = +1`` (exponential growth); repaired: ``-1`` (sigma-modification).
    """
    return a_i * phi * phi * ye_i * ye_i + leakage_sign * chi_i * theta_i


def grid_centers(u, v, r) -> np.ndarray:
    """Cartesian product of per-axis centre lists -> (n_nodes, 3)."""
    U, V, R = np.meshgrid(np.asarray(u, float), np.asarray(v, float), np.asarray(r, float),
                          indexing="ij")
    return np.stack([U.ravel(), V.ravel(), R.ravel()], axis=1)
