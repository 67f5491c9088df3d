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
from tooluse.errors import UnreachableError, ValidationError
from tooluse.frames import FloatArray
from tooluse.plan import Plan, PlanStep
from tooluse.sim.collision import Clearance, CollisionModel
from tooluse.sim.ik import ArmIK, IKInfeasible, IKResult, _score, shared_solver
from tooluse.sim.transit import JointPathPlanner, path_at, path_lengths

#: m, largest grip-site error at a motion step's end (or in a hold) of a trackable plan.
TRACK_POSITION_TOLERANCE = 0.01
#: rad, the same for orientation (5 deg).
TRACK_ORIENTATION_TOLERANCE = float(np.deg2rad(5.0))
#: m, the button arm's pressing margins ("approach") apply only while its target is this
#: close to a press pose: about the length of the Rethink gripper's fingers (the fingers
#: cannot reach the tool's body from farther away).
FINGER_ZONE = 0.06
#: rad: an arm whose target has not changed and whose last IK step moved no joint by more
#: than this is at rest there (numerically: the step is rounding noise, a nanometre at
#: the hand) and holds its command, as an arm that has reached its target does
#: (``sweep(..., settle=True)``).
SETTLE_STEP = 1e-9
#: Clearances are evaluated every this many control ticks (and at every step boundary).
CLEARANCE_STRIDE = 4
#: Seed of a transit's path planner (plus the transit's id): the same plan, the same path.
TRANSIT_SEED = 20261217

#: an interaction phase label; a second or later press cycle is numbered
#: (``mp1.before2``, ``mp1.during2``, ``mp1.after2``: see :mod:`tooluse.segment`)
_INTERACTION = re.compile(r"\.(before|during|after)(?:[1-9][0-9]*)?(/|$)")


def interaction_phase(step: PlanStep | None, button_arm: str) -> str:
    """The collision model's phase for a step of the plan: ``"press"`` for the button
    arm's ``mpK.during[N]``, ``"approach"`` for its ``mpK.before[N]``/``mpK.after[N]``, else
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


@dataclass(frozen=True, eq=False)
class Transit:
    """A joint-space transit that replaces the middle of a Cartesian motion step.

    Between ``t_start`` and ``t_end`` the arm moves in joint space (minimum jerk) from its
    command to the IK solution of the plan's pose at ``t_end``; before and after, it
    tracks the plan's Cartesian path. ``radius`` (m) is how close to the step's start and
    end poses the Cartesian path was kept (see :func:`transit_for`).
    """

    arm: str
    step: int  #: index into plan.steps
    t_start: float  #: plan time (s)
    t_end: float  #: plan time (s)
    radius: float
    #: s the executor spends on the transit beyond the plan's ``t_end - t_start`` (the
    #: plan's clock stands slower meanwhile), so its path stays slow enough for the servos
    delay: float = 0.0
    #: (m, 7) joint waypoints of its collision-free path (:mod:`tooluse.sim.transit`),
    #: from the arm's command at ``t_start`` to its IK goal; None: the straight line to
    #: the collision-aware IK's solution, found when the transit starts
    path: FloatArray | None = None
    #: position (m) and orientation (rad) error of the path's goal (the IK's)
    goal_error: tuple[float, float] = (0.0, 0.0)

    def to_dict(self) -> dict[str, Any]:
        return {"arm": self.arm, "step": self.step, "t_start": self.t_start,
                "t_end": self.t_end, "radius": self.radius, "delay": self.delay,
                "waypoints": None if self.path is None else np.asarray(self.path).tolist()}


@dataclass(frozen=True)
class Slowdown:
    """A stretch of the plan the executor runs slower: the plan's ``[t_start, t_end]`` is
    spread over ``t_end - t_start + delay`` executor seconds (:func:`plan_clock`)."""

    t_start: float  #: plan time (s)
    t_end: float  #: plan time (s)
    delay: float  #: s

    def to_dict(self) -> dict[str, Any]:
        return {"t_start": self.t_start, "t_end": self.t_end, "delay": self.delay}


@dataclass
class Sweep:
    """The executor's joint commands for every control tick, and what the IK saw."""

    commands: dict[str, FloatArray]  #: arm -> (n, 7) joint commands
    position_error: dict[str, FloatArray]  #: arm -> (n,) grip-site error of the command (m)
    orientation_error: dict[str, FloatArray]  #: arm -> (n,) rad
    interaction: list[str]  #: (n,) interaction phase per tick (:func:`interaction_phase`)
    infeasible: list[tuple[float, str]] = field(default_factory=list)  #: (time, arm)
    #: joint_step id -> (joints at its start, its goal) of every joint-space move
    joint_moves: dict[int, tuple[FloatArray, FloatArray]] = field(default_factory=dict)
    #: joint_step id -> (position, orientation) error of the move's goal
    joint_move_errors: dict[int, tuple[float, float]] = field(default_factory=dict)
    #: arm -> (n,) whether the arm had reached its target after each tick (or, with
    #: ``settle``, come to rest short of it): it holds its command while the target stays
    reached: dict[str, np.ndarray] = field(default_factory=dict)
    #: True when the sweep stopped at its first predicted collision (``stop_at_collision``):
    #: its arrays cover the ticks up to it only, and it must not be executed
    stopped: bool = False
    #: the clearances looked at while sweeping (``scan``), reused by :func:`evaluate_sweep`
    scan: _ClearanceScan | None = field(default=None, repr=False, compare=False)


@dataclass(frozen=True)
class TickSchedule:
    """Per-tick targets and step indices of a plan on the control grid."""

    t0: float
    dt: float
    tick_times: FloatArray
    #: (n,) the plan's time at each tick: ``tick_times`` unless a transit's delay slows
    #: the plan's clock (:func:`plan_clock`)
    plan_times: FloatArray
    targets: Mapping[str, tuple[FloatArray, FloatArray, FloatArray]]  #: pos, quat, grip
    target_mats: Mapping[str, FloatArray]  #: arm -> (n, 3, 3)
    step_index: np.ndarray  #: (n,) the step running at each tick (-1: none)
    arm_step: Mapping[str, np.ndarray]  #: arm -> (n,) that arm's step at each tick
    #: arm -> (n,) its joint-space move at each tick (-1: none): a plan step's index, or
    #: ``len(plan.steps) + j`` for ``transits[j]``
    joint_step: Mapping[str, np.ndarray]
    reference: Mapping[str, FloatArray | None]  #: arm -> (n, 7) posture reference
    transits: tuple[Transit, ...] = ()  #: joint-space transits inside Cartesian steps
    slowdowns: tuple[Slowdown, ...] = ()  #: stretches run slower (time scaling)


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


def schedule(plan: Plan, n: int, dt: float, transits: tuple[Transit, ...] = (),
             slowdowns: tuple[Slowdown, ...] = ()) -> TickSchedule:
    """The plan sampled on ``n`` control ticks of ``dt`` seconds from its first time, with
    ``transits`` (joint-space moves inside Cartesian steps) marked in ``joint_step`` and
    the plan's clock slowed by their delays and by ``slowdowns`` (which must not overlap
    them)."""
    t0 = float(plan.times[0])
    tick_times: FloatArray = t0 + dt * np.arange(n, dtype=np.float64)
    plan_times = plan_clock(tick_times, (*transits, *slowdowns))
    targets = {}
    for arm in ARMS:
        pos, quat, grip = plan.sample(arm, plan_times)
        targets[arm] = (np.asarray(pos), np.asarray(quat), np.asarray(grip))
    mats = {arm: np.stack([_quat_to_mat(q) for q in targets[arm][1]]) for arm in ARMS}
    step_index = np.array([_step_at(plan.steps, float(t)) for t in plan_times], dtype=np.int64)
    arm_step = {arm: np.array([_step_at(plan.steps, float(t), arm) for t in plan_times],
                              dtype=np.int64) for arm in ARMS}
    joint_step = {arm: np.full(n, -1, dtype=np.int64) for arm in ARMS}
    for i, s in enumerate(plan.steps):
        if s.interpolation == "joint":
            inside = (plan_times >= s.t_start) & (plan_times < s.t_end)
            joint_step[s.arm][inside] = i
    for j, tr in enumerate(transits):
        inside = (plan_times >= tr.t_start) & (plan_times < tr.t_end)
        joint_step[tr.arm][inside] = len(plan.steps) + j
    reference: dict[str, FloatArray | None] = {
        arm: (np.asarray(plan.sample_joint_reference(arm, plan_times), dtype=np.float64)
              if plan.arms[arm].joint_reference is not None else None)
        for arm in ARMS
    }
    return TickSchedule(t0, dt, tick_times, plan_times, targets, mats, step_index, arm_step,
                        joint_step, reference, tuple(transits), tuple(slowdowns))


def plan_clock(tick_times: FloatArray,
               transits: tuple[Transit | Slowdown, ...] = ()) -> FloatArray:
    """The plan's time at each executor tick: the same, except that each transit's (or
    slowdown's) plan time ``[t_start, t_end]`` is spread over ``t_end - t_start + delay``
    executor seconds (and everything after it comes ``delay`` later)."""
    delayed = sorted((tr for tr in transits if tr.delay > 0), key=lambda tr: tr.t_start)
    if not delayed:
        return tick_times
    ex_knots, plan_knots = [float(tick_times[0])], [float(tick_times[0])]
    shift = 0.0
    for tr in delayed:
        ex_knots.append(tr.t_start + shift)
        plan_knots.append(tr.t_start)
        shift += tr.delay
        ex_knots.append(tr.t_end + shift)
        plan_knots.append(tr.t_end)
    far = float(tick_times[-1]) + 1.0
    ex_knots.append(far + shift)
    plan_knots.append(far)
    return np.asarray(np.interp(tick_times, ex_knots, plan_knots), dtype=np.float64)


def sweep(
    plan: Plan,
    sched: TickSchedule,
    iks: Mapping[str, ArmIK],
    q_start: Mapping[str, FloatArray],
    *,
    iterations: int = 1,
    posture: bool = False,
    resume: tuple[Sweep, int] | None = None,
    scan: CollisionModel | None = None,
    stop_at_collision: bool = False,
    settle: bool = False,
) -> Sweep:
    """The executor's joint commands, tick by tick (see the module docstring).

    With collision-aware ``iks`` each arm's problem sees the other arm at its latest
    command and the grippers at the plan's commands; ``posture`` uses the plan's
    demonstrated joint reference as the posture target where it has one. ``resume``
    ``(earlier, k)``: the first ``k`` ticks are ``earlier``'s (a sweep of a schedule that
    agrees with this one before tick ``k``, with fresh ``iks``): the same commands as a
    sweep from the start, computed from tick ``k`` on only. ``scan``: a collision model
    whose clearances are looked at while sweeping (what :func:`evaluate_sweep` would
    look at, so it need not look again); with ``stop_at_collision`` the sweep stops at the
    first predicted collision (a penetration or an infeasible IK step), since the check
    will refuse the plan whatever comes after it (:attr:`Sweep.stopped`). ``settle``: an
    arm at rest on an unchanged target (its last IK step under :data:`SETTLE_STEP` in every
    joint) holds its command until its target changes, as an arm that has reached it does
    (the IK is not solved for it meanwhile).
    """
    if stop_at_collision and scan is None:
        raise ValidationError("stop_at_collision needs a collision model to scan with")
    n = len(sched.tick_times)
    n_steps = len(plan.steps)
    button = other_arm(plan.tool_arm)
    q_cmd = {arm: np.asarray(q_start[arm], dtype=np.float64).copy() for arm in ARMS}
    out = {arm: np.empty((n, 7)) for arm in ARMS}
    perr = {arm: np.zeros(n) for arm in ARMS}
    rerr = {arm: np.zeros(n) for arm in ARMS}
    inter = interaction_phases(plan.steps, button, sched.plan_times, sched.targets[button][0],
                               sched.targets[button][2])
    reached = {arm: False for arm in ARMS}
    reached_at = {arm: np.zeros(n, dtype=bool) for arm in ARMS}
    joint_segments: dict[int, tuple[FloatArray, FloatArray]] = {}
    joint_errors: dict[int, tuple[float, float]] = {}
    transit_paths: dict[int, tuple[FloatArray, FloatArray]] = {}
    infeasible: list[tuple[float, str]] = []
    collision = any(ik.collision is not None for ik in iks.values())
    k_first = 0
    if resume is not None:
        earlier, k_first = resume
        if not 0 < k_first <= min(n, len(earlier.interaction)):
            raise ValidationError(f"resume tick must be in 1..{n}, got {k_first}")
        for arm in ARMS:
            out[arm][:k_first] = earlier.commands[arm][:k_first]
            perr[arm][:k_first] = earlier.position_error[arm][:k_first]
            rerr[arm][:k_first] = earlier.orientation_error[arm][:k_first]
            reached_at[arm][:k_first] = earlier.reached[arm][:k_first]
            reached[arm] = bool(earlier.reached[arm][k_first - 1])
            q_cmd[arm] = out[arm][k_first - 1].copy()
        t_first = float(sched.tick_times[k_first]) - sched.t0
        infeasible = [(t, a) for t, a in earlier.infeasible if t < t_first - 1e-9]
        started = {int(js) for arm in ARMS for js in np.unique(sched.joint_step[arm][:k_first])}
        for js in started - {-1}:
            joint_segments[js] = earlier.joint_moves[js]
            joint_errors[js] = earlier.joint_move_errors[js]
            if js >= n_steps and sched.transits[js - n_steps].path is not None:
                path = np.asarray(sched.transits[js - n_steps].path)
                transit_paths[js] = (path, path_lengths(path))

    watch = _ClearanceScan(sched, scan) if scan is not None else None
    if watch is not None:
        for k in range(k_first):
            watch.look(k, {arm: out[arm][k] for arm in ARMS}, inter[k])
    stopped = False
    last_inter: dict[str, str | None] = {arm: None for arm in ARMS}
    for k in range(k_first, n):
        tp = float(sched.tick_times[k])
        tplan = float(sched.plan_times[k])
        grips = {arm: float(sched.targets[arm][2][k]) for arm in ARMS}
        q_new: dict[str, FloatArray] = {}
        for arm in ARMS:
            ik = iks[arm]
            pos, quat = sched.targets[arm][0][k], sched.targets[arm][1][k]

            js = int(sched.joint_step[arm][k])
            if js >= 0:
                if js < n_steps:
                    s = plan.steps[js]
                    t_from, t_to = s.t_start, s.t_end
                else:
                    tr = sched.transits[js - n_steps]
                    t_from, t_to = tr.t_start, tr.t_end
                if js not in joint_segments:
                    if js >= n_steps and tr.path is not None:
                        # a transit with its collision-free path (planned from this tick)
                        path = np.asarray(tr.path)
                        transit_paths[js] = (path, path_lengths(path))
                        joint_segments[js] = (q_cmd[arm].copy(), path[-1].copy())
                        joint_errors[js] = tr.goal_error
                    else:
                        end_pose = _pose_at(plan, arm, t_to)
                        if collision:
                            _pose_world(ik, arm, k, q_new, q_cmd, grips, inter, last_inter,
                                        posture, sched.reference[arm])
                        end = ik.solve_robust(end_pose, q_cmd[arm])
                        joint_segments[js] = (q_cmd[arm].copy(), end.q)
                        # a joint-space move is judged by where it ends: its IK error
                        joint_errors[js] = (end.position_error, end.orientation_error)
                q_from, q_to = joint_segments[js]
                tau = (tplan - t_from) / max(t_to - t_from, 1e-9)
                if js in transit_paths:
                    path, lengths = transit_paths[js]
                    q_new[arm] = path_at(path, lengths, _min_jerk(tau))
                else:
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
            solved = True
            if collision:
                _pose_world(ik, arm, k, q_new, q_cmd, grips, inter, last_inter,
                            posture, sched.reference[arm])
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
                solved = False
            cur_p, cur_m = ik.site_arrays()
            dp = float(np.linalg.norm(cur_p - pos))
            da = _rotation_angle(cur_m, sched.target_mats[arm][k])
            perr[arm][k], rerr[arm][k] = dp, da
            reached[arm] = dp < 1e-4 and da < 1e-3
            if settle and unchanged and solved and not reached[arm]:
                reached[arm] = float(np.max(np.abs(q_new[arm] - q_cmd[arm]))) <= SETTLE_STEP
        for arm in ARMS:
            out[arm][k] = q_new[arm]
            q_cmd[arm] = q_new[arm]
            reached_at[arm][k] = reached[arm]
        if watch is not None:
            watch.look(k, q_new, inter[k])
            if stop_at_collision and (infeasible or watch.first_hit is not None) and k + 1 < n:
                stopped, n = True, k + 1
                break
    if stopped:
        out, perr, rerr = ({arm: a[arm][:n] for arm in ARMS} for a in (out, perr, rerr))
        reached_at = {arm: reached_at[arm][:n] for arm in ARMS}
        inter = inter[:n]
    return Sweep(out, perr, rerr, inter, infeasible, joint_segments, joint_errors, reached_at,
                 stopped, watch)


def _pose_world(
    ik: ArmIK, arm: str, k: int, q_new: Mapping[str, FloatArray],
    q_cmd: Mapping[str, FloatArray], grips: Mapping[str, float], inter: list[str],
    last_inter: dict[str, str | None], posture: bool, reference: FloatArray | None,
) -> None:
    """What ``arm``'s collision-aware IK sees at tick ``k`` (set only where it is solved):
    the other arm at its latest command, the grippers, the interaction phase and (with
    ``posture``) the posture target from the demonstrated joints ``reference``."""
    other = other_arm(arm)
    ik.set_world({other: q_new.get(other, q_cmd[other])}, grips)
    if last_inter[arm] != inter[k]:
        ik.set_interaction(inter[k])
        last_inter[arm] = inter[k]
    if posture:
        ik.set_posture(None if reference is None else reference[k])


def saturated_ticks(sched: TickSchedule, result: Sweep, limits: FloatArray,
                    tolerance: float = 1e-3) -> np.ndarray:
    """(n,) whether at that tick an arm tracking the plan's Cartesian path (not in a
    joint-space move) commands some joint at its velocity limit (``limits``, rad/s, within
    ``tolerance`` of it): the IK cannot follow the plan's speed there, and the position
    servos lag such commands."""
    n = len(sched.tick_times)
    out = np.zeros(n, dtype=bool)
    if n < 2:
        return out
    cap = (1.0 - tolerance) * np.asarray(limits) * sched.dt
    for arm in ARMS:
        step = np.abs(np.diff(result.commands[arm], axis=0))
        fast = np.any(step >= cap, axis=1)
        out[1:] |= fast & (sched.joint_step[arm][1:] < 0)
    return out


def plan_transit(
    ik: ArmIK, planner: JointPathPlanner, pose: Any, q_from: FloatArray, first: IKResult,
    reference: FloatArray | None, rng: np.random.Generator, *, goals: str = "aware",
) -> tuple[IKResult, FloatArray] | None:
    """A transit's goal joints and its collision-free path, or None.

    Goal candidates, each the collision-aware IK's solution of the transit's end pose:
    from the arm's command (``first``), from the demonstrated joints there
    (``reference``, the teacher's branch) and from the plain IK's solution (neutral and
    restarts, no margins: a query walking from the command may be held back on the way).
    Converged candidates that keep every margin are tried, the best first, until the
    planner finds a path to one.

    ``goals`` (:data:`TRANSIT_GOALS`): ``"aware"`` tries these candidates only;
    ``"plain"`` also tries the plain IK's own solutions, from the command, from the
    demonstrated joints and from neutral with restarts (a collision-aware refinement that
    is held back by a margin on its way may not converge although the plain solution keeps
    every margin), with every candidate projected into the joint range (the QP keeps the
    limits only up to its numerical tolerance, and a goal a micro-radian past its stop is
    refused by the planner).
    """
    candidates = [first]
    if reference is not None and np.all(np.isfinite(reference)):
        candidates.append(ik.solve(pose, reference))
    robust = shared_solver(ik.arm).solve_robust(pose, None)
    candidates.append(ik.solve(pose, robust.q))
    if goals == "plain":
        candidates = _plain_goals(ik, pose, q_from, reference, robust, candidates)
    elif goals != "aware":
        raise ValidationError(f"goals must be one of {list(TRANSIT_GOALS)}, got {goals!r}")
    tried: list[FloatArray] = []
    for goal in sorted(candidates, key=_score):
        if not goal.converged or any(np.allclose(goal.q, q, atol=1e-6) for q in tried):
            continue
        tried.append(goal.q)
        if not planner.valid_goal(goal.q):
            continue
        path = planner.plan(q_from, goal.q, rng)
        if path is not None:
            return goal, path
    return None


#: Which goals a transit may end at (:func:`plan_transit`): the collision-aware IK's
#: solutions only (``"aware"``), or also the plain IK's, all projected into the joint range
#: (``"plain"``).
TRANSIT_GOALS = ("aware", "plain")


def _plain_goals(ik: ArmIK, pose: Any, q_from: FloatArray, reference: FloatArray | None,
                 robust: IKResult, candidates: list[IKResult]) -> list[IKResult]:
    """``candidates`` and the plain IK's solutions of ``pose`` (from ``q_from``, from
    ``reference``, and ``robust``: from neutral with restarts), each projected into
    ``ik``'s joint range, with its pose error recomputed there."""
    plain = shared_solver(ik.arm)
    found = list(candidates)
    found.append(plain.solve(pose, q_from))
    if reference is not None and np.all(np.isfinite(reference)):
        found.append(plain.solve(pose, reference))
    found.append(robust)
    lo, hi = ik._joint_range()
    out = []
    for res in found:
        q = np.clip(res.q, lo, hi)
        if not np.array_equal(q, res.q):
            plain.fk_arrays(q)
            dp, da = plain.current_error(pose)
            res = IKResult(q, dp, da, res.iterations)
        out.append(res)
    return out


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
    #: the first (arm, step index) that cannot be tracked (the reason "unreachable", or
    #: behind a predicted collision), else None
    untracked: tuple[str, int] | None = None
    transits: tuple[Transit, ...] = ()  #: joint-space transits the plan was executed with
    slowdowns: tuple[Slowdown, ...] = ()  #: stretches the plan was run slower
    #: the refusal the plan had under the replanning rules before the wider ones
    #: (``ExecutorOptions.replan_on`` etc.) when those made it pass, else None
    refused_before: str | None = None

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
            # only when there are some: plans checked without transits keep their records
            **({"transits": [tr.to_dict() for tr in self.transits]} if self.transits else {}),
            **({"slowdowns": [sd.to_dict() for sd in self.slowdowns]}
               if self.slowdowns else {}),
            **({"refused_before": self.refused_before} if self.refused_before else {}),
        }


def _step_name(plan: Plan, index: int, t: float) -> str:
    if index < 0:
        return f"after the plan's end (t={t:.2f} s)"
    s = plan.steps[index]
    return f"step {index} ({s.label!r}, {s.arm} arm, t={t:.2f} s)"


#: When a motion step's tracking is judged: at the step's last tick, or at the first tick
#: from then on where the arm is within tolerance, up to its last tick before its next
#: step (or the sweep's end): an arm held back by a clearance margin may wait there for the
#: other arm to clear its way, as long as it arrives before it has to move on. Every plan
#: the first rule accepts, the second accepts too.
ARRIVALS = ("step-end", "before-next-step")


class _ClearanceScan:
    """The clearances a plan check looks at: every :data:`CLEARANCE_STRIDE`-th tick and
    every step boundary, skipping ticks where nothing moved since the last look; keeps
    the closest pair of each class and the first penetration (signed distance < 0)."""

    def __init__(self, sched: TickSchedule, collision: CollisionModel) -> None:
        n = len(sched.tick_times)
        boundary = np.zeros(n, dtype=bool)
        boundary[0] = boundary[-1] = True
        boundary[1:] |= sched.step_index[1:] != sched.step_index[:-1]
        self.sched, self.collision, self.boundary = sched, collision, boundary
        self.best: dict[str, Clearance] = {}
        self.when: dict[str, float] = {}
        self.first_hit: tuple[float, int, Clearance] | None = None
        self._last: tuple[Any, ...] | None = None

    def look(self, k: int, commands: Mapping[str, FloatArray], phase: str) -> None:
        """Tick ``k`` with the arms at ``commands`` (arm -> (7,)) in interaction ``phase``."""
        if k % CLEARANCE_STRIDE and not self.boundary[k]:
            return
        sched = self.sched
        state = (np.concatenate([commands[arm] for arm in ARMS]),
                 tuple(float(sched.targets[arm][2][k]) for arm in ARMS), phase)
        last = self._last
        if last is not None and state[1:] == last[1:] and np.array_equal(state[0], last[0]):
            return  # nothing moved since the last look: the same clearances
        self._last = state
        self.collision.set_state({arm: commands[arm] for arm in ARMS},
                                 dict(zip(ARMS, state[1], strict=True)))
        t = float(sched.tick_times[k] - sched.t0)
        for c in self.collision.clearances(None, phase=phase):
            if c.pair_class not in self.best or c.distance < self.best[c.pair_class].distance:
                self.best[c.pair_class], self.when[c.pair_class] = c, t
            if c.distance < 0.0 and self.first_hit is None:
                self.first_hit = (t, int(sched.step_index[k]), c)


def evaluate_sweep(
    plan: Plan, sched: TickSchedule, result: Sweep, collision: CollisionModel,
    *, arrival: str = "step-end",
) -> PlanCheck:
    """Judge a :class:`Sweep`: clearances with the arms posed at their commands, and
    tracking errors at step ends (``arrival``, :data:`ARRIVALS`) and in holds.

    The first predicted collision in time is reported: a penetration, or a tick where the
    collision-aware IK had no feasible step (at the same tick, the latter). A sweep that
    stopped there (:attr:`Sweep.stopped`) is judged on the ticks it covers."""
    if arrival not in ARRIVALS:
        raise ValidationError(f"arrival must be one of {list(ARRIVALS)}, got {arrival!r}")
    n = len(result.interaction)
    scan = result.scan
    if scan is None or scan.collision is not collision or scan.sched is not sched:
        scan = _ClearanceScan(sched, collision)
        for k in range(n):
            scan.look(k, {arm: result.commands[arm][k] for arm in ARMS}, result.interaction[k])
    best, when, first_hit = scan.best, scan.when, scan.first_hit
    # tracking: at the last tick of every motion step of the arm, and in its holds
    checks = {arm: np.zeros(n, dtype=bool) for arm in ARMS}
    checked_step = {arm: np.full(n, -1, dtype=np.int64) for arm in ARMS}
    for i, s in enumerate(plan.steps):
        inside = np.flatnonzero(sched.arm_step[s.arm][:n] == i)
        if not len(inside):
            continue
        if s.kind == "hold":
            checks[s.arm][inside] = True
            checked_step[s.arm][inside] = i
        else:
            k_end = int(inside[-1])
            if arrival == "before-next-step":
                # the first tick from the step's end on where the arm is there, if it
                # gets there before its next step (else the last tick before it)
                later = np.flatnonzero(sched.arm_step[s.arm][k_end + 1:n] >= 0)
                k_last = k_end + int(later[0]) if len(later) else n - 1
                window = np.arange(k_end, k_last + 1)
                there = np.flatnonzero(
                    (result.position_error[s.arm][window] <= TRACK_POSITION_TOLERANCE)
                    & (result.orientation_error[s.arm][window] <= TRACK_ORIENTATION_TOLERANCE)
                )
                k_end = int(window[there[0]]) if len(there) else k_last
            checks[s.arm][k_end] = True
            checked_step[s.arm][k_end] = i
    max_p = {arm: float(np.max(result.position_error[arm][checks[arm]], initial=0.0))
             for arm in ARMS}
    max_r = {arm: float(np.max(result.orientation_error[arm][checks[arm]], initial=0.0))
             for arm in ARMS}
    reason, message = None, "the plan is collision-free and trackable"
    untracked: tuple[str, int] | None = None
    if result.infeasible and (first_hit is None or result.infeasible[0][0] <= first_hit[0]):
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
    # the untracked step is named also behind a collision (replanning may start there)
    for arm in ARMS:
        bad = np.flatnonzero(checks[arm] & (
            (result.position_error[arm] > TRACK_POSITION_TOLERANCE)
            | (result.orientation_error[arm] > TRACK_ORIENTATION_TOLERANCE)
        ))
        if len(bad):
            k = int(bad[0])
            t = float(sched.tick_times[k] - sched.t0)
            untracked = (arm, int(checked_step[arm][k]))
            if reason is None:
                reason = "unreachable"
                message = (
                    f"the {arm} arm cannot track {_step_name(plan, int(checked_step[arm][k]), t)}"
                    f": its grip site would stay {result.position_error[arm][k] * 1000:.1f} mm "
                    f"and {np.rad2deg(result.orientation_error[arm][k]):.1f} deg off the plan "
                    f"(limits {TRACK_POSITION_TOLERANCE * 1000:.0f} mm, "
                    f"{np.rad2deg(TRACK_ORIENTATION_TOLERANCE):.0f} deg), held back by its "
                    "joint limits or clearance margins; move the action point towards the robot"
                )
            break
    return PlanCheck(reason is None, reason, message, best, when, max_p, max_r,
                     tuple(result.infeasible), untracked, sched.transits, sched.slowdowns)


def transit_for(plan: Plan, sched: TickSchedule, arm: str, step: int,
                radius: float) -> Transit | None:
    """The joint-space transit of a Cartesian motion step that keeps its path only within
    ``radius`` of the step's start and end poses.

    The transit starts at the first tick where the planned grip site is farther than
    ``radius`` from the step's start and ends at the first tick from which it stays
    within ``radius`` of the step's end. None when the path never leaves those two balls
    (nothing to replace) or the step is not a Cartesian motion of ``arm``.
    """
    s = plan.steps[step]
    if s.arm != arm or s.kind == "hold" or s.interpolation != "cartesian":
        return None
    inside = np.flatnonzero(sched.arm_step[arm] == step)
    if len(inside) < 3:
        return None
    pos = sched.targets[arm][0][inside]
    start, end = pos[0], pos[-1]
    away = np.flatnonzero(np.linalg.norm(pos - start, axis=1) > radius)
    far = np.flatnonzero(np.linalg.norm(pos - end, axis=1) > radius)
    if not len(away) or not len(far):
        return None
    a, b = int(away[0]), int(far[-1]) + 1
    if b >= len(inside) or b - a < 2:
        return None
    return Transit(arm, step, float(sched.plan_times[inside[a]]),
                   float(sched.plan_times[inside[b]]), float(radius))


__all__ = [
    "ARRIVALS",
    "CLEARANCE_STRIDE",
    "FINGER_ZONE",
    "SETTLE_STEP",
    "TRACK_ORIENTATION_TOLERANCE",
    "TRACK_POSITION_TOLERANCE",
    "TRANSIT_GOALS",
    "PlanCheck",
    "PlanRejected",
    "Slowdown",
    "Sweep",
    "TickSchedule",
    "Transit",
    "evaluate_sweep",
    "interaction_phase",
    "interaction_phases",
    "plan_clock",
    "plan_transit",
    "saturated_ticks",
    "schedule",
    "sweep",
    "transit_for",
]
