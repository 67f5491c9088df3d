"""The fixed phase grid on which per-segment signals are stored.

A segment's phase is ``s = (t - t_start) / (t_end - t_start)`` in [0, 1]: the fraction of
its duration, the same on the demonstration and on a replay at any ``duration_scale``
(a DMP keeps the demonstrated timing, only stretched). Signals that are not learned by a
DMP but kept as they were demonstrated (the hand's distance profile of the return rule,
the joint configuration of the posture reference) are stored as values on
:data:`PHASE_SAMPLES` equally spaced phases, ``s = 0, 1/(G-1), ..., 1``, first and last
sample exact. The grid size is implied by the stored array's length, so files written
with another size still read.
"""

from __future__ import annotations

import numpy as np

from tooluse.frames import FloatArray

#: Samples of the phase grid (s = 0, 0.02, ..., 1).
PHASE_SAMPLES = 51


def phase_grid(n: int = PHASE_SAMPLES) -> FloatArray:
    """``n`` equally spaced phases from 0 to exactly 1."""
    return np.linspace(0.0, 1.0, n)


def demo_phases(times: FloatArray) -> FloatArray:
    """Phases of a segment's sample times (0 to exactly 1; all 0 for a single instant)."""
    span = float(times[-1] - times[0])
    if span <= 0.0:
        return np.zeros(len(times))
    u = (times - times[0]) / span
    u[-1] = 1.0
    return u


def resample(times: FloatArray, values: FloatArray, n: int = PHASE_SAMPLES) -> FloatArray:
    """``values`` ``(N, k)`` sampled at ``times`` as ``(n, k)`` on the phase grid (linear
    interpolation; the first and last rows are the first and last samples exactly)."""
    u = demo_phases(times)
    if u[-1] == 0.0:  # a single instant: the signal is constant over the segment
        return np.repeat(values[:1], n, axis=0)
    grid = phase_grid(n)
    return np.stack([np.interp(grid, u, values[:, k]) for k in range(values.shape[1])], axis=1)


def evaluate(values: FloatArray, u: FloatArray) -> FloatArray:
    """Rows ``(len(u), k)`` of finite grid values ``(G, k)`` at phases ``u`` in [0, 1]
    (linear, ``(1 - f) a + f b``: exact at the grid points, so at ``u = 0`` and ``u = 1``)."""
    g = len(values)
    if g == 1:
        return np.repeat(values, len(u), axis=0)
    x = np.clip(u, 0.0, 1.0) * (g - 1)
    i = np.minimum(x.astype(np.intp), g - 2)
    f = (x - i)[:, None]
    out: FloatArray = (1.0 - f) * values[i] + f * values[i + 1]
    return out
