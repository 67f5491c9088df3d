"""Frames chosen by the data: in which frame does a segment's goal vary least across demos?

With several demonstrations at different action points, the frame a motion belongs to is
what stays put. For each motion segment and each candidate frame

* ``"action"``: the demonstration's action point P;
* ``"tool"``: the other arm's hand (it holds the tool) where the segment starts -- only for
  the button arm's segments;
* ``"base"``: the robot's base frame;
* ``"start"``: the segment arm's start pose (where its first segment begins),

the goal of every demonstration is expressed in that frame, ``F_d^-1 @ goal_d``, and its
*spread* measured: position ``sigma_p`` (RMS distance from the mean position, m) and
orientation ``sigma_r`` (RMS angle from the chordal mean orientation, rad), combined as

    score = sqrt(sigma_p^2 + (ANGLE_LENGTH * sigma_r)^2),   ANGLE_LENGTH = 0.1 m/rad

(an angle error moves a point 10 cm away, about a hand tool's size, by ``0.1 * angle``:
1 deg weighs as 1.75 mm). The frame with the lowest score wins when it is *clearly* lower:
every other candidate scores more than ``CLEAR_RATIO = 2`` times ``max(best, SPREAD_FLOOR)``
(``SPREAD_FLOOR = 1 mm``: below it differences are recording noise). Otherwise there is no
clear winner -- typically two frames that coincide in the data, such as ``base`` and
``start`` when every demonstration starts from the same neutral pose, or ``action`` and
``tool`` when the tool arm puts the tool exactly at P -- and the segment falls back to the
rule (:mod:`tooluse.model.frames`), which the reason says. The whole comparison is
recorded (:class:`FrameChoice`, ``LearnedSegment.frame_choice`` in the model file).

The ``robust`` learning configuration (``choose(..., prefer_best=True)``) does not fall
back to a rule's frame that the data rule out: when the rule's frame scores more than
``RULE_FAR_RATIO = 3`` times the best *and* more than ``RULE_FAR_MARGIN = 5 mm`` above
it, the best-scoring of the tied frames is used, and the reason says so (three
demonstrations from one neutral pose whose retreat ends at a pose fixed in the base frame:
``base`` and ``start`` tie at 0.2 / 0.3 mm, the rule's ``action`` 208 mm worse: ``base``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from tooluse.frames import FloatArray
from tooluse.model._kernels import _CONJ, _qmul_rows

#: m per rad: the weight of the orientation spread in a candidate's score.
ANGLE_LENGTH = 0.1
#: A winner's score must be below every other candidate's by this factor.
CLEAR_RATIO = 2.0
#: m: scores are compared as ``max(score, SPREAD_FLOOR)`` (noise level of a recording).
SPREAD_FLOOR = 1e-3
#: robust: the rule's frame is given up when its score exceeds the best's this many times
RULE_FAR_RATIO = 3.0
#: m, ... and exceeds it by more than this.
RULE_FAR_MARGIN = 5e-3
#: Candidate frames, in the order they are listed.
CANDIDATES: tuple[str, ...] = ("action", "tool", "base", "start")


def mean_quaternion(quats: FloatArray) -> FloatArray:
    """The chordal L2 mean of unit quaternions ``(D, 4)`` (sign-invariant): the principal
    eigenvector of ``sum q q^T``, with the sign of the first."""
    m = quats.T @ quats
    _, vecs = np.linalg.eigh(m)
    q = vecs[:, -1]
    if float(q @ quats[0]) < 0.0:
        q = -q
    out: FloatArray = q / np.linalg.norm(q)
    return out


def angles_from(mean: FloatArray, quats: FloatArray) -> FloatArray:
    """Angles (rad) of ``mean^-1 (x) q`` for every row of ``quats``."""
    rx, ry, rz, rw = _qmul_rows(np.broadcast_to(mean * _CONJ, quats.shape), quats).T
    out: FloatArray = 2.0 * np.arctan2(np.sqrt(rx * rx + ry * ry + rz * rz), np.abs(rw))
    return out


@dataclass(frozen=True)
class Spread:
    """How much a goal varies across demonstrations in one frame."""

    position: float  #: m, RMS distance from the mean position
    angle: float  #: rad, RMS angle from the mean orientation
    mean_position: FloatArray
    mean_quaternion: FloatArray

    @property
    def score(self) -> float:
        """m: ``sqrt(position^2 + (ANGLE_LENGTH * angle)^2)``."""
        return math.hypot(self.position, ANGLE_LENGTH * self.angle)

    def to_dict(self) -> dict[str, float]:
        return {"position_m": self.position, "angle_rad": self.angle, "score_m": self.score}


def spread(positions: FloatArray, quaternions: FloatArray) -> Spread:
    """The :class:`Spread` of poses ``(D, 3)``, ``(D, 4)``."""
    p = np.asarray(positions, dtype=np.float64)
    q = np.asarray(quaternions, dtype=np.float64)
    mp = p.mean(axis=0)
    mq = mean_quaternion(q)
    sp = float(np.sqrt(np.mean(np.sum((p - mp) ** 2, axis=1))))
    sa = float(np.sqrt(np.mean(angles_from(mq, q) ** 2)))
    return Spread(sp, sa, mp, mq)


@dataclass(frozen=True)
class FrameChoice:
    """The data's verdict on one segment's frame."""

    frame: str  #: the frame used (the winner, or the rule's frame when there is none)
    rule: str  #: the rule's frame
    clear: bool  #: whether the data had a clear winner
    best: str  #: the lowest-scoring candidate
    spreads: Mapping[str, Spread]
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "frame": self.frame,
            "rule": self.rule,
            "clear": self.clear,
            "best": self.best,
            "reason": self.reason,
            "angle_length_m_per_rad": ANGLE_LENGTH,
            "clear_ratio": CLEAR_RATIO,
            "spread_floor_m": SPREAD_FLOOR,
            "candidates": {k: v.to_dict() for k, v in self.spreads.items()},
        }


def _describe(spreads: Mapping[str, Spread]) -> str:
    return ", ".join(
        f"{k} {v.position * 1000:.1f} mm/{math.degrees(v.angle):.1f} deg"
        for k, v in sorted(spreads.items(), key=lambda kv: kv[1].score)
    )


def choose(
    goals: Mapping[str, tuple[FloatArray, FloatArray]],
    rule: str,
    *,
    clear_ratio: float = CLEAR_RATIO,
    floor: float = SPREAD_FLOOR,
    prefer_best: bool = False,
) -> FrameChoice:
    """Choose among candidate frames from the goals expressed in each.

    Args:
        goals: per candidate frame, the demonstrations' goals in it: positions ``(D, 3)``
            and quaternions ``(D, 4)``.
        rule: the rule's frame, used when there is no clear winner.
        prefer_best: the robust configuration's tie rule (see the module doc): a rule's
            frame far worse than the best gives way to the best of the tied frames.
    """
    spreads = {k: spread(p, q) for k, (p, q) in goals.items()}
    ranked = sorted(spreads, key=lambda k: spreads[k].score)
    best = ranked[0]
    level = max(spreads[best].score, floor)
    rivals = [k for k in ranked[1:] if spreads[k].score <= clear_ratio * level]
    text = _describe(spreads)
    if not rivals:
        return FrameChoice(best, rule, True, best, spreads,
                           f"data: the goal varies least in the {best} frame ({text})")
    tied = " / ".join([best, *rivals])
    if prefer_best and rule in spreads and rule not in (best, *rivals):
        worst, top = spreads[rule].score, spreads[best].score
        if worst > RULE_FAR_RATIO * top and worst - top > RULE_FAR_MARGIN:
            return FrameChoice(
                best, rule, False, best, spreads,
                f"data: no clear winner ({tied} within x{clear_ratio:g}; {text}); the rule's "
                f"{rule} frame is {(worst - top) * 1000:.1f} mm worse (> x{RULE_FAR_RATIO:g} "
                f"and > {RULE_FAR_MARGIN * 1000:g} mm): robust takes the best tied frame, "
                f"{best}")
    how = "the rule's frame is among them" if rule in (best, *rivals) else "falls back to the rule"
    return FrameChoice(rule, rule, False, best, spreads,
                       f"data: no clear winner ({tied} within x{clear_ratio:g}; {text}); "
                       f"{how}: {rule}")
