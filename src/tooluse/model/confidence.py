"""How far a new action point P' lies outside what was demonstrated (several demonstrations).

A model learned from D >= 2 demonstrations knows their action points P_1..P_D. For a plan
at P' every segment reports (``plan.metadata["confidence"]``, and ``tooluse plan``):

* ``mahalanobis``: the Mahalanobis distance of P' from the demonstrated action points, on
  the 6-vector ``[position, ANGLE_LENGTH * Log(mean^-1 q)]`` (m; the same weighting of
  orientation as the frame choice, 0.1 m/rad), with the points' sample covariance
  regularised by ``REGULARISATION**2 * I`` (``REGULARISATION = 0.02`` m: three or five
  points span at most a plane or a 4-D subspace, and a P' 2 cm off the demonstrated ones in
  a direction they do not span is still "seen"). 0 at the points' mean; it grows without
  bound with the distance from them; ``<= 1`` roughly means "inside the demonstrated set";
* ``nearest_m``: the distance (m) of P' from the nearest demonstrated action point;
* ``goal_spread_mm`` / ``goal_spread_deg`` and ``path_spread_mm``: how much the segment's goal
  and path varied across the demonstrations in its frame (from
  :class:`~tooluse.model.segments.SegmentVariation`): the demonstrations' own disagreement,
  the figure to read beside the distance;
* ``frame``: the segment's frame (a base- or start-frame goal does not move with P').

Holds report the figures of P' only. Models from one demonstration report nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from tooluse.dmp.orientation import quat_log
from tooluse.frames import FloatArray, Pose
from tooluse.model._kernels import _CONJ, _qmul_rows
from tooluse.model.frame_choice import ANGLE_LENGTH, mean_quaternion
from tooluse.model.segments import LearnedSegment

#: m: the covariance of the demonstrated action points is regularised by this squared.
REGULARISATION = 0.02


def _features(poses: Sequence[Pose], mean_q: FloatArray) -> FloatArray:
    p = np.array([x.position for x in poses])
    q = np.array([x.quaternion for x in poses])
    r = quat_log(_qmul_rows(np.broadcast_to(mean_q * _CONJ, q.shape), q))
    out: FloatArray = np.hstack([p, ANGLE_LENGTH * r])
    return out


def mahalanobis(action_point: Pose, demonstrated: Sequence[Pose]) -> float:
    """Regularised Mahalanobis distance of ``action_point`` from ``demonstrated`` poses."""
    mean_q = mean_quaternion(np.array([x.quaternion for x in demonstrated]))
    f = _features(demonstrated, mean_q)
    mu = f.mean(axis=0)
    cov = np.cov(f, rowvar=False) if len(f) > 1 else np.zeros((6, 6))
    cov = cov + REGULARISATION**2 * np.eye(6)
    x = _features([action_point], mean_q)[0] - mu
    return float(math.sqrt(max(float(x @ np.linalg.solve(cov, x)), 0.0)))


def plan_confidence(
    segments: Sequence[LearnedSegment], action_point: Pose, demonstrated: Sequence[Pose]
) -> dict[str, Any]:
    """The per-segment confidence figures of a plan at ``action_point`` (see module doc)."""
    d_m = mahalanobis(action_point, demonstrated)
    nearest = float(min(np.linalg.norm(action_point.position - x.position)
                        for x in demonstrated))
    out: dict[str, Any] = {
        "n_demos": len(demonstrated),
        "mahalanobis": d_m,
        "nearest_m": nearest,
        "segments": {},
    }
    for s in segments:
        row: dict[str, Any] = {"frame": s.frame, "mahalanobis": d_m, "nearest_m": nearest}
        v = s.variation
        if v is not None:
            row.update({
                "goal_spread_mm": v.goal_spread[0] * 1000.0,
                "goal_spread_deg": math.degrees(v.goal_spread[1]),
                "path_spread_mm": v.path_spread * 1000.0,
            })
        out["segments"][s.label] = row
    return out
