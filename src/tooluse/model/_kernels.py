"""Array helpers of the plan's hot path: poses as (position, xyzw quaternion) arrays.

No :class:`~tooluse.frames.Pose` or scipy ``Rotation`` objects (their validation costs more
than the arithmetic on a 3-vector), and element-wise formulas rather than BLAS where equal
inputs must give bitwise-equal outputs.
"""

from __future__ import annotations

import math

import numpy as np

from tooluse.frames import FloatArray, make_quaternions_continuous

#: Multiplying an xyzw quaternion by this conjugates it.
_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])
_CONJ.setflags(write=False)

_ZERO1 = np.zeros(1)
_ZERO1.setflags(write=False)


def _grid(duration: float, dt: float) -> FloatArray:
    """Uniform times from 0 to exactly ``duration`` with a step no larger than ``dt``."""
    n = max(1, math.ceil(duration / dt - 1e-9))
    return np.linspace(0.0, duration, n + 1)


def _left_product(q: FloatArray) -> FloatArray:
    """The 4x4 matrix ``L`` with ``q * p == L @ p`` (Hamilton product, xyzw)."""
    x, y, z, w = (float(v) for v in q)
    return np.array([[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]])


def _qmul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product of two xyzw quaternions."""
    return np.asarray(_left_product(a) @ b)


def _qmul_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise Hamilton products ``a[i] (x) b[i]`` of ``(N, 4)`` xyzw quaternions."""
    x1, y1, z1, w1 = a.T
    x2, y2, z2, w2 = b.T
    return np.stack([
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    ], axis=1)


def _rotation_matrix(q: FloatArray) -> FloatArray:
    """Rotation matrix of a unit xyzw quaternion."""
    x, y, z, w = (float(v) for v in q)
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ])


def _compose(pa: FloatArray, qa: FloatArray, pb: FloatArray, qb: FloatArray) -> tuple[
    FloatArray, FloatArray
]:
    """``a @ b`` of two poses given as arrays (no scipy objects: this is the hot path)."""
    x, y, z, w = (float(v) for v in qa)
    px, py, pz = (float(v) for v in pb)
    # rotate pb by qa: t = 2 u x p, p' = p + w t + u x t (plain floats: 3-vectors)
    tx, ty, tz = 2.0 * (y * pz - z * py), 2.0 * (z * px - x * pz), 2.0 * (x * py - y * px)
    rotated = np.array([px + w * tx + (y * tz - z * ty), py + w * ty + (z * tx - x * tz),
                        pz + w * tz + (x * ty - y * tx)])
    return pa + rotated, _qmul(qa, qb)


def _compose_rows(pa: FloatArray, qa: FloatArray, pb: FloatArray, qb: FloatArray) -> tuple[
    FloatArray, FloatArray
]:
    """``a @ b[i]`` for one pose ``a`` and rows ``(N, 3)`` / ``(N, 4)`` of poses ``b``
    (:func:`tooluse.frames.compose` without scipy objects; quaternions normalised as scipy's)."""
    # element-wise, not BLAS: equal rows give bitwise-equal results (a still segment keeps
    # an exactly constant orientation, hence a zero log chart and zero weights)
    q = _qmul_rows(np.asarray(qa, dtype=np.float64)[None, :], qb)
    q /= np.sqrt(np.sum(q * q, axis=1))[:, None]
    r = _rotation_matrix(qa)
    px, py, pz = pb.T
    pos = np.stack([pa[i] + r[i, 0] * px + r[i, 1] * py + r[i, 2] * pz for i in range(3)], axis=1)
    return pos, q


def _distance(pa: FloatArray, qa: FloatArray, pb: FloatArray, qb: FloatArray) -> tuple[
    float, float
]:
    """Position distance (m) and rotation angle (rad) between two poses."""
    dot = min(1.0, abs(float(np.dot(qa, qb))))
    return float(np.linalg.norm(pa - pb)), 2.0 * math.acos(dot)


def _continuous(q: FloatArray) -> FloatArray:
    """:func:`make_quaternions_continuous`, skipped when no consecutive rows flip sign."""
    if np.any(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0.0):
        return make_quaternions_continuous(q)
    return q
