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
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LearnedSegment:
        """From :meth:`to_dict`; ``follow`` and ``joints`` are optional (schema 1 has none)."""
        follow, joints = d.get("follow"), d.get("joints")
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
        )
