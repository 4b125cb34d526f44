"""Ocean-current disturbance d(t) = [tau_wu, tau_wv, tau_wr] (paper Section 5).

``d_a(t) = bias_a + amplitude_a sin(frequency_a t + phase_a) + p_a(t)``; the paper's
``[30 sin 2t + p1, 30 cos 2t + p2, 30 sin t + p3]`` is amplitude 30, frequencies (2, 2, 1) and
phases (0, pi/2, 0).  ``p_a`` is band-limited white noise with Simulink semantics
("noise power 100, sample time 1"): Gaussian samples of standard deviation
``sqrt(power / interval)`` held for ``interval`` seconds, drawn from a seeded generator.

One implementation: :func:`current_start` and :func:`current_step` are the only code that
evaluates ``d``; the plant loop calls them at every RK4 stage and :func:`current_at_samples`
(the lower bound, analysis) at the sample instants, so both see the same numbers bit for bit.
The sinusoids advance by exact rotation (angle addition) from their value at the start of a
control interval: 3 sin/cos pairs per interval instead of 9 sines per plant step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

# columns of CurrentTables.coef, per axis
BIAS, AMPLITUDE, FREQUENCY, PHASE = 0, 1, 2, 3


class CurrentTables(NamedTuple):
    """Flat data the current kernels read (a numba-friendly bundle).

    ``coef[a] = [bias, amplitude, frequency, phase]`` per axis (columns ``BIAS`` ...
    ``PHASE``); ``noise[j, a]`` the j-th held sample; ``hold_steps`` plant steps per noise
    sample; ``enabled`` 1.0 or 0.0.
    """

    coef: np.ndarray
    noise: np.ndarray
    hold_steps: int
    enabled: float


#: the name of the bundle before the sim layer was split (kept for one release)
DisturbanceTables = CurrentTables


def compile_disturbance(cfg, dt: float, duration: float, rng: np.random.Generator) -> CurrentTables:
    """Build :class:`CurrentTables` from a :class:`~marine_ftc.config.DisturbanceConfig`."""
    coef = np.zeros((3, 4))
    if not cfg.enabled:
        return CurrentTables(coef, np.zeros((1, 3)), 1, 0.0)
    coef[:, BIAS] = cfg.bias
    coef[:, AMPLITUDE] = cfg.amplitude
    coef[:, FREQUENCY] = cfg.frequency
    coef[:, PHASE] = cfg.phase
    hold_steps = max(1, round(cfg.noise_interval / dt))
    n = math.ceil(duration / (hold_steps * dt)) + 2
    power = np.asarray(cfg.noise_power, dtype=float)
    sigma = np.sqrt(power / cfg.noise_interval)
    noise = rng.standard_normal((n, 3)) * sigma
    return CurrentTables(coef, noise, hold_steps, 1.0)


@njit(cache=True)
def current_start(t0: float, dt: float, current: CurrentTables, sn: np.ndarray, cs: np.ndarray,
                  rot_c: np.ndarray, rot_s: np.ndarray) -> None:
    """Start a control interval at ``t0``: the sinusoids' sine ``sn`` and cosine ``cs`` per
    axis, and the rotation by half a plant step (``rot_c``, ``rot_s``)."""
    coef = current.coef
    for a in range(3):
        ang = coef[a, FREQUENCY] * t0 + coef[a, PHASE]
        sn[a] = np.sin(ang)
        cs[a] = np.cos(ang)
        rot_c[a] = np.cos(0.5 * coef[a, FREQUENCY] * dt)
        rot_s[a] = np.sin(0.5 * coef[a, FREQUENCY] * dt)


@njit(cache=True)
def current_step(k: int, current: CurrentTables, sn: np.ndarray, cs: np.ndarray, rot_c: np.ndarray,
                 rot_s: np.ndarray, d: np.ndarray, d_mid: np.ndarray, d_end: np.ndarray) -> None:
    """d at the start, middle and end of plant step ``k`` (N, N, N m; the noise sample of
    step ``k`` throughout); advances ``sn``, ``cs`` to the end of the step."""
    coef = current.coef
    noise = current.noise
    on = current.enabled
    j = k // current.hold_steps
    if j >= noise.shape[0]:
        j = noise.shape[0] - 1
    for a in range(3):
        base = coef[a, BIAS] + noise[j, a]
        amp = coef[a, AMPLITUDE]
        d[a] = on * (base + amp * sn[a])
        s_half = sn[a] * rot_c[a] + cs[a] * rot_s[a]
        c_half = cs[a] * rot_c[a] - sn[a] * rot_s[a]
        d_mid[a] = on * (base + amp * s_half)
        s_full = s_half * rot_c[a] + c_half * rot_s[a]
        c_full = c_half * rot_c[a] - s_half * rot_s[a]
        d_end[a] = on * (base + amp * s_full)
        sn[a] = s_full
        cs[a] = c_full


@njit(cache=True)
def current_at_samples(n_ticks: int, n_sub: int, dt: float, current: CurrentTables,
                       out: np.ndarray) -> None:
    """d at every control sample ``t_j = j n_sub dt`` (``out``: n_ticks x 3), exactly as the
    plant loop evaluates it at the first plant step of each interval."""
    sn = np.empty(3)
    cs = np.empty(3)
    rot_c = np.empty(3)
    rot_s = np.empty(3)
    d_mid = np.empty(3)
    d_end = np.empty(3)
    for j in range(n_ticks):
        k = j * n_sub
        current_start(k * dt, dt, current, sn, cs, rot_c, rot_s)
        current_step(k, current, sn, cs, rot_c, rot_s, out[j], d_mid, d_end)
