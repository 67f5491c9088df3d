"""Orientation DMP on unit quaternions (xyzw), handled as rotations through log/exp.

The orientation is mapped to the rotation vector from it to a *reference* rotation
``R_ref`` (the goal when the rollout starts)::

    e(t) = Log(R_ref R(t)^T),          R(t) = Exp(-e(t)) R_ref

and the linear DMP of :mod:`tooluse.dmp.position` runs on ``e`` in R^3 with goal
``e = 0``. This is the logarithmic-map formulation of Koutras & Doulgeri (2020), which
corrects Ude et al. (2014): the quaternion stays unit by construction (it is an ``Exp``),
the system is linear in ``e`` so the same exact discretisation applies, and an online
goal change is a change of the goal in ``e``. Angular velocities are spatial (world
frame): ``omega = -J_r(e) de/dt`` with ``J_r`` the right Jacobian of SO(3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple, Self

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from tooluse.dmp import _linear, _params
from tooluse.dmp._base import LinearDMP
from tooluse.dmp._core import FloatArray, check_times
from tooluse.errors import FileFormatError, ValidationError
from tooluse.frames import check_quaternions, check_shape, make_quaternions_continuous

#: A demo whose orientation gets closer than this (rad) to pi away from its final
#: orientation is rejected: the log chart at the goal is singular there.
MAX_ANGLE_FROM_GOAL = math.pi - 1e-3


# -- SO(3) helpers --------------------------------------------------------------------
def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of ``(..., 3)`` arrays (faster than ``np.cross`` for small N)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _coefficients_ab(theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``a = (1-cos)/t^2``, ``b = (t-sin)/t^3`` (series for small t), with ``1 - cos t`` and
    ``t - sin t`` (``t`` replaced by 1 where small) for the derivatives."""
    t2 = theta * theta
    small = theta < 1e-3
    ts = np.where(small, 1.0, theta)
    t2s = ts * ts
    one_minus_cos = 1.0 - np.cos(ts)
    t_minus_sin = ts - np.sin(ts)
    a = one_minus_cos / t2s
    b = t_minus_sin / (t2s * ts)
    if np.any(small):
        a = np.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, a)
        b = np.where(small, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0, b)
    return a, b, one_minus_cos, t_minus_sin


def _coefficients(theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``a = (1-cos)/t^2``, ``b = (t-sin)/t^3`` and ``a'/t``, ``b'/t`` (series for small t)."""
    a, b, one_minus_cos, t_minus_sin = _coefficients_ab(theta)
    t2 = theta * theta
    small = theta < 1e-3
    ts = np.where(small, 1.0, theta)
    t4s = (ts * ts) ** 2
    da = (ts * (ts - t_minus_sin) - 2.0 * one_minus_cos) / t4s  # ts - t_minus_sin = sin
    db = (one_minus_cos * ts - 3.0 * t_minus_sin) / (t4s * ts)
    if np.any(small):
        da = np.where(small, -1.0 / 12.0 + t2 / 180.0, da)
        db = np.where(small, -1.0 / 60.0 + t2 / 1260.0, db)
    return a, b, da, db


def right_jacobian_apply(e: FloatArray, v: FloatArray) -> FloatArray:
    """``J_r(e) v`` for batches ``(N, 3)``: ``Exp(e + d) = Exp(e) Exp(J_r(e) d)`` to first order."""
    theta = np.linalg.norm(e, axis=-1)
    a, b, _, _ = _coefficients(theta)
    exv = _cross(e, v)
    return np.asarray(v - a[..., None] * exv + b[..., None] * _cross(e, exv))


def right_jacobian(e: FloatArray) -> FloatArray:
    """``J_r(e)`` as a ``(3, 3)`` matrix for one rotation vector."""
    return right_jacobian_apply(np.broadcast_to(e, (3, 3)), np.eye(3)).T


def angular_kinematics(
    e: FloatArray, ed: FloatArray, edd: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Spatial angular velocity and acceleration of ``R = Exp(-e) R_ref`` (batched).

    ``omega = -J_r(e) ed`` and ``domega = -(J_r(e) edd + (dJ_r/dt) ed)``; the time
    derivative of ``J_r`` is analytic (``a'``, ``b'``). Computed on component rows, which is
    several times faster than row-wise ``(N, 3)`` operations for N ~ 1000.
    """
    if e.ndim == 1:
        w, wd = angular_kinematics(e[None], ed[None], edd[None])
        return w[0], wd[0]
    ex, ey, ez = np.ascontiguousarray(e.T)
    vx, vy, vz = np.ascontiguousarray(ed.T)
    ax_, ay_, az_ = np.ascontiguousarray(edd.T)
    theta = np.sqrt(ex * ex + ey * ey + ez * ez)
    a, b, da, db = _coefficients(theta)
    omega, (cx, cy, cz), (ccx, ccy, ccz) = _omega(ex, ey, ez, vx, vy, vz, a, b)
    # J_r(e) edd
    dx, dy, dz = ey * az_ - ez * ay_, ez * ax_ - ex * az_, ex * ay_ - ey * ax_
    ddx, ddy, ddz = ey * dz - ez * dy, ez * dx - ex * dz, ex * dy - ey * dx
    # (dJ_r/dt) ed = (b'/t (e.ed)) e x (e x ed) - (a'/t (e.ed)) e x ed + b ed x (e x ed)
    edot = ex * vx + ey * vy + ez * vz
    pa, pb = da * edot, db * edot
    fx, fy, fz = vy * cz - vz * cy, vz * cx - vx * cz, vx * cy - vy * cx
    omega_dot = np.stack(
        [
            -(ax_ - a * dx + b * ddx + pb * ccx - pa * cx + b * fx),
            -(ay_ - a * dy + b * ddy + pb * ccy - pa * cy + b * fy),
            -(az_ - a * dz + b * ddz + pb * ccz - pa * cz + b * fz),
        ],
        axis=1,
    )
    return omega, omega_dot


def _omega(
    ex: FloatArray, ey: FloatArray, ez: FloatArray,
    vx: FloatArray, vy: FloatArray, vz: FloatArray,
    a: FloatArray, b: FloatArray,
) -> tuple[FloatArray, tuple[FloatArray, ...], tuple[FloatArray, ...]]:
    """``omega = -J_r(e) ed`` from component rows, with ``e x ed`` and ``e x (e x ed)``."""
    cx, cy, cz = ey * vz - ez * vy, ez * vx - ex * vz, ex * vy - ey * vx
    ccx, ccy, ccz = ey * cz - ez * cy, ez * cx - ex * cz, ex * cy - ey * cx
    omega = np.stack([a * cx - b * ccx - vx, a * cy - b * ccy - vy, a * cz - b * ccz - vz], axis=1)
    return omega, (cx, cy, cz), (ccx, ccy, ccz)


def angular_velocity(e: FloatArray, ed: FloatArray) -> FloatArray:
    """The angular velocity of :func:`angular_kinematics` alone, ``(N, 3)`` (bitwise the same)."""
    ex, ey, ez = np.ascontiguousarray(e.T)
    vx, vy, vz = np.ascontiguousarray(ed.T)
    a, b, _, _ = _coefficients_ab(np.sqrt(ex * ex + ey * ey + ez * ez))
    return _omega(ex, ey, ez, vx, vy, vz, a, b)[0]


def _qmul(q: FloatArray, r: FloatArray) -> FloatArray:
    """Hamilton product of xyzw quaternions (broadcast)."""
    x1, y1, z1, w1 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    x2, y2, z2, w2 = r[..., 0], r[..., 1], r[..., 2], r[..., 3]
    return np.stack(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ],
        axis=-1,
    )


def quat_exp(rotvec: FloatArray) -> FloatArray:
    """Unit quaternion (xyzw) of rotation vectors ``(..., 3)`` (continuous in the vector)."""
    theta = np.sqrt(np.sum(rotvec * rotvec, axis=-1))
    half = 0.5 * theta
    small = theta < 1e-6
    k = np.where(small, 0.5 - theta * theta / 48.0, np.sin(half) / np.where(small, 1.0, theta))
    return np.concatenate([rotvec * k[..., None], np.cos(half)[..., None]], axis=-1)


def right_product_matrix(r: FloatArray) -> FloatArray:
    """``M`` with ``q (x) r == q @ M`` for xyzw quaternions (row vectors)."""
    x, y, z, w = (float(v) for v in r)
    return np.array(
        [
            [w, -z, y, -x],
            [z, w, -x, -y],
            [-y, x, w, -z],
            [x, y, z, w],
        ]
    )


def quat_log(q: FloatArray) -> FloatArray:
    """Rotation vector ``(..., 3)`` of unit quaternions (xyzw), angle in [0, pi]."""
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    v = q[..., :3]
    s = np.linalg.norm(v, axis=-1)
    theta = 2.0 * np.arctan2(s, q[..., 3])
    small = s < 1e-12
    with np.errstate(over="ignore", divide="ignore"):  # the branch np.where does not take
        k = np.where(
            small, 2.0 / np.where(q[..., 3] == 0.0, 1.0, q[..., 3]), theta / np.where(small, 1.0, s)
        )
    return np.asarray(v * k[..., None])


def quat_conj(q: FloatArray) -> FloatArray:
    return np.asarray(q * np.array([-1.0, -1.0, -1.0, 1.0]))


def chart(reference: FloatArray, q: FloatArray) -> FloatArray:
    """``e = Log(R_ref R^T)`` for quaternions ``q`` ``(..., 4)``."""
    return quat_log(_qmul(reference, quat_conj(q)))


def chart_one(reference: FloatArray, q: FloatArray) -> FloatArray:
    """:func:`chart` of one quaternion in plain floats (the plan's hot path)."""
    x1, y1, z1, w1 = (float(v) for v in reference)
    x2, y2, z2, w2 = (float(v) for v in q)
    # reference (x) conj(q)
    x = -w1 * x2 + x1 * w2 - y1 * z2 + z1 * y2
    y = -w1 * y2 + x1 * z2 + y1 * w2 - z1 * x2
    z = -w1 * z2 - x1 * y2 + y1 * x2 + z1 * w2
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    k = 2.0 / (w if w != 0.0 else 1.0) if s < 1e-12 else 2.0 * math.atan2(s, w) / s
    return np.array([x * k, y * k, z * k])


def unchart(reference: FloatArray, e: FloatArray) -> FloatArray:
    """``R = Exp(-e) R_ref`` as quaternions (inverse of :func:`chart`), sign-continuous."""
    return np.asarray(quat_exp(-e) @ right_product_matrix(reference))


def unchart_one(reference: FloatArray, e: FloatArray, sign: float = 1.0) -> FloatArray:
    """:func:`unchart` for one rotation vector, in plain floats (the ``step`` hot path)."""
    ex, ey, ez = -float(e[0]), -float(e[1]), -float(e[2])
    theta = math.sqrt(ex * ex + ey * ey + ez * ez)
    k = 0.5 - theta * theta / 48.0 if theta < 1e-6 else math.sin(0.5 * theta) / theta
    x1, y1, z1, w1 = ex * k, ey * k, ez * k, math.cos(0.5 * theta)
    x2, y2, z2, w2 = (float(v) for v in reference)
    out = np.array(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
    )
    return np.asarray(out * (sign / math.sqrt(float(out @ out))))


# -- public types -----------------------------------------------------------------------
@dataclass(frozen=True)
class OrientationTrajectory:
    """A sampled orientation rollout: quaternions xyzw ``(N, 4)``, spatial rates ``(N, 3)``."""

    times: FloatArray
    quaternions: FloatArray
    angular_velocities: FloatArray
    angular_accelerations: FloatArray
    #: the rotation vectors ``e`` the DMP ran on, and their rates (for diagnostics)
    log_errors: FloatArray


class OrientationState(NamedTuple):
    """State of an online orientation rollout; advance it with :meth:`OrientationDMP.step`.

    ``core`` is the linear DMP state in the log chart (``core.x`` is ``e``).
    """

    core: _linear.LinearState
    reference: FloatArray  # R_ref as xyzw
    sign: float  # +1 or -1: keeps the output in the caller's hemisphere

    @property
    def t(self) -> float:
        return self.core.t

    @property
    def quaternion(self) -> FloatArray:
        return unchart_one(self.reference, self.core.zu[0], self.sign)

    @property
    def angular_velocity(self) -> FloatArray:
        return angular_kinematics(self.core.zu[0], self.core.zu[1], self.core.xdd)[0]

    @property
    def angular_acceleration(self) -> FloatArray:
        return angular_kinematics(self.core.zu[0], self.core.zu[1], self.core.xdd)[1]

    @property
    def goal(self) -> FloatArray:
        """The filtered goal orientation (xyzw) the system is currently pulled to."""
        return unchart_one(self.reference, self.core.goal, self.sign)


def log_chart_of_demo(quaternions_xyzw: ArrayLike, n: int) -> tuple[FloatArray, FloatArray]:
    """Validated, sign-continuous quaternions ``(n, 4)`` and their chart ``e`` at the last one.

    Raises if the demo passes through the far side of its final orientation, where the
    chart is singular.
    """
    q = make_quaternions_continuous(check_unit_quaternions("quaternions", quaternions_xyzw, n))
    e = chart(q[-1], q)
    angles = np.linalg.norm(e, axis=1)
    jumps = np.linalg.norm(np.diff(e, axis=0), axis=1) > 0.5 * math.pi
    worst = int(np.argmax(angles))
    if angles[worst] > MAX_ANGLE_FROM_GOAL or np.any(jumps):
        if np.any(jumps):
            worst = int(np.argmax(jumps)) + 1
        raise ValidationError(
            f"quaternions: at index {worst} the demo is "
            f"{np.degrees(angles[worst]):.1f} deg away from its final orientation and "
            "passes through the far side (180 deg); the orientation DMP needs every "
            "sample less than 180 deg from the goal: split the demonstration into "
            "shorter segments"
        )
    e[-1] = 0.0
    return q, e


def check_unit_quaternions(name: str, quaternions: ArrayLike, n: int | None = None) -> FloatArray:
    q = check_shape(name, quaternions, (n, 4))
    return check_quaternions(name, q)


def _one_quaternion(name: str, q: ArrayLike) -> FloatArray:
    return check_quaternions(name, check_shape(name, q, (4,)))


def orientation_outputs(
    reference: FloatArray, start: FloatArray, e: FloatArray, ed: FloatArray, edd: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Quaternions (in ``start``'s hemisphere), angular velocities and accelerations of a
    rollout ``e``, ``ed``, ``edd`` ``(N, 3)`` in the chart at ``reference``."""
    omega, omega_dot = angular_kinematics(e, ed, edd)
    return unchart_near(reference, start, e), omega, omega_dot


def unchart_near(reference: FloatArray, start: FloatArray, e: FloatArray) -> FloatArray:
    """:func:`unchart` of ``e`` ``(N, 3)``, sign-flipped so the first row is in ``start``'s
    hemisphere (continuous: Exp is continuous in e)."""
    q = unchart(reference, e)
    return -q if float(q[0] @ start) < 0.0 else q


def hemisphere(reference: FloatArray, e0: FloatArray, start: FloatArray) -> float:
    """+1 or -1: the sign that puts ``unchart(reference, e0)`` in ``start``'s hemisphere."""
    return 1.0 if float(unchart_one(reference, e0) @ start) >= 0.0 else -1.0


class OrientationDMP(LinearDMP):
    """Discrete DMP for orientations given as unit quaternions in xyzw order.

    Same hyperparameters as :class:`~tooluse.dmp.PositionDMP`. Learned attributes:
    ``start_`` and ``goal_`` (xyzw), ``duration_``, ``dt_``, ``weights_`` ``(n_basis, 3)``.
    """

    _start: FloatArray | None = None  # the demo's first and last quaternion (xyzw)
    _goal: FloatArray | None = None

    @property
    def start_(self) -> FloatArray:
        self.model_  # noqa: B018 - raises if unfitted
        assert self._start is not None
        return self._start

    @property
    def goal_(self) -> FloatArray:
        self.model_  # noqa: B018
        assert self._goal is not None
        return self._goal

    @property
    def goal_angular_velocity_(self) -> FloatArray:
        """The demo's angular velocity at its end, as the fitted DMP reproduces it."""
        return np.asarray(-self.model_.goal_velocity)

    def fit(self, times: ArrayLike, quaternions_xyzw: ArrayLike) -> Self:
        """Learn from ``times`` ``(N,)`` s and unit quaternions ``(N, 4)`` xyzw.

        Sign flips (``q`` and ``-q`` are one rotation) are removed before learning.
        """
        t = check_times(times)
        q, e = log_chart_of_demo(quaternions_xyzw, len(t))
        self._set_model(_linear.fit(self._p, t, e), q)
        return self

    def _set_model(self, model: _linear.LinearModel, q: FloatArray) -> None:
        self._m = model
        self._start = q[0].copy()
        self._goal = q[-1].copy()

    def _resolve(
        self,
        start: ArrayLike | None,
        goal: ArrayLike | None,
        duration: float | None,
        start_angular_velocity: ArrayLike | None,
        goal_angular_velocity: ArrayLike | None,
    ) -> tuple[FloatArray, FloatArray, FloatArray, float, FloatArray, FloatArray]:
        m = self.model_
        q0 = self.start_ if start is None else _one_quaternion("start", start)
        qg = self.goal_ if goal is None else _one_quaternion("goal", goal)
        e0 = m.start if start is None and goal is None else chart(qg, q0)
        tau = self._duration(duration)
        scale = m.duration / tau
        if start_angular_velocity is None:
            v0 = m.start_velocity * scale
        else:
            w0 = _params.angular_velocity("start_angular_velocity", start_angular_velocity)
            v0 = -np.asarray(np.linalg.solve(right_jacobian(e0), w0), dtype=np.float64)
        if goal_angular_velocity is None:
            vg = np.zeros(3)
        else:  # at the goal e = 0 and J_r = I, so de/dt = -omega
            wg = _params.angular_velocity("goal_angular_velocity", goal_angular_velocity)
            vg = -wg - m.goal_velocity * scale
        return q0, qg, e0, tau, v0, vg

    def rollout(
        self,
        start: ArrayLike | None = None,
        goal: ArrayLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        *,
        start_angular_velocity: ArrayLike | None = None,
        goal_angular_velocity: ArrayLike | None = None,
    ) -> OrientationTrajectory:
        """Roll out from quaternion ``start`` to ``goal`` (xyzw); see ``PositionDMP.rollout``."""
        q0, qg, e0, tau, v0, vg = self._resolve(
            start, goal, duration, start_angular_velocity, goal_angular_velocity
        )
        t, e, ed, edd = self._rollout(e0, np.zeros(3), tau, dt, v0, vg)
        return OrientationTrajectory(t, *orientation_outputs(qg, q0, e, ed, edd), e)

    def start_state(
        self,
        start: ArrayLike | None = None,
        goal: ArrayLike | None = None,
        duration: float | None = None,
        *,
        start_angular_velocity: ArrayLike | None = None,
        goal_angular_velocity: ArrayLike | None = None,
    ) -> OrientationState:
        """The state at t = 0 of an online rollout (same arguments as :meth:`rollout`)."""
        q0, qg, e0, tau, v0, vg = self._resolve(
            start, goal, duration, start_angular_velocity, goal_angular_velocity
        )
        core = self._start_state(e0, np.zeros(3), tau, v0, vg)
        return OrientationState(core, qg, hemisphere(qg, e0, q0))

    def step(
        self, state: OrientationState, dt: float, goal: ArrayLike | None = None
    ) -> OrientationState:
        """Advance by ``dt`` s; ``goal`` (xyzw) switches the goal online (filtered in the chart)."""
        self._check_state(state, OrientationState)
        target = None
        if goal is not None:
            target = chart(state.reference, _one_quaternion("goal", goal))
        return OrientationState(self._step(state.core, dt, target), state.reference, state.sign)

    def _learned_extra(self) -> dict[str, Any]:
        assert self._start is not None and self._goal is not None
        return {
            "start_quaternion_xyzw": self._start.tolist(),
            "goal_quaternion_xyzw": self._goal.tolist(),
        }

    def _load_extra(self, learned: dict[str, Any] | None) -> None:
        self._start = self._goal = None
        if learned is None:
            return
        try:
            self._start = _one_quaternion("start_quaternion_xyzw", learned["start_quaternion_xyzw"])
            self._goal = _one_quaternion("goal_quaternion_xyzw", learned["goal_quaternion_xyzw"])
        except KeyError as exc:
            raise FileFormatError(
                f"an OrientationDMP's 'learned' entry lacks {exc}; re-save the model"
            ) from exc


# Rotation is imported for users who want scipy objects from trajectories.
def as_rotations(quaternions: FloatArray) -> Rotation:
    """scipy rotations of ``(N, 4)`` xyzw quaternions (copied: scipy needs writable input)."""
    return Rotation.from_quat(np.array(quaternions, dtype=np.float64, copy=True))
