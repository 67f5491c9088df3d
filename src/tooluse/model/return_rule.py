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

from tooluse._validate import is_number, seen
from tooluse.baseline import min_jerk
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
    if not isinstance(value, str) or value not in RETURN_RULES:
        raise ValidationError(
            f"return_rule must be one of {list(RETURN_RULES)} or None (the model's default), "
            f"got {seen(value)}"
        )
    return str(value)


def check_release_clearance(value: object, name: str = "release_clearance") -> float:
    """A release clearance in metres: finite, > 0 and < 1 m."""
    try:
        r = float(value) if is_number(value) else math.nan  # type: ignore[arg-type]
    except OverflowError:
        r = math.nan
    if not math.isfinite(r) or not 0.0 < r < 1.0:
        raise ValidationError(
            f"{name} must be a finite distance in metres with 0 < r < 1, got {seen(value)}; it is "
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
    and never increases); the grid values are reproduced exactly. :meth:`on_grid` caches the
    weights per number of samples (they do not depend on P'), as the DMPs cache their forced
    response.
    """

    _CACHE_SIZE = 8

    def __init__(self, distance: FloatArray, release_clearance: float) -> None:
        self.distance = distance
        self.r = float(release_clearance)
        self._d = PchipInterpolator(phase_grid(len(distance)), distance)
        #: the hand never gets 2 r away: w is ramped to 0 over the end of the segment
        self.forced = bool(distance[-1] < 2.0 * self.r)
        self._cache: dict[int, tuple[FloatArray, FloatArray]] = {}

    def __call__(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``w`` and ``dw/ds`` at phases ``u`` in [0, 1]."""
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

    def on_grid(self, n: int) -> tuple[FloatArray, FloatArray]:
        """:meth:`__call__` at ``n`` equally spaced phases from 0 to 1 (cached, read-only)."""
        hit = self._cache.get(n)
        if hit is None:
            if len(self._cache) >= self._CACHE_SIZE:
                self._cache.pop(next(iter(self._cache)))
            w, dw = self(np.linspace(0.0, 1.0, n))
            w.setflags(write=False)
            dw.setflags(write=False)
            hit = self._cache[n] = (w, dw)
        return hit


def weight_support(w: FloatArray) -> tuple[int, int]:
    """``(k, n)``: ``w == 1`` on rows ``[0, k)`` (the leading run) and ``w == 0`` on rows
    ``[n, N)`` (the trailing run); only rows ``[k, n)`` need blending, and A only rows
    ``[0, n)``."""
    below = np.flatnonzero(w != 1.0)
    positive = np.flatnonzero(w != 0.0)
    k = int(below[0]) if below.size else len(w)
    n = int(positive[-1]) + 1 if positive.size else 0
    return min(k, n), n


def _slerp_rates(
    qb: FloatArray, qa: FloatArray, ob: FloatArray, oa: FloatArray, w: FloatArray,
    wdot: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """``q = qb (x) Exp(w phi)``, ``phi = Log(qb^-1 (x) qa)`` (the short way), and its exact
    spatial angular velocity.

    With ``J_l`` the left Jacobian of SO(3), ``omega = ob + R_b J_l(w phi) (wdot phi + w phi')``
    and ``phi' = J_l(phi)^-1 R_b^T (oa - ob)``. ``J_l(w phi) phi = phi``, and ``J_l(w phi)
    J_l(phi)^-1`` is one polynomial ``I + A K + B K^2`` in ``K = [phi / theta]x``, so with
    ``psi = R_b phi`` (angle ``theta``) and ``d = oa - ob``:
    ``omega = ob + wdot psi + w (d + (A / theta) psi x d + (B / theta^2) psi x (psi x d))``.
    Rows of ``(m, 4)`` / ``(m, 3)`` arrays, on component vectors (the blend runs in every
    plan: few numpy operations).
    """
    bx, by, bz, bw = qb.T
    # r = conj(qb) (x) qa, in the hemisphere w >= 0
    rx, ry, rz, rw = _qmul_rows(qb * _CONJ, qa).T
    sgn = np.where(rw < 0.0, -1.0, 1.0)
    sn = np.sqrt(rx * rx + ry * ry + rz * rz)
    theta = 2.0 * np.arctan2(sn, rw * sgn)
    # the blended orientation qb (x) Exp(w phi), Exp(w phi) = (sin(w theta / 2) r_v / |r_v|,
    # cos(w theta / 2)) with r_v the vector part of r
    wt = w * theta
    small = sn < 1e-12
    e = np.where(small, w * sgn, np.sin(0.5 * wt) * sgn / np.where(small, 1.0, sn))
    quat = _qmul_rows(qb, np.stack([rx * e, ry * e, rz * e, np.cos(0.5 * wt)], axis=1))
    # psi = R_b phi = (2 theta / |r_v|) R_b r_v (sign-corrected), rotated as v + 2 w t + u x t
    k = np.where(small, 2.0 * sgn, theta * sgn / np.where(small, 1.0, sn))
    vx, vy, vz = rx * k, ry * k, rz * k
    tx, ty, tz = 2.0 * (by * vz - bz * vy), 2.0 * (bz * vx - bx * vz), 2.0 * (bx * vy - by * vx)
    sx = vx + bw * tx + by * tz - bz * ty
    sy = vy + bw * ty + bz * tx - bx * tz
    sz = vz + bw * tz + bx * ty - by * tx
    # J_l(s n) = I + a1 K + b1 K^2 (s = w theta), J_l(theta n)^-1 = I + a2 K + b2 K^2;
    # with K^3 = -K their product is I + A K + B K^2
    flat = theta < 1e-4
    th = np.where(flat, 1.0, theta)
    wts = np.where(flat, 1.0, wt)
    a1 = np.where(wt < 1e-4, 0.5 * wt, (1.0 - np.cos(wts)) / np.where(wt < 1e-4, 1.0, wts))
    b1 = np.where(wt < 1e-4, wt * wt / 6.0, 1.0 - np.sin(wts) / np.where(wt < 1e-4, 1.0, wts))
    half = 0.5 * th
    a2 = -0.5 * theta
    b2 = np.where(flat, theta * theta / 12.0, 1.0 - half * np.cos(half) / np.sin(half))
    big_a = a1 + a2 - a1 * b2 - a2 * b1
    big_b = b1 + b2 + a1 * a2 - b1 * b2
    # alpha = A / theta, beta = B / theta^2, their limits as theta -> 0
    alpha = np.where(flat, 0.5 * (w - 1.0), big_a / th)
    beta = np.where(flat, w * w / 6.0 + 1.0 / 12.0 - 0.25 * w, big_b / (th * th))
    dx, dy, dz = oa[:, 0] - ob[:, 0], oa[:, 1] - ob[:, 1], oa[:, 2] - ob[:, 2]
    cx, cy, cz = sy * dz - sz * dy, sz * dx - sx * dz, sx * dy - sy * dx
    ccx, ccy, ccz = sy * cz - sz * cy, sz * cx - sx * cz, sx * cy - sy * cx
    omega = np.stack([
        ob[:, 0] + wdot * sx + w * (dx + alpha * cx + beta * ccx),
        ob[:, 1] + wdot * sy + w * (dy + alpha * cy + beta * ccy),
        ob[:, 2] + wdot * sz + w * (dz + alpha * cz + beta * ccz),
    ], axis=1)
    return quat, omega


def blend(
    t: FloatArray,
    w: FloatArray,
    wdot: FloatArray,
    a: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    b: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Blend rollouts ``a`` and ``b`` (positions, linear velocities, quaternions, angular
    velocities, base frame) with weight ``w`` on ``a`` and its rate ``wdot`` (1/s), both
    given on the times ``t`` of ``b``; ``a`` may be cut to the rows where ``w > 0`` (``w``
    never increases, so that is a prefix).

    Positions ``w pa + (1 - w) pb``, velocities ``w va + (1 - w) vb + wdot (pa - pb)``;
    orientations ``q = qb (x) Exp(w phi)`` with ``phi = Log(qb^-1 (x) qa)`` (slerp from b to
    a, the short way), angular velocities (spatial)
    ``wb + R_b J_l(w phi) (wdot phi + w J_l(phi)^-1 R_b^T (wa - wb))``: the exact derivatives
    of the blended path, no finite differences. The leading rows with ``w = 1`` are ``a``'s
    and the trailing rows with ``w = 0`` are ``b``'s, bit for bit (``a``'s quaternion
    sign-flipped into ``b``'s hemisphere where they disagree); there ``dw/dt = 0`` (see
    :class:`ReleaseWeight`), and every row between is blended by the formulas.
    """
    pa, va, qa, oa = a
    pb, vb, qb, ob = b
    k, n = weight_support(w)  # rows [0, k): w = 1, [k, n): blended, [n, N): w = 0
    if len(pa) < n or len(t) != len(pb) or len(w) != len(pb):
        raise ValueError("blend: a must cover every row where w > 0, b and w every row of t")
    pa, va, qa, oa = pa[:n], va[:n], qa[:n], oa[:n]
    pos, vel, quat, omega = pb.copy(), vb.copy(), qb.copy(), ob.copy()
    flip = np.einsum("ij,ij->i", qa, qb[:n]) < 0.0
    qa = np.where(flip[:, None], -qa, qa)  # b's hemisphere
    pos[:k], vel[:k], quat[:k], omega[:k] = pa[:k], va[:k], qa[:k], oa[:k]
    if n > k:
        mid = slice(k, n)
        ww, wd = w[mid, None], wdot[mid, None]
        pam, pbm, qbm = pa[mid], pb[mid], qb[mid]
        pos[mid] = ww * pam + (1.0 - ww) * pbm
        vel[mid] = ww * va[mid] + (1.0 - ww) * vb[mid] + wd * (pam - pbm)
        quat[mid], omega[mid] = _slerp_rates(qbm, qa[mid], ob[mid], oa[mid], w[mid], wdot[mid])
    return pos, vel, quat, omega
