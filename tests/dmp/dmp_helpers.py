"""Random smooth demonstrations for the DMP tests (seeded, no global randomness)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


def smooth_demo(
    seed: int, dims: int = 3, n: int = 200, duration: float = 1.0, bumps: int = 3
) -> tuple[FloatArray, FloatArray]:
    """A minimum-jerk reach plus smooth bumps that vanish at both ends, shape (n, dims)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n)
    xi = t / duration
    mj = 10 * xi**3 - 15 * xi**4 + 6 * xi**5
    x0 = rng.normal(size=dims) * 0.2
    g = x0 + rng.normal(size=dims) * 0.3
    x = x0 + np.outer(mj, g - x0)
    for k in range(1, bumps + 1):
        x += np.outer(np.sin(k * np.pi * xi) * np.sin(np.pi * xi), rng.normal(size=dims) * 0.05)
    return t, x


def smooth_rotations(
    seed: int, n: int = 200, duration: float = 1.0
) -> tuple[FloatArray, FloatArray]:
    """Unit quaternions (xyzw) along a smooth path of rotation vectors, with sign flips."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n)
    xi = t / duration
    r0 = rng.normal(size=3) * 0.5
    r1 = rng.normal(size=3) * 0.5
    mj = 10 * xi**3 - 15 * xi**4 + 6 * xi**5
    rv = r0 + np.outer(mj, r1 - r0)
    rv += np.outer(np.sin(np.pi * xi) ** 2, rng.normal(size=3) * 0.3)
    q = Rotation.from_rotvec(rv).as_quat()
    flips = rng.random(n) < 0.3
    q[flips] *= -1.0
    return t, q


def rotation_angle(q1: FloatArray, q2: FloatArray) -> FloatArray:
    """Angle (rad) between quaternions, row-wise."""
    r1 = Rotation.from_quat(np.array(q1, dtype=np.float64, copy=True))
    r2 = Rotation.from_quat(np.array(q2, dtype=np.float64, copy=True))
    return np.asarray((r1.inv() * r2).magnitude())


seeds = st.integers(min_value=0, max_value=2**31 - 1)
dims = st.integers(min_value=1, max_value=4)
sizes = st.integers(min_value=40, max_value=300)
durations = st.floats(min_value=0.3, max_value=3.0)
