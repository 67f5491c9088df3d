"""Execute a :class:`~tooluse.plan.Plan` on the simulated Baxter and record an Episode.

Control runs at 100 Hz over 500 Hz physics (5 substeps per tick). Every tick, for each arm:

* in a ``"cartesian"`` step (or while holding), the plan's grip-site target at that time is
  tracked by a few warm-started mink IK iterations (:meth:`ArmIK.track`) within the
  joint and velocity limits; an arm whose target has not moved and is already reached
  is not re-solved (it holds its joints);
* in a ``"joint"`` step, the joints follow a minimum-jerk interpolation from the joint
  command at the step's start to the IK solution of the step's last pose;
* the joint command goes to the position servos with velocity feed-forward
  (``ctrl = q + kv/kp * qdot``, so the servo's damping does not lag the motion);
* the plan's gripper command (0 closed .. 1 open) becomes finger servo targets. Opening
  the tool arm's gripper (command > 0.5) releases the tool's weld: the tool is dropped.

Before any motion, :func:`check_reachable` solves IK for every step's first and last pose
and raises :class:`~tooluse.errors.UnreachableError` naming the arm, step, pose and error.

After the plan's last target the controller keeps the final targets until both arms are
settled (within 5 mm / 3 deg of their targets and nearly at rest); if that does not happen
within the time budget (plan duration + ``settle_time``, or ``timeout``) the episode is
marked ``timed_out``. Same scene, plan and seed give a bit-identical episode.

Contacts: every contact the solver acts on between bodies of different collision groups
is recorded, including those still inside the geoms' margin (depth 0), so an arm held
off the head or the tool by a contact force shows up in ``Episode.collisions``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from tooluse._schema import ARMS, other_arm
from tooluse._validate import as_float, as_int, check_seed, seen
from tooluse.errors import UnreachableError, ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.plan import Plan
from tooluse.sim.collision import MARGINS, CollisionModel, build_collision_model
from tooluse.sim.episode import Collision, Episode
from tooluse.sim.ik import VELOCITY_LIMITS, ArmIK, shared_solver
from tooluse.sim.plan_check import (
    ARRIVALS,
    FINGER_ZONE,
    TRACK_POSITION_TOLERANCE,
    TRANSIT_GOALS,
    TRANSIT_SEED,
    PlanCheck,
    PlanRejected,
    Slowdown,
    Sweep,
    TickSchedule,
    Transit,
    _quat_to_mat,
    _rotation_angle,
    evaluate_sweep,
    interaction_phase,
    plan_transit,
    saturated_ticks,
    schedule,
    sweep,
    transit_for,
)
from tooluse.sim.robot import ARM_KP, ARM_KV, NEUTRAL_Q, finger_positions, opening_from_fingers
from tooluse.sim.scene import TIMESTEP, Scene
from tooluse.sim.transit import JointPathPlanner, peak_joint_speed

#: Which refused plans the transit replanning takes on (``ExecutorOptions.replan_on``).
REPLAN_ON: tuple[str, ...] = ("unreachable", "untracked")
#: How close to a step's end a transit may keep its path (``ExecutorOptions.transit_close``).
TRANSIT_CLOSE: tuple[str, ...] = ("fingers", "tracking")
#: Time scaling of accepted plans (``ExecutorOptions.time_scaling``).
TIME_SCALINGS: tuple[str, ...] = ("none", "saturation")
#: The replanning rules before the wider ones: the transit replanning always tries these
#: first, and the options' own values only where they leave the plan refused.
RULES_BEFORE: dict[str, str] = {"replan_on": "unreachable", "transit_goals": "aware",
                                "transit_close": "fingers"}


@dataclass(frozen=True)
class OptionRange:
    """The values one :class:`ExecutorOptions` field allows (a row of :data:`OPTION_RANGES`).

    ``kind``: ``"float"`` (a finite number in ``[low, high]``, ``(low, high]`` with
    ``low_open``; ints are taken, bools are not), ``"int"`` (an integer in ``[low, high]``),
    ``"bool"``, ``"choice"`` (one of ``choices``), ``"rate"`` (a control rate in Hz in
    ``[low, high]`` that divides the physics rate) or ``"margins"`` ((name, metres) pairs
    with names of :data:`tooluse.sim.collision.MARGINS`, each in ``[low, high]``).
    """

    kind: str
    low: float = 0.0
    high: float = 0.0
    low_open: bool = False
    unit: str = ""
    choices: tuple[str, ...] = ()

    def describe(self) -> str:
        """The allowed values in words (the docs' table and the error messages)."""
        u = f" {self.unit}" if self.unit else ""
        if self.kind == "bool":
            return "true or false"
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        if self.kind == "int":
            return f"an integer in [{self.low:g}, {self.high:g}]"
        if self.kind == "rate":
            return (f"a rate in [{self.low:g}, {self.high:g}] Hz that divides the physics rate "
                    f"{1 / TIMESTEP:g} Hz (500, 250, 125, 100, 50, ...)")
        if self.kind == "margins":
            return (f"(name, metres) pairs, names among {sorted(MARGINS)}, each in "
                    f"[{self.low:g}, {self.high:g}] m")
        return f"a number in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}]{u}"


#: The allowed values of every :class:`ExecutorOptions` field, checked in one place
#: (:func:`check_option`, by ``ExecutorOptions.__post_init__`` and :func:`parse_overrides`,
#: so ``tooluse experiment --executor-option`` is refused before anything is taught). The
#: bounds are far outside any useful setting and keep a run finite: the time budget
#: (plan duration + ``settle_time``) and the ticks per second bound the episode's size.
OPTION_RANGES: Mapping[str, OptionRange] = {
    "control_rate": OptionRange("rate", 1.0, 1.0 / TIMESTEP, unit="Hz"),
    "settle_time": OptionRange("float", 0.0, 60.0, unit="s"),
    "ik_iterations": OptionRange("int", 1, 100),
    "reach_position_tolerance": OptionRange("float", 0.0, 0.1, low_open=True, unit="m"),
    "reach_orientation_tolerance": OptionRange("float", 0.0, math.pi, low_open=True,
                                               unit="rad"),
    "settle_position_tolerance": OptionRange("float", 0.0, 0.1, low_open=True, unit="m"),
    "settle_orientation_tolerance": OptionRange("float", 0.0, math.pi, low_open=True,
                                                unit="rad"),
    "settle_joint_speed": OptionRange("float", 0.0, 10.0, low_open=True, unit="rad/s"),
    "initial_joint_noise": OptionRange("float", 0.0, 0.5, unit="rad"),
    "collision_avoidance": OptionRange("bool"),
    "posture": OptionRange("choice", choices=("demonstration", "neutral")),
    "check_plan": OptionRange("bool"),
    "margins": OptionRange("margins", -0.01, 0.2, unit="m"),
    "joint_limit_margin": OptionRange("float", 0.0, 0.4, unit="rad"),
    "arrival": OptionRange("choice", choices=ARRIVALS),
    "transit": OptionRange("choice", choices=("joint", "none")),
    "stop_at_collision": OptionRange("bool"),
    "hold_settled": OptionRange("bool"),
    "transit_goals": OptionRange("choice", choices=TRANSIT_GOALS),
    "replan_on": OptionRange("choice", choices=REPLAN_ON),
    "transit_close": OptionRange("choice", choices=TRANSIT_CLOSE),
    "time_scaling": OptionRange("choice", choices=TIME_SCALINGS),
}


def check_option(what: str, name: str, value: object) -> object:
    """``value`` of the :class:`ExecutorOptions` field ``name`` as it is stored, else a
    one-line :class:`~tooluse.errors.ValidationError` naming ``what``, the value and the
    range of :data:`OPTION_RANGES`."""
    if name not in OPTION_RANGES:
        raise ValidationError(
            f"{seen(name)} is not an ExecutorOptions field; use one of {sorted(OPTION_RANGES)}"
        )
    r = OPTION_RANGES[name]
    if r.kind == "float":
        return as_float(what, value, low=r.low, high=r.high, low_open=r.low_open,
                        unit=r.unit)
    if r.kind == "int":
        return as_int(what, value, low=int(r.low), high=int(r.high))
    if r.kind == "bool":
        if not isinstance(value, bool | np.bool_):
            raise ValidationError(f"{what} must be true or false, got {seen(value)}")
        return bool(value)
    if r.kind == "choice":
        if not isinstance(value, str) or value not in r.choices:
            raise ValidationError(f"{what} must be one of {list(r.choices)}, got {seen(value)}")
        return value
    if r.kind == "rate":
        rate = as_float(what, value, low=r.low, high=r.high, unit=r.unit,
                        fix=f"pick one that divides the physics rate {1 / TIMESTEP:g} Hz, "
                        "e.g. 100")
        n_sub = round(1.0 / rate / TIMESTEP)
        if n_sub < 1 or abs(n_sub * TIMESTEP - 1.0 / rate) > 1e-9:
            raise ValidationError(f"{what} must be {r.describe()}, got {seen(value)}")
        return rate
    return _check_margins(what, value, r)


def _check_margins(what: str, value: object, r: OptionRange) -> tuple[tuple[str, float], ...]:
    pairs: list[Any]
    if isinstance(value, Mapping):
        pairs = list(value.items())
    elif isinstance(value, tuple | list) and len(value) <= len(MARGINS):
        pairs = list(value)
    else:
        raise ValidationError(f"{what} must be {r.describe()} (at most {len(MARGINS)}), got "
                              f"{seen(value)}")
    out: dict[str, float] = {}
    for pair in pairs:
        if not isinstance(pair, tuple | list) or len(pair) != 2:
            raise ValidationError(f"{what} must be {r.describe()}, got the item {seen(pair)}")
        name, metres = pair
        if not isinstance(name, str) or name not in MARGINS:
            raise ValidationError(f"{what} names the margin {seen(name)}; use some of "
                                  f"{sorted(MARGINS)}")
        if name in out:
            raise ValidationError(f"{what} gives the margin {name!r} twice")
        out[name] = as_float(f"{what} {name!r}", metres, low=r.low, high=r.high, unit="m")
    return tuple(out.items())


def _check_names(overrides: Mapping[str, object]) -> None:
    unknown = sorted(str(k) for k in overrides if k not in OPTION_RANGES)
    if unknown:
        raise ValidationError(
            f"executor options {seen(unknown)} are not ExecutorOptions fields; use some of "
            f"{sorted(OPTION_RANGES)}"
        )


@dataclass(frozen=True)
class ExecutorOptions:
    control_rate: float = 100.0  #: Hz
    settle_time: float = 1.5  #: s allowed after the plan's end to come to rest
    ik_iterations: int = 1  #: mink iterations per control tick and arm (warm-started)
    #: key poses farther than this from their best IK solution are unreachable
    reach_position_tolerance: float = 5e-3  #: m
    reach_orientation_tolerance: float = float(np.deg2rad(3.0))  #: rad
    #: "finished": both arms this close to their final targets and slower than
    settle_position_tolerance: float = 5e-3
    settle_orientation_tolerance: float = float(np.deg2rad(3.0))
    settle_joint_speed: float = 0.05  #: rad/s
    #: std (rad) of a seeded perturbation of the start joints (0: start exactly neutral)
    initial_joint_noise: float = 0.0
    #: collision-aware IK on the scene's collision model (False: plain 7-joint IK)
    collision_avoidance: bool = True
    #: posture target of the IK: "demonstration" (the plan's demonstrated joints where it
    #: has them, else neutral) or "neutral"
    posture: str = "demonstration"
    #: sweep the plan with the collision model before moving and reject it if it would
    #: collide or cannot be tracked (collision-aware IK only)
    check_plan: bool = True
    #: collision-aware IK: named margins that differ from the collision model's defaults
    #: (:data:`tooluse.sim.collision.MARGINS`), as (name, metres) pairs
    margins: tuple[tuple[str, float], ...] = ()
    #: collision-aware IK: rad kept from every joint limit
    joint_limit_margin: float = 0.0
    #: plan check: a motion step's tracking is judged at its last tick ("step-end") or
    #: where the arm is before its next step ("before-next-step": it may wait for the
    #: other arm to clear its way; :data:`tooluse.sim.plan_check.ARRIVALS`)
    arrival: str = "before-next-step"
    #: plan check: when a Cartesian motion step cannot be tracked, retry it with a
    #: joint-space transit in its middle ("joint": the path is kept only near the step's
    #: start and end, :data:`TRANSIT_RADII`) or not ("none"). Applies with ``check_plan``.
    transit: str = "joint"
    #: plan check: stop sweeping a plan at its first predicted collision (the check refuses
    #: it whatever comes after; the verdict and its message are the same, only the refused
    #: plan's clearances cover less of it). False sweeps every refused plan to its end.
    #: Applies with ``check_plan``.
    stop_at_collision: bool = True
    #: collision-aware IK: an arm at rest on an unchanged target (its last IK step under
    #: :data:`tooluse.sim.plan_check.SETTLE_STEP` in every joint, e.g. the tool arm holding
    #: the tool while the other arm presses, kept a fraction of a millimetre off by its
    #: posture task) holds its command until its target changes, as an arm that reached
    #: its target does (40 % fewer IK ticks). Off by default (every arm solved every tick
    #: until it reaches its target): a held arm no longer yields to the other arm, and on
    #: held-out points the baseline's joint-space return then runs the button arm's gripper
    #: into the held tool arm's (docs/simulation.md)
    hold_settled: bool = False
    #: plan check, transits: the goals a transit may end at
    #: (:data:`tooluse.sim.plan_check.TRANSIT_GOALS`): ``"plain"`` also the plain IK's
    #: solutions projected into the joint range, ``"aware"`` (the rule before) the
    #: collision-aware IK's only
    transit_goals: str = "plain"
    #: plan check, transits: which refusals are replanned (:data:`REPLAN_ON`):
    #: ``"untracked"`` every plan with a motion step that cannot be tracked, also when the
    #: check names a collision (usually the consequence: the arm is not where the plan
    #: has it), ``"unreachable"`` (the rule before) only plans refused as unreachable.
    #: Either widening is tried only where the rules before leave the plan refused.
    replan_on: str = "untracked"
    #: plan check, transits: the closest a transit may keep the plan's path to the step's
    #: end (:data:`TRANSIT_CLOSE`): ``"tracking"`` after :data:`TRANSIT_RADII` also the check's
    #: tracking tolerance (:data:`~tooluse.sim.plan_check.TRACK_POSITION_TOLERANCE`), the path
    #: held to the margins of the phase where it ends; ``"fingers"`` (the rule before) the
    #: finger zone, the path held to the free margins
    transit_close: str = "tracking"
    #: plan check: time scaling of an accepted plan (:data:`TIME_SCALINGS`): ``"saturation"``
    #: runs each stretch where the IK commands a joint at its velocity limit slower, so
    #: that its commands stay within :data:`TRANSIT_SPEED_FRACTION` of the limits
    #: (kept if the slowed plan passes the check too); ``"none"`` (the rule before, and
    #: ``noreplan()``'s)
    time_scaling: str = "saturation"

    def __post_init__(self) -> None:
        # every field against :data:`OPTION_RANGES` (one place, before any work); numbers
        # are stored as the field's type (an int 100 for control_rate becomes 100.0)
        for f in dataclasses.fields(self):
            value = check_option(f"ExecutorOptions.{f.name}", f.name, getattr(self, f.name))
            object.__setattr__(self, f.name, value)

    @classmethod
    def paper(cls, **overrides: object) -> ExecutorOptions:
        """The paper-faithful execution: plain IK towards neutral, no plan check."""
        _check_names(overrides)
        base: dict[str, object] = {"collision_avoidance": False, "posture": "neutral",
                                   "check_plan": False}
        base.update(overrides)
        return cls(**base)  # type: ignore[arg-type]

    @classmethod
    def noreplan(cls, **overrides: object) -> ExecutorOptions:
        """The collision-aware execution as it was before replanning (issue 10's): every
        motion step judged at its end, no joint-space transit, no time scaling, every arm's
        IK solved every tick until it reaches its target."""
        _check_names(overrides)
        base: dict[str, object] = {"arrival": "step-end", "transit": "none",
                                   "time_scaling": "none"}
        base.update(overrides)
        return cls(**base)  # type: ignore[arg-type]

    @classmethod
    def for_execution(cls, execution: str, **overrides: object) -> ExecutorOptions:
        """Options of a named execution (:data:`EXECUTIONS`), with ``overrides`` of its
        fields (an unknown name is a :class:`~tooluse.errors.ValidationError`)."""
        _check_names(overrides)
        if execution == "paper":
            return cls.paper(**overrides)
        if execution == "aware":
            return cls(**overrides)  # type: ignore[arg-type]
        if execution == "aware-noreplan":
            return cls.noreplan(**overrides)
        raise ValidationError(
            f"execution must be one of {list(EXECUTIONS)}, got {execution!r}"
        )


_KIND_WORDS: dict[type, str] = {bool: "a flag", int: "an integer", float: "a number",
                                str: "a name"}


def parse_overrides(items: Sequence[str]) -> dict[str, object]:
    """``NAME=VALUE`` strings (e.g. from the command line) as :class:`ExecutorOptions`
    overrides, each value converted to the type of the field's default (``true``/``false``
    for a flag) and checked against :data:`OPTION_RANGES`; fields that hold tuples are not
    settable this way."""
    if isinstance(items, str | bytes) or not isinstance(items, Sequence):
        raise ValidationError(f"executor options must be a list of NAME=VALUE strings, got "
                              f"{seen(items)}")
    defaults = {f.name: f.default for f in dataclasses.fields(ExecutorOptions)}
    out: dict[str, object] = {}
    for item in items:
        if not isinstance(item, str):
            raise ValidationError(f"executor option {seen(item)} must be a NAME=VALUE string")
        name, sep, text = item.partition("=")
        name, text = name.strip(), text.strip()
        if not sep or not name or not text:
            raise ValidationError(
                f"executor option {seen(item)} must be NAME=VALUE, e.g. time_scaling=saturation"
            )
        if name not in defaults:
            raise ValidationError(
                f"executor option {seen(name)} is not an ExecutorOptions field; use one of "
                f"{sorted(defaults)}"
            )
        default = defaults[name]
        if not isinstance(default, (bool, int, float, str)):
            raise ValidationError(
                f"executor option {name!r} holds a {type(default).__name__}; set it from "
                "Python (ExecutorOptions) instead"
            )
        allowed = OPTION_RANGES[name].describe()
        value: object
        try:
            if isinstance(default, bool):
                if text.lower() not in ("true", "false"):
                    raise ValueError(text)
                value = text.lower() == "true"
            elif isinstance(default, int):
                value = int(text)
            elif isinstance(default, float):
                value = float(text)
            else:
                value = text
        except ValueError:
            raise ValidationError(
                f"executor option {name}={seen(text)} must be {allowed} (the field is "
                f"{_KIND_WORDS[type(default)]}, default {default!r})"
            ) from None
        if name in out:
            raise ValidationError(f"executor option {name!r} is given twice")
        out[name] = check_option(f"executor option {name}", name, value)
    return out


#: The named executions: collision- and demonstration-aware with replanning (default),
#: the same without replanning, paper-faithful.
EXECUTIONS: tuple[str, ...] = ("aware", "aware-noreplan", "paper")


@dataclass(frozen=True)
class KeyPose:
    """One pose checked before motion."""

    arm: str
    step: int  #: index into plan.steps
    label: str
    which: str  #: "start" or "end"
    time: float
    pose: Pose
    q: FloatArray
    position_error: float
    orientation_error: float


def _key_poses(plan: Plan) -> list[tuple[float, str, int, str, str]]:
    keys = []
    for i, step in enumerate(plan.steps):
        keys.append((step.t_start, step.arm, i, step.label, "start"))
        keys.append((step.t_end, step.arm, i, step.label, "end"))
    keys.sort(key=lambda k: (k[0], k[2], k[4] != "start"))
    return keys


def _pose_at(plan: Plan, arm: str, t: float) -> Pose:
    pos, quat, _ = plan.sample(arm, t)
    return Pose(np.asarray(pos), np.asarray(quat))


def make_solvers(scene: Scene | None, options: ExecutorOptions | None = None) -> dict[str, ArmIK]:
    """One IK per arm: collision-aware on ``scene``'s collision model, or plain."""
    opt = options or ExecutorOptions()
    if opt.collision_avoidance:
        if scene is None:
            raise ValidationError(
                "collision-aware IK needs the scene; pass it, or use ExecutorOptions.paper()"
            )
        return {arm: _aware_solver(scene, opt, arm) for arm in ARMS}
    return {arm: ArmIK(arm) for arm in ARMS}


def _aware_solver(scene: Scene, opt: ExecutorOptions, arm: str) -> ArmIK:
    """The collision-aware IK of one arm on ``scene``'s collision model."""
    return ArmIK(arm, collision=_collision_model(scene, opt),
                 joint_limit_margin=opt.joint_limit_margin)


def _collision_model(scene: Scene, opt: ExecutorOptions) -> CollisionModel:
    cm = build_collision_model(scene)
    return cm.with_margins(**dict(opt.margins)) if opt.margins else cm


def check_reachable(
    scene: Scene | None,
    plan: Plan,
    options: ExecutorOptions | None = None,
    solvers: Mapping[str, ArmIK] | None = None,
) -> list[KeyPose]:
    """Solve IK for every step's start and end pose; raise if one is out of reach.

    Poses are visited in time order and each arm's IK is seeded with its previous key
    pose's solution (starting from neutral), so the solutions form one consistent branch.
    With collision-aware IK each solution keeps the collision margins with the other arm
    at its latest key solution. Raises :class:`UnreachableError` for the first pose whose
    best solution is more than ``reach_position_tolerance`` /
    ``reach_orientation_tolerance`` off.
    """
    opt = options or ExecutorOptions()
    iks = solvers or make_solvers(scene, opt)
    seeds: dict[str, FloatArray | None] = {arm: None for arm in ARMS}
    button = other_arm(plan.tool_arm)
    out = []
    for t, arm, index, label, which in _key_poses(plan):
        pose = _pose_at(plan, arm, t)
        ik = iks[arm]
        if ik.collision is not None:
            other = other_arm(arm)
            q_other = seeds[other] if seeds[other] is not None else NEUTRAL_Q[other]
            # the grippers as commanded within this step (a boundary sample would give the
            # next step's command, e.g. closed at the end of the approach to a press)
            grips = {a: float(plan.sample(a, t)[2]) for a in ARMS}
            grips[arm] = float(plan.steps[index].gripper_command)
            ik.set_world({other: np.asarray(q_other)}, grips)
            phase = interaction_phase(plan.steps[index], button)
            ik.set_interaction(phase)
        result = ik.solve_robust(pose, seeds[arm])
        if (
            result.position_error > opt.reach_position_tolerance
            or result.orientation_error > opt.reach_orientation_tolerance
        ):
            p = np.round(pose.position, 3).tolist()
            q = np.round(pose.quaternion, 3).tolist()
            margins = ""
            if ik.collision is not None:
                cm = ik.collision
                cm.set_state({arm: result.q, other: np.asarray(q_other)}, grips)
                tight = min(cm.clearances(arm, phase), key=lambda c: c.distance - c.margin)
                margins = (f" while keeping its collision margins (closest: {tight.body_a} and "
                           f"{tight.body_b} at {tight.distance * 1000:.1f} mm, margin "
                           f"{tight.margin * 1000:.0f} mm)")
            raise UnreachableError(
                f"the {arm} arm cannot reach the {which} pose of step {index} ({label!r}, "
                f"t={t:.2f} s){margins}: position {p} m, quaternion xyzw {q} in the base "
                f"frame; the best IK solution is {result.position_error * 1000:.1f} mm and "
                f"{np.rad2deg(result.orientation_error):.1f} deg off (limits "
                f"{opt.reach_position_tolerance * 1000:.0f} mm, "
                f"{np.rad2deg(opt.reach_orientation_tolerance):.0f} deg); move the action "
                "point towards the robot or re-plan"
            )
        seeds[arm] = result.q
        out.append(
            KeyPose(arm, index, label, which, t, pose, result.q, result.position_error,
                    result.orientation_error)
        )
    return out


def check_plan(
    scene: Scene,
    plan: Plan,
    options: ExecutorOptions | None = None,
    *,
    timeout: float | None = None,
) -> PlanCheck:
    """Sweep ``plan`` kinematically with the collision model before any motion.

    Runs :func:`check_reachable` (raises :class:`UnreachableError`), then the executor's
    own command sweep (:func:`tooluse.sim.plan_check.sweep`) and judges it
    (:func:`~tooluse.sim.plan_check.evaluate_sweep`). Returns the :class:`PlanCheck`;
    ``check.raise_if_rejected()`` raises :class:`~tooluse.sim.plan_check.PlanRejected`.
    """
    opt = options or ExecutorOptions()
    if not opt.collision_avoidance:
        opt = ExecutorOptions(**{**opt.__dict__, "collision_avoidance": True})
    prepared = _prepare(scene, plan, opt, timeout)
    assert prepared.check is not None
    return prepared.check


#: wxyz -> xyzw (a gather: the same values np.roll(q, -1) gives, without its overhead)
_XYZW = np.array([1, 2, 3, 0])


class _Recorder:
    """Collects the episode signals tick by tick."""

    def __init__(self, scene: Scene, n_max: int) -> None:
        self.scene = scene
        self.n = 0
        self.times = np.zeros(n_max)
        self.ee_p = {a: np.zeros((n_max, 3)) for a in ARMS}
        self.ee_q = {a: np.zeros((n_max, 4)) for a in ARMS}
        self.joints = {a: np.zeros((n_max, 7)) for a in ARMS}
        self.opening = {a: np.zeros(n_max) for a in ARMS}
        self.button = np.zeros(n_max)
        self.tip_p = np.zeros((n_max, 3))
        self.tip_q = np.zeros((n_max, 4))
        self.slip = np.zeros(n_max)
        self.collisions: list[Collision] = []
        self._active: dict[tuple[int, int], int] = {}
        m = scene.model
        self._body_names = [m.body(i).name for i in range(m.nbody)]
        self._groups = scene.body_groups
        codes = {g: i for i, g in enumerate(sorted({g for g in self._groups if g is not None}))}
        self._group_code = np.array(
            [codes[g] if g is not None else -1 for g in self._groups], dtype=np.int64
        )
        self._geom_body = np.asarray(m.geom_bodyid, dtype=np.int64)
        self._geom_body_l: list[int] = self._geom_body.tolist()
        self._group_code_l: list[int] = self._group_code.tolist()
        self._quat = np.empty(4)
        self._grip_from_tool = (
            scene.tool_spec.grip_from_tool.position.copy() if scene.tool_spec is not None else None
        )

    def record(self, t: float) -> None:
        sc, d, k = self.scene, self.scene.data, self.n
        names = sc.names
        site_xpos, site_xmat, qpos = d.site_xpos, d.site_xmat, d.qpos
        quat = self._quat
        self.times[k] = t
        for arm in ARMS:
            sid = names.grip_site[arm]
            self.ee_p[arm][k] = site_xpos[sid]
            mujoco.mju_mat2Quat(quat, site_xmat[sid])
            self.ee_q[arm][k] = quat[_XYZW]
            self.joints[arm][k] = qpos[names.arm_qpos[arm]]
            ql, qr = qpos[names.finger_qpos[arm]].tolist()
            self.opening[arm][k] = opening_from_fingers(ql, qr)
        if names.tool_body >= 0 and self._grip_from_tool is not None:
            self.button[k] = qpos[names.button_qpos]
            tip = names.tool_tip_site
            self.tip_p[k] = site_xpos[tip]
            mujoco.mju_mat2Quat(quat, site_xmat[tip])
            self.tip_q[k] = quat[_XYZW]
            grip = names.grip_site[sc.tool_arm]
            rot = site_xmat[grip].reshape(3, 3)
            want = site_xpos[grip] + rot @ self._grip_from_tool
            off = d.xpos[names.tool_body] - want
            self.slip[k] = math.sqrt(float(off.dot(off)))  # = np.linalg.norm, bit for bit
        else:
            self.tip_p[k] = self.ee_p[sc.tool_arm][k]
            self.tip_q[k] = self.ee_q[sc.tool_arm][k]
        self._contacts(t)
        self.n += 1

    def _contacts(self, t: float) -> None:
        d = self.scene.data
        pairs: dict[tuple[int, int], float] = {}
        n = d.ncon
        if n:
            con = d.contact
            body, code = self._geom_body_l, self._group_code_l
            # every contact the solver acts on (exclude == 0), also those still inside the
            # geoms' margin (dist > 0): the arm links and the head have a 1 mm margin each,
            # so such a contact pushes (tens of N m) before the surfaces touch. Dropping
            # dist > 0 hid e.g. an elbow held off the head; depth stays the geometric
            # penetration (0 inside the margin). One contact at a time in plain Python
            # (a handful per tick: cheaper than numpy's per-call overhead).
            for (g1, g2), dd, ex in zip(con.geom[:n].tolist(), con.dist[:n].tolist(),
                                        con.exclude[:n].tolist(), strict=True):
                if ex != 0:
                    continue
                b1, b2 = body[g1], body[g2]
                c1, c2 = code[b1], code[b2]
                if c1 < 0 or c2 < 0 or c1 == c2:
                    continue
                key = (b1, b2) if b1 < b2 else (b2, b1)
                pairs[key] = max(pairs.get(key, 0.0), max(-dd, 0.0))
        if not pairs and not self._active:
            return
        for key, depth in sorted(pairs.items()):
            if key in self._active:
                i = self._active[key]
                c = self.collisions[i]
                if depth > c.depth:
                    self.collisions[i] = Collision(c.time, c.body_a, c.body_b, c.group_a,
                                                   c.group_b, depth)
            else:
                a, b = key
                self._active[key] = len(self.collisions)
                self.collisions.append(Collision(
                    float(t), self._body_names[a], self._body_names[b],
                    str(self._groups[a]), str(self._groups[b]), depth,
                ))
        for key in [k for k in self._active if k not in pairs]:
            del self._active[key]

    def episode(
        self,
        plan: Plan,
        timed_out: bool,
        metadata: dict,
        targets: Mapping[str, tuple[FloatArray, FloatArray, FloatArray]],
        step_index: np.ndarray,
    ) -> Episode:
        n, sc = self.n, self.scene
        return Episode(
            times=self.times[:n].copy(),
            ee_positions={a: self.ee_p[a][:n].copy() for a in ARMS},
            ee_quaternions={a: self.ee_q[a][:n].copy() for a in ARMS},
            joint_positions={a: self.joints[a][:n].copy() for a in ARMS},
            gripper_opening={a: self.opening[a][:n].copy() for a in ARMS},
            gripper_command={a: targets[a][2][:n].copy() for a in ARMS},
            button_travel=self.button[:n].copy(),
            tip_positions=self.tip_p[:n].copy(),
            tip_quaternions=self.tip_q[:n].copy(),
            tool_slip=self.slip[:n].copy(),
            collisions=list(self.collisions),
            step_index=step_index[:n].copy(),
            action_point=sc.action_point,
            neutral={a: sc.neutral_pose(a) for a in ARMS},
            tool=plan.tool,
            tool_arm=plan.tool_arm,
            timed_out=timed_out,
            plan_method=plan.method,
            target_positions={a: targets[a][0][:n].copy() for a in ARMS},
            target_quaternions={a: targets[a][1][:n].copy() for a in ARMS},
            metadata=metadata,
        )


def _compensate_payload(scene: Scene, jacp: FloatArray) -> None:
    """Payload gravity compensation: the tool arm's joints carry the held tool's weight.

    Baxter's controller compensates a configured payload; here the torques
    ``J(com)^T (-m g)`` of the tool's weight at its centre of mass (through the grip body)
    are applied to the tool arm's joints, so the tool does not make the arm sag.
    """
    model, data, names = scene.model, scene.data, scene.names
    body = names.tool_body
    mass = float(model.body_subtreemass[body])
    grip_body = int(model.site_bodyid[names.grip_site[scene.tool_arm]])
    mujoco.mj_jac(model, data, jacp, None, data.subtree_com[body], grip_body)
    dofs = names.arm_dof[scene.tool_arm]
    data.qfrc_applied[dofs] = jacp[:, dofs].T @ (-mass * model.opt.gravity)


@dataclass
class _Prepared:
    """Everything decided before the robot moves: schedule, commands and their check."""

    dt: float
    n_sub: int
    budget: float
    schedule: TickSchedule
    sweep: Sweep
    check: PlanCheck | None


def _prepare(scene: Scene, plan: Plan, opt: ExecutorOptions, timeout: float | None,
             q_start: Mapping[str, FloatArray] | None = None) -> _Prepared:
    if scene.tool is not None and plan.tool != scene.tool:
        raise ValidationError(
            f"the plan is for tool {plan.tool!r} but the scene holds {scene.tool!r}; build "
            f"the scene with build_scene({plan.tool!r}, ...)"
        )
    if plan.tool_arm != scene.tool_arm:
        raise ValidationError(
            f"the plan's tool arm is {plan.tool_arm!r} but the scene's is {scene.tool_arm!r}; "
            "build the scene with the plan's tool_arm"
        )
    dt = 1.0 / opt.control_rate
    n_sub = round(dt / TIMESTEP)
    if n_sub < 1 or abs(n_sub * TIMESTEP - dt) > 1e-9:
        raise ValidationError(
            f"control_rate {opt.control_rate} Hz must divide the physics rate "
            f"{1 / TIMESTEP:.0f} Hz; use e.g. 100 Hz"
        )
    iks = make_solvers(scene, opt)
    # reach is the arm's question alone (plain IK, as the paper's planner asks it); the
    # collision margins are judged along the path by the sweep, which tracks it
    # continuously instead of jumping between key poses
    plain = iks if not opt.collision_avoidance else {arm: shared_solver(arm) for arm in ARMS}
    check_reachable(scene, plan, opt, plain)
    budget = plan.duration + opt.settle_time if timeout is None else float(timeout)
    if budget <= 0:
        raise ValidationError(f"timeout must be positive, got {budget}")
    n_max = int(np.floor(budget / dt + 1e-9)) + 1
    sched = schedule(plan, n_max, dt)
    starts = dict(q_start) if q_start is not None else {
        arm: np.asarray(scene.neutral_q[arm], dtype=np.float64) for arm in ARMS
    }
    posture = opt.collision_avoidance and opt.posture == "demonstration"
    collision = _collision_model(scene, opt) if opt.collision_avoidance else None
    stop = collision is not None and opt.check_plan and opt.stop_at_collision
    result = sweep(plan, sched, iks, starts, iterations=opt.ik_iterations, posture=posture,
                   scan=collision, stop_at_collision=stop, settle=opt.hold_settled)
    check = None
    if collision is not None:
        check = evaluate_sweep(plan, sched, result, collision, arrival=opt.arrival)
        if opt.check_plan and opt.transit == "joint":
            sched, result, check = _replan(scene, plan, opt, n_max, dt, starts, collision,
                                           iks, sched, result, check)
        if opt.check_plan and opt.time_scaling == "saturation" and check.ok:
            sched, result, check = _slow_saturated(scene, plan, opt, starts, collision,
                                                   sched, result, check)
    budget += sum(tr.delay for tr in sched.transits) + sum(sd.delay for sd in sched.slowdowns)
    return _Prepared(dt, n_sub, budget, sched, result, check)


#: How close (m) to a Cartesian step's start and end a joint-space transit keeps the
#: plan's path, tried in this order (most of the path first): the tool's radius about its
#: button (its extent as seen from where it is pressed; the return rule's distance), half
#: of it, and the finger zone (:data:`tooluse.sim.plan_check.FINGER_ZONE`).
TRANSIT_RADII: tuple[str, ...] = ("tool", "half-tool", "fingers")


def transit_radii(scene: Scene) -> list[float]:
    """:data:`TRANSIT_RADII` in metres for ``scene``'s tool (the finger zone only when the
    scene has no tool spec with a button)."""
    from tooluse.sim.collision import tool_radius

    if scene.tool_spec is None or getattr(scene.tool_spec, "button", None) is None:
        return [FINGER_ZONE]
    r = tool_radius(scene.tool_spec)
    return sorted({max(r, FINGER_ZONE), max(r / 2, FINGER_ZONE), FINGER_ZONE}, reverse=True)


#: The most motion steps one plan may have replaced by transits.
MAX_TRANSITS = 4
#: A transit's minimum-jerk joint interpolation may reach at most this fraction of the
#: joint velocity limits (:data:`tooluse.sim.ik.VELOCITY_LIMITS`): a faster move is not
#: followed closely enough by the position servos to keep the margins it was planned with.
#: A transit that needs more time than the plan gives it gets a delay
#: (:attr:`~tooluse.sim.plan_check.Transit.delay`).
TRANSIT_SPEED_FRACTION = 0.5
#: s, the longest delay one transit may add.
MAX_TRANSIT_DELAY = 10.0


def transit_delay(transit: Transit, path: FloatArray, dt: float) -> float:
    """Seconds (a multiple of ``dt``) to add to a transit so that running ``path``
    (waypoints (m, 7)) by a minimum-jerk profile keeps every joint within
    :data:`TRANSIT_SPEED_FRACTION` of its velocity limit."""
    duration = transit.t_end - transit.t_start
    peak = peak_joint_speed(np.asarray(path), duration)
    need = duration * float(np.max(peak / (TRANSIT_SPEED_FRACTION * VELOCITY_LIMITS)))
    return float(np.ceil(max(need - duration, 0.0) / dt - 1e-9) * dt)


def _replan(
    scene: Scene, plan: Plan, opt: ExecutorOptions, n_max: int, dt: float,
    starts: Mapping[str, FloatArray], collision: CollisionModel, iks: Mapping[str, ArmIK],
    sched: TickSchedule, result: Sweep, check: PlanCheck,
) -> tuple[TickSchedule, Sweep, PlanCheck]:
    """The transit replanning by the rules before (:data:`RULES_BEFORE`), then, only where
    those leave the plan refused, by ``opt``'s wider rules: a plan the rules before accept
    runs exactly as it did, and one that stays refused keeps the refusal it had."""
    before = _replan_transits(scene, plan, opt, n_max, dt, starts, collision, sched, result,
                              check)
    if before[2].ok or all(getattr(opt, k) == v for k, v in RULES_BEFORE.items()):
        return before
    if result.stopped and opt.replan_on == "untracked" and any(
            st.kind != "hold" and st.interpolation == "cartesian" for st in plan.steps):
        # the wider rules look for an untracked step also behind the first collision
        result = sweep(plan, sched, iks, starts, iterations=opt.ik_iterations,
                       posture=opt.posture == "demonstration",
                       resume=(result, len(result.interaction)), scan=collision,
                       settle=opt.hold_settled)
        check = evaluate_sweep(plan, sched, result, collision, arrival=opt.arrival)
    w_sched, w_result, w_check = _replan_transits(scene, plan, opt, n_max, dt, starts,
                                                  collision, sched, result, check, wide=True)
    if not w_check.ok:
        return before
    return w_sched, w_result, dataclasses.replace(w_check, refused_before=before[2].reason)


def _replan_transits(
    scene: Scene, plan: Plan, opt: ExecutorOptions, n_max: int, dt: float,
    starts: Mapping[str, FloatArray], collision: CollisionModel, sched: TickSchedule,
    result: Sweep, check: PlanCheck, *, wide: bool = False,
) -> tuple[TickSchedule, Sweep, PlanCheck]:
    """A plan whose Cartesian motion step cannot be tracked gets a joint-space transit in
    that step's middle (:func:`~tooluse.sim.plan_check.transit_for`, radii
    :data:`TRANSIT_RADII`, the largest first): a collision-free joint path
    (:mod:`tooluse.sim.transit`) from the arm's command there to a collision-free IK
    solution of the pose where the path resumes, slowed down by a delay where the plan's
    time is too short for it. The plan is swept again from the transit on and checked;
    the first radius whose plan passes the check, or fails only at a later step, is kept
    (and that step is replanned in turn). When no radius helps, that step's check stands.

    ``wide``: with ``opt``'s wider rules (``replan_on``, ``transit_goals``,
    ``transit_close``) instead of the rules before (:data:`RULES_BEFORE`)."""
    rules = opt if wide else dataclasses.replace(opt, **RULES_BEFORE)  # type: ignore[arg-type]
    replan_on, goals, close = rules.replan_on, rules.transit_goals, rules.transit_close

    def replannable(c: PlanCheck) -> bool:
        return c.untracked is not None and (
            c.reason == "unreachable" or (replan_on == "untracked" and not c.ok))

    if not replannable(check):
        return sched, result, check
    transits: tuple[Transit, ...] = ()
    posture = opt.posture == "demonstration"
    # a candidate refused for a collision may still be replanned at a later untracked step
    stop = opt.stop_at_collision and replan_on != "untracked"
    radii = transit_radii(scene)
    if close == "tracking":
        radii.append(TRACK_POSITION_TOLERANCE)
    while replannable(check) and len(transits) < MAX_TRANSITS:
        assert check.untracked is not None
        arm, step = check.untracked
        if any(tr.step == step for tr in transits):
            break
        accepted = None
        for radius in radii:
            tr = transit_for(plan, sched, arm, step, radius)
            if tr is None:
                continue
            tr = _with_path(scene, opt, plan, sched, result, tr, len(plan.steps) + len(transits),
                            goals, close == "tracking")
            if tr is None:
                continue
            trs = (*transits, tr)
            n = n_max + int(np.ceil(sum(t.delay for t in trs) / dt - 1e-9))
            cand_sched = schedule(plan, n, dt, trs)
            k_start = int(np.searchsorted(sched.plan_times, tr.t_start))
            cand = sweep(plan, cand_sched, make_solvers(scene, opt), starts,
                         iterations=opt.ik_iterations, posture=posture,
                         resume=(result, k_start) if k_start > 0 else None,
                         scan=collision, stop_at_collision=stop, settle=opt.hold_settled)
            cand_check = evaluate_sweep(plan, cand_sched, cand, collision,
                                        arrival=opt.arrival)
            later = replannable(cand_check) and cand_check.untracked is not None \
                and cand_check.untracked[1] > step
            if cand_check.ok or later:
                accepted = (tr, cand_sched, cand, cand_check)
                break
        if accepted is None:
            break
        tr, sched, result, check = accepted
        transits = (*transits, tr)
    return sched, result, check


def _slow_saturated(
    scene: Scene, plan: Plan, opt: ExecutorOptions, starts: Mapping[str, FloatArray],
    collision: CollisionModel, sched: TickSchedule, result: Sweep, check: PlanCheck,
) -> tuple[TickSchedule, Sweep, PlanCheck]:
    """Time scaling of an accepted plan where its commands saturate the velocity limits
    (:func:`~tooluse.sim.plan_check.saturated_ticks`): each run of saturated ticks (outside
    the transits) becomes a :class:`~tooluse.sim.plan_check.Slowdown` of the plan's clock
    that gives the run ``1 / TRANSIT_SPEED_FRACTION`` times the executor time it had, so
    the joint motion the saturated IK made there at its limits fits within that fraction
    of them. The plan is swept again from the first slowdown on and kept if it passes the
    check; otherwise the plan stands as it was. A plan that never saturates is unchanged."""
    sat = saturated_ticks(sched, result, VELOCITY_LIMITS)
    if not sat.any():
        return sched, result, check
    dt = sched.dt
    idx = np.flatnonzero(sat)
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts_i = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends_i = np.concatenate([idx[breaks], [idx[-1]]])
    slow: list[Slowdown] = []
    for a, b in zip(starts_i.tolist(), ends_i.tolist(), strict=True):
        t_a, t_b = float(sched.plan_times[a - 1]), float(sched.plan_times[b])
        if t_b <= t_a or any(tr.t_start < t_b and t_a < tr.t_end for tr in sched.transits):
            continue
        ticks = b - a + 1  # executor ticks the run had
        delay = float(np.ceil(ticks * (1.0 / TRANSIT_SPEED_FRACTION - 1.0) - 1e-9) * dt)
        slow.append(Slowdown(t_a, t_b, delay))
    if not slow:
        return sched, result, check
    n = len(sched.tick_times) + int(np.ceil(sum(sd.delay for sd in slow) / dt - 1e-9))
    cand_sched = schedule(plan, n, dt, sched.transits, tuple(slow))
    k_start = int(np.searchsorted(sched.plan_times, slow[0].t_start, side="right"))
    cand = sweep(plan, cand_sched, make_solvers(scene, opt), starts,
                 iterations=opt.ik_iterations, posture=opt.posture == "demonstration",
                 resume=(result, k_start) if k_start > 0 else None, scan=collision,
                 stop_at_collision=opt.stop_at_collision, settle=opt.hold_settled)
    cand_check = evaluate_sweep(plan, cand_sched, cand, collision, arrival=opt.arrival)
    if not cand_check.ok:
        return sched, result, check
    return cand_sched, cand, dataclasses.replace(cand_check, refused_before=check.refused_before)


def _with_path(scene: Scene, opt: ExecutorOptions, plan: Plan, sched: TickSchedule,
               result: Sweep, tr: Transit, seed_offset: int,
               goals: str = "aware", end_phase: bool = False) -> Transit | None:
    """``tr`` with its collision-free path and delay, or None when there is none: planned
    from the arm's command in ``result`` just before the transit, with the other arm and
    the grippers as they are there (one arm moves at a time). ``goals``: the goal
    candidates (:func:`~tooluse.sim.plan_check.plan_transit`); ``end_phase``: the path keeps
    the margins of the interaction phase where the transit ends (else the free ones)."""
    k_a = int(np.searchsorted(sched.plan_times, tr.t_start))
    k_b = min(int(np.searchsorted(sched.plan_times, tr.t_end)), len(sched.plan_times) - 1)
    if k_a < 1:
        return None
    arm, other = tr.arm, other_arm(tr.arm)
    q_from = result.commands[arm][k_a - 1]
    q_other = result.commands[other][k_a - 1]
    grips = {a: float(sched.targets[a][2][k_a]) for a in ARMS}
    ik = _aware_solver(scene, opt, arm)
    ik.set_world({other: q_other}, grips)
    ik.set_interaction(result.interaction[k_b])
    pos, quat, _ = plan.sample(arm, tr.t_end)
    pose = Pose(np.asarray(pos), np.asarray(quat))
    assert ik.collision is not None
    planner = JointPathPlanner(ik.collision, arm, q_other, grips,
                               result.interaction[k_b] if end_phase else "free")
    ref = sched.reference[arm]
    found = plan_transit(ik, planner, pose, q_from, ik.solve_robust(pose, q_from),
                         None if ref is None else ref[k_b],
                         np.random.default_rng(TRANSIT_SEED + seed_offset), goals=goals)
    if found is None:
        return None
    goal, path = found
    delay = transit_delay(tr, path, 1.0 / opt.control_rate)
    if delay > MAX_TRANSIT_DELAY:
        return None
    return dataclasses.replace(tr, delay=delay, path=path,
                               goal_error=(goal.position_error, goal.orientation_error))


def execute(
    scene: Scene,
    plan: Plan,
    *,
    seed: int = 0,
    timeout: float | None = None,
    options: ExecutorOptions | None = None,
) -> Episode:
    """Run ``plan`` on ``scene`` (reset first) and return the recorded :class:`Episode`.

    Raises :class:`UnreachableError` before any motion if a key pose is out of reach, and
    (collision-aware execution with ``check_plan``) :class:`PlanRejected` if the plan's
    sweep predicts a collision or cannot be tracked. ``timeout`` is the total time budget
    (s); default: plan duration + settle time.
    """
    opt = options or ExecutorOptions()
    rng = np.random.default_rng(check_seed("seed", seed))
    scene.reset()
    model, data, names = scene.model, scene.data, scene.names
    q0 = {arm: data.qpos[names.arm_qpos[arm]].copy() for arm in ARMS}
    if opt.initial_joint_noise > 0:
        for arm in ARMS:
            q0[arm] = q0[arm] + rng.normal(0.0, opt.initial_joint_noise, 7)
    prep = _prepare(scene, plan, opt, timeout, q0)
    if prep.check is not None and opt.check_plan:
        prep.check.raise_if_rejected()
    assert not prep.sweep.stopped, "a sweep stopped at a collision is refused, never run"
    dt, n_sub, sched = prep.dt, prep.n_sub, prep.schedule
    n_max = len(sched.tick_times)
    t0 = sched.t0
    plan_times = sched.plan_times
    targets = sched.targets
    commands = prep.sweep.commands

    q_cmd = {arm: q0[arm].copy() for arm in ARMS}
    if opt.initial_joint_noise > 0:
        for arm in ARMS:
            data.qpos[names.arm_qpos[arm]] = q_cmd[arm]
    _, _, g0 = plan.sample(scene.button_arm, t0)
    data.qpos[names.finger_qpos[scene.button_arm]] = finger_positions(float(g0))
    mujoco.mj_forward(model, data)

    ff = ARM_KV / ARM_KP
    ctrl_lo, ctrl_hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    t_last = float(plan.times[-1])
    final = {arm: plan.sample(arm, t_last) for arm in ARMS}
    final_p = {arm: np.asarray(final[arm][0]) for arm in ARMS}
    final_m = {arm: _quat_to_mat(np.asarray(final[arm][1])) for arm in ARMS}

    weld_on = names.weld >= 0
    jacp = np.zeros((3, model.nv))
    if weld_on:
        _compensate_payload(scene, jacp)
    recorder = _Recorder(scene, n_max)
    timed_out = True
    for k in range(n_max):
        tp = float(sched.tick_times[k])
        recorder.record(tp - t0)

        # finished? (after the plan's end: settled at the final targets)
        if float(plan_times[k]) >= t_last - 1e-9:
            settled = True
            for arm in ARMS:
                sid = names.grip_site[arm]
                dp = float(np.linalg.norm(data.site_xpos[sid] - final_p[arm]))
                da = _rotation_angle(data.site_xmat[sid], final_m[arm])
                speed = float(np.max(np.abs(data.qvel[names.arm_dof[arm]])))
                if (dp > opt.settle_position_tolerance
                        or da > opt.settle_orientation_tolerance
                        or speed > opt.settle_joint_speed):
                    settled = False
                    break
            if settled:
                timed_out = False
                break

        for arm in ARMS:
            q_new = commands[arm][k]
            qd = (q_new - q_cmd[arm]) / dt
            acts = names.arm_actuators[arm]
            data.ctrl[acts] = np.minimum(np.maximum(q_new + ff * qd, ctrl_lo[acts]),
                                         ctrl_hi[acts])
            data.ctrl[names.finger_actuators[arm]] = finger_positions(targets[arm][2][k])
            q_cmd[arm] = q_new
        if weld_on and targets[scene.tool_arm][2][k] > 0.5:
            data.eq_active[names.weld] = 0  # the tool arm let go of the tool
            weld_on = False
            data.qfrc_applied[names.arm_dof[scene.tool_arm]] = 0.0
        if weld_on:
            _compensate_payload(scene, jacp)
        for _ in range(n_sub):
            mujoco.mj_step(model, data)

    metadata: dict[str, object] = {
        "seed": int(seed),
        "control_rate": opt.control_rate,
        "physics_rate": 1.0 / TIMESTEP,
        "time_budget": prep.budget,
        "tool_released": not weld_on and names.weld >= 0,
        "warnings": scene.warnings(),
    }
    if opt.collision_avoidance:
        metadata["execution"] = {
            "collision_avoidance": True,
            "posture": opt.posture,
            "check_plan": opt.check_plan,
            "ik_infeasible": [{"time": t, "arm": a} for t, a in prep.sweep.infeasible],
            "plan_check": None if prep.check is None else prep.check.to_dict(),
        }
    return recorder.episode(plan, timed_out, metadata, targets, sched.step_index)


__all__ = [
    "EXECUTIONS",
    "MAX_TRANSITS",
    "MAX_TRANSIT_DELAY",
    "REPLAN_ON",
    "RULES_BEFORE",
    "TIME_SCALINGS",
    "TRANSIT_CLOSE",
    "TRANSIT_RADII",
    "TRANSIT_SPEED_FRACTION",
    "ExecutorOptions",
    "KeyPose",
    "PlanRejected",
    "check_plan",
    "check_reachable",
    "execute",
    "make_solvers",
    "parse_overrides",
    "transit_delay",
    "transit_radii",
]
