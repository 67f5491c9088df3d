"""The tool-use model (paper Sec. III.C): one pose DMP per motion segment, in temporal order.

``ToolUse_X := {M(i, T'_i)_tau, S_i}``: the segmentation (:mod:`tooluse.segment`) gives
the temporal order of the arms' primitives and their gripper commands; each motion
segment gets a :class:`~tooluse.dmp.PoseDMP` learned in the frame where its goal is
expressed; each ``during`` part is a hold of constant, demonstrated duration.

Frame rule (recorded per segment in ``LearnedSegment.frame`` / ``frame_reason``,
overridable with ``learn(..., frames={"mp1.after": "action"})``):

* a motion whose goal is within ``return_tolerance`` (default 3 cm and 10 deg) of its
  arm's demonstrated start pose (where the arm's first segment begins), and whose own
  start is not, *returns the arm to its starting (neutral) pose*: it is learned in the
  robot base frame and on replay goes to the arm's start pose of the plan
  (``frame="start"``);
* every other motion is learned in the action-point frame (``action_from_ee`` with the
  demonstrated P), so on replay for P' its goal is ``P' @ action_from_ee`` in full SE(3)
  and its path turns and moves with P'.

Override values: ``"action"``, ``"base"`` (goal fixed in the base frame where it was
demonstrated) and ``"start"`` (base frame, goal = the arm's start pose of the plan).

Replay (:meth:`ToolUseModel.plan`): the DMP of a segment starts from the arm's *current*
pose in the plan (its start pose, or where its previous segment ended), so consecutive
segments chain without jumps; idle time of the demonstration is left out; the arm that is
not scheduled holds its pose and gripper command.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from tooluse._atomic import atomic_write_text
from tooluse._schema import ARMS, TOOLS, check_arm, check_schema, other_arm
from tooluse.baseline import straight_line_arrays
from tooluse.demo import Demonstration
from tooluse.dmp import PoseDMP
from tooluse.dmp.orientation import (
    angular_velocity,
    hemisphere,
    quat_exp,
    right_product_matrix,
    unchart_near,
    unchart_one,
)
from tooluse.errors import FileFormatError, ModelError, ToolUseError, ValidationError
from tooluse.frames import FloatArray, Pose, make_quaternions_continuous
from tooluse.plan import ArmPlan, Plan, PlanStep
from tooluse.segment import Segmentation, SegmentOptions, segment

MODEL_SCHEMA_VERSION = 1
Method = Literal["dmp", "sequential-cartesian", "sequential-joint"]
METHODS: tuple[str, ...] = ("dmp", "sequential-cartesian", "sequential-joint")
FrameName = Literal["action", "base", "start"]
FRAMES: tuple[str, ...] = ("action", "base", "start")
#: Default plan time step (s).
DEFAULT_DT = 0.01
#: A DMP needs this many samples; shorter motions are resampled (linear/slerp) to it.
_MIN_FIT_SAMPLES = 5


def check_method(method: object) -> str:
    if method not in METHODS:
        raise ValidationError(f"method must be one of {list(METHODS)}, got {method!r}")
    return str(method)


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
    frame: str  #: "action", "base" or "start" (see the module docstring)
    frame_reason: str  #: why this frame was chosen
    start: Pose  #: demonstrated start, in ``frame`` (base frame for "start")
    goal: Pose  #: demonstrated goal, in ``frame`` (base frame for "start")
    demo_t_start: float
    demo_t_end: float
    dmp: PoseDMP | None = field(default=None, compare=False, repr=False)

    @property
    def plan_frame(self) -> str:
        """The PlanStep frame: ``"action"`` or ``"base"``."""
        return "action" if self.frame == "action" else "base"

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
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LearnedSegment:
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
        )


def _grid(duration: float, dt: float) -> FloatArray:
    """Uniform times from 0 to exactly ``duration`` with a step no larger than ``dt``."""
    n = max(1, math.ceil(duration / dt - 1e-9))
    return np.linspace(0.0, duration, n + 1)


_ZERO1 = np.zeros(1)
_ZERO1.setflags(write=False)


@dataclass
class _Chunk:
    """One segment of a plan being assembled: the scheduled arm's rows (a held pose as
    ``(3,)`` / ``(4,)`` with no velocities) and what the other arm holds."""

    arm: str
    t: FloatArray
    pos: FloatArray
    quat: FloatArray
    vel: FloatArray | None
    omega: FloatArray | None
    grip: dict[str, float]
    hold: dict[str, tuple[FloatArray, FloatArray]]


@dataclass(frozen=True)
class _Pending:
    """A DMP segment's log-chart rollout, mapped to quaternions and rates in one batch."""

    chunk: int
    reference: FloatArray
    sign: float
    in_action: bool
    e: FloatArray
    ed: FloatArray
    edd: FloatArray
    start_quaternion: FloatArray  #: where the arm is (base frame)


def _map_orientations(
    pending: list[_Pending], chunks: list[_Chunk], ap_rot: FloatArray, ap_lprod: FloatArray
) -> None:
    """Quaternions and angular velocities (base frame) of all DMP segments at once.

    ``q = ap (x) Exp(-e) (x) q_ref`` is one 4x4 product per segment after a batched
    ``Exp``; the angular velocities come from one batched :func:`angular_velocity`.
    """
    e = np.concatenate([p.e for p in pending])
    omega_all = angular_velocity(e, np.concatenate([p.ed for p in pending]))
    q_all = quat_exp(-e)
    k = 0
    for p in pending:
        n = len(p.e)
        c = chunks[p.chunk]
        m = right_product_matrix(p.reference) * p.sign
        omega = omega_all[k : k + n]
        if p.in_action:
            m = m @ ap_lprod.T
            omega = omega @ ap_rot.T
        quat = q_all[k : k + n] @ m
        quat[0] = p.start_quaternion  # drop the round-off of the frames
        c.quat, c.omega = quat, omega
        k += n


def _qmul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product of two xyzw quaternions."""
    return np.asarray(_left_product(a) @ b)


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
    x1, y1, z1, w1 = (float(v) for v in qa)
    x2, y2, z2, w2 = qb.T
    q = np.stack([
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    ], axis=1)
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


def _in_frame(frame: str, ap_inv: Pose, rec: Any, i: int) -> Pose:
    p, q = rec.positions[i], rec.quaternions[i]
    if frame == "action":
        p, q = _compose(ap_inv.position, ap_inv.quaternion, p, q)
    return Pose(p, q)


_CONJ = np.array([-1.0, -1.0, -1.0, 1.0])
_CONJ.setflags(write=False)


def _continuous(q: FloatArray) -> FloatArray:
    """:func:`make_quaternions_continuous`, skipped when no consecutive rows flip sign."""
    if np.any(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0.0):
        return make_quaternions_continuous(q)
    return q


def _rotation_matrix(q: FloatArray) -> FloatArray:
    """Rotation matrix of a unit xyzw quaternion."""
    x, y, z, w = (float(v) for v in q)
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ])


def _left_product(q: FloatArray) -> FloatArray:
    """The 4x4 matrix ``L`` with ``q * p == L @ p`` (Hamilton product, xyzw)."""
    x, y, z, w = (float(v) for v in q)
    return np.array([[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]])


#: Basis sizes tried, in order, by ``n_basis="auto"``.
AUTO_N_BASIS: tuple[int, ...] = (50, 100, 200, 400)
#: Reproduction tolerance of ``n_basis="auto"``: max position error (m), max angle (rad).
DEFAULT_FIT_TOLERANCE: tuple[float, float] = (0.5e-3, math.radians(0.25))


def reproduction_error(
    dmp: PoseDMP, times: FloatArray, positions: FloatArray, quaternions: FloatArray
) -> tuple[float, float]:
    """Max position (m) and angle (rad) error of ``dmp``'s rollout against the demo it fit.

    The rollout (at the demo's mean step) is interpolated to the demo's times: linearly in
    position, by slerp in orientation. A uniformly sampled demo is rolled out at its own
    times, so nothing needs interpolating.
    """
    start, goal = dmp.position.model_, dmp.orientation
    t_out, z, _, _ = dmp.rollout_linear(
        start.start, goal.start_, start.goal, goal.goal_, start.duration, start.dt
    )
    tt = times - times[0]
    q_out = unchart_near(goal.goal_, goal.start_, z[:, 3:])
    if len(t_out) == len(tt) and bool(np.max(np.abs(t_out - tt)) <= 1e-9 * t_out[-1]):
        pos, quat = z[:, :3], q_out
    else:
        pos = np.stack([np.interp(tt, t_out, z[:, k]) for k in range(3)], axis=1)
        quat = Slerp(t_out, Rotation.from_quat(q_out))(
            np.clip(tt, t_out[0], t_out[-1])
        ).as_quat()
    dpos = float(np.max(np.linalg.norm(pos - positions, axis=1)))
    # angle of quat^-1 (x) q, robust near 0: 2 atan2(|vector part|, |scalar part|)
    x1, y1, z1, w1 = quat.T
    x2, y2, z2, w2 = quaternions.T
    rx = w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2
    ry = w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2
    rz = w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2
    rw = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    dang = float(np.max(2.0 * np.arctan2(np.sqrt(rx * rx + ry * ry + rz * rz), np.abs(rw))))
    return dpos, dang


def _fit_pose_dmp(
    t: FloatArray,
    pos: FloatArray,
    quat: FloatArray,
    n_basis: int | str,
    tolerance: tuple[float, float],
    **params: Any,
) -> PoseDMP:
    if n_basis != "auto":
        return PoseDMP(n_basis=int(n_basis), **params).fit(t, pos, quat)
    dmp = None
    continuous = make_quaternions_continuous(quat)
    for n in AUTO_N_BASIS:
        dmp = PoseDMP(n_basis=n, **params).fit(t, pos, quat)
        dpos, dang = reproduction_error(dmp, t, pos, continuous)
        if dpos <= tolerance[0] and dang <= tolerance[1]:
            break
    assert dmp is not None
    return dmp


def _resample(times: FloatArray, pos: FloatArray, quat: FloatArray, n: int) -> tuple[
    FloatArray, FloatArray, FloatArray
]:
    t = np.linspace(times[0], times[-1], n)
    p = np.stack([np.interp(t, times, pos[:, k]) for k in range(3)], axis=1)
    q = Slerp(times, Rotation.from_quat(quat.copy()))(t).as_quat()
    return t, p, q


@dataclass(frozen=True)
class ToolUseModel:
    """A learned tool use: segments in temporal order with their frames, DMPs and holds."""

    tool: str
    tool_arm: str
    method: str  #: the method it was learned for; "dmp" models can also replay baselines
    segments: tuple[LearnedSegment, ...]
    action_point: Pose  #: P of the demonstration
    start_poses: Mapping[str, Pose]  #: each arm's pose where its first segment starts
    initial_gripper: Mapping[str, float]  #: each arm's gripper command at the start
    dmp_params: Mapping[str, Any] = field(default_factory=dict)
    segmentation: Mapping[str, Any] = field(default_factory=dict)  #: options and notes
    source: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.tool not in TOOLS:
            raise ModelError(f"model tool must be one of {list(TOOLS)}, got {self.tool!r}")
        check_arm("tool_arm", self.tool_arm)
        check_method(self.method)
        if not self.segments:
            raise ModelError("a model needs at least one segment; the demonstration had none")
        for s in self.segments:
            if s.frame not in FRAMES:
                raise ModelError(f"segment {s.label} has frame {s.frame!r}; use one of {FRAMES}")
            if self.method == "dmp" and s.kind == "motion" and s.dmp is None:
                raise ModelError(f"segment {s.label} of a 'dmp' model has no DMP")
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "start_poses", {a: self.start_poses[a] for a in ARMS})
        object.__setattr__(self, "initial_gripper",
                           {a: float(self.initial_gripper[a]) for a in ARMS})

    @property
    def button_arm(self) -> str:
        return other_arm(self.tool_arm)

    @property
    def duration(self) -> float:
        """Duration of a replay at ``duration_scale=1`` (idle time left out)."""
        return float(sum(s.duration for s in self.segments))

    # ------------------------------------------------------------------ learning
    @classmethod
    def learn(
        cls,
        demo: Demonstration,
        *,
        method: str = "dmp",
        segmentation: Segmentation | None = None,
        segment_options: SegmentOptions | None = None,
        frames: Mapping[str | int, str] | None = None,
        return_tolerance: tuple[float, float] = (0.03, math.radians(10.0)),
        n_basis: int | Literal["auto"] = "auto",
        fit_tolerance: tuple[float, float] = DEFAULT_FIT_TOLERANCE,
        basis: str = "fourier",
        K: float = 625.0,
        alpha: float = 12.0,
    ) -> ToolUseModel:
        """Learn a model from one demonstration.

        Args:
            demo: the demonstration.
            method: ``"dmp"`` (the paper's model) or a Sequential-MPs baseline
                (``"sequential-cartesian"``, ``"sequential-joint"``: no DMPs are fitted).
            segmentation: a ready segmentation (else :func:`tooluse.segment.segment` with
                ``segment_options``).
            frames: per-segment frame overrides by label (``"mp1.after"``) or index:
                ``"action"``, ``"base"`` or ``"start"``.
            return_tolerance: (m, rad) within which a goal counts as the arm's start pose.
            n_basis: basis functions per DMP, or ``"auto"`` (default): for each segment the
                smallest of :data:`AUTO_N_BASIS` whose rollout reproduces the demonstrated
                segment within ``fit_tolerance`` (max position error m, max angle rad); the
                largest is used when none does. Long segments with several stops need more
                terms than short single strokes.
            basis, K, alpha: the pose DMPs' other hyperparameters.
        """
        check_method(method)
        seg = segmentation if segmentation is not None else segment(demo, segment_options)
        overrides = dict(frames or {})
        labels = {s.label for s in seg.segments}
        for key, value in overrides.items():
            if value not in FRAMES:
                raise ValidationError(
                    f"frames[{key!r}] is {value!r}; use one of {list(FRAMES)}"
                )
            if not (key in labels or (isinstance(key, int) and 0 <= key < len(seg.segments))):
                raise ValidationError(
                    f"frames names segment {key!r}, which does not exist; the segments are "
                    f"{[s.label for s in seg.segments]}"
                )
        ap = demo.action_point()
        ap_inv = ap.inverse()
        # each arm's demonstrated start: where its first segment begins (an arm may settle
        # or sag a little while the other one is taught), sample 0 for an arm never active
        first_index = {a: next((x.start_index for x in seg.segments if x.arm == a), 0)
                       for a in ARMS}
        start_poses = {a: demo.arms[a].pose(first_index[a]) for a in ARMS}
        pos_tol, ang_tol = return_tolerance
        if n_basis != "auto" and (not isinstance(n_basis, int) or n_basis < 1):
            raise ValidationError(f"n_basis must be a positive integer or 'auto', got {n_basis!r}")
        params: dict[str, Any] = {"n_basis": n_basis, "basis": basis, "K": K, "alpha": alpha}
        if n_basis == "auto":
            params["fit_tolerance"] = [float(fit_tolerance[0]), float(fit_tolerance[1])]
        learned: list[LearnedSegment] = []
        for s in seg.segments:
            rec = demo.arms[s.arm]
            sl = slice(s.start_index, s.end_index + 1)
            i0, i1 = s.start_index, s.end_index
            home = start_poses[s.arm]
            if s.kind == "hold":
                frame, reason = "action", "hold: the arm stays where the previous motion left it"
            else:
                dg = _distance(home.position, home.quaternion, rec.positions[i1],
                               rec.quaternions[i1])
                d0 = _distance(home.position, home.quaternion, rec.positions[i0],
                               rec.quaternions[i0])
                returns = dg[0] <= pos_tol and dg[1] <= ang_tol and not (
                    d0[0] <= pos_tol and d0[1] <= ang_tol
                )
                if returns:
                    frame = "start"
                    reason = (f"goal within {dg[0] * 1000:.1f} mm / {math.degrees(dg[1]):.1f} deg "
                              "of the arm's start pose: returns to start (base frame)")
                else:
                    frame, reason = "action", "goal relative to the action point"
            for key in (s.label, s.index):
                if key in overrides:
                    frame, reason = overrides[key], "set by the user"
            dmp = None
            start_f, goal_f = None, None
            if s.kind == "motion" and method == "dmp":
                t = demo.times[sl] - demo.times[s.start_index]
                pos, quat = rec.positions[sl], rec.quaternions[sl]
                if frame == "action":
                    pos, quat = _compose_rows(ap_inv.position, ap_inv.quaternion, pos, quat)
                start_f, goal_f = Pose(pos[0], quat[0]), Pose(pos[-1], quat[-1])
                if len(t) < _MIN_FIT_SAMPLES:
                    t, pos, quat = _resample(t, pos, quat, _MIN_FIT_SAMPLES)
                try:
                    dmp = _fit_pose_dmp(t, pos, quat, n_basis, fit_tolerance,
                                        basis=basis, K=K, alpha=alpha)
                except ToolUseError as exc:
                    raise ModelError(f"cannot learn a DMP for segment {s.label}: {exc}") from exc
            learned.append(LearnedSegment(
                index=len(learned),
                label=s.label,
                arm=s.arm,
                kind=s.kind,
                phase=s.phase,
                primitive=s.primitive,
                duration=s.duration,
                gripper_command=s.gripper_command,
                frame=frame,
                frame_reason=reason,
                start=start_f if start_f is not None else _in_frame(frame, ap_inv, rec, i0),
                goal=goal_f if goal_f is not None else _in_frame(frame, ap_inv, rec, i1),
                demo_t_start=s.t_start,
                demo_t_end=s.t_end,
                dmp=dmp,
            ))
        return cls(
            tool=demo.tool,
            tool_arm=demo.tool_arm,
            method=method,
            segments=tuple(learned),
            action_point=ap,
            start_poses=start_poses,
            initial_gripper=dict(seg.initial_gripper),
            dmp_params=params if method == "dmp" else {},
            segmentation={
                "options": {k: getattr(seg.options, k) for k in seg.options.__dataclass_fields__},
                "gripper_source": dict(seg.gripper_source),
                "notes": list(seg.notes),
            },
            source=demo.source,
            metadata={"demo_duration": demo.duration, "demo_samples": demo.n_samples},
        )

    # ------------------------------------------------------------------ replay
    def goal_for(self, index: int, action_point: Pose, start_poses: Mapping[str, Pose]) -> Pose:
        """The base-frame goal of segment ``index`` for ``action_point`` and ``start_poses``."""
        s = self.segments[index]
        if s.frame == "start":
            return start_poses[s.arm]
        if s.frame == "base":
            return s.goal
        return Pose(*_compose(action_point.position, action_point.quaternion, s.goal.position,
                              s.goal.quaternion))

    def plan(
        self,
        action_point: Pose,
        start_poses: Mapping[str, Pose] | None = None,
        duration_scale: float = 1.0,
        *,
        dt: float = DEFAULT_DT,
        method: str | None = None,
    ) -> Plan:
        """Plan both arms for a new action point P' (see the module docstring).

        Args:
            action_point: P' in the base frame.
            start_poses: the arms' current poses (default: the demonstrated start poses);
                a mapping may give only one arm.
            duration_scale: multiplies every motion's duration (holds keep theirs).
            dt: largest time step (s); each segment is sampled uniformly with
                ``ceil(duration / dt)`` steps so its duration is exact.
            method: replay method (default: the model's); a ``"dmp"`` model can also
                replay the Sequential-MPs baselines with the same goals and timing.
        """
        how = check_method(self.method if method is None else method)
        if how == "dmp" and self.method != "dmp":
            raise ModelError(
                f"this model was learned with method {self.method!r} and has no DMPs; "
                "learn it with method='dmp' to replay DMPs"
            )
        if not isinstance(action_point, Pose):
            raise ValidationError(
                f"action_point must be a tooluse.frames.Pose, got {type(action_point).__name__}"
            )
        scale = float(duration_scale)
        if not math.isfinite(scale) or scale <= 0:
            raise ValidationError(
                f"duration_scale must be a finite number > 0, got {duration_scale!r}"
            )
        if not math.isfinite(dt) or dt <= 0:
            raise ValidationError(f"dt must be a finite number of seconds > 0, got {dt!r}")
        starts = dict(self.start_poses)
        for arm, pose in (start_poses or {}).items():
            check_arm("start_poses key", arm)
            if not isinstance(pose, Pose):
                raise ValidationError(f"start_poses[{arm!r}] must be a Pose, got {pose!r}")
            starts[arm] = pose

        ap_p, ap_q = action_point.position, action_point.quaternion
        ap_rot = _rotation_matrix(ap_q)
        ap_lprod = _left_product(ap_q)
        # P'^-1 as arrays: conjugate quaternion, -R^T p
        inv_p, inv_q = -(ap_rot.T @ ap_p), ap_q * _CONJ
        # poses as (position, quaternion) arrays: no Pose objects (validation) per segment
        current = {a: (starts[a].position, starts[a].quaternion) for a in ARMS}
        grip = dict(self.initial_gripper)
        chunks: list[_Chunk] = []
        pending: list[_Pending] = []
        steps: list[PlanStep] = []
        t0 = 0.0
        for s in self.segments:
            here_p, here_q = current[s.arm]
            if s.kind == "hold":
                t = _grid(s.duration, dt) if s.duration > 0 else _ZERO1
                pos, quat, vel, omega = here_p, here_q, None, None
                interp = "cartesian"
            else:
                duration = s.duration * scale
                in_action = s.plan_frame == "action"
                use_dmp = how == "dmp" and duration > 0
                if use_dmp:
                    assert s.dmp is not None
                    g = s.goal
                    if in_action:
                        sp, sq = _compose(inv_p, inv_q, here_p, here_q)
                    else:
                        sp, sq = here_p, here_q
                        if s.frame == "start":
                            g = starts[s.arm]
                    t, z, zd, zdd = s.dmp.rollout_linear(
                        sp, sq, g.position, g.quaternion, duration, dt
                    )
                    e = z[:, 3:]
                    sign = hemisphere(g.quaternion, e[0], sq)
                    end_q = unchart_one(g.quaternion, e[-1], sign)
                    pos, vel = z[:, :3], zd[:, :3]
                    if in_action:
                        pos = ap_p + pos @ ap_rot.T
                        vel = vel @ ap_rot.T
                        end_q = _qmul(ap_q, end_q)
                    else:
                        pos = pos.copy()
                    # the rollout starts where the arm is; drop the round-off of the frames
                    pos[0] = here_p
                    # orientations of all DMP segments are mapped back together below
                    pending.append(_Pending(len(chunks), g.quaternion, sign, in_action, e,
                                            zd[:, 3:], zdd[:, 3:], here_q))
                    quat, omega = end_q[None, :], None
                else:
                    t = _grid(duration, dt) if duration > 0 else _ZERO1
                    gp, gq = self._goal_arrays(s, ap_p, ap_q, starts)
                    if duration > 0:
                        pos, quat, vel, omega = straight_line_arrays(here_p, here_q, gp, gq, t)
                    else:
                        pos, quat, vel, omega = gp[None, :], gq[None, :], None, None
                interp = "joint" if how == "sequential-joint" else "cartesian"
            grip[s.arm] = s.gripper_command
            chunks.append(_Chunk(s.arm, t0 + t, pos, quat, vel, omega, dict(grip),
                                 {a: current[a] for a in ARMS if a != s.arm}))
            t_end = t0 + float(t[-1])
            steps.append(PlanStep(
                arm=s.arm, kind="hold" if s.kind == "hold" else "motion", label=s.label,
                t_start=t0, t_end=t_end, gripper_command=s.gripper_command,
                interpolation=interp,  # type: ignore[arg-type]
                frame=s.plan_frame, segment_index=s.index,
            ))
            if pos.ndim == 2:
                current[s.arm] = (pos[-1].copy(), quat[-1].copy())
            t0 = t_end
        if pending:
            _map_orientations(pending, chunks, ap_rot, ap_lprod)
        return self._assemble(chunks, steps, starts, action_point, how, scale, dt)

    def _goal_arrays(
        self, s: LearnedSegment, ap_p: FloatArray, ap_q: FloatArray, starts: Mapping[str, Pose]
    ) -> tuple[FloatArray, FloatArray]:
        """:meth:`goal_for` as (position, quaternion) arrays."""
        if s.frame == "start":
            return starts[s.arm].position, starts[s.arm].quaternion
        if s.frame == "base":
            return s.goal.position, s.goal.quaternion
        return _compose(ap_p, ap_q, s.goal.position, s.goal.quaternion)

    def _assemble(
        self,
        chunks: list[_Chunk],
        steps: list[PlanStep],
        starts: Mapping[str, Pose],
        action_point: Pose,
        how: str,
        scale: float,
        dt: float,
    ) -> Plan:
        # every chunk but the last drops its final sample: it equals the next one's first,
        # and the boundary belongs to the step that starts there (its gripper command)
        lengths = [len(c.t) - 1 for c in chunks]
        lengths[-1] += 1
        total = sum(lengths)
        times = np.empty(total)
        out = {a: (np.empty((total, 3)), np.empty((total, 4)), np.zeros((total, 3)),
                   np.zeros((total, 3)), np.empty(total)) for a in ARMS}
        k = 0
        for c, m in zip(chunks, lengths, strict=True):
            sl = slice(k, k + m)
            times[sl] = c.t[:m]
            for arm in ARMS:
                p, q, v, w, g = out[arm]
                if c.arm == arm:
                    p[sl] = c.pos[:m] if c.pos.ndim == 2 else c.pos
                    q[sl] = c.quat[:m] if c.quat.ndim == 2 else c.quat
                    if c.vel is not None:
                        v[sl] = c.vel[:m]
                    if c.omega is not None:
                        w[sl] = c.omega[:m]
                else:
                    held_p, held_q = c.hold[arm]
                    p[sl] = held_p
                    q[sl] = held_q
                g[sl] = c.grip[arm]
            k += m
        arms = {
            arm: ArmPlan(
                positions=p,
                quaternions=_continuous(q),
                linear_velocities=v,
                angular_velocities=w,
                gripper_command=g,
            )
            for arm, (p, q, v, w, g) in out.items()
        }
        return Plan(
            times=times,
            arms=arms,
            steps=tuple(steps),
            action_point=action_point,
            tool=self.tool,
            tool_arm=self.tool_arm,
            method=how,
            metadata={
                "duration_scale": scale,
                "dt": dt,
                "model_source": self.source,
                "start_poses": {a: starts[a].to_dict() for a in ARMS},
            },
        )

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict with ``kind``, ``schema_version``, roles, segments and DMP weights."""
        return {
            "kind": "model",
            "schema_version": MODEL_SCHEMA_VERSION,
            "tool": self.tool,
            "tool_arm": self.tool_arm,
            "button_arm": self.button_arm,
            "method": self.method,
            "action_point": self.action_point.to_dict(),
            "start_poses": {a: self.start_poses[a].to_dict() for a in ARMS},
            "initial_gripper": dict(self.initial_gripper),
            "dmp_params": dict(self.dmp_params),
            "segmentation": dict(self.segmentation),
            "source": self.source,
            "metadata": dict(self.metadata),
            "segments": [s.to_dict() for s in self.segments],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "model") -> ToolUseModel:
        if not isinstance(data, Mapping):
            raise FileFormatError(f"{source} does not hold a JSON object; pass a model file")
        check_schema("model", dict(data), MODEL_SCHEMA_VERSION, source)
        try:
            return cls(
                tool=data["tool"],
                tool_arm=data["tool_arm"],
                method=data["method"],
                segments=tuple(LearnedSegment.from_dict(s) for s in data["segments"]),
                action_point=Pose.from_dict(data["action_point"]),
                start_poses={a: Pose.from_dict(data["start_poses"][a]) for a in ARMS},
                initial_gripper={a: float(data["initial_gripper"][a]) for a in ARMS},
                dmp_params=data.get("dmp_params", {}),
                segmentation=data.get("segmentation", {}),
                source=data.get("source", ""),
                metadata=data.get("metadata", {}),
            )
        except KeyError as exc:
            raise FileFormatError(f"{source} lacks the field {exc}; re-learn the model") from exc
        except (TypeError, ValueError) as exc:
            raise FileFormatError(f"{source} has a malformed field ({exc}); re-learn the model") \
                from exc

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the model as JSON (atomically) and return the path."""
        atomic_write_text(path, self.to_json())
        return Path(path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ToolUseModel:
        p = Path(path)
        if not p.is_file():
            raise FileFormatError(f"model file {str(p)!r} does not exist")
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise FileFormatError(
                f"{str(p)!r} is not a JSON model file ({exc}); is it truncated or corrupt?"
            ) from exc
        return cls.from_dict(data, source=repr(str(p)))

    def summary(self) -> str:
        lines = [
            f"model: {self.tool}, tool arm {self.tool_arm}, button arm {self.button_arm}, "
            f"method {self.method}, {len(self.segments)} segments, {self.duration:.2f} s",
            f"{'segment':<14}{'arm':<7}{'kind':<8}{'dur s':>7}  {'gripper':<8}{'frame':<7}why",
        ]
        for s in self.segments:
            lines.append(
                f"{s.label:<14}{s.arm:<7}{s.kind:<8}{s.duration:>7.3f}  "
                f"{'open' if s.gripper_command > 0.5 else 'closed':<8}{s.frame:<7}{s.frame_reason}"
            )
        return "\n".join(lines)


def learn(demo: Demonstration, **options: Any) -> ToolUseModel:
    """Shorthand for :meth:`ToolUseModel.learn`."""
    return ToolUseModel.learn(demo, **options)


def load_model(path: str | os.PathLike[str]) -> ToolUseModel:
    return ToolUseModel.load(path)


__all__ = [
    "DEFAULT_DT",
    "FRAMES",
    "METHODS",
    "MODEL_SCHEMA_VERSION",
    "LearnedSegment",
    "ToolUseModel",
    "check_method",
    "learn",
    "load_model",
]

