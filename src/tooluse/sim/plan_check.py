"""Check before moving: sweep a plan kinematically with the collision model.

The executor's joint commands depend only on the plan (its IK integrates from its own
previous command, never from the measured state), so the whole command sequence can be
computed before the robot moves. :func:`sweep` does exactly that, tick by tick at the
control rate, with the executor's IK; :func:`check_plan` then looks at what the commands
would do, with the arms posed kinematically in the scene's collision model:

* ``predicted_collision``: a pair of bodies the planner keeps apart (see
  :mod:`tooluse.sim.collision`) would touch or penetrate (signed distance < 0), or the
  collision-aware IK found no feasible step (its margins contradict its limits);
* ``unreachable``: at the end of a motion step, or anywhere in a hold, the grip site would
  be farther than :data:`TRACK_POSITION_TOLERANCE` / :data:`TRACK_ORIENTATION_TOLERANCE`
  from the plan's target: the plan cannot be tracked (e.g. the arm is held back by a
  margin).

A rejected plan names the step, the time, the bodies and the distance. The executor runs
the same sweep and then replays its commands on the physics, so what was checked is what
is executed.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tooluse._schema import ARMS, other_arm
from tooluse.errors import UnreachableError
from tooluse.frames import FloatArray
from tooluse.plan import Plan, PlanStep
from tooluse.sim.collision import Clearance, CollisionModel
from tooluse.sim.ik import ArmIK, IKInfeasible

#: m, largest grip-site error at a motion step's end (or in a hold) of a trackable plan.
TRACK_POSITION_TOLERANCE = 0.01
#: rad, the same for orientation (5 deg).
TRACK_ORIENTATION_TOLERANCE = float(np.deg2rad(5.0))
#: m, the button arm's pressing margins ("approach") apply only while its target is this
#: close to a press pose: about the length of the Rethink gripper's fingers (the fingers
#: cannot reach the tool's body from farther away).
FINGER_ZONE = 0.06
#: Clearances are evaluated every this many control ticks (and at every step boundary).
CLEARANCE_STRIDE = 4

_INTERACTION = re.compile(r"\.(before|during|after)(/|$)")


def interaction_phase(step: PlanStep | None, button_arm: str) -> str:
    """The collision model's phase for a step of the plan: ``"press"`` for the button
    arm's ``mpK.during``, ``"approach"`` for its ``mpK.before``/``mpK.after``, else
    ``"free"`` (see :meth:`~tooluse.sim.collision.CollisionModel.pair_sets`)."""
    if step is None or step.arm != button_arm:
        return "free"
    match = _INTERACTION.search(step.label)
    if match is None:
        return "free"
    return "press" if match.group(1) == "during" else "approach"


def interaction_phases(
    steps: tuple[PlanStep, ...] | list[PlanStep],
    button_arm: str,
    times: FloatArray,
    positions: FloatArray,
    gripper: FloatArray,
) -> list[str]:
    """The interaction phase at each of ``times`` from the button arm's grip-site
    ``positions`` (N, 3) and gripper commands (N,) there.

    Within the button arm's press primitives (:func:`interaction_phase`; between two steps
    the last one started counts), the phase is ``"press"`` wherever its gripper is commanded
    away from its rest opening (the first sample's) and ``"approach"`` elsewhere, but only
    within :data:`FINGER_ZONE` of a press pose: farther away the fingers cannot reach the
    tool, and the ordinary (``"free"``) margins hold.
    """
    n = len(times)
    ordered = sorted(steps, key=lambda st: st.t_start)
    phase = ["free"] * n
    j, current = 0, None
    for k in range(n):
        t = float(times[k])
        while j < len(ordered) and ordered[j].t_start <= t + 1e-12:
            current = ordered[j]
            j += 1
        phase[k] = interaction_phase(current, button_arm)
    rest = float(gripper[0])
    for k in range(n):
        if phase[k] != "free" and abs(float(gripper[k]) - rest) > 0.5:
            phase[k] = "press"
    pos = np.asarray(positions)
    starts = [k for k in range(n) if phase[k] == "press" and (k == 0 or phase[k - 1] != "press")]
    if starts:
        press = pos[starts]
        far = np.min(np.linalg.norm(pos[:, None, :] - press[None, :, :], axis=2), axis=1)
        for k in range(n):
            if phase[k] == "approach" and far[k] > FINGER_ZONE:
                phase[k] = "free"
    return phase


class PlanRejected(UnreachableError):
    """A plan rejected before any motion; ``reason`` is ``predicted_collision`` or
    ``unreachable``."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


def _min_jerk(tau: float) -> float:
    s = float(np.clip(tau, 0.0, 1.0))
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def _rotation_angle(mat_a: FloatArray, mat_b: FloatArray) -> float:
    """Angle (rad) of the rotation between two 3x3 rotation matrices (flattened ok)."""
    a = np.asarray(mat_a).reshape(3, 3)
    b = np.asarray(mat_b).reshape(3, 3)
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


@dataclass
class Sweep:
    """The executor's joint commands for every control tick, and what the IK saw."""

    commands: dict[str, FloatArray]  #: arm -> (n, 7) joint commands
    position_error: dict[str, FloatArray]  #: arm -> (n,) grip-site error of the command (m)
    orientation_error: dict[str, FloatArray]  #: arm -> (n,) rad
    interaction: list[str]  #: (n,) interaction phase per tick (:func:`interaction_phase`)
    infeasible: list[tuple[float, str]] = field(default_factory=list)  #: (time, arm)


@dataclass(frozen=True)
class TickSchedule:
    """Per-tick targets and step indices of a plan on the control grid."""

    t0: float
    dt: float
    tick_times: FloatArray
    targets: Mapping[str, tuple[FloatArray, FloatArray, FloatArray]]  #: pos, quat, grip
    target_mats: Mapping[str, FloatArray]  #: arm -> (n, 3, 3)
    step_index: np.ndarray  #: (n,) the step running at each tick (-1: none)
    arm_step: Mapping[str, np.ndarray]  #: arm -> (n,) that arm's step at each tick
    joint_step: Mapping[str, np.ndarray]  #: arm -> (n,) its joint-space step (-1: none)
    reference: Mapping[str, FloatArray | None]  #: arm -> (n, 7) posture reference


def _quat_to_mat(q: FloatArray) -> FloatArray:
    """Rotation matrix (3, 3) of an xyzw quaternion (MuJoCo's conversion)."""
    import mujoco

    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.array([q[3], q[0], q[1], q[2]]))
    return mat.reshape(3, 3)


def _step_at(steps: tuple[PlanStep, ...], t: float, arm: str | None = None) -> int:
    for i, step in enumerate(steps):
        if (arm is None or step.arm == arm) and step.t_start <= t < step.t_end:
            return i
    return -1


def schedule(plan: Plan, n: int, dt: float) -> TickSchedule:
    """The plan sampled on ``n`` control ticks of ``dt`` seconds from its first time."""
    t0 = float(plan.times[0])
    tick_times: FloatArray = t0 + dt * np.arange(n, dtype=np.float64)
    targets = {}
    for arm in ARMS:
        pos, quat, grip = plan.sample(arm, tick_times)
        targets[arm] = (np.asarray(pos), np.asarray(quat), np.asarray(grip))
    mats = {arm: np.stack([_quat_to_mat(q) for q in targets[arm][1]]) for arm in ARMS}
    step_index = np.array([_step_at(plan.steps, float(t)) for t in tick_times], dtype=np.int64)
    arm_step = {arm: np.array([_step_at(plan.steps, float(t), arm) for t in tick_times],
                              dtype=np.int64) for arm in ARMS}
    joint_step = {arm: np.full(n, -1, dtype=np.int64) for arm in ARMS}
    for i, s in enumerate(plan.steps):
        if s.interpolation == "joint":
            inside = (tick_times >= s.t_start) & (tick_times < s.t_end)
            joint_step[s.arm][inside] = i
    reference: dict[str, FloatArray | None] = {
        arm: (np.asarray(plan.sample_joint_reference(arm, tick_times), dtype=np.float64)
              if plan.arms[arm].joint_reference is not None else None)
        for arm in ARMS
    }
    return TickSchedule(t0, dt, tick_times, targets, mats, step_index, arm_step, joint_step,
                        reference)


def sweep(
    plan: Plan,
    sched: TickSchedule,
    iks: Mapping[str, ArmIK],
    q_start: Mapping[str, FloatArray],
    *,
    iterations: int = 1,
    posture: bool = False,
) -> Sweep:
    """The executor's joint commands, tick by tick (see the module docstring).

    With collision-aware ``iks`` each arm's problem sees the other arm at its latest
    command and the grippers at the plan's commands; ``posture`` uses the plan's
    demonstrated joint reference as the posture target where it has one.
    """
    n = len(sched.tick_times)
    button = other_arm(plan.tool_arm)
    q_cmd = {arm: np.asarray(q_start[arm], dtype=np.float64).copy() for arm in ARMS}
    out = {arm: np.empty((n, 7)) for arm in ARMS}
    perr = {arm: np.zeros(n) for arm in ARMS}
    rerr = {arm: np.zeros(n) for arm in ARMS}
    inter = interaction_phases(plan.steps, button, sched.tick_times, sched.targets[button][0],
                               sched.targets[button][2])
    reached = {arm: False for arm in ARMS}
    joint_segments: dict[int, tuple[FloatArray, FloatArray]] = {}
    joint_errors: dict[int, tuple[float, float]] = {}
    infeasible: list[tuple[float, str]] = []
    collision = any(ik.collision is not None for ik in iks.values())

    last_inter: dict[str, str | None] = {arm: None for arm in ARMS}
    for k in range(n):
        tp = float(sched.tick_times[k])
        grips = {arm: float(sched.targets[arm][2][k]) for arm in ARMS}
        q_new: dict[str, FloatArray] = {}
        for arm in ARMS:
            ik = iks[arm]
            pos, quat = sched.targets[arm][0][k], sched.targets[arm][1][k]
            if collision:
                other = other_arm(arm)
                ik.set_world({other: q_new.get(other, q_cmd[other])}, grips)
                if last_inter[arm] != inter[k]:
                    ik.set_interaction(inter[k])
                    last_inter[arm] = inter[k]
                if posture:
                    ref = sched.reference[arm]
                    ik.set_posture(None if ref is None else ref[k])
            js = int(sched.joint_step[arm][k])
            if js >= 0:
                s = plan.steps[js]
                if js not in joint_segments:
                    end_pose = _pose_at(plan, arm, s.t_end)
                    end = ik.solve_robust(end_pose, q_cmd[arm])
                    joint_segments[js] = (q_cmd[arm].copy(), end.q)
                    # a joint-space move is judged by where it ends: its IK solution's error
                    joint_errors[js] = (end.position_error, end.orientation_error)
                q_from, q_to = joint_segments[js]
                tau = (tp - s.t_start) / max(s.t_end - s.t_start, 1e-9)
                q_new[arm] = q_from + _min_jerk(tau) * (q_to - q_from)
                reached[arm] = False
                perr[arm][k], rerr[arm][k] = joint_errors[js]
                continue
            unchanged = k > 0 and sched.joint_step[arm][k - 1] < 0 and (
                float(np.max(np.abs(sched.targets[arm][0][k - 1] - pos))) < 1e-12
                and float(np.max(np.abs(sched.targets[arm][1][k - 1] - quat))) < 1e-12
            )
            if unchanged and reached[arm]:
                q_new[arm] = q_cmd[arm]
                if k > 0:
                    perr[arm][k], rerr[arm][k] = perr[arm][k - 1], rerr[arm][k - 1]
                continue
            try:
                q_new[arm] = ik.track_arrays(pos, quat, q_cmd[arm], sched.dt, iterations)
            except IKInfeasible:
                # an arm that holds still while the other one intrudes on a margin cannot
                # be blamed for it (the intrusion shows in the clearances); an arm that
                # moves and cannot keep its margins makes the plan infeasible
                if not unchanged:
                    infeasible.append((tp - sched.t0, arm))
                q_new[arm] = q_cmd[arm]
                ik.fk_arrays(q_cmd[arm])
            cur_p, cur_m = ik.site_arrays()
            dp = float(np.linalg.norm(cur_p - pos))
            da = _rotation_angle(cur_m, sched.target_mats[arm][k])
            perr[arm][k], rerr[arm][k] = dp, da
            reached[arm] = dp < 1e-4 and da < 1e-3
        for arm in ARMS:
            out[arm][k] = q_new[arm]
            q_cmd[arm] = q_new[arm]
    return Sweep(out, perr, rerr, inter, infeasible)


def _pose_at(plan: Plan, arm: str, t: float) -> Any:
    from tooluse.frames import Pose

    pos, quat, _ = plan.sample(arm, t)
    return Pose(np.asarray(pos), np.asarray(quat))


@dataclass(frozen=True)
class PlanCheck:
    """What :func:`check_plan` found."""

    ok: bool
    reason: str | None  #: "predicted_collision", "unreachable" or None
    message: str
    #: the closest pair of every class over the whole plan (pair class -> Clearance)
    clearances: Mapping[str, Clearance]
    #: when the closest pair of each class happened (s from the plan's start)
    clearance_times: Mapping[str, float]
    max_position_error: Mapping[str, float]  #: at step ends and in holds, per arm (m)
    max_orientation_error: Mapping[str, float]  #: rad
    infeasible: tuple[tuple[float, str], ...] = ()

    def raise_if_rejected(self) -> None:
        if not self.ok:
            raise PlanRejected(str(self.reason), self.message)

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "reason": self.reason,
            "message": self.message,
            "clearances": {k: c.to_dict() for k, c in self.clearances.items()},
            "clearance_times": dict(self.clearance_times),
            "max_position_error": dict(self.max_position_error),
            "max_orientation_error": dict(self.max_orientation_error),
            "ik_infeasible": [{"time": t, "arm": a} for t, a in self.infeasible],
        }


def _step_name(plan: Plan, index: int, t: float) -> str:
    if index < 0:
        return f"after the plan's end (t={t:.2f} s)"
    s = plan.steps[index]
    return f"step {index} ({s.label!r}, {s.arm} arm, t={t:.2f} s)"


def evaluate_sweep(
    plan: Plan, sched: TickSchedule, result: Sweep, collision: CollisionModel
) -> PlanCheck:
    """Judge a :class:`Sweep`: clearances with the arms posed at their commands, and
    tracking errors at step ends and in holds."""
    n = len(sched.tick_times)
    boundary = np.zeros(n, dtype=bool)
    boundary[0] = boundary[-1] = True
    boundary[1:] |= sched.step_index[1:] != sched.step_index[:-1]
    best: dict[str, Clearance] = {}
    when: dict[str, float] = {}
    first_hit: tuple[float, int, Clearance] | None = None
    last: tuple[Any, ...] | None = None
    for k in range(n):
        if k % CLEARANCE_STRIDE and not boundary[k]:
            continue
        state = (np.concatenate([result.commands[arm][k] for arm in ARMS]),
                 tuple(float(sched.targets[arm][2][k]) for arm in ARMS), result.interaction[k])
        if last is not None and state[1:] == last[1:] and np.array_equal(state[0], last[0]):
            continue  # nothing moved since the last look: the same clearances
        last = state
        collision.set_state({arm: result.commands[arm][k] for arm in ARMS},
                            {arm: float(sched.targets[arm][2][k]) for arm in ARMS})
        t = float(sched.tick_times[k] - sched.t0)
        for c in collision.clearances(None, phase=result.interaction[k]):
            if c.pair_class not in best or c.distance < best[c.pair_class].distance:
                best[c.pair_class], when[c.pair_class] = c, t
            if c.distance < 0.0 and first_hit is None:
                first_hit = (t, int(sched.step_index[k]), c)
    # tracking: at the last tick of every motion step of the arm, and in its holds
    checks = {arm: np.zeros(n, dtype=bool) for arm in ARMS}
    for i, s in enumerate(plan.steps):
        inside = np.flatnonzero(sched.arm_step[s.arm] == i)
        if not len(inside):
            continue
        if s.kind == "hold":
            checks[s.arm][inside] = True
        else:
            checks[s.arm][inside[-1]] = True
    max_p = {arm: float(np.max(result.position_error[arm][checks[arm]], initial=0.0))
             for arm in ARMS}
    max_r = {arm: float(np.max(result.orientation_error[arm][checks[arm]], initial=0.0))
             for arm in ARMS}
    reason, message = None, "the plan is collision-free and trackable"
    if result.infeasible:
        t, arm = result.infeasible[0]
        k = int(np.argmin(np.abs(sched.tick_times - sched.t0 - t)))
        reason = "predicted_collision"
        message = (f"the {arm} arm's collision-aware IK has no feasible step at "
                   f"{_step_name(plan, int(sched.step_index[k]), t)}: its clearance margins "
                   "cannot be kept there; move the action point or re-teach this primitive")
    elif first_hit is not None:
        t, idx, c = first_hit
        reason = "predicted_collision"
        message = (f"{c.body_a} and {c.body_b} would collide ({c.distance * 1000:.1f} mm, "
                   f"{c.pair_class} pair) at {_step_name(plan, idx, t)}; move the action "
                   "point or re-teach this primitive")
    else:
        for arm in ARMS:
            bad = np.flatnonzero(checks[arm] & (
                (result.position_error[arm] > TRACK_POSITION_TOLERANCE)
                | (result.orientation_error[arm] > TRACK_ORIENTATION_TOLERANCE)
            ))
            if len(bad):
                k = int(bad[0])
                t = float(sched.tick_times[k] - sched.t0)
                reason = "unreachable"
                message = (
                    f"the {arm} arm cannot track {_step_name(plan, int(sched.arm_step[arm][k]), t)}"
                    f": its grip site would stay {result.position_error[arm][k] * 1000:.1f} mm "
                    f"and {np.rad2deg(result.orientation_error[arm][k]):.1f} deg off the plan "
                    f"(limits {TRACK_POSITION_TOLERANCE * 1000:.0f} mm, "
                    f"{np.rad2deg(TRACK_ORIENTATION_TOLERANCE):.0f} deg), held back by its "
                    "joint limits or clearance margins; move the action point towards the robot"
                )
                break
    return PlanCheck(reason is None, reason, message, best, when, max_p, max_r,
                     tuple(result.infeasible))


__all__ = [
    "CLEARANCE_STRIDE",
    "FINGER_ZONE",
    "TRACK_ORIENTATION_TOLERANCE",
    "TRACK_POSITION_TOLERANCE",
    "PlanCheck",
    "PlanRejected",
    "Sweep",
    "TickSchedule",
    "evaluate_sweep",
    "interaction_phase",
    "interaction_phases",
    "schedule",
    "sweep",
]
