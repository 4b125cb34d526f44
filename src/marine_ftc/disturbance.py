"""Ocean-current disturbance d(t) = [tau_wu, tau_wv, tau_wr] (paper Section 5).

``d_a(t) = bias_a + amplitude_a sin(frequency_a t + phase_a) + p_a(t)``; the paper's
``[30 sin 2t + p1, 30 cos 2t + p2, 30 sin t + p3]`` is amplitude 30, frequencies (2, 2, 1) and
phases (0, pi/2, 0).  ``p_a`` is band-limited white noise with Simulink semantics
("noise power 100, sample time 1"): Gaussian samples of standard deviation
``sqrt(power / interval)`` held for ``interval`` seconds, drawn from a seeded generator.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


class DisturbanceTables:
    """Flat data for :func:`disturbance_at`.

    ``coef[a] = [bias, amplitude, frequency, phase]`` per axis; ``noise[j, a]`` the j-th held
    sample; ``hold_steps`` plant steps per noise sample; ``enabled`` 0 or 1.
    """

    def __init__(self, coef: np.ndarray, noise: np.ndarray, hold_steps: int, enabled: bool):
        self.coef = coef
        self.noise = noise
        self.hold_steps = hold_steps
        self.enabled = 1.0 if enabled else 0.0


def compile_disturbance(cfg, dt: float, duration: float, rng: np.random.Generator):
    """Build :class:`DisturbanceTables` from a :class:`~marine_ftc.scenario.DisturbanceConfig`."""
    coef = np.zeros((3, 4))
    if not cfg.enabled:
        return DisturbanceTables(coef, np.zeros((1, 3)), 1, False)
    coef[:, 0] = cfg.bias
    coef[:, 1] = cfg.amplitude
    coef[:, 2] = cfg.frequency
    coef[:, 3] = cfg.phase
    hold_steps = max(1, round(cfg.noise_interval / dt))
    n = math.ceil(duration / (hold_steps * dt)) + 2
    power = np.asarray(cfg.noise_power, dtype=float)
    sigma = np.sqrt(power / cfg.noise_interval)
    noise = rng.standard_normal((n, 3)) * sigma
    return DisturbanceTables(coef, noise, hold_steps, True)


@njit(cache=True)
def disturbance_at(
    t: float, k: int, coef: np.ndarray, noise: np.ndarray, hold_steps: int, enabled: float,
    out: np.ndarray,
) -> None:
    """d at time ``t`` within plant step ``k`` (the noise sample is that of step k)."""
    if enabled == 0.0:
        out[0] = 0.0
        out[1] = 0.0
        out[2] = 0.0
        return
    j = k // hold_steps
    if j >= noise.shape[0]:
        j = noise.shape[0] - 1
    for a in range(3):
        out[a] = coef[a, 0] + coef[a, 1] * np.sin(coef[a, 2] * t + coef[a, 3]) + noise[j, a]
