"""The learned segment: one replayable part of the model (a motion with its DMP, or a hold)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tooluse import _validate
from tooluse._schema import check_arm
from tooluse.dmp import PoseDMP
from tooluse.errors import ModelError
from tooluse.frames import FloatArray, Pose
from tooluse.model.frames import plan_frame
from tooluse.plan import JOINT_SUFFIXES


@dataclass(frozen=True, eq=False)
class ReturnFollow:
    """What the ``"follow-tool"`` return rule needs of a retreat (see
    :mod:`tooluse.model.return_rule`): the segment learned again in the action frame, and
    the demonstrated hand's distance profile."""

    dmp: PoseDMP  #: the segment's DMP in the action frame (``action_from_ee``)
    start: Pose  #: demonstrated start, action frame
    goal: Pose  #: demonstrated goal, action frame
    #: ``(G,)`` m: running max of the hand's distance from its position at the segment's
    #: start, in the action frame, on the phase grid
    distance: FloatArray

    def __post_init__(self) -> None:
        d = np.asarray(self.distance, dtype=np.float64)
        if d.ndim != 1 or len(d) < 2 or not np.all(np.isfinite(d)) or np.any(np.diff(d) < 0):
            raise ModelError(
                f"a return's distance profile must be a finite, non-decreasing list of >= 2 "
                f"values, got shape {d.shape}; re-learn the model"
            )
        d.setflags(write=False)
        object.__setattr__(self, "distance", d)

    def to_dict(self) -> dict[str, Any]:
        return {
            "start": self.start.to_dict(),
            "goal": self.goal.to_dict(),
            "distance": self.distance.tolist(),
            "dmp": self.dmp.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ReturnFollow:
        return cls(
            dmp=PoseDMP.from_dict(d["dmp"]),
            start=Pose.from_dict(d["start"]),
            goal=Pose.from_dict(d["goal"]),
            distance=np.asarray(d["distance"], dtype=np.float64),
        )


@dataclass(frozen=True, eq=False)
class SegmentVariation:
    """What several demonstrations say about one motion segment (ProMP-style statistics of
    the per-demonstration DMP weights, and the spreads behind the confidence figures)."""

    n_demos: int
    durations: FloatArray  #: ``(D,)`` s, each demonstration's segment duration
    goal_spread: tuple[float, float]  #: (m, rad) RMS spread of the goal in the segment's frame
    path_spread: float  #: m, max over the phase of the paths' RMS distance from their mean
    weight_mean: FloatArray  #: ``(n_basis, 6)`` mean of the per-demonstration weights
    #: ``(D, n_basis, 6)`` per-demonstration weights minus ``weight_mean``; the weights'
    #: covariance is ``sum_d dev_d dev_d^T / (D - 1)`` (rank <= D - 1: kept as this factor)
    weight_deviations: FloatArray

    def __post_init__(self) -> None:
        m = np.asarray(self.weight_mean, dtype=np.float64)
        dev = np.asarray(self.weight_deviations, dtype=np.float64)
        dur = np.asarray(self.durations, dtype=np.float64)
        ok = (m.ndim == 2 and dev.ndim == 3 and dev.shape[1:] == m.shape
              and dev.shape[0] == self.n_demos == len(dur) and self.n_demos >= 1
              and all(np.all(np.isfinite(a)) for a in (m, dev, dur)))
        if not ok:
            raise ModelError(
                f"a segment's variation has inconsistent arrays (weight_mean {m.shape}, "
                f"weight_deviations {dev.shape}, {len(dur)} durations, n_demos "
                f"{self.n_demos}); re-learn the model"
            )
        for a in (m, dev, dur):
            a.setflags(write=False)
        object.__setattr__(self, "weight_mean", m)
        object.__setattr__(self, "weight_deviations", dev)
        object.__setattr__(self, "durations", dur)
        object.__setattr__(self, "goal_spread",
                           (float(self.goal_spread[0]), float(self.goal_spread[1])))
        object.__setattr__(self, "path_spread", float(self.path_spread))

    def weight_covariance(self) -> FloatArray:
        """``(6 n_basis, 6 n_basis)`` sample covariance of the flattened weights (row-major
        ``(n_basis, 6)``); zero for one demonstration."""
        a = self.weight_deviations.reshape(self.n_demos, -1)
        out: FloatArray = a.T @ a / max(self.n_demos - 1, 1)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_demos": self.n_demos,
            "durations": self.durations.tolist(),
            "goal_spread": list(self.goal_spread),
            "path_spread": self.path_spread,
            "weight_mean": self.weight_mean.tolist(),
            "weight_deviations": self.weight_deviations.tolist(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SegmentVariation:
        gs = d["goal_spread"]
        return cls(
            n_demos=int(d["n_demos"]),
            durations=np.asarray(d["durations"], dtype=np.float64),
            goal_spread=(float(gs[0]), float(gs[1])),
            path_spread=float(d["path_spread"]),
            weight_mean=np.asarray(d["weight_mean"], dtype=np.float64),
            weight_deviations=np.asarray(d["weight_deviations"], dtype=np.float64),
        )


def _check_joints(label: str, joints: object) -> FloatArray | None:
    if joints is None:
        return None
    j = np.asarray(joints, dtype=np.float64)
    if j.ndim != 2 or j.shape[1] != len(JOINT_SUFFIXES) or len(j) < 1 or not np.all(
        np.isfinite(j)
    ):
        raise ModelError(
            f"segment {label}: joints must be finite (G, {len(JOINT_SUFFIXES)}) angles on "
            f"the phase grid, got shape {j.shape}; re-learn the model"
        )
    j.setflags(write=False)
    return j


#: The kinds of a learned segment.
SEGMENT_KINDS: tuple[str, ...] = ("motion", "hold")


@dataclass(frozen=True)
class LearnedSegment:
    """One replayable part of the model: a motion (with its DMP) or a hold."""

    index: int
    label: str
    arm: str
    kind: str  #: "motion" or "hold"
    phase: str  #: "full", "before", "during", "after"
    primitive: int
    duration: float  #: demonstrated duration (s)
    gripper_command: float  #: commanded opening during the segment
    frame: str  #: "action", "base" or "start" (see :mod:`tooluse.model.frames`)
    frame_reason: str  #: why this frame was chosen
    start: Pose  #: demonstrated start, in ``frame`` (base frame for "start")
    goal: Pose  #: demonstrated goal, in ``frame`` (base frame for "start")
    demo_t_start: float
    demo_t_end: float
    dmp: PoseDMP | None = field(default=None, compare=False, repr=False)
    #: the follow-tool rule's data (retreats not in the action frame of a "dmp" model)
    follow: ReturnFollow | None = field(default=None, compare=False, repr=False)
    #: ``(G, 7)`` rad: the arm's demonstrated joints s0..w2 on the phase grid, or None
    joints: FloatArray | None = field(default=None, compare=False, repr=False)
    #: frame ``"start"`` learned from several demonstrations: the goal in the arm's start
    #: frame (``start_from_goal``; replayed as ``start' @ start_offset``); None: the goal
    #: is the arm's start pose itself (the rule)
    start_offset: Pose | None = field(default=None, compare=False, repr=False)
    #: several demonstrations: the frame comparison (:class:`~tooluse.model.frame_choice.
    #: FrameChoice` as a dict: every candidate's spread, the rule, why)
    frame_choice: Mapping[str, Any] | None = field(default=None, compare=False, repr=False)
    #: several demonstrations: the weights' statistics and spreads (motions of "dmp" models)
    variation: SegmentVariation | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        label = self.label if isinstance(self.label, str) else _validate.seen(self.label)
        if not isinstance(self.label, str):
            raise ModelError(f"a segment's label must be a string, got {label}")
        check_arm(f"segment {label}: arm", self.arm)
        if not isinstance(self.kind, str) or self.kind not in SEGMENT_KINDS:
            raise ModelError(f"segment {label}: kind must be one of {list(SEGMENT_KINDS)}, got "
                             f"{_validate.seen(self.kind)}")
        for name, kind in (("start", Pose), ("goal", Pose)):
            _validate.check_instance(f"segment {label}: {name}", getattr(self, name), kind)
        if self.dmp is not None:
            _validate.check_instance(f"segment {label}: dmp", self.dmp, PoseDMP)
        if self.follow is not None:
            _validate.check_instance(f"segment {label}: follow", self.follow, ReturnFollow)
        _validate.as_float(f"segment {label}: duration", self.duration, low=0.0, unit="s")
        _validate.as_float(f"segment {label}: gripper_command", self.gripper_command, low=0.0,
                           high=1.0, fix="0 is closed, 1 open")
        object.__setattr__(self, "joints", _check_joints(self.label, self.joints))

    @property
    def plan_frame(self) -> str:
        """The PlanStep frame: ``"action"`` or ``"base"``."""
        return plan_frame(self.frame)

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "label": self.label,
            "arm": self.arm,
            "kind": self.kind,
            "phase": self.phase,
            "primitive": self.primitive,
            "duration": self.duration,
            "gripper_command": self.gripper_command,
            "frame": self.frame,
            "frame_reason": self.frame_reason,
            "start": self.start.to_dict(),
            "goal": self.goal.to_dict(),
            "demo_t_start": self.demo_t_start,
            "demo_t_end": self.demo_t_end,
            "dmp": None if self.dmp is None else self.dmp.to_dict(),
            "follow": None if self.follow is None else self.follow.to_dict(),
            "joints": None if self.joints is None else self.joints.tolist(),
            "start_offset": None if self.start_offset is None else self.start_offset.to_dict(),
            "frame_choice": None if self.frame_choice is None else dict(self.frame_choice),
            "variation": None if self.variation is None else self.variation.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LearnedSegment:
        """From :meth:`to_dict`; ``follow`` and ``joints`` are optional (schema 1 has none),
        so are ``start_offset``, ``frame_choice`` and ``variation`` (schema <= 2 has none)."""
        follow, joints = d.get("follow"), d.get("joints")
        offset, choice, variation = d.get("start_offset"), d.get("frame_choice"), \
            d.get("variation")
        return cls(
            index=int(d["index"]),
            label=str(d["label"]),
            arm=check_arm("segment.arm", d["arm"]),
            kind=str(d["kind"]),
            phase=str(d["phase"]),
            primitive=int(d["primitive"]),
            duration=float(d["duration"]),
            gripper_command=float(d["gripper_command"]),
            frame=str(d["frame"]),
            frame_reason=str(d["frame_reason"]),
            start=Pose.from_dict(d["start"]),
            goal=Pose.from_dict(d["goal"]),
            demo_t_start=float(d["demo_t_start"]),
            demo_t_end=float(d["demo_t_end"]),
            dmp=None if d["dmp"] is None else PoseDMP.from_dict(d["dmp"]),
            follow=None if follow is None else ReturnFollow.from_dict(follow),
            joints=None if joints is None else np.asarray(joints, dtype=np.float64),
            start_offset=None if offset is None else Pose.from_dict(offset),
            frame_choice=None if choice is None else dict(choice),
            variation=None if variation is None else SegmentVariation.from_dict(variation),
        )
