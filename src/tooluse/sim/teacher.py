"""A scripted kinesthetic teacher: demonstrates each tool as a person would on Baxter.

The teacher moves one arm at a time in zero-gravity mode and toggles that arm's
activation S_i with the cuff button: on when the arm starts to move, off when it has come
to rest, with short idle gaps between the arms. The script (paper Figs. 11-13):

* **MP1, tool arm:** from neutral up and over to a via point above the use pose, then down
  until the tip is ``hover_height`` above P (glue pen and drill pointing down, the tacker's
  nose just above P);
* **MP2, button arm:** ``before``: neutral -> a via point above the approach point ->
  approach via point (on the button's pressing side, :attr:`ToolSpec.tool_from_approach`)
  -> press pose (:attr:`ToolSpec.tool_from_press`); ``during``: the gripper presses (glue
  pen, drill: close the open gripper; tacker: open the closed gripper), holds, and lets
  go; ``after``: back out to the approach point, up, and to neutral;
* **MP3, tool arm:** back up through the via point to neutral.

Timing is human-like: every piece is a minimum-jerk motion whose duration comes from its
length and a seeded speed (varied piece by piece), plus dwell times at via points and
seeded idle gaps; a seeded physiological tremor (band-limited 6-12 Hz noise, 0.3 mm RMS)
is added to the active arm's hand position. :func:`teaching_script` builds all of this as a
:class:`~tooluse.plan.Plan` (both arms on one 100 Hz time base) plus the activation
signals; :func:`teach` runs the plan through the executor on the simulated Baxter and
turns the recorded :class:`~tooluse.sim.episode.Episode` into a
:class:`~tooluse.demo.Demonstration` holding exactly what Baxter records: both grip-site
poses, measured gripper openings and the gripper commands, S1/S2, the joint states and the
marker pose P.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt
from scipy.spatial.transform import Rotation

from tooluse._schema import ARMS, check_arm, other_arm
from tooluse._validate import check_seed
from tooluse.demo import ArmRecording, Demonstration
from tooluse.errors import DemonstrationError, ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.plan import ArmPlan, Plan, PlanStep
from tooluse.sim.tools import resolve_tool
from tooluse.sim.toolspec import ToolSpec

#: A tool as the teacher takes it: a built-in tool's name or a :class:`ToolSpec`.
ToolLike = str | ToolSpec

RATE = 100.0  #: Hz, the script's and the recording's sample rate
#: m, height of the tool arm's via point above the use pose (MP1 and MP3)
LIFT = 0.10
TREMOR_RMS = 0.0003  #: m, per axis, physiological tremor of the teacher's hand
TREMOR_BAND = (6.0, 12.0)  #: Hz
#: seeded ranges (low, high) of the teacher's behaviour
SPEED_RANGE = (0.12, 0.20)  #: m/s, mean speed of a free motion piece
SLOW_SPEED_RANGE = (0.04, 0.07)  #: m/s, the last few cm into the use or press pose
TURN_RATE_RANGE = (0.7, 1.1)  #: rad/s, mean turning rate of the hand
DWELL_RANGE = (0.15, 0.35)  #: s, pause at a via point or at the end of a motion
IDLE_RANGE = (0.4, 0.8)  #: s, both arms idle (start, between MPs, end)
CUFF_DELAY_RANGE = (0.15, 0.30)  #: s, cuff press -> hand starts moving (and stop -> cuff)
GRIPPER_HOLD_RANGE = (0.8, 1.2)  #: s, gripper pressing the button
MIN_PIECE = 0.5  #: s, shortest motion piece


@dataclass(frozen=True)
class TeachingScript:
    """The teacher's plan and the cuff-button activations on its time base."""

    plan: Plan
    activation: Mapping[str, NDArray[np.bool_]]  #: arm -> (M,) S_i on plan.times
    key_poses: Mapping[str, Pose] = field(default_factory=dict)  #: name -> grip-site pose

    def activation_at(self, arm: str, times: FloatArray) -> NDArray[np.bool_]:
        """S_i at arbitrary times (the last plan sample at or before each time; False after)."""
        t = np.asarray(times, dtype=np.float64)
        idx = np.searchsorted(self.plan.times, t + 1e-9, side="right") - 1
        act = np.asarray(self.activation[check_arm("arm", arm)])
        out = np.where((idx >= 0) & (idx < len(act)), act[np.clip(idx, 0, len(act) - 1)], False)
        return out & (t <= self.plan.times[-1] + 1e-9)


def _min_jerk(s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Minimum-jerk profile and its derivative for s in [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2), 30 * s**2 * (1 - s) ** 2


class _Track:
    """One arm's pose and gripper samples, built piece by piece on the 100 Hz grid."""

    def __init__(self, start: Pose, gripper: float) -> None:
        self.pos: list[FloatArray] = [start.position.copy()]
        self.quat: list[FloatArray] = [start.quaternion.copy()]
        self.vel: list[FloatArray] = [np.zeros(3)]
        self.omega: list[FloatArray] = [np.zeros(3)]
        self.grip: list[float] = [gripper]

    @property
    def pose(self) -> Pose:
        return Pose(self.pos[-1], self.quat[-1])

    def hold(self, n: int) -> None:
        for _ in range(n):
            self.pos.append(self.pos[-1].copy())
            self.quat.append(self.quat[-1].copy())
            self.vel.append(np.zeros(3))
            self.omega.append(np.zeros(3))
            self.grip.append(self.grip[-1])

    def move(self, goal: Pose, duration: float) -> None:
        n = max(1, round(duration * RATE))
        p0, q0 = self.pos[-1], Rotation.from_quat(self.quat[-1].copy())
        dp = goal.position - p0
        rotvec = (goal.rotation * q0.inv()).as_rotvec()
        s, ds = _min_jerk(np.arange(1, n + 1) / n)
        T = n / RATE
        for k in range(n):
            self.pos.append(p0 + s[k] * dp)
            self.quat.append((Rotation.from_rotvec(s[k] * rotvec) * q0).as_quat())
            self.vel.append(ds[k] / T * dp)
            self.omega.append(ds[k] / T * rotvec)
            self.grip.append(self.grip[-1])
        self.quat[-1] = goal.quaternion.copy()
        self.pos[-1] = goal.position.copy()

    def set_gripper(self, value: float) -> None:
        self.grip[-1] = float(value)

    def __len__(self) -> int:
        return len(self.pos)


class _ScriptSteps:
    """Both arms' tracks on one time base and the plan steps made from them (what a
    teacher's script builder shares)."""

    def __init__(self, tracks: Mapping[str, _Track], tool_arm: str) -> None:
        self.tracks = tracks
        self.tool_arm = tool_arm
        self.steps: list[PlanStep] = []

    def now(self) -> int:
        """The index of the last sample (both tracks are equally long)."""
        return len(self.tracks[self.tool_arm]) - 1

    def idle(self, n: int) -> None:
        """Both arms hold still for ``n`` samples."""
        for tr in self.tracks.values():
            tr.hold(n)

    def step(self, arm: str, kind: str, label: str, i0: int, i1: int, segment: int) -> None:
        """A plan step of ``arm`` over samples ``i0..i1`` (base frame)."""
        self.steps.append(PlanStep(arm=arm, kind=kind,  # type: ignore[arg-type]
                                   label=label, t_start=i0 / RATE, t_end=i1 / RATE,
                                   gripper_command=self.tracks[arm].grip[i1],
                                   segment_index=segment, frame="base"))


class _Teacher:
    """Seeded human timing."""

    def __init__(self, rng: np.random.Generator, speed: float) -> None:
        self.rng = rng
        self.speed = speed

    def uniform(self, bounds: tuple[float, float]) -> float:
        return float(self.rng.uniform(*bounds))

    def samples(self, bounds: tuple[float, float]) -> int:
        return max(1, round(self.uniform(bounds) / self.speed * RATE))

    def duration(self, a: Pose, b: Pose, slow: bool = False) -> float:
        dist, angle = a.distance_to(b)
        v = self.uniform(SLOW_SPEED_RANGE if slow else SPEED_RANGE)
        w = self.uniform(TURN_RATE_RANGE)
        # min-jerk peak speed is 1.875x its mean: the mean speed sets the duration
        return max(MIN_PIECE, dist / v, angle / w) / self.speed


def _tremor(rng: np.random.Generator, n: int, rms: float = TREMOR_RMS,
            band: tuple[float, float] = TREMOR_BAND) -> FloatArray:
    """(n, 3) band-limited noise (``band`` Hz) with ``rms`` per axis."""
    if n < 16:
        return np.zeros((n, 3))
    sos = butter(2, band, btype="bandpass", fs=RATE, output="sos")
    raw = sosfiltfilt(sos, rng.standard_normal((n + 64, 3)), axis=0)[32:32 + n]
    std = raw.std(axis=0)
    return np.asarray(raw / np.where(std > 0, std, 1.0) * rms)


def use_poses(
    tool: ToolLike, action_point: Pose, tool_arm: str = "right"
) -> dict[str, Pose]:
    """The script's key grip-site poses for ``action_point`` (base frame), from the spec
    alone (``tool``: a :class:`ToolSpec` or a built-in tool's name).

    ``tool_use``/``tool_above``: the tool arm in use and at the via point above;
    ``press``/``approach``: the button arm at the press and at the approach via point;
    ``retreat``: the button arm's via point above the approach point (on the way in and out).
    """
    spec = resolve_tool(tool, tool_arm)
    world_from_tool = action_point @ spec.action_from_tool
    use = world_from_tool @ spec.grip_from_tool.inverse()
    up = action_point.rotation.apply([0.0, 0.0, LIFT])
    approach = world_from_tool @ spec.tool_from_approach
    return {
        "tool_use": use,
        "tool_above": Pose(use.position + up, use.quaternion),
        "press": world_from_tool @ spec.tool_from_press,
        "approach": approach,
        "retreat": Pose(approach.position + up, approach.quaternion),
    }


def teaching_script(
    tool: ToolLike,
    action_point: Pose,
    neutral: Mapping[str, Pose],
    *,
    tool_arm: str = "right",
    seed: int | np.random.Generator = 0,
    speed: float = 1.0,
) -> TeachingScript:
    """The teacher's demonstration as a plan (poses of both arms, 100 Hz) and S1/S2.

    ``neutral`` gives each arm's grip-site pose at rest (``Scene.neutral_pose``).
    ``tool`` is a :class:`ToolSpec` (``Scene.tool_spec``) or a built-in tool's name; the
    script comes from the spec alone (its use, press and approach poses and press mode).
    """
    check_arm("tool_arm", tool_arm)
    spec: ToolSpec = resolve_tool(tool, tool_arm)
    if not (np.isfinite(speed) and 0.2 <= speed <= 5.0):
        raise ValidationError(f"speed must be between 0.2 and 5 (1 = normal), got {speed!r}")
    for arm in ARMS:
        if arm not in neutral:
            raise ValidationError(f"neutral is missing the {arm!r} arm's pose")
    rng = np.random.default_rng(check_seed("seed", seed))  # a Generator is used as it is
    teacher = _Teacher(rng, float(speed))
    button_arm = other_arm(tool_arm)
    keys = use_poses(spec, action_point, tool_arm)
    rest_open = 1.0 if spec.press_mode == "close" else 0.0
    tracks = {tool_arm: _Track(neutral[tool_arm], 0.0), button_arm: _Track(neutral[button_arm],
                                                                           rest_open)}
    activation: dict[str, list[tuple[int, int]]] = {arm: [] for arm in ARMS}
    script_steps = _ScriptSteps(tracks, tool_arm)
    steps, now, idle, step = script_steps.steps, script_steps.now, script_steps.idle, \
        script_steps.step
    tremor_spans: list[tuple[str, int, int]] = []

    def moving(arm: str, label: str, segment: int, pieces: list[tuple[Pose, bool]]) -> None:
        """Move ``arm`` through ``pieces`` (goal, slow?) with dwells; the other arm holds.

        Each piece is one plan step (``label/1``, ``label/2``, ...), so the executor's
        reachability check visits every via point.
        """
        for k, (goal, slow) in enumerate(pieces):
            tr = tracks[arm]
            n0 = len(tr)
            tr.move(goal, teacher.duration(tr.pose, goal, slow))
            tracks[other_arm(arm)].hold(len(tr) - n0)
            step(arm, "motion", f"{label}/{k + 1}", n0 - 1, len(tr) - 1, segment)
            if k < len(pieces) - 1:
                idle(teacher.samples(DWELL_RANGE))

    idle(teacher.samples(IDLE_RANGE))
    # MP1: the tool arm brings the tool over P
    on = now()
    idle(teacher.samples(CUFF_DELAY_RANGE))
    moving(tool_arm, "mp0", 0, [(keys["tool_above"], False), (keys["tool_use"], True)])
    idle(teacher.samples(DWELL_RANGE))
    activation[tool_arm].append((on, now()))
    tremor_spans.append((tool_arm, on, now()))
    idle(teacher.samples(IDLE_RANGE))

    # MP2: the button arm presses the button
    on = now()
    idle(teacher.samples(CUFF_DELAY_RANGE))
    moving(button_arm, "mp1.before", 1, [(keys["retreat"], False), (keys["approach"], False),
                                          (keys["press"], True)])
    idle(teacher.samples(DWELL_RANGE))
    i0 = now()
    tracks[button_arm].set_gripper(1.0 - rest_open)  # press: close (or open for the tacker)
    idle(teacher.samples(GRIPPER_HOLD_RANGE))
    tracks[button_arm].set_gripper(rest_open)  # let go
    step(button_arm, "hold", "mp1.during", i0, now(), 2)
    idle(teacher.samples(DWELL_RANGE))
    moving(button_arm, "mp1.after", 3, [(keys["approach"], True), (keys["retreat"], False),
                                         (neutral[button_arm], False)])
    idle(teacher.samples(DWELL_RANGE))
    activation[button_arm].append((on, now()))
    tremor_spans.append((button_arm, on, now()))
    idle(teacher.samples(IDLE_RANGE))

    # MP3: the tool arm returns to neutral
    on = now()
    idle(teacher.samples(CUFF_DELAY_RANGE))
    moving(tool_arm, "mp2", 4, [(keys["tool_above"], False), (neutral[tool_arm], False)])
    idle(teacher.samples(DWELL_RANGE))
    activation[tool_arm].append((on, now()))
    tremor_spans.append((tool_arm, on, now()))
    idle(teacher.samples(IDLE_RANGE))

    m = len(tracks[tool_arm])
    times = np.arange(m) / RATE
    arms: dict[str, ArmPlan] = {}
    for arm in ARMS:
        tr = tracks[arm]
        pos = np.asarray(tr.pos)
        vel = np.asarray(tr.vel)
        for span_arm, a, b in tremor_spans:
            if span_arm != arm:
                continue
            window = np.sin(np.linspace(0.0, np.pi, b - a + 1)) ** 2
            shake = _tremor(rng, b - a + 1) * window[:, None]
            pos[a:b + 1] += shake
            vel[a:b + 1] += np.gradient(shake, 1.0 / RATE, axis=0)
        arms[arm] = ArmPlan(
            positions=pos,
            quaternions=np.asarray(tr.quat),
            linear_velocities=vel,
            angular_velocities=np.asarray(tr.omega),
            gripper_command=np.asarray(tr.grip),
        )
    act = {arm: np.zeros(m, dtype=bool) for arm in ARMS}
    for arm, spans in activation.items():
        for a, b in spans:
            act[arm][a:b + 1] = True
    plan = Plan(
        times=times,
        arms=arms,
        steps=tuple(steps),
        action_point=action_point,
        tool=spec.name,
        tool_arm=tool_arm,
        method="teacher",
        metadata={"source": "tooluse.sim.teacher", "speed": float(speed)},
    )
    return TeachingScript(plan=plan, activation=act, key_poses=keys)


def seen_action_point(tool: ToolLike, tool_arm: str = "right") -> Pose:
    """The demonstration's action point: on the workpiece in front of the tool arm.

    0.75 m ahead and 8 cm to the tool arm's side of the robot's mid-plane, on a 3 cm
    workpiece on the table (marker facing up): both arms reach their key poses for every
    tool there. The point does not depend on the tool (``tool``: a spec or any tool name).
    """
    from tooluse._schema import check_tool
    from tooluse.sim.scene import SceneOptions

    if not isinstance(tool, ToolSpec):
        check_tool("tool", tool)
    side = -1.0 if check_arm("tool_arm", tool_arm) == "right" else 1.0
    z = SceneOptions().table_top_z + 0.03
    return Pose(np.array([0.75, 0.08 * side, z]), np.array([0.0, 0.0, 0.0, 1.0]))


@dataclass(frozen=True)
class TeachingResult:
    """Everything one teaching run produced."""

    demonstration: Demonstration
    episode: Any  #: tooluse.sim.episode.Episode
    outcome: Any  #: tooluse.sim.monitor.Outcome
    script: TeachingScript


def episode_to_demonstration(
    episode: Any, script: TeachingScript, metadata: Mapping[str, Any] | None = None,
    source: str = "tooluse.sim.teacher",
) -> Demonstration:
    """What Baxter records during the executed demonstration (100 Hz); ``source`` names
    the teacher in ``Demonstration.source``."""
    from tooluse.sim.robot import ARM_JOINTS

    times = np.asarray(episode.times, dtype=np.float64)
    arms = {}
    for arm in ARMS:
        arms[arm] = ArmRecording(
            positions=np.asarray(episode.ee_positions[arm]),
            quaternions=np.asarray(episode.ee_quaternions[arm]),
            gripper=np.asarray(episode.gripper_opening[arm]),
            gripper_command=np.asarray(episode.gripper_command[arm]),
            activation=script.activation_at(arm, times),
        )
    ap: Pose = episode.action_point
    return Demonstration(
        times=times,
        arms=arms,
        action_point_positions=ap.position.copy(),
        action_point_quaternions=ap.quaternion.copy(),
        tool=episode.tool,
        tool_arm=episode.tool_arm,
        source=source,
        joint_names=tuple(ARM_JOINTS["left"]) + tuple(ARM_JOINTS["right"]),
        joint_positions=np.hstack(
            [np.asarray(episode.joint_positions["left"]),
             np.asarray(episode.joint_positions["right"])]
        ),
        metadata=dict(metadata or {}),
    )


def run_teaching_script(
    scene: Any, spec: ToolSpec, script: TeachingScript, *, seed: int = 0,
    execution: str = "aware",
) -> tuple[Any, Any, dict[str, Any], str]:
    """Execute a teacher's ``script`` on ``scene`` as the teacher's own run: the episode,
    the monitor's outcome, :func:`demonstration_clearances` and the execution's name
    (``"aware-noreplan"`` taught as ``"aware"``). Shared by every teacher."""
    from tooluse.sim.executor import ExecutorOptions, execute
    from tooluse.sim.monitor import evaluate

    # the collision-aware executions differ only in how a plan is checked and replanned,
    # which the teacher's own (unchecked) execution does not do: one teacher for both
    if execution == "aware-noreplan":
        execution = "aware"
    if execution == "aware":
        options = ExecutorOptions.noreplan(check_plan=False, margins=TEACHER_MARGINS,
                                           joint_limit_margin=TEACHER_JOINT_LIMIT_MARGIN)
    else:
        options = ExecutorOptions.for_execution(execution)
    episode = execute(scene, script.plan, seed=seed, options=options)
    outcome = evaluate(episode, spec)
    clearances = demonstration_clearances(scene, episode, script)
    return episode, outcome, clearances, execution


def teach_run(
    tool: ToolLike,
    action_point: Pose,
    *,
    tool_arm: str = "right",
    seed: int = 0,
    speed: float = 1.0,
    execution: str = "aware",
    keep_failed: bool = False,
) -> TeachingResult:
    """Demonstrate ``tool`` at ``action_point`` on the simulated Baxter (see :func:`teach`).

    ``execution``: how the teacher's motions are executed, ``"aware"`` (collision-aware IK)
    or ``"paper"`` (plain IK, today's demonstrations bit for bit). ``keep_failed``: a
    demonstration that breaks the careful teacher's clearances is returned (its
    ``metadata["human_clearance"]["kept"]`` False) instead of raising DemonstrationError.
    The demonstration records the spec it was made with (``metadata["tool_spec"]``,
    :func:`tooluse.sim.toolspec.tool_spec_record`).
    """
    from tooluse.errors import UnreachableError
    from tooluse.sim.scene import build_scene
    from tooluse.sim.toolspec import tool_spec_record

    spec = resolve_tool(tool, tool_arm)  # loaded once; the scene and the script share it
    scene = build_scene(spec, tool_arm, action_point)
    neutral = {arm: scene.neutral_pose(arm) for arm in ARMS}
    script = teaching_script(spec, action_point, neutral, tool_arm=tool_arm, seed=seed,
                             speed=speed)
    try:
        episode, outcome, clearances, execution = run_teaching_script(
            scene, spec, script, seed=seed, execution=execution)
    except UnreachableError as exc:
        err = UnreachableError(f"{exc}. {UNREACHABLE_ADVICE}")
        err.reason = getattr(exc, "reason", "unreachable")  # type: ignore[attr-defined]
        raise err from exc
    meta: dict[str, Any] = {
        "teacher_seed": int(seed),
        "teacher_speed": float(speed),
        "teacher_steps": [s.to_dict() for s in script.plan.steps],
        "monitor": outcome.to_dict(),
        "teacher_execution": execution,
        # the tool's extent about its button: how far the hand must withdraw from where
        # it pressed before the return stops following the tool (docs/model.md)
        "release_clearance": spec.radius_about_button(),
        "clearances": clearances,
    }
    broken = clearance_violations(clearances)
    if broken and execution == "aware" and not keep_failed:
        raise DemonstrationError(
            f"the scripted demonstration of {spec.name} at P = "
            f"{np.round(action_point.position, 3).tolist()} (seed {seed}) does not keep a "
            "careful teacher's clearances: " + "; ".join(broken) + ". " + CLEARANCE_ADVICE
        )
    meta["human_clearance"] = {"kept": not broken, "violations": broken,
                               "required": dict(HUMAN_CLEARANCE)}
    meta["tool_spec"] = tool_spec_record(spec)
    demo = episode_to_demonstration(episode, script, meta)
    return TeachingResult(demo, episode, outcome, script)


#: What to change when the teacher's arms come too close (the message of a refused
#: demonstration): the spec's poses first, then the action point, then the CLI's spelling.
CLEARANCE_ADVICE = (
    "Move the grasp (grasp.position) away from the press pose (press.position), or turn "
    "the press's approach (press.z_axis) so that the arms stay apart (tooluse sim tool "
    "check measures the two grippers' clearance); or teach it at another action point "
    "(--action-point); or record it as it is with --execution paper (execution='paper')"
)
#: What to change when a key pose of the teacher's script is out of reach.
UNREACHABLE_ADVICE = (
    "The script's poses come from the tool spec: the grasp's orientation (grasp.x_axis, "
    "grasp.z_axis) and the use pose (use.x_axis, use.z_axis) decide how far the tool arm's "
    "wrist must turn, the press and its approach (press.position, press.z_axis) the button "
    "arm's: grasp the tool from another side, turn the press's approach, or move the action "
    "point towards the robot (--action-point); tooluse sim tool check tries both poses at "
    "the seen action point"
)


#: Clearances of a demonstration are measured every this many samples (100 Hz).
CLEARANCE_STRIDE = 5


#: What the scripted teacher keeps, as a careful person would (m, rad): every arm link
#: from the head, torso and pedestal; the two arms (grippers included) from each other and
#: the button arm from the tool, except near the press (:data:`FINGER_ZONE`); every joint
#: from its limits. :func:`teach_run` refuses a demonstration that breaks one of them.
HUMAN_CLEARANCE: dict[str, float] = {"body": 0.03, "arm": 0.03, "tool": 0.02,
                                     "joint_limit": 0.1}
#: The margins the teacher's own (collision-aware) execution keeps: the clearances above
#: plus what the position servos may deviate from their commands.
TEACHER_MARGINS: tuple[tuple[str, float], ...] = (
    ("body", 0.035), ("arm", 0.035), ("tool", 0.025),
)
#: rad, the joint-limit margin of the teacher's execution.
TEACHER_JOINT_LIMIT_MARGIN = 0.12


def demonstration_clearances(scene: Any, episode: Any, script: TeachingScript) -> dict[str, Any]:
    """The closest pair of every class over the demonstration, with the arms posed at the
    recorded joint angles in the collision model, and each joint's closest approach to its
    limits: ``{"pairs": {class: {distance, body_a, body_b, time, phase}}, "free": {...}
    (the same outside the press zone), "joint_limit": {distance, joint, time}}`` (m, rad, s).
    """
    from tooluse.sim.collision import build_collision_model
    from tooluse.sim.plan_check import interaction_phases
    from tooluse.sim.robot import ARM_JOINTS

    cm = build_collision_model(scene)
    plan = script.plan
    button = other_arm(plan.tool_arm)
    times = np.asarray(episode.times)
    phases = interaction_phases(plan.steps, button, times,
                                np.asarray(episode.ee_positions[button]),
                                np.asarray(episode.gripper_command[button]))
    pairs: dict[str, dict[str, Any]] = {}
    free: dict[str, dict[str, Any]] = {}
    for k in range(0, len(times), CLEARANCE_STRIDE):
        t, phase = float(times[k]), phases[k]
        cm.set_state({a: episode.joint_positions[a][k] for a in ARMS},
                     {a: float(episode.gripper_opening[a][k]) for a in ARMS})
        for c in cm.clearances(None, phase):
            entry = {**c.to_dict(), "time": t, "phase": phase}
            if c.pair_class not in pairs or c.distance < pairs[c.pair_class]["distance"]:
                pairs[c.pair_class] = entry
            if phase == "free" and (c.pair_class not in free
                                    or c.distance < free[c.pair_class]["distance"]):
                free[c.pair_class] = entry
    limit: dict[str, Any] = {"distance": float("inf"), "joint": "", "time": 0.0}
    for arm in ARMS:
        ids = [cm.model.joint(j).id for j in ARM_JOINTS[arm]]
        lo, hi = cm.model.jnt_range[ids, 0], cm.model.jnt_range[ids, 1]
        q = np.asarray(episode.joint_positions[arm])
        room = np.minimum(q - lo, hi - q)
        kk, jj = np.unravel_index(int(np.argmin(room)), room.shape)
        if float(room[kk, jj]) < limit["distance"]:
            limit = {"distance": float(room[kk, jj]), "joint": ARM_JOINTS[arm][int(jj)],
                     "time": float(times[int(kk)])}
    return {"pairs": pairs, "free": free, "joint_limit": limit}


def clearance_violations(clearances: Mapping[str, Any]) -> list[str]:
    """What a demonstration's :func:`demonstration_clearances` breaks of
    :data:`HUMAN_CLEARANCE`, one line each (empty: none)."""
    out = []
    body = clearances["pairs"].get("body")
    if body is not None and body["distance"] < HUMAN_CLEARANCE["body"]:
        keep = HUMAN_CLEARANCE["body"] * 1000
        out.append(f"{body['body_a']} and {body['body_b']} {body['distance'] * 1000:.1f} mm "
                   f"apart at t={body['time']:.2f} s (keep {keep:.0f} mm)")
    for cls in ("arm", "tool"):
        c = clearances["free"].get(cls)
        if c is not None and c["distance"] < HUMAN_CLEARANCE[cls]:
            out.append(f"{c['body_a']} and {c['body_b']} {c['distance'] * 1000:.1f} mm apart at "
                       f"t={c['time']:.2f} s away from the press (keep "
                       f"{HUMAN_CLEARANCE[cls] * 1000:.0f} mm)")
    lim = clearances["joint_limit"]
    if lim["distance"] < HUMAN_CLEARANCE["joint_limit"]:
        out.append(f"joint {lim['joint']} {lim['distance']:.3f} rad from its limit at "
                   f"t={lim['time']:.2f} s (keep {HUMAN_CLEARANCE['joint_limit']} rad)")
    return out


def teach(
    tool: ToolLike,
    action_point: Pose,
    *,
    tool_arm: str = "right",
    seed: int = 0,
    speed: float = 1.0,
    execution: str = "aware",
    keep_failed: bool = False,
) -> Demonstration:
    """A scripted kinesthetic demonstration of ``tool`` at ``action_point`` (100 Hz).

    ``tool`` is a :class:`ToolSpec` (any tool described by a spec file) or a built-in
    tool's name.

    The script runs through the executor on the simulated Baxter, so the recording is what
    the real robot would record. The monitor's verdict on the run is kept in
    ``demonstration.metadata["monitor"]``.
    """
    return teach_run(tool, action_point, tool_arm=tool_arm, seed=seed, speed=speed,
                     execution=execution, keep_failed=keep_failed).demonstration


__all__ = [
    "LIFT",
    "RATE",
    "TREMOR_RMS",
    "TeachingResult",
    "TeachingScript",
    "episode_to_demonstration",
    "run_teaching_script",
    "seen_action_point",
    "teach",
    "teach_run",
    "teaching_script",
    "use_poses",
]
