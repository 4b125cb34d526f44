"""Reference preview: the reference a controller sees when it may look ahead along a known
trajectory.

A planned trajectory is known in advance, so a tracking controller need not wait for a corner
to reach it. With a preview window ``W`` (s) the controller is handed, at every sample ``t``,
the reference smoothed by a Hann (raised-cosine) window of width ``W`` centred on ``t``::

    x_s(t) = int w(s) x_d(t + s) ds,       w(s) = (1 + cos(2 pi s / W)) / W  on |s| <= W/2

and the first two derivatives of that same smoothed pose, ``x_s' = -int w'(s) x_d(t + s) ds``
and ``x_s'' = int w''(s) x_d(t + s) ds`` -- so a step in the reference heading, or a corner in
its path, becomes a turn that starts ``W/2`` before it and ends ``W/2`` after, with a bounded
rate and acceleration, instead of a jump no thruster can follow. The window reproduces straight
lines exactly (it is symmetric and sums to one); on a curve it cuts inside by about
``var(w) x_d'' / 2`` (a radius-10 m arc at 1.25 m/s, ``W = 1.2`` s: 3.7 mm).

Where the window changes the reference by rounding only (a straight stretch: less than
:data:`SAME_TOLERANCE` in every column) the controller gets the reference's own row, so a run
with a preview is bit for bit the run without one until a corner comes within ``W/2``.

It looks ``W/2`` ahead, so it is not causal in the reference: it needs the trajectory to be
known, as a planned one is. The error every metric measures is still against the reference
itself (the tables of :func:`marine_ftc.sim.inputs.compile_tables`); only the controller's input
changes. ``W = 0`` hands the controller the reference unchanged.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from marine_ftc.config.references import PREVIEW_MIN_SAMPLES as MIN_SAMPLES

#: a sample whose smoothed row differs from the reference's by less than this in every column
#: (m, rad, m/s, rad/s, m/s^2, rad/s^2) is handed the reference's own row: on a straight stretch
#: the window changes the reference by rounding only (~1e-12), which a controller's gains would
#: otherwise amplify into a different run
SAME_TOLERANCE = 1e-9


def hann_weights(window: float, sample_time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete weights ``(w0, w1, w2)`` on the offsets ``m * sample_time``, ``|m| <= n``, of the
    smoothed pose and its first two derivatives: ``sum(w0) = 1``, and on a polynomial of degree
    <= 2 ``w1`` and ``w2`` give its exact first and second derivatives (normalised so). The
    window is rounded to an even number ``2 n`` of sample times."""
    n = round(window / sample_time / 2.0)
    if n < MIN_SAMPLES // 2:
        raise ValueError(f"a preview window of {window} s spans fewer than {MIN_SAMPLES} samples "
                         f"of {sample_time} s")
    s = np.arange(-n, n + 1) * sample_time
    c = np.pi / (n * sample_time)
    w0 = 1.0 + np.cos(c * s)
    w0 /= w0.sum()
    w1 = c * np.sin(c * s)  # -w'(s), up to scale: x_s' = sum(w1 x(t + s))
    w1 /= float((s * w1).sum())  # exact on x = t
    w2 = -c * c * np.cos(c * s)  # w''(s), up to scale
    w2 -= w2.mean()  # exact on constants
    w2 /= float((0.5 * s * s * w2).sum())  # exact on x = t^2 / 2
    return w0, w1, w2


def preview_table(reference, n_ticks: int, sample_time: float, window: float) -> np.ndarray:
    """The ``(n_ticks, 9)`` reference table a controller with a preview of ``window`` seconds
    sees at the samples ``j * sample_time`` (``reference.evaluate`` on a grid extended by
    ``window / 2`` at both ends, so the last samples look ahead along the reference too).
    ``window = 0`` returns the reference's own table."""
    t = np.arange(n_ticks) * sample_time
    if window == 0.0:
        return np.ascontiguousarray(reference.evaluate(t))
    w0, w1, w2 = hann_weights(window, sample_time)
    n = (w0.shape[0] - 1) // 2
    ext = np.asarray(reference.evaluate(np.arange(-n, n_ticks + n) * sample_time), dtype=float)
    pose = ext[:, :3].copy()
    pose[:, 2] = np.unwrap(pose[:, 2])
    win = sliding_window_view(pose, 2 * n + 1, axis=0)  # (n_ticks, 3, 2n + 1): t - nh .. t + nh
    out = np.empty((n_ticks, 9))
    out[:, 0:3] = win @ w0
    out[:, 3:6] = win @ w1
    out[:, 6:9] = win @ w2
    own = ext[n:n + n_ticks]
    # the heading on the reference's own branch (its table may wrap where the unwrapped does not)
    out[:, 2] += own[:, 2] - pose[n:n + n_ticks, 2]
    # where the window changes nothing but rounding (a straight stretch) the reference itself,
    # so that a preview leaves a run bit for bit unchanged until a corner comes within reach
    same = np.max(np.abs(out - own), axis=1) < SAME_TOLERANCE
    out[same] = own[same]
    return np.ascontiguousarray(out)
