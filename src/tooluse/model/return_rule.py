"""The return rule: how a retreat after an interaction is replayed for a new action point.

A button arm's retreat (``mp1.after``: from the button back to the arm's start pose) is
learned in the base frame (``frame="start"``): its goal is a fixed pose of the robot, not of
the tool. Replayed from a start moved with the tool (P' != P), the DMP's start term
``-K (g - x0) s`` dies out with the phase (``alpha = 12``: within the first 5-10 % of the
motion), and the DMP is translation-equivariant only as a whole, start *and* goal: with the
goal held where it was, the rollout falls back onto the demonstration's absolute path, through
where the tool *was*, while the hand is still next to where the tool *is*. Learning the
segment in the action frame instead moves the path with the tool but then its goal moves too,
and the arm does not return to its start pose.

``return_rule="follow-tool"`` blends the two:

* A, the segment's DMP learned in the action frame, started from where the arm is (in P')
  and going to the demonstrated goal in the action frame, mapped to the base frame by P':
  the demonstrated retreat, rigidly moved with the tool;
* B, the base-frame rollout of ``return_rule="base"`` (goal: the arm's start pose);
* weight ``w(s)`` on A: 1 while the demonstrated hand is within the *release clearance*
  ``r`` of where it left the button (its distance profile ``d(s)``, running maximum, in the
  action frame), 0 once it is ``2 r`` away, and the minimum-jerk step of ``(d - r) / r``
  in between; position ``w A + (1 - w) B``, orientation ``slerp(B, A, w)``.

So the hand withdraws from the tool exactly as demonstrated relative to the tool, and only
then bends over to the base-frame return, which ends where B ends (at the arm's start pose).
When the demonstrated hand never gets ``2 r`` away, ``w`` is additionally brought to 0 by a
minimum-jerk ramp over the last :data:`FORCED_RELEASE_FRACTION` of the segment.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from scipy.interpolate import PchipInterpolator

from tooluse.baseline import min_jerk
from tooluse.dmp.orientation import quat_exp, quat_log
from tooluse.errors import ValidationError
from tooluse.frames import FloatArray
from tooluse.model._kernels import _CONJ, _qmul_rows
from tooluse.model.phase import PHASE_SAMPLES, phase_grid, resample

ReturnRule = Literal["follow-tool", "base"]
RETURN_RULES: tuple[str, ...] = ("follow-tool", "base")
#: m, the release clearance when neither ``learn()`` nor the demonstration gives one.
DEFAULT_RELEASE_CLEARANCE = 0.06
#: Last fraction of a segment over which ``w`` is ramped to 0 when the demonstrated hand
#: never gets ``2 r`` away from where the segment started.
FORCED_RELEASE_FRACTION = 0.25


def check_return_rule(value: object) -> str:
    if value not in RETURN_RULES:
        raise ValidationError(
            f"return_rule must be one of {list(RETURN_RULES)} or None (the model's default), "
            f"got {value!r}"
        )
    return str(value)


def check_release_clearance(value: object, name: str = "release_clearance") -> float:
    """A release clearance in metres: finite, > 0 and < 1 m."""
    try:
        r = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        r = math.nan
    if isinstance(value, bool) or not math.isfinite(r) or not 0.0 < r < 1.0:
        raise ValidationError(
            f"{name} must be a finite distance in metres with 0 < r < 1, got {value!r}; it is "
            "how far the hand withdraws from where it left the button before the return stops "
            f"following the tool (default {DEFAULT_RELEASE_CLEARANCE} m)"
        )
    return r


def resolve_release_clearance(value: object, metadata: Mapping[str, Any]) -> float:
    """``value``, else the demonstration's ``metadata["release_clearance"]``, else
    :data:`DEFAULT_RELEASE_CLEARANCE`, validated."""
    if value is not None:
        return check_release_clearance(value)
    if metadata.get("release_clearance") is not None:
        return check_release_clearance(
            metadata["release_clearance"], "demo.metadata['release_clearance']"
        )
    return DEFAULT_RELEASE_CLEARANCE


def release_profile(times: FloatArray, positions: FloatArray, n: int = PHASE_SAMPLES) -> (
    FloatArray
):
    """``d(s)`` on the phase grid: the running maximum of the hand's distance (m) from its
    position at the segment's first sample (``positions`` in the action frame)."""
    d = np.maximum.accumulate(np.linalg.norm(positions - positions[0], axis=1))
    out: FloatArray = resample(times, d[:, None], n)[:, 0]
    return out


class ReleaseWeight:
    """``w(s)`` and ``dw/ds`` of one segment's distance profile for a clearance ``r``.

    ``d(s)`` is interpolated by a monotone cubic (PCHIP: C1, no overshoot, so ``w`` is smooth
    and never increases); the grid values are reproduced exactly.
    """

    def __init__(self, distance: FloatArray, release_clearance: float) -> None:
        self.distance = distance
        self.r = float(release_clearance)
        self._d = PchipInterpolator(phase_grid(len(distance)), distance)
        #: the hand never gets 2 r away: w is ramped to 0 over the end of the segment
        self.forced = bool(distance[-1] < 2.0 * self.r)

    def __call__(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        d = self._d(u)
        dd = self._d(u, 1)
        m, dm = min_jerk((d - self.r) / self.r)  # clipped to [0, 1], dm = 0 outside
        w = 1.0 - m
        dw = -dm * dd / self.r
        if self.forced:
            a = FORCED_RELEASE_FRACTION
            mt, dmt = min_jerk((u - (1.0 - a)) / a)
            taper = 1.0 - mt
            dw = dw * taper - w * dmt / a
            w = w * taper
        return np.asarray(w), np.asarray(dw)


def _rotate_rows(q: FloatArray, v: FloatArray) -> FloatArray:
    """Rotate rows ``v`` ``(N, 3)`` by unit xyzw quaternions ``q`` ``(N, 4)``."""
    u, w = q[:, :3], q[:, 3:]
    t = 2.0 * np.cross(u, v)
    out: FloatArray = v + w * t + np.cross(u, t)
    return out


def _left_jacobian_apply(phi: FloatArray, v: FloatArray, inverse: bool = False) -> FloatArray:
    """``J_l(phi) v`` (or ``J_l(phi)^-1 v``) for rotation vectors ``phi`` (rows): the left
    Jacobian maps the rate of ``phi`` to the spatial angular velocity of ``Exp(phi)``."""
    theta2 = np.sum(phi * phi, axis=1)
    theta = np.sqrt(theta2)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    c1 = np.cross(phi, v)
    c2 = np.cross(phi, c1)
    if inverse:
        s = np.sin(safe)
        tiny = small | (np.abs(s) < 1e-12)
        c = np.where(
            tiny, 1.0 / 12.0 + theta2 / 720.0,
            1.0 / (safe * safe) - (1.0 + np.cos(safe)) / (2.0 * safe * np.where(tiny, 1.0, s)),
        )
        out: FloatArray = v - 0.5 * c1 + c[:, None] * c2
        return out
    a = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    b = np.where(small, 1.0 / 6.0 - theta2 / 120.0, (safe - np.sin(safe)) / (safe * safe * safe))
    out = v + a[:, None] * c1 + b[:, None] * c2
    return out


def blend(
    t: FloatArray,
    w: FloatArray,
    wdot: FloatArray,
    a: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    b: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Blend rollouts ``a`` and ``b`` (positions, linear velocities, quaternions, angular
    velocities, base frame, on the times ``t``) with weight ``w`` on ``a`` and its rate
    ``wdot`` (1/s).

    Positions ``w pa + (1 - w) pb``, velocities ``w va + (1 - w) vb + wdot (pa - pb)``;
    orientations ``q = qb (x) Exp(w phi)`` with ``phi = Log(qb^-1 (x) qa)`` (slerp from b to
    a, the short way), angular velocities (spatial)
    ``wb + R_b J_l(w phi) (wdot phi + w J_l(phi)^-1 R_b^T (wa - wb))``: the exact derivatives
    of the blended path, no finite differences. Rows with ``w = 1`` are ``a``'s and rows
    with ``w = 0`` are ``b``'s, bit for bit (``a``'s quaternion sign-flipped into ``b``'s
    hemisphere where they disagree).
    """
    pa, va, qa, oa = a
    pb, vb, qb, ob = b
    ww = w[:, None]
    pos = ww * pa + (1.0 - ww) * pb
    vel = ww * va + (1.0 - ww) * vb + wdot[:, None] * (pa - pb)
    qa = np.where((np.einsum("ij,ij->i", qa, qb) < 0.0)[:, None], -qa, qa)  # b's hemisphere
    phi = quat_log(_qmul_rows(qb * _CONJ, qa))
    v = ww * phi
    quat = _qmul_rows(qb, quat_exp(v))
    rel_rate = _left_jacobian_apply(phi, _rotate_rows(qb * _CONJ, oa - ob), inverse=True)
    omega = ob + _rotate_rows(qb, _left_jacobian_apply(v, wdot[:, None] * phi + ww * rel_rate))
    one, zero = w == 1.0, w == 0.0
    quat[one], quat[zero] = qa[one], qb[zero]
    omega[one & (wdot == 0.0)] = oa[one & (wdot == 0.0)]
    omega[zero & (wdot == 0.0)] = ob[zero & (wdot == 0.0)]
    return pos, vel, quat, omega
