"""Replay: a plan for a new action point P', segment after segment.

The DMP of a segment starts from the arm's *current* pose in the plan (its start pose, or
where its previous segment ended), so consecutive segments chain without jumps; idle time of
the demonstration is left out; the arm that is not scheduled holds its pose and gripper
command. Each segment is sampled uniformly with ``ceil(duration / dt)`` steps. Retreats are
replayed by the return rule (:mod:`tooluse.model.return_rule`); the demonstrated joints go
with every row at the same phase (:mod:`tooluse.model.joints`).

The hot path works on raw position/quaternion arrays (no ``Pose`` objects per segment), maps
the log charts of all DMP rollouts back to quaternions and angular velocities in one batch
(:func:`_map_orientations`), and writes the rows straight into preallocated plan arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from tooluse import _validate
from tooluse._schema import ARMS, check_arm
from tooluse._validate import seen
from tooluse.baseline import straight_line_arrays
from tooluse.dmp.orientation import (
    angular_velocity,
    hemisphere,
    quat_exp,
    right_product_matrix,
    unchart_one,
)
from tooluse.errors import ModelError, ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.model._kernels import (
    _CONJ,
    _ZERO1,
    _compose,
    _continuous,
    _grid,
    _left_product,
    _qmul,
    _rotation_matrix,
)
from tooluse.model.joints import NO_REFERENCE
from tooluse.model.methods import check_method
from tooluse.model.phase import evaluate
from tooluse.model.return_rule import blend, check_return_rule, weight_support
from tooluse.model.segments import LearnedSegment
from tooluse.plan import ArmPlan, Plan, PlanStep

if TYPE_CHECKING:
    from tooluse.model.core import ToolUseModel

#: Default plan time step (s).
DEFAULT_DT = 0.01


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
    joints: FloatArray | None = None  #: the scheduled arm's joint reference rows
    held_joints: dict[str, FloatArray] | None = None  #: the other arm's (7,) reference


@dataclass
class _Rollout:
    """One of the two rollouts of a blended return (base frame)."""

    pos: FloatArray
    vel: FloatArray
    quat: FloatArray | None = None
    omega: FloatArray | None = None


@dataclass(frozen=True)
class _Pending:
    """A DMP rollout's log chart, mapped to quaternions and rates in one batch into
    ``target`` (a :class:`_Chunk`, or a :class:`_Rollout` of a blend)."""

    target: _Chunk | _Rollout
    reference: FloatArray
    sign: float
    in_action: bool
    e: FloatArray
    ed: FloatArray
    start_quaternion: FloatArray  #: where the arm is (base frame)
    #: the rollout frame's rotation matrix and left-product matrix (P', or the tool's
    #: pose for a ``"tool"`` segment); None: P'
    frame_rot: FloatArray | None = None
    frame_lprod: FloatArray | None = None


@dataclass(frozen=True)
class _Blend:
    chunk: int
    t: FloatArray
    w: FloatArray
    wdot: FloatArray
    a: _Rollout  #: follows the tool
    b: _Rollout  #: base frame


def _map_orientations(pending: list[_Pending], ap_rot: FloatArray, ap_lprod: FloatArray) -> None:
    """Quaternions and angular velocities (base frame) of all DMP rollouts at once.

    ``q = ap (x) Exp(-e) (x) q_ref`` is one 4x4 product per rollout after a batched
    ``Exp``; the angular velocities come from one batched :func:`angular_velocity`.
    """
    e = np.concatenate([p.e for p in pending])
    omega_all = angular_velocity(e, np.concatenate([p.ed for p in pending]))
    q_all = quat_exp(-e)
    k = 0
    for p in pending:
        n = len(p.e)
        m = right_product_matrix(p.reference) * p.sign
        omega = omega_all[k : k + n]
        if p.in_action:
            rot = ap_rot if p.frame_rot is None else p.frame_rot
            lprod = ap_lprod if p.frame_lprod is None else p.frame_lprod
            m = m @ lprod.T
            omega = omega @ rot.T
        quat = q_all[k : k + n] @ m
        quat[0] = p.start_quaternion  # drop the round-off of the frames
        p.target.quat, p.target.omega = quat, omega
        k += n


def resolve_return_rule(model: ToolUseModel, how: str, return_rule: str | None) -> str:
    """The rule a plan uses: ``return_rule`` or the model's default; baselines (which keep
    start and goal only) always replay ``"base"``."""
    rule = model.default_return_rule if return_rule is None else check_return_rule(return_rule)
    if how != "dmp":
        return "base"
    if rule == "follow-tool" and not model.can_follow_tool:
        raise ModelError(
            "return_rule='follow-tool' needs the action-frame DMPs of the model's retreats, "
            "which this model (schema_version 1, or learned before the rule existed) does not "
            "have; re-learn it from its demonstration, or plan with return_rule='base'"
        )
    return rule


def goal_arrays(
    s: LearnedSegment,
    ap_p: FloatArray,
    ap_q: FloatArray,
    starts: Mapping[str, Pose],
    tool_pose: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The base-frame goal of ``s`` as (position, quaternion) arrays; a ``"tool"`` segment
    needs ``tool_pose``, the other arm's hand where the segment starts."""
    if s.frame == "start":
        return start_goal(s, starts)
    if s.frame == "base":
        return s.goal.position, s.goal.quaternion
    if s.frame == "tool":
        if tool_pose is None:
            raise ModelError(f"segment {s.label} is in the tool frame: its goal needs the "
                             "other arm's pose (tool_pose)")
        return _compose(tool_pose[0], tool_pose[1], s.goal.position, s.goal.quaternion)
    return _compose(ap_p, ap_q, s.goal.position, s.goal.quaternion)


def start_goal(s: LearnedSegment, starts: Mapping[str, Pose]) -> tuple[FloatArray, FloatArray]:
    """The goal of a ``"start"`` segment: the arm's start pose of the plan, moved by the
    segment's ``start_offset`` when it has one (learned from several demonstrations)."""
    home = starts[s.arm]
    if s.start_offset is None:
        return home.position, home.quaternion
    return _compose(home.position, home.quaternion, s.start_offset.position,
                    s.start_offset.quaternion)


def _segment_joints(s: LearnedSegment, t: FloatArray) -> FloatArray:
    """The segment's joint reference rows on its local times ``t`` (0 .. duration)."""
    if s.joints is None:
        return np.broadcast_to(NO_REFERENCE, (len(t), len(NO_REFERENCE)))
    end = float(t[-1])
    u = t / end if end > 0 else np.zeros(len(t))
    return evaluate(s.joints, u)


def check_plan_size(model: ToolUseModel, scale: float, dt: float) -> int:
    """The number of plan rows, checked against the limits before anything is allocated:
    every segment's (scaled) duration 0 or in ``[MIN_DURATION, MAX_DURATION]`` (holds keep
    theirs and need only be <= ``MAX_DURATION``), at most ``MAX_ROLLOUT_SAMPLES`` per
    segment and ``MAX_PLAN_SAMPLES`` in all."""
    total = 1
    for s in model.segments:
        d = s.duration if s.kind == "hold" else s.duration * scale
        what = "duration" if s.kind == "hold" else "duration x duration_scale"
        if not (math.isfinite(d) and 0.0 <= d <= _validate.MAX_DURATION):
            raise ModelError(
                f"segment {s.label}: its {what} is {d:g} s, outside [0, "
                f"{_validate.MAX_DURATION:g}] s; re-learn the model or use a smaller "
                "duration_scale"
            )
        if s.kind != "hold" and 0.0 < d < _validate.MIN_DURATION:
            raise ValidationError(
                f"segment {s.label}: its duration x duration_scale is {d:g} s, shorter than "
                f"{_validate.MIN_DURATION:g} s; use a larger duration_scale"
            )
        if d > 0:
            total += _validate.rollout_samples(d, dt, f"segment {s.label}")
    _validate.check_size("the number of plan rows", total, _validate.MAX_PLAN_SAMPLES,
                         "pass a larger dt or a smaller duration_scale")
    return total


def plan_model(
    model: ToolUseModel,
    action_point: Pose,
    start_poses: Mapping[str, Pose] | None,
    duration_scale: float,
    dt: float,
    method: str | None,
    return_rule: str | None,
) -> Plan:
    """:meth:`ToolUseModel.plan` (see there)."""
    how = check_method(model.method if method is None else method)
    if how == "dmp" and model.method != "dmp":
        raise ModelError(
            f"this model was learned with method {model.method!r} and has no DMPs; "
            "learn it with method='dmp' to replay DMPs"
        )
    _validate.check_instance("action_point", action_point, Pose,
                             "build one with tooluse.frames.yaw_pose(xyz, yaw)")
    scale = _validate.check_duration_scale("duration_scale", duration_scale)
    dt = _validate.check_dt("dt", dt)
    rule = resolve_return_rule(model, how, return_rule)
    follow = rule == "follow-tool"
    starts = dict(model.start_poses)
    if start_poses is not None:
        _validate.check_mapping("start_poses", start_poses,
                                "pass {'left': Pose(...), 'right': Pose(...)} or None")
    for arm, pose in (start_poses or {}).items():
        if not isinstance(arm, str):
            raise ValidationError(f"start_poses key must be 'left' or 'right', got {seen(arm)}")
        check_arm("start_poses key", arm)
        _validate.check_instance(f"start_poses[{arm!r}]", pose, Pose)
        starts[arm] = pose
    check_plan_size(model, scale, dt)

    ap_p, ap_q = action_point.position, action_point.quaternion
    ap_rot = _rotation_matrix(ap_q)
    ap_lprod = _left_product(ap_q)
    # P'^-1 as arrays: conjugate quaternion, -R^T p
    inv_p, inv_q = -(ap_rot.T @ ap_p), ap_q * _CONJ
    # poses as (position, quaternion) arrays: no Pose objects (validation) per segment
    current = {a: (starts[a].position, starts[a].quaternion) for a in ARMS}
    with_joints = model.has_joint_reference
    current_joints = {a: NO_REFERENCE for a in ARMS}
    grip = dict(model.initial_gripper)
    chunks: list[_Chunk] = []
    pending: list[_Pending] = []
    blends: list[_Blend] = []
    steps: list[PlanStep] = []
    t0 = 0.0
    for s in model.segments:
        here_p, here_q = current[s.arm]
        chunk = _Chunk(s.arm, _ZERO1, here_p, here_q, None, None, {}, {})
        if s.kind == "hold":
            t = _grid(s.duration, dt) if s.duration > 0 else _ZERO1
            pos, quat, vel, omega = here_p, here_q, None, None
            interp = "cartesian"
        else:
            duration = s.duration * scale
            in_action = s.plan_frame == "action"
            use_dmp = how == "dmp" and duration > 0
            # the frame the segment moves with: P', or the tool arm's hand for "tool"
            f_p, f_q, f_rot, f_inv_p, f_inv_q = ap_p, ap_q, ap_rot, inv_p, inv_q
            f_lprod: FloatArray | None = None
            if s.frame == "tool":
                f_p, f_q = current[model.tool_arm if s.arm != model.tool_arm
                                   else model.button_arm]
                f_rot, f_lprod = _rotation_matrix(f_q), _left_product(f_q)
                f_inv_p, f_inv_q = -(f_rot.T @ f_p), f_q * _CONJ
            if use_dmp:
                assert s.dmp is not None
                g = s.goal
                if in_action:
                    sp, sq = _compose(f_inv_p, f_inv_q, here_p, here_q)
                else:
                    sp, sq = here_p, here_q
                    if s.frame == "start":
                        g = Pose(*start_goal(s, starts)) if s.start_offset is not None \
                            else starts[s.arm]
                t, z, zd, _ = s.dmp.rollout_linear(
                    sp, sq, g.position, g.quaternion, duration, dt
                )
                e = z[:, 3:]
                sign = hemisphere(g.quaternion, e[0], sq)
                end_q = unchart_one(g.quaternion, e[-1], sign)
                pos, vel = z[:, :3], zd[:, :3]
                if in_action:
                    pos = f_p + pos @ f_rot.T
                    vel = vel @ f_rot.T
                    end_q = _qmul(f_q, end_q)
                else:
                    pos = pos.copy()
                # the rollout starts where the arm is; drop the round-off of the frames
                pos[0] = here_p
                # orientations of all DMP rollouts are mapped back together below
                target: _Chunk | _Rollout = chunk
                if follow and s.follow is not None:
                    target = _Rollout(pos, vel)
                    blends.append(_follow_tool(
                        model, s, len(chunks), t, duration, dt, target, here_p, here_q,
                        inv_p, inv_q, ap_p, ap_rot, pending,
                    ))
                pending.append(_Pending(target, g.quaternion, sign, in_action, e, zd[:, 3:],
                                        here_q, None if f_lprod is None else f_rot, f_lprod))
                quat, omega = end_q[None, :], None
            else:
                t = _grid(duration, dt) if duration > 0 else _ZERO1
                gp, gq = goal_arrays(s, ap_p, ap_q, starts, (f_p, f_q))
                if duration > 0:
                    pos, quat, vel, omega = straight_line_arrays(here_p, here_q, gp, gq, t)
                else:
                    pos, quat, vel, omega = gp[None, :], gq[None, :], None, None
            interp = "joint" if how == "sequential-joint" else "cartesian"
        grip[s.arm] = s.gripper_command
        chunk.t, chunk.pos, chunk.quat, chunk.vel, chunk.omega = t0 + t, pos, quat, vel, omega
        chunk.grip = dict(grip)
        chunk.hold = {a: current[a] for a in ARMS if a != s.arm}
        if with_joints:
            chunk.joints = _segment_joints(s, t)
            chunk.held_joints = {a: current_joints[a] for a in ARMS if a != s.arm}
            current_joints[s.arm] = chunk.joints[-1]
        chunks.append(chunk)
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
        _map_orientations(pending, ap_rot, ap_lprod)
    for b in blends:
        _apply_blend(chunks[b.chunk], b)
    return _assemble(model, chunks, steps, starts, action_point, how, rule, scale, dt)


def _follow_tool(
    model: ToolUseModel,
    s: LearnedSegment,
    chunk: int,
    t: FloatArray,
    duration: float,
    dt: float,
    base: _Rollout,
    here_p: FloatArray,
    here_q: FloatArray,
    inv_p: FloatArray,
    inv_q: FloatArray,
    ap_p: FloatArray,
    ap_rot: FloatArray,
    pending: list[_Pending],
) -> _Blend:
    """Roll out the action-frame DMP of a retreat (A) and the blend weight; its orientation
    joins the batch in ``pending``; :func:`_apply_blend` mixes it with ``base`` (B) later."""
    f = s.follow
    assert f is not None and model.release_clearance is not None
    sp, sq = _compose(inv_p, inv_q, here_p, here_q)
    g = f.goal
    w, dw = model._release_weight(s.index).on_grid(len(t))
    # A is needed only while w > 0: a prefix, since w never increases
    _, n = weight_support(w)
    ta, z, zd, _ = f.dmp.rollout_linear(sp, sq, g.position, g.quaternion, duration, dt)
    if len(ta) != len(t):  # the same duration and dt give the same grid
        raise ModelError(f"segment {s.label}: the two rollouts of the return differ in length")
    e = z[:n, 3:]
    pos = ap_p + z[:n, :3] @ ap_rot.T
    pos[0] = here_p
    a = _Rollout(pos, zd[:n, :3] @ ap_rot.T)
    pending.append(_Pending(a, g.quaternion, hemisphere(g.quaternion, e[0], sq), True, e,
                            zd[:n, 3:], here_q))
    return _Blend(chunk, t, w, dw / duration, a, base)


def _apply_blend(chunk: _Chunk, b: _Blend) -> None:
    a, base = b.a, b.b
    assert a.quat is not None and a.omega is not None
    assert base.quat is not None and base.omega is not None
    pos, vel, quat, omega = blend(b.t, b.w, b.wdot, (a.pos, a.vel, a.quat, a.omega),
                                  (base.pos, base.vel, base.quat, base.omega))
    pos[0] = base.pos[0]  # where the arm is, exactly (w = 1 there: it is a's, the same)
    chunk.pos, chunk.vel, chunk.quat, chunk.omega = pos, vel, quat, omega


def _assemble(
    model: ToolUseModel,
    chunks: list[_Chunk],
    steps: list[PlanStep],
    starts: Mapping[str, Pose],
    action_point: Pose,
    how: str,
    rule: str,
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
    with_joints = model.has_joint_reference
    joints = {a: np.empty((total, len(NO_REFERENCE))) for a in ARMS} if with_joints else {}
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
            if with_joints:
                assert c.joints is not None and c.held_joints is not None
                joints[arm][sl] = c.joints[:m] if c.arm == arm else c.held_joints[arm]
        k += m
    arms = {
        arm: ArmPlan(
            positions=p,
            quaternions=_continuous(q),
            linear_velocities=v,
            angular_velocities=w,
            gripper_command=g,
            joint_reference=joints.get(arm),
        )
        for arm, (p, q, v, w, g) in out.items()
    }
    return Plan(
        times=times,
        arms=arms,
        steps=tuple(steps),
        action_point=action_point,
        tool=model.tool,
        tool_arm=model.tool_arm,
        method=how,
        metadata={
            "duration_scale": scale,
            "dt": dt,
            "model_source": model.source,
            "start_poses": {a: starts[a].to_dict() for a in ARMS},
            "return_rule": rule,
            "release_clearance": model.release_clearance if rule == "follow-tool" else None,
            # the tool spec the model was taught with (models that record one)
            **({"tool_spec": model.metadata["tool_spec"]}
               if isinstance(model.metadata.get("tool_spec"), Mapping) else {}),
        },
    )
