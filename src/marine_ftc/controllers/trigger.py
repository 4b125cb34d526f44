"""Event trigger, paper Eqs. 47-48: the virtual input is held between events.

``theta(t) = L(t_k)`` for ``t`` in ``[t_k, t_{k+1})`` and (our reading of the undefined
"|e(t)| >= |u(t)|", see docs/interpretation.md) a relative-plus-absolute threshold::

    t_{k+1} = first sample t > t_k with |L(t) - theta(t_k)| >= d * |ref(t)| + m

where ``ref`` is ``L(t)`` (``relative_to = "law"``) or the held ``theta(t_k)`` (``"held"``),
per thruster or on the vector norm.  It is evaluated at controller samples only, so it never
fires faster than the sample rate; with ``d = m = 0`` it fires at every sample.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def trigger_update(L: np.ndarray, held: np.ndarray, events: np.ndarray, d: float, m: float,
                   vector: bool, relative_to_held: bool, first: bool) -> int:
    """Update ``held`` in place from the law ``L``; ``events[i] = 1`` where thruster i updated.

    Returns the number of thrusters updated.
    """
    n = L.shape[0]
    count = 0
    if first:
        for i in range(n):
            held[i] = L[i]
            events[i] = 1.0
        return n
    if vector:
        e2 = 0.0
        r2 = 0.0
        for i in range(n):
            e2 += (L[i] - held[i]) ** 2
            r2 += (held[i] if relative_to_held else L[i]) ** 2
        fire = np.sqrt(e2) >= d * np.sqrt(r2) + m
        for i in range(n):
            events[i] = 0.0
            if fire:
                held[i] = L[i]
                events[i] = 1.0
                count += 1
        return count
    for i in range(n):
        ref = held[i] if relative_to_held else L[i]
        events[i] = 0.0
        if abs(L[i] - held[i]) >= d * abs(ref) + m:
            held[i] = L[i]
            events[i] = 1.0
            count += 1
    return count
