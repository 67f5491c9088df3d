"""Functional numeric core of the DMP engine (no classes with state, only arrays in, arrays out).

The transformation system of Pastor et al. (2009), in seconds (``xd = dx/dt``)::

    tau^2 xdd = K (g(t) - x) - D tau (xd - gd) - K (g - x0) s + K f(s)

is, for a known phase ``s(t)``, a *linear* second-order system driven by one input::

    tau^2 xdd = K (u - x) - D tau xd,
    u(t) = g(t) + (D tau / K) gd - (g - x0) s + f(s),      g(t) = g + gd (t - T)

so every dimension is the same scalar filter applied to its own ``u``. We discretise it
exactly for a fixed step ``h``: the state ``z = (x, xd)`` obeys
``z[k+1] = Phi z[k] + G0 u[k] + G1 u[k+1]`` when ``u`` is linear between samples
(first-order hold), which is exact for the goal terms and second-order accurate for the
forcing. For a whole rollout the same recursion is run as a second-order IIR filter
(:func:`scipy.signal.lfilter`), which is what makes a batch rollout cost microseconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm
from scipy.signal import lfilter

from tooluse import _validate
from tooluse.errors import ValidationError

FloatArray = NDArray[np.float64]

#: Minimum number of samples in a demonstration.
MIN_SAMPLES = 5


@dataclass(frozen=True)
class Discretisation:
    """Exact first-order-hold discretisation of the critically damped (x, xd) system.

    ``phi`` (2, 2), ``g0`` and ``g1`` (2,): ``z[k+1] = phi @ z[k] + g0 u[k] + g1 u[k+1]``.
    ``den``: IIR denominator ``[1, -trace, det]``; ``num_pos`` / ``num_vel``: numerators
    ``(b0, b1, b2)`` of the position and velocity outputs.
    """

    phi: FloatArray
    g0: FloatArray
    g1: FloatArray
    den: FloatArray
    num_pos: FloatArray
    num_vel: FloatArray


@lru_cache(maxsize=256)
def discretise(K: float, D: float, tau: float, h: float) -> Discretisation:
    """Exact FOH discretisation: stiffness ``K``, damping ``D``, time scale ``tau``, step ``h``."""
    a = np.array([[0.0, 1.0], [-K / tau**2, -D / tau]])
    b = np.array([0.0, K / tau**2])
    aug = np.zeros((4, 4))
    aug[:2, :2] = a
    aug[:2, 2] = b
    aug[2, 3] = 1.0
    e = expm(aug * h)
    phi = e[:2, :2].copy()
    gamma_a = e[:2, 2].copy()  # response to a held input
    gamma_b = e[:2, 3].copy()  # response to a unit input slope
    g1 = gamma_b / h
    g0 = gamma_a - g1
    trace = float(phi[0, 0] + phi[1, 1])
    det = float(phi[0, 0] * phi[1, 1] - phi[0, 1] * phi[1, 0])
    den = np.array([1.0, -trace, det])
    shifted = phi - trace * np.eye(2)
    nums = []
    for row in (0, 1):
        c = np.eye(2)[row]
        nums.append(np.array([c @ g1, c @ g0 + c @ shifted @ g1, c @ shifted @ g0]))
    for arr in (phi, g0, g1, den, *nums):
        arr.setflags(write=False)
    return Discretisation(phi, g0, g1, den, nums[0], nums[1])


def simulate(
    disc: Discretisation, u: FloatArray, x0: FloatArray, xd0: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Positions and velocities ``(N, D)`` of the discretised system driven by ``u`` ``(N, D)``.

    Equals ``N - 1`` applications of ``z <- phi z + g0 u[k] + g1 u[k+1]`` from ``(x0, xd0)``,
    run as one IIR filter over all columns: the first two outputs seed the recursion.
    """
    n, dims = u.shape
    if n == 1:
        return np.array(x0, dtype=np.float64).reshape(1, dims), np.array(
            xd0, dtype=np.float64
        ).reshape(1, dims)
    trace = -disc.den[1]
    r = np.empty((n, 2 * dims))
    # first sample is the initial state, second from one explicit step
    x1 = disc.phi[0, 0] * x0 + disc.phi[0, 1] * xd0 + disc.g0[0] * u[0] + disc.g1[0] * u[1]
    v1 = disc.phi[1, 0] * x0 + disc.phi[1, 1] * xd0 + disc.g0[1] * u[0] + disc.g1[1] * u[1]
    r[0, :dims] = x0
    r[0, dims:] = xd0
    r[1, :dims] = x1 - trace * x0
    r[1, dims:] = v1 - trace * xd0
    if n > 2:
        bp, bv = disc.num_pos, disc.num_vel
        r[2:, :dims] = bp[0] * u[2:] + bp[1] * u[1:-1] + bp[2] * u[:-2]
        r[2:, dims:] = bv[0] * u[2:] + bv[1] * u[1:-1] + bv[2] * u[:-2]
    y = lfilter([1.0], disc.den, r, axis=0)
    return y[:, :dims], y[:, dims:]


def acceleration(
    K: float, D: float, tau: float, u: FloatArray, x: FloatArray, xd: FloatArray
) -> FloatArray:
    """``xdd`` from the transformation system (exact at the samples)."""
    return (K * (u - x) - D * tau * xd) / tau**2


def phase(t: FloatArray | float, tau: float, alpha: float) -> FloatArray:
    """Canonical system ``tau ds/dt = -alpha s`` with ``s(0) = 1``."""
    return np.asarray(np.exp(-alpha * np.asarray(t, dtype=np.float64) / tau))


def check_times(times: object, name: str = "times") -> FloatArray:
    """Validate demo timestamps: 1-D, finite, at least MIN_SAMPLES and at most
    ``MAX_FIT_SAMPLES``, strictly increasing, spanning ``[MIN_DURATION, MAX_DURATION]``."""
    t = _validate.as_array(name, times)
    if t.ndim != 1:
        raise ValidationError(
            f"{name} must have shape (N,) (seconds), got shape {t.shape}; "
            "pass one timestamp per sample"
        )
    if t.shape[0] < MIN_SAMPLES:
        raise ValidationError(
            f"{name} has {t.shape[0]} samples; a DMP needs at least {MIN_SAMPLES}: "
            "record a longer demonstration or at a higher rate"
        )
    _validate.check_size(f"the number of {name}", t.shape[0], _validate.MAX_FIT_SAMPLES,
                         "downsample the demonstration")
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        i = int(np.argwhere(dt <= 0.0)[0, 0])
        kind = "duplicate" if dt[i] == 0.0 else "unsorted"
        raise ValidationError(
            f"{name} must be strictly increasing, but has {kind} timestamps at index {i}..{i + 1} "
            f"({t[i]!r} then {t[i + 1]!r}); sort the samples and drop duplicates first"
        )
    median = float(np.median(dt))
    tight = dt < _validate.MIN_SAMPLE_SPACING * median
    if np.any(tight):
        i = int(np.argmax(tight))
        raise ValidationError(
            f"{name} has samples {dt[i]:.3g} s apart at index {i}..{i + 1}, less than "
            f"{_validate.MIN_SAMPLE_SPACING:g} of the median step {median:.3g} s: a near-duplicate "
            "timestamp; drop or re-time that sample"
        )
    span = float(t[-1] - t[0])
    if not _validate.MIN_DURATION <= span <= _validate.MAX_DURATION:
        raise ValidationError(
            f"{name} span {span:.6g} s; a DMP's duration must be in "
            f"[{_validate.MIN_DURATION:g}, {_validate.MAX_DURATION:g}] s: pass times in seconds"
        )
    return t


def check_positive(name: str, value: object) -> float:
    """A finite, strictly positive float."""
    return _validate.as_float(name, value, low=0.0, low_open=True)


def endpoint_velocity(t: FloatArray, x: FloatArray, at_end: bool) -> FloatArray:
    """Velocity at the first or last sample from a local quadratic least-squares fit.

    Uses the ``max(5, N // 20)`` samples nearest the end, which averages out sensor noise
    that a two-point difference would amplify by ``1/dt``.
    """
    n = len(t)
    m = min(n, max(MIN_SAMPLES, n // 20))
    sl = slice(n - m, n) if at_end else slice(0, m)
    tt = t[sl] - (t[-1] if at_end else t[0])
    scale = max(float(np.max(np.abs(tt))), 1e-12)
    a = np.stack([np.ones(m), tt / scale, (tt / scale) ** 2], axis=1)
    coef, *_ = np.linalg.lstsq(a, x[sl], rcond=None)
    return np.asarray(coef[1] / scale)


def rollout_grid(duration: float, dt: float) -> FloatArray:
    """Uniform times from 0 to exactly ``duration`` with a step no larger than ``dt``."""
    n = max(1, int(np.ceil(duration / dt - 1e-9)))
    return np.linspace(0.0, duration, n + 1)
