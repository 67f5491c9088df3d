"""Analytic dual-arm demonstrations with known segment times and gripper events.

:func:`synthetic_demo` builds a :class:`~tooluse.demo.Demonstration` of one of the three
tool patterns of the paper without a simulator, for tests, examples and other engineers:

* ``glue-pen`` and ``drill``: the tool arm brings the tool over the action point P (MP0);
  the button arm moves to the button, closes its gripper to press (open -> close -> open)
  and returns to its starting (neutral) pose (MP1 = before / during / after).
* ``tacker``: as above, but the button arm first makes an extra alignment motion to a via
  point beside the button (MP1, no gripper change), and its gripper starts *closed* and
  opens to press (close -> open -> close) in MP2.

Every motion is a minimum-jerk path plus a smooth sideways/upward bump (zero velocity at
both ends), so a straight-line planner and a DMP give visibly different paths. The
geometry of everything that relates to the tool is expressed in the frame of P, so a
demonstration generated for a rigidly moved P is the first one rigidly moved (apart from
the neutral poses, which stay in the robot base frame).

The generator reports what the segmenter should find (:class:`ExpectedSegment`): each
boundary is the first sample at or after the instant an activation or gripper command
changes, so the answer is exact on any sample rate or timestamp jitter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from tooluse import _validate as _v
from tooluse._schema import ARMS, TOOLS, other_arm
from tooluse.demo import ArmRecording, Demonstration
from tooluse.errors import ValidationError
from tooluse.frames import FloatArray, Pose

#: Default action point: on the table in front of the robot, yawed by 0.1 rad.
DEFAULT_ACTION_POINT = Pose.from_xyz_rpy((0.72, -0.05, -0.06), (0.0, 0.0, 0.1))
#: Neutral (starting) end-effector poses in Baxter's base frame: grippers pointing down.
NEUTRAL_POSES: dict[str, Pose] = {
    "left": Pose.from_xyz_rpy((0.58, 0.45, 0.22), (np.pi, 0.0, 0.0)),
    "right": Pose.from_xyz_rpy((0.58, -0.45, 0.22), (np.pi, 0.0, 0.0)),
}
#: Highest sample rate (Hz) and most press cycles a synthetic demonstration takes.
MAX_RATE = 10_000.0
MAX_PRESS_CYCLES = 100
#: Measured opening of a gripper closed on the tool / on a button (fingers stop on it).
CLOSED_ON_OBJECT = 0.25


@dataclass(frozen=True)
class ToolGeometry:
    """Where the end-effectors go, in the action-point frame, for a right-hand tool arm.

    ``*_rpy`` are extrinsic roll-pitch-yaw angles (rad). For a left tool arm everything is
    mirrored through the x-z plane of P.
    """

    tool_ee: tuple[float, ...]  #: tool arm's end-effector over P (x, y, z)
    tool_ee_rpy: tuple[float, ...]
    press_ee: tuple[float, ...]  #: button arm's end-effector while pressing
    press_ee_rpy: tuple[float, ...]
    approach_ee: tuple[float, ...]  #: via point of the tacker's alignment step
    press_mode: str  #: "close" (glue-pen, drill) or "open" (tacker)
    alignment_step: bool  #: an extra MP of the button arm before pressing
    tool_bump: tuple[float, ...] = (0.0, -0.06, 0.10)  #: arc of the tool arm (P frame)
    press_bump: tuple[float, ...] = (-0.05, 0.04, 0.08)  #: arc towards the button (P frame)
    return_bump: tuple[float, ...] = (0.0, 0.0, 0.07)  #: arc back to neutral (base frame)


TOOL_GEOMETRY: dict[str, ToolGeometry] = {
    "glue-pen": ToolGeometry(
        tool_ee=(0.0, 0.0, 0.20), tool_ee_rpy=(np.pi, 0.0, 0.3),
        press_ee=(0.02, 0.09, 0.27), press_ee_rpy=(np.pi / 2, 0.0, -0.2),
        approach_ee=(0.02, 0.18, 0.30), press_mode="close", alignment_step=False,
    ),
    "drill": ToolGeometry(
        tool_ee=(-0.03, 0.0, 0.24), tool_ee_rpy=(np.pi, 0.25, 0.0),
        press_ee=(0.08, 0.07, 0.18), press_ee_rpy=(np.pi / 2, 0.3, 0.4),
        approach_ee=(0.15, 0.15, 0.22), press_mode="close", alignment_step=False,
        press_bump=(0.08, 0.06, -0.04),
    ),
    "tacker": ToolGeometry(
        tool_ee=(0.0, 0.01, 0.16), tool_ee_rpy=(np.pi, 0.0, -0.2),
        press_ee=(-0.02, 0.05, 0.25), press_ee_rpy=(2.4, 0.0, 0.1),
        approach_ee=(-0.02, 0.16, 0.33), press_mode="open", alignment_step=True,
    ),
}


Window = tuple[float, float] | None


@dataclass(frozen=True)
class ExpectedSegment:
    """A segment the segmenter should find: boundaries are sample times."""

    arm: str
    kind: str  #: "motion" or "hold"
    phase: str  #: "full", "before", "during" or "after"
    primitive: int
    t_start: float
    t_end: float
    gripper_command: float  #: commanded opening during the segment
    #: for a split between two press cycles: the times of the dwell where it may fall
    split_window: tuple[float, float] | None = None


@dataclass(frozen=True)
class GripperEvent:
    """The gripper command of ``arm`` changes to ``command`` at sample time ``time``."""

    time: float
    arm: str
    command: float


@dataclass(frozen=True)
class SyntheticDemo:
    """A generated demonstration and the ground truth it was generated from."""

    demo: Demonstration
    segments: tuple[ExpectedSegment, ...]
    gripper_events: tuple[GripperEvent, ...]
    neutral: dict[str, Pose]
    action_point: Pose
    #: analytic poses of each arm at any time (no noise): ``pose_at[arm](t) -> (pos, quat)``
    keyframes: dict[str, tuple[_Move, ...]] = field(repr=False, default_factory=dict)

    def true_poses(self, arm: str, times: NDArray[np.float64]) -> tuple[FloatArray, FloatArray]:
        """Noise-free poses of ``arm`` at ``times`` (the analytic trajectory)."""
        return _evaluate(self.keyframes[arm], self.neutral[arm], np.asarray(times, float))


@dataclass(frozen=True)
class _Move:
    t0: float
    t1: float
    start: Pose
    goal: Pose
    bump: FloatArray  #: peak offset of the arc, base frame


def _min_jerk(s: FloatArray) -> FloatArray:
    return np.clip(10 * s**3 - 15 * s**4 + 6 * s**5, 0.0, 1.0)


def _evaluate(
    moves: Sequence[_Move], rest: Pose, times: FloatArray
) -> tuple[FloatArray, FloatArray]:
    n = len(times)
    pos = np.broadcast_to(rest.position, (n, 3)).copy()
    quat = np.broadcast_to(rest.quaternion, (n, 4)).copy()
    for mv in moves:  # in time order: after a move the arm rests at its goal
        after = times >= mv.t1
        pos[after] = mv.goal.position
        quat[after] = mv.goal.quaternion
        inside = (times > mv.t0) & (times < mv.t1)
        if not np.any(inside):
            continue
        s = (times[inside] - mv.t0) / (mv.t1 - mv.t0)
        m = _min_jerk(s)
        bump = 16.0 * s**2 * (1.0 - s) ** 2
        pos[inside] = (
            mv.start.position + m[:, None] * (mv.goal.position - mv.start.position)
            + bump[:, None] * mv.bump
        )
        key = Rotation.from_quat(np.stack([mv.start.quaternion, mv.goal.quaternion]))
        quat[inside] = Slerp([0.0, 1.0], key)(m).as_quat()
    return pos, quat


def _rel(ap: Pose, xyz: Sequence[float], rpy: Sequence[float], mirror: bool) -> Pose:
    x, y, z = xyz
    r, p, yaw = rpy
    if mirror:
        y, r, yaw = -y, -r, -yaw
    return ap @ Pose.from_xyz_rpy((x, y, z), (r, p, yaw))


def _vec(ap: Pose, v: Sequence[float], mirror: bool) -> FloatArray:
    x, y, z = v
    return ap.rotation.apply(np.array([x, -y if mirror else y, z]))


def synthetic_demo(
    tool: str = "glue-pen",
    *,
    tool_arm: str = "right",
    action_point: Pose | None = None,
    neutral: dict[str, Pose] | None = None,
    rate: float = 100.0,
    jitter: float = 0.0,
    noise: float = 0.0,
    chatter: bool = False,
    lead_idle: float = 0.5,
    trail_idle: float = 0.5,
    gap: float = 0.5,
    move_time: float = 2.0,
    dwell: float = 0.3,
    press_time: float = 0.6,
    press_cycles: int = 1,
    tool_return: bool = False,
    speed: float = 1.0,
    seed: int | np.random.Generator | None = 0,
) -> SyntheticDemo:
    """Generate a demonstration of ``tool`` with known segments and gripper events.

    Args:
        tool: one of ``glue-pen``, ``drill``, ``tacker``.
        tool_arm: the arm holding the tool; the other arm presses the button.
        action_point: P (default :data:`DEFAULT_ACTION_POINT`).
        neutral: starting poses of the arms (default :data:`NEUTRAL_POSES`).
        rate: sample rate (Hz); ``jitter`` adds uniform timestamp noise of that fraction
            of a sample period (timestamps stay sorted).
        noise: standard deviation (m) of Gaussian noise on the recorded positions (and
            ``noise`` rad on orientations, and on the measured gripper opening).
        chatter: add cuff-button and gripper bounce (toggles shorter than 40 ms) at every
            activation and gripper edge.
        lead_idle, trail_idle: idle time (s) before the first / after the last MP; 0 makes
            the activation start at sample 0 / end at the last sample.
        gap: idle time between MPs (s). move_time: duration of each motion (s).
        dwell: pause (s) inside an MP before and after each motion and press.
        press_time: how long the button is held (s). press_cycles: presses per MP.
        tool_return: end with an MP of the tool arm bringing the tool back to neutral
            (as the simulated teacher does).
        speed: divides every duration (a faster teacher).
        seed: seed or Generator for noise, jitter and chatter.
    """
    if not isinstance(tool, str) or tool not in TOOLS:
        raise ValidationError(
            f"tool must be one of {list(TOOLS)}, got {_v.seen(tool)}: synthetic_demo knows the "
            "built-in tools' geometry only (any tool name works in a recorded Demonstration)"
        )
    if not isinstance(tool_arm, str) or tool_arm not in ARMS:
        raise ValidationError(f"tool_arm must be one of {list(ARMS)}, got {_v.seen(tool_arm)}")
    press_cycles = _v.as_int("press_cycles", press_cycles, low=1, high=MAX_PRESS_CYCLES)
    rate = _v.as_float("rate", rate, low=0.0, low_open=True, high=MAX_RATE, unit="Hz")
    speed = _v.check_duration_scale("speed", speed)
    jitter = _v.as_float("jitter", jitter, low=0.0, high=1.0,
                         fix="a fraction of the sample period")
    noise = _v.as_float("noise", noise, low=0.0, high=1.0, unit="m (and rad)")
    for name, value in (("lead_idle", lead_idle), ("trail_idle", trail_idle), ("gap", gap),
                        ("dwell", dwell)):
        _v.as_float(name, value, low=0.0, high=_v.MAX_DURATION, unit="s")
    for name, value in (("move_time", move_time), ("press_time", press_time)):
        _v.check_duration(name, value)
    if action_point is not None:
        _v.check_instance("action_point", action_point, Pose)
    if neutral is not None:
        _v.check_mapping("neutral", neutral, "pass {'left': Pose, 'right': Pose} or None")
        for arm in ARMS:
            if arm not in neutral:
                raise ValidationError(f"neutral lacks the arm {arm!r}; give a Pose for both arms")
            _v.check_instance(f"neutral[{arm!r}]", neutral[arm], Pose)
    if not (seed is None or isinstance(seed, np.random.Generator) or (
        isinstance(seed, int | np.integer) and not isinstance(seed, bool) and seed >= 0
    )):
        raise ValidationError(
            f"seed must be an integer >= 0, a numpy Generator or None, got {_v.seen(seed)}"
        )
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    geo = TOOL_GEOMETRY[tool]
    ap = action_point if action_point is not None else DEFAULT_ACTION_POINT
    rest = dict(neutral) if neutral is not None else dict(NEUTRAL_POSES)
    mirror = tool_arm == "left"
    button_arm = other_arm(tool_arm)
    mt, dw, pt = move_time / speed, dwell / speed, press_time / speed

    tool_goal = _rel(ap, geo.tool_ee, geo.tool_ee_rpy, mirror)
    press = _rel(ap, geo.press_ee, geo.press_ee_rpy, mirror)
    approach = _rel(ap, geo.approach_ee, geo.press_ee_rpy, mirror)
    pressed = 0.0 if geo.press_mode == "close" else 1.0
    released = 1.0 - pressed

    moves: dict[str, list[_Move]] = {a: [] for a in ARMS}
    # MPs: (arm, t_on, t_off, phases); a phase is (kind, phase, command, t_end, window)
    # with t_end the instant of the gripper change that ends it (None: the MP's end) and
    # window the dwell in which a split between two presses falls.
    mps: list[tuple[str, float, float, list[tuple[str, str, float, float | None, Window]]]] = []
    grip_changes: list[tuple[str, float, float]] = []
    t = lead_idle / speed

    # MP0: the tool arm positions the tool over P
    moves[tool_arm].append(
        _Move(t + dw, t + dw + mt, rest[tool_arm], tool_goal, _vec(ap, geo.tool_bump, mirror))
    )
    mps.append((tool_arm, t, t + 2 * dw + mt, [("motion", "full", 0.0, None, None)]))
    t = t + 2 * dw + mt + gap / speed
    current = rest[button_arm]
    if geo.alignment_step:
        moves[button_arm].append(
            _Move(t + dw, t + dw + mt, current, approach, _vec(ap, geo.press_bump, mirror))
        )
        mps.append((button_arm, t, t + 2 * dw + mt, [("motion", "full", released, None, None)]))
        current = approach
        t = t + 2 * dw + mt + gap / speed
    # the pressing MP: before / during / after, once per press cycle
    t_on = t
    phases: list[tuple[str, str, float, float | None, Window]] = []
    for cycle in range(press_cycles):
        if cycle == 0:
            bump = _vec(ap, geo.press_bump, mirror)
            moves[button_arm].append(_Move(t + dw, t + dw + mt, current, press, bump))
            t_press = t + 2 * dw + mt
        else:  # retract to the via point, rest there, come back to the button
            half = mt / 2
            moves[button_arm].append(_Move(t + dw, t + dw + half, press, approach, np.zeros(3)))
            rest_t0 = t + dw + half
            rest_t1 = rest_t0 + 2 * dw
            moves[button_arm].append(_Move(rest_t1, rest_t1 + half, approach, press, np.zeros(3)))
            t_press = rest_t1 + half + dw
            # the previous 'after' and this 'before' share the retract: split in the rest
            phases.append(("motion", "after", released, t_press, (rest_t0, rest_t1)))
        phases.append(("motion", "before", released, t_press, None))
        grip_changes.append((button_arm, t_press, pressed))
        t_release = t_press + pt
        phases.append(("hold", "during", pressed, t_release, None))
        grip_changes.append((button_arm, t_release, released))
        current = press
        t = t_release
    moves[button_arm].append(
        _Move(t + dw, t + dw + mt, current, rest[button_arm],
              np.asarray(geo.return_bump, dtype=np.float64))
    )
    phases.append(("motion", "after", released, None, None))
    t_off = t + 2 * dw + mt
    mps.append((button_arm, t_on, t_off, phases))
    if tool_return:  # the tool arm brings the tool back to its neutral pose
        t = t_off + gap / speed
        moves[tool_arm].append(
            _Move(t + dw, t + dw + mt, tool_goal, rest[tool_arm],
                  np.asarray(geo.return_bump, dtype=np.float64))
        )
        t_off = t + 2 * dw + mt
        mps.append((tool_arm, t, t_off, [("motion", "full", 0.0, None, None)]))
    t_end = t_off + trail_idle / speed

    # ------------------------------------------------------------ sampling
    period = 1.0 / rate
    _v.check_size("the number of samples (duration x rate)", int(t_end * rate) + 1,
                  _v.MAX_PLAN_SAMPLES, "lower the rate or shorten the timings")
    n = int(np.floor(t_end * rate + 1e-9)) + 1
    times: FloatArray = np.arange(n, dtype=np.float64) * period
    if jitter > 0:
        times = times + rng.uniform(-0.5, 0.5, n) * min(jitter, 0.9) * period
        times[0] = 0.0
    if times[-1] < t_off - 1e-12:  # the last sample must see the last motion end
        times = np.append(times, t_off)
    n = len(times)

    def first_at(t_event: float) -> int:
        return int(np.searchsorted(times, t_event - 1e-9, side="left"))

    act = {a: np.zeros(n, dtype=bool) for a in ARMS}
    for k, (arm, on, off, _) in enumerate(mps):
        last_mp = k == len(mps) - 1
        stop = n if (last_mp and trail_idle <= 0) else first_at(off)
        act[arm][first_at(on) : stop] = True
    command = {tool_arm: np.zeros(n), button_arm: np.full(n, released)}
    for arm, tc, value in sorted(grip_changes, key=lambda c: c[1]):
        command[arm][first_at(tc) :] = value

    arms_rec: dict[str, ArmRecording] = {}
    for arm in ARMS:
        pos, quat = _evaluate(moves[arm], rest[arm], times)
        if noise > 0:
            pos = pos + rng.normal(0.0, noise, pos.shape)
            quat = (Rotation.from_rotvec(rng.normal(0.0, noise, (n, 3)))
                    * Rotation.from_quat(quat)).as_quat()
        measured = _measured_opening(times, command[arm])
        if noise > 0:
            measured = np.clip(measured + rng.normal(0.0, noise, n), 0.0, 1.0)
        a_arm = act[arm]
        cmd = command[arm]
        if chatter:
            a_arm = _add_chatter(times, a_arm, rng)
            cmd = np.where(_add_chatter(times, cmd > 0.5, rng), 1.0, 0.0)
        arms_rec[arm] = ArmRecording(pos, quat, measured, cmd, a_arm)

    # ------------------------------------------------------------ ground truth
    expected: list[ExpectedSegment] = []
    for mp_i, (arm, _, _, mp_phases) in enumerate(mps):
        i_start = first_at(mps[mp_i][1])
        inactive = np.flatnonzero(~act[arm][i_start:])
        i_stop = i_start + int(inactive[0]) - 1 if inactive.size else n - 1
        lo = i_start
        for kind, phase, cmd_value, p_end, window in mp_phases:
            if window is not None:  # split between two presses: the dwell's middle sample
                w0, w1 = first_at(window[0]), first_at(window[1]) - 1
                assert p_end is not None
                mid = 0.5 * (times[lo] + times[first_at(p_end)])
                hi = min(max(int(np.argmin(np.abs(times - mid))), w0), w1)
            elif p_end is None:
                hi = i_stop
            else:
                hi = first_at(p_end)
            expected.append(ExpectedSegment(
                arm, kind, phase, mp_i, float(times[lo]), float(times[hi]), cmd_value,
                None if window is None else (float(times[w0]), float(times[w1])),
            ))
            lo = hi
    events = tuple(
        GripperEvent(float(times[first_at(tc)]), arm, value)
        for arm, tc, value in sorted(grip_changes, key=lambda c: c[1])
    )
    demo = Demonstration(
        times=times,
        arms=arms_rec,
        action_point_positions=ap.position,
        action_point_quaternions=ap.quaternion,
        tool=tool,
        tool_arm=tool_arm,
        source=f"synthetic:{tool}",
        metadata={
            "generator": "tooluse.synthetic",
            "rate": rate, "jitter": jitter, "noise": noise, "chatter": chatter,
            "press_cycles": press_cycles, "tool_return": tool_return, "speed": speed,
        },
    )
    return SyntheticDemo(
        demo=demo,
        segments=tuple(expected),
        gripper_events=events,
        neutral=rest,
        action_point=ap,
        keyframes={a: tuple(moves[a]) for a in ARMS},
    )


def _measured_opening(times: FloatArray, command: FloatArray) -> FloatArray:
    """First-order response (time constant 50 ms) of the fingers; they stop on the object."""
    target = np.where(command > 0.5, 1.0, CLOSED_ON_OBJECT)
    out = np.empty_like(target)
    out[0] = target[0]
    dt = np.diff(times, prepend=times[0])
    for k in range(1, len(times)):
        a = 1.0 - np.exp(-dt[k] / 0.05)
        out[k] = out[k - 1] + a * (target[k] - out[k - 1])
    return out


def _add_chatter(times: FloatArray, mask: NDArray[np.bool_], rng: np.random.Generator) -> (
    NDArray[np.bool_]
):
    """Toggle a few samples next to every edge (bounce shorter than 40 ms)."""
    out = mask.copy()
    edges = np.flatnonzero(np.diff(mask.astype(np.int8))) + 1
    for e in edges:
        lo = np.searchsorted(times, times[e] - 0.04)
        hi = np.searchsorted(times, times[e] + 0.04)
        for k in range(lo, hi):
            if k != e and rng.random() < 0.3:
                out[k] = ~out[k]
    return out


__all__ = [
    "DEFAULT_ACTION_POINT",
    "NEUTRAL_POSES",
    "TOOL_GEOMETRY",
    "ExpectedSegment",
    "GripperEvent",
    "SyntheticDemo",
    "ToolGeometry",
    "synthetic_demo",
]
