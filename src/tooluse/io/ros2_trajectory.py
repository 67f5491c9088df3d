"""Plans as ROS 2 joint trajectories: ``JointTrajectory`` and ``FollowJointTrajectory`` goals.

:func:`export_trajectory` turns a :class:`~tooluse.plan.Plan` (end-effector poses) into one
``trajectory_msgs/msg/JointTrajectory`` per arm, positions, velocities, accelerations and
``time_from_start`` at every plan sample (or at ``rate`` Hz), and writes

- a rosbag2 folder (storage ``sqlite3`` or ``mcap``) with, per arm, the trajectory on
  ``/{controller}/joint_trajectory`` (the topic ``joint_trajectory_controller`` listens
  to, so ``ros2 bag play`` drives the arm) and the ``control_msgs/action/
  FollowJointTrajectory_Goal`` holding it on ``/{controller}/follow_joint_trajectory/goal``
  (a record of the goal; actions are not played back from bags), stamped at ``start_time``;
- one YAML file per arm, ``<bag>.<arm>.goal.yaml``, the goal as ``ros2 action send_goal
  /{controller}/follow_joint_trajectory control_msgs/action/FollowJointTrajectory`` takes
  it (the exact command is the file's first line).

The bag and the two YAML files are written together or not at all
(:func:`tooluse._atomic.atomic_outputs`), and every argument and output path (none may be
an input) is checked before the IK (:func:`output_paths`, the ``check_*`` functions).

rosbags' type stores do not ship ``control_msgs``; :func:`typestore` adds the
definitions of ``control_msgs`` 4.x (Humble) ``FollowJointTrajectory`` goal,
``JointTolerance`` and ``JointComponentTolerance``, restated field for field.

Joint positions come from IK on the simulated Baxter (:func:`tooluse.io.export.
sim_joint_solver`, each sample seeded with the previous one, as ``tooluse export``
does). Velocities and accelerations are the time derivatives of the positions (second-order
finite differences on the sample times; zero at the ends when the plan is at rest there).
Before anything is written they are checked (:func:`check_trajectory`) against Baxter's
joint position and velocity limits and an acceleration bound, and against the plan: the
end-effector velocity the joint motion gives, ``J(q) q'``, must match the plan's linear and
angular velocity (an IK branch flip or an unreachable stretch fails here). A violation is
a :class:`TrajectoryError` naming the arm, joint and time.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import string
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tooluse._atomic import atomic_outputs, check_outputs
from tooluse._paths import check_output_folder, check_output_path, input_path, os_error_message
from tooluse._schema import ARMS, check_arm
from tooluse._validate import as_array, as_float, check_instance, seen
from tooluse.errors import BagError, OutputPathError, ToolUseError, ValidationError
from tooluse.frames import FloatArray
from tooluse.io import baxter
from tooluse.io.export import (
    MAX_EXPORT_SAMPLES,
    JointSolver,
    _start_ns,
    check_rate,
    earlier_ros2_bag,
    joint_trajectory,
)
from tooluse.plan import Plan

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

_NS = 1_000_000_000
JointTrajectory = "trajectory_msgs/msg/JointTrajectory"
JointTrajectoryPoint = "trajectory_msgs/msg/JointTrajectoryPoint"
FollowJointTrajectoryGoal = "control_msgs/action/FollowJointTrajectory_Goal"
JointTolerance = "control_msgs/msg/JointTolerance"
JointComponentTolerance = "control_msgs/msg/JointComponentTolerance"

#: Baxter's joint velocity limits (rad/s, s0 s1 e0 e1 w0 w1 w2; the URDF's).
BAXTER_VELOCITY_LIMITS = np.array([2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0])
#: Baxter's joint position limits (rad, lower and upper; the URDF's, same for both arms).
BAXTER_POSITION_LIMITS = np.array([
    [-1.70168, 1.70168], [-2.147, 1.047], [-3.05418, 3.05418], [-0.05, 2.618],
    [-3.059, 3.059], [-1.5708, 2.094], [-3.059, 3.059],
])
#: Acceleration bound (rad/s^2). Baxter's URDF and SDK publish none: this is tooluse's
#: guard against jumps (an IK branch flip between two 100 Hz samples is thousands of
#: rad/s^2), above what a kinesthetic demonstration gives (up to about 15 rad/s^2).
#: Configurable (``JointLimits.baxter(acceleration=...)``, ``--max-acceleration``).
DEFAULT_ACCELERATION_LIMITS = np.full(7, 20.0)
#: How far (m/s, rad/s) the hand velocity of the joint motion may differ from the plan's.
DEFAULT_PLAN_TOLERANCE = (0.05, 0.3)
#: Largest acceleration bound (rad/s^2) ``JointLimits``/``--max-acceleration`` take.
MAX_ACCELERATION_LIMIT = 1e6
#: Largest ``goal_time_tolerance`` (s): how late the controller may reach the goal.
MAX_GOAL_TIME_TOLERANCE = 3600.0
#: Largest plan tolerance (m/s, rad/s) of :func:`check_against_plan`.
MAX_PLAN_TOLERANCE = 100.0
#: Longest bag folder name (bytes): the goal YAML files beside it add ``.right.goal.yaml``
#: (16 bytes) and their temporary names 16 more; sqlite3 adds ``.db3-journal`` inside.
MAX_BAG_NAME = 200
#: Longest path (bytes) of a sqlite3 bag's storage file while it is written (in the
#: temporary folder beside the bag): SQLite opens paths below 512 bytes with the
#: ``-journal`` suffix added.
MAX_SQLITE_PATH = 500
#: Longest controller name and joint name (characters).
MAX_NAME_LENGTH = 200
#: The storage plugins a trajectory bag can be written with.
STORAGES = ("sqlite3", "mcap")

_TOLERANCE = """\
string name
float64 position
float64 velocity
float64 acceleration
"""

_COMPONENT_TOLERANCE = """\
uint16 X_AXIS=1
uint16 Y_AXIS=2
uint16 Z_AXIS=3
uint16 TRANSLATION=4
uint16 ROTATION=5

string joint_name
uint16 component
float64 position
float64 velocity
float64 acceleration
"""

_GOAL = """\
trajectory_msgs/JointTrajectory trajectory
trajectory_msgs/MultiDOFJointTrajectory multi_dof_trajectory
control_msgs/JointTolerance[] path_tolerance
control_msgs/JointComponentTolerance[] component_path_tolerance
control_msgs/JointTolerance[] goal_tolerance
control_msgs/JointComponentTolerance[] component_goal_tolerance
builtin_interfaces/Duration goal_time_tolerance
"""


class TrajectoryError(ValidationError):
    """A joint trajectory exceeds a limit or departs from its plan."""


@cache
def typestore() -> Typestore:
    """The Humble store with the Baxter messages and ``control_msgs``' goal types."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in {**baxter.definitions(2), JointTolerance: _TOLERANCE,
                       JointComponentTolerance: _COMPONENT_TOLERANCE,
                       FollowJointTrajectoryGoal: _GOAL}.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


@dataclass(frozen=True)
class JointLimits:
    """Per-joint bounds of one arm (7 joints, rad, rad/s, rad/s^2)."""

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    acceleration: FloatArray

    def __post_init__(self) -> None:
        fix = "pass 7 finite numbers per field (JointLimits.baxter() gives Baxter's)"
        arrays = {name: as_array(f"JointLimits.{name}", getattr(self, name), (7,), fix=fix)
                  for name in ("lower", "upper", "velocity", "acceleration")}
        if not np.all(arrays["lower"] < arrays["upper"]):
            raise ValidationError(
                f"JointLimits.lower must be below JointLimits.upper for every joint, got "
                f"{seen(arrays['lower'])} and {seen(arrays['upper'])}")
        for name in ("velocity", "acceleration"):
            a = arrays[name]
            if not np.all((a > 0) & (a <= MAX_ACCELERATION_LIMIT)):
                raise ValidationError(
                    f"JointLimits.{name} must be numbers in (0, {MAX_ACCELERATION_LIMIT:g}], "
                    f"got {seen(a)}")
        for name, a in arrays.items():
            object.__setattr__(self, name, a)

    @classmethod
    def baxter(cls, acceleration: object = None) -> JointLimits:
        """Baxter's position and velocity limits; ``acceleration`` (rad/s^2, one number or 7,
        in (0, :data:`MAX_ACCELERATION_LIMIT`]) defaults to :data:`DEFAULT_ACCELERATION_LIMITS`."""
        if acceleration is None:
            acc = DEFAULT_ACCELERATION_LIMITS.copy()
        elif isinstance(acceleration, np.ndarray | list | tuple):
            acc = as_array("acceleration limits", acceleration, (7,),
                           fix="pass one number or 7 (rad/s^2)")
        else:
            acc = np.full(7, as_float("acceleration limit", acceleration, low=0.0,
                                      low_open=True, high=MAX_ACCELERATION_LIMIT,
                                      unit="rad/s^2", fix="e.g. --max-acceleration 20"))
        if not np.all((acc > 0) & (acc <= MAX_ACCELERATION_LIMIT)):
            raise ValidationError(
                f"acceleration limits must be in (0, {MAX_ACCELERATION_LIMIT:g}] rad/s^2, got "
                f"{seen(acc)}")
        return cls(BAXTER_POSITION_LIMITS[:, 0].copy(), BAXTER_POSITION_LIMITS[:, 1].copy(),
                   BAXTER_VELOCITY_LIMITS.copy(), acc)


@dataclass(frozen=True)
class ArmTrajectory:
    """One arm's joint trajectory on the exported sample times."""

    arm: str
    joint_names: tuple[str, ...]
    times: FloatArray  #: (M,) s from the plan's start (time_from_start)
    positions: FloatArray  #: (M, 7) rad
    velocities: FloatArray  #: (M, 7) rad/s
    accelerations: FloatArray  #: (M, 7) rad/s^2


def derivatives(times: FloatArray, q: FloatArray, rest: tuple[bool, bool] = (True, True)
                ) -> tuple[FloatArray, FloatArray]:
    """Velocities and accelerations of ``q`` (M, J) on ``times`` (second-order differences);
    ``rest`` sets them to zero at the first / last sample."""
    t = np.asarray(times, dtype=np.float64)
    if len(t) < 3:
        z = np.zeros_like(q)
        return z, z.copy()
    v = np.gradient(q, t, axis=0, edge_order=2)
    for end, at in zip(rest, (0, -1), strict=True):
        if end:
            v[at] = 0.0
    a = np.gradient(v, t, axis=0, edge_order=2)
    for end, at in zip(rest, (0, -1), strict=True):
        if end:
            a[at] = 0.0
    return v, a


_FORMATTER = string.Formatter()


def check_joint_template(template: object, what: str = "joint name template") -> str:
    """A joint name template: a string whose only field is ``{arm}`` (no format spec, no
    conversion; ``{{``/``}}`` for braces), else a ValidationError."""
    if not isinstance(template, str):
        raise ValidationError(f"{what} must be a string, got {type(template).__name__} "
                              f"{seen(template)}")
    fix = "use '{arm}' for the arm's name and nothing else in braces, e.g. '{arm}_s0'"
    try:
        fields = [(f, spec, conv) for _, f, spec, conv in _FORMATTER.parse(template)
                  if f is not None]
    except ValueError as exc:  # an unmatched brace
        raise ValidationError(f"{what} {seen(template)} is not a valid template ({exc}); "
                              f"{fix}") from exc
    for field, spec, conv in fields:
        if field != "arm" or spec or conv:
            shown = "{" + field + (f"!{conv}" if conv else "") + (f":{spec}" if spec else "") + "}"
            raise ValidationError(f"{what} {seen(template)} has the field {shown!r}; {fix}")
    return template


def _check_joint_name(arm: str, name: object) -> str:
    if not isinstance(name, str):
        raise ValidationError(f"joint names of the {arm} arm must be strings, got "
                              f"{type(name).__name__} {seen(name)}")
    if not name.strip() or len(name) > MAX_NAME_LENGTH or not name.isprintable():
        raise ValidationError(
            f"joint name {seen(name)} of the {arm} arm must be 1 to {MAX_NAME_LENGTH} "
            "printable characters, not blank; pass the names of the robot's URDF")
    return name


def joint_names_for(arm: str, names: Sequence[str] | Mapping[str, Sequence[str]] | None
                    ) -> tuple[str, ...]:
    """The 7 joint names of ``arm``: Baxter's by default, else from ``names`` (a mapping
    of both arms -> 7 names, or a list of 7 templates in which ``{arm}`` is the arm)."""
    check_arm("arm", arm)
    if names is None:
        return baxter.joint_names(arm)
    fix = ("pass 7 names per arm ({'left': [...], 'right': [...]}) or 7 templates with "
           "'{arm}'")
    if isinstance(names, Mapping):
        extra = sorted(str(k) for k in names if k not in ARMS)
        missing = [a for a in ARMS if a not in names]
        if extra or missing:
            raise ValidationError(
                f"joint_names must name the arms {list(ARMS)}, got the keys "
                f"{seen(sorted(map(str, names)))}; {fix}")
        chosen = names[arm]
        if isinstance(chosen, str | bytes) or not isinstance(chosen, Sequence):
            raise ValidationError(f"joint names of the {arm} arm must be a list of 7 names, "
                                  f"got {seen(chosen)}; {fix}")
        out = tuple(_check_joint_name(arm, n) for n in chosen)
    else:
        if isinstance(names, str | bytes) or not isinstance(names, Sequence):
            raise ValidationError(f"joint_names must be a list of 7 templates or a mapping "
                                  f"arm -> 7 names, got {seen(names)}; {fix}")
        if len(names) != 7:
            raise ValidationError(f"joint names of the {arm} arm must be 7 distinct names, "
                                  f"got {len(names)}: {seen(list(names))}")
        out = tuple(_check_joint_name(arm, check_joint_template(n).format(arm=arm))
                    for n in names)
    if len(out) != 7 or len(set(out)) != 7:
        raise ValidationError(f"joint names of the {arm} arm must be 7 distinct names, got "
                              f"{seen(list(out))}")
    return out


_ROS_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def check_controller_name(arm: str, name: object) -> str:
    """A controller name (relative ROS 2 name): tokens of letters, digits and underscores,
    not starting with a digit, separated by single ``/``, no ``/`` at either end."""
    rule = ("a relative ROS 2 name: letters, digits and underscores, tokens not starting "
            "with a digit, separated by single '/' (none leading or trailing), e.g. "
            f"'{arm}_arm_controller'")
    if not isinstance(name, str):
        raise ValidationError(f"controller of the {arm} arm must be {rule}; got "
                              f"{type(name).__name__} {seen(name)}")
    if len(name) > MAX_NAME_LENGTH or not all(_ROS_TOKEN.match(t) for t in name.split("/")):
        raise ValidationError(f"controller of the {arm} arm must be {rule}; got {seen(name)}")
    return name


def check_controllers(controllers: object) -> dict[str, str]:
    """The controller name of each arm (defaults for arms not given), validated."""
    out = default_controllers()
    if controllers is None:
        return out
    if not isinstance(controllers, Mapping):
        raise ValidationError(f"controllers must be a mapping arm -> controller name, got "
                              f"{seen(controllers)}")
    for arm, name in controllers.items():
        if arm not in ARMS:
            raise ValidationError(f"controllers has the arm {seen(arm)}; the arms are "
                                  f"{list(ARMS)}")
        out[arm] = check_controller_name(arm, name)
    return out


def check_storage(storage: object) -> str:
    if not isinstance(storage, str) or storage not in STORAGES:
        raise ValidationError(f"storage must be 'sqlite3' or 'mcap', got {seen(storage)}")
    return storage


def check_goal_time_tolerance(value: object) -> float:
    return as_float("goal_time_tolerance", value, low=0.0, low_open=True,
                    high=MAX_GOAL_TIME_TOLERANCE, unit="s",
                    fix="how late (s) the controller may reach the goal, e.g. 0.5")


def _check_plan_tolerance(value: object) -> tuple[float, float] | None:
    if value is None:
        return None
    if isinstance(value, str | bytes) or not isinstance(value, Sequence) or len(value) != 2:
        raise ValidationError(f"plan_tolerance must be None or (m/s, rad/s), got {seen(value)}")
    lin, ang = (as_float(f"plan_tolerance[{k}]", v, low=0.0, low_open=True,
                         high=MAX_PLAN_TOLERANCE, fix="e.g. (0.05, 0.3)")
                for k, v in enumerate(value))
    return lin, ang


def _check_callable(name: str, value: object) -> None:
    if value is not None and not callable(value):
        raise ValidationError(f"{name} must be a function or None, got {seen(value)}")


def _input_list(inputs: object) -> list[str | os.PathLike[str]]:
    if isinstance(inputs, str | os.PathLike):
        return [inputs]
    if not isinstance(inputs, Iterable):
        raise ValidationError(f"inputs must be a list of paths, got {seen(inputs)}")
    out = list(inputs)
    for item in out:
        input_path(item, "inputs")
    return out


def _check_sqlite_path(bag: Path) -> None:
    """SQLite (as rosbags opens it, a ``file:`` URI) needs short paths without ``?#%``."""
    where = os.fsencode(os.path.abspath(bag.parent))
    name = len(os.fsencode(bag.name))
    holder = len(os.fsencode(bag.name[:16])) + 14  # .<name[:16]>.XXXXXXXX.tmp
    longest = len(where) + 1 + holder + 1 + name + 1 + name + len(".db3-journal")
    if longest > MAX_SQLITE_PATH:
        raise OutputPathError(
            f"bag folder {seen(str(bag))} is too long for sqlite3 storage (its storage file "
            f"would have a path of {longest} bytes while written; SQLite takes at most "
            f"{MAX_SQLITE_PATH}): pass a shorter path, or --storage mcap")
    bad = sorted({c for c in os.fsdecode(where) + bag.name if c in "?#%"})
    if bad:
        raise OutputPathError(
            f"bag folder {seen(str(bag))} has {' '.join(repr(c) for c in bad)} in its path, "
            "which SQLite reads as part of a URI: pass a path without them, or --storage mcap")


def output_paths(path: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str]] = (),
                 storage: str = "sqlite3") -> tuple[Path, dict[str, Path]]:
    """The bag folder and the goal YAML file of each arm for ``path``, checked as outputs
    (against each other and every input) before any work; raises OutputPathError."""
    sources = _input_list(inputs)
    storage = check_storage(storage)
    bag = check_output_path(path, what="bag folder", inputs=sources, folder=True)
    n = len(os.fsencode(bag.name))
    if n > MAX_BAG_NAME:
        raise OutputPathError(
            f"bag folder {seen(str(bag))} has a name of {n} bytes; at most {MAX_BAG_NAME} fit "
            "(the goal files beside it add '.right.goal.yaml'): pass a shorter name")
    if not bag.name.isprintable():
        raise OutputPathError(
            f"bag folder {seen(str(bag))} has a control character (a newline, a tab) in its "
            "name, which the goal files' ros2 command line cannot carry: pass a plain name")
    check_output_folder(bag, what="bag folder", inputs=sources, replaceable=earlier_ros2_bag,
                        kind="ROS 2 bag")
    if storage == "sqlite3":
        _check_sqlite_path(bag)
    yamls = {arm: goal_yaml_path(bag, arm) for arm in ARMS}
    check_outputs([bag, *yamls.values()], what="output", inputs=sources, folders=[bag])
    return bag, yamls


def _at_rest(plan: Plan, arm: str, index: int) -> bool:
    a = plan.arms[arm]
    return bool(np.allclose(a.linear_velocities[index], 0.0, atol=1e-9)
                and np.allclose(a.angular_velocities[index], 0.0, atol=1e-9))


def plan_trajectories(
    plan: Plan,
    joint_solver: JointSolver | None = None,
    *,
    rate: float | None = None,
    joint_names: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, ArmTrajectory]:
    """Joint positions (IK), velocities and accelerations of both arms (not yet checked)."""
    check_instance("plan", plan, Plan, "load it with Plan.from_parquet")
    _check_callable("joint_solver", joint_solver)
    _check_callable("progress", progress)
    names = {arm: joint_names_for(arm, joint_names) for arm in ARMS}
    times, joints, _ = joint_trajectory(plan, joint_solver, rate=rate, progress=progress)
    rel = np.asarray(times, dtype=np.float64) - float(times[0])
    out = {}
    for arm in ARMS:
        at_plan = rate is None
        rest = (_at_rest(plan, arm, 0) if at_plan else True,
                _at_rest(plan, arm, -1) if at_plan else True)
        v, a = derivatives(rel, joints[arm], rest)
        out[arm] = ArmTrajectory(arm, names[arm], rel, joints[arm], v, a)
    return out


def check_limits(traj: ArmTrajectory, limits: JointLimits) -> None:
    """Raise :class:`TrajectoryError` for the first sample beyond a position, velocity or
    acceleration limit (naming the joint, the value, the limit and the time)."""
    checks = (
        ("position", traj.positions, None),
        ("velocity", np.abs(traj.velocities), limits.velocity),
        ("acceleration", np.abs(traj.accelerations), limits.acceleration),
    )
    for what, values, bound in checks:
        if bound is None:
            bad = (values < limits.lower - 1e-9) | (values > limits.upper + 1e-9)
        else:
            bad = values > bound + 1e-9
        if np.any(bad):
            k, j = (int(x) for x in np.argwhere(bad)[0])
            name = traj.joint_names[j]
            if bound is None:
                raise TrajectoryError(
                    f"the {traj.arm} arm's joint {name} is at {values[k, j]:.4f} rad at "
                    f"t={traj.times[k]:.3f} s, outside Baxter's range [{limits.lower[j]:g}, "
                    f"{limits.upper[j]:g}] rad; move the action point so the arm can reach "
                    "it within its joint range")
            unit = "rad/s" if what == "velocity" else "rad/s^2"
            article = "a" if what == "velocity" else "an"
            raise TrajectoryError(
                f"the {traj.arm} arm's joint {name} reaches {article} {what} of {values[k, j]:.3f} "
                f"{unit} at t={traj.times[k]:.3f} s, beyond the limit {bound[j]:g} {unit}; "
                "slow the plan down (tooluse plan --duration-scale 1.5) or resample it "
                "(--rate)")


def check_against_plan(
    plan: Plan, trajectories: Mapping[str, ArmTrajectory], *,
    tolerance: tuple[float, float] = DEFAULT_PLAN_TOLERANCE,
) -> None:
    """The hand velocity ``J(q) q'`` of each arm's joint motion must match the plan's
    (within ``tolerance`` m/s and rad/s) at every exported sample."""
    import mujoco

    from tooluse.sim import ik
    from tooluse.sim.robot import GRIP_SITE

    for arm in ARMS:
        traj = trajectories[arm]
        t_abs = traj.times + float(plan.times[0])
        v_plan, w_plan = _plan_velocities(plan, arm, t_abs)
        solver = ik.ArmIK(arm)
        model = solver.model
        data = solver.configuration.data
        site = model.site(GRIP_SITE[arm]).id
        jacp = np.zeros((3, model.nv))
        jacr = np.zeros((3, model.nv))
        for k in range(len(traj.times)):
            solver.fk(traj.positions[k])
            mujoco.mj_jacSite(model, data, jacp, jacr, site)
            v = jacp[:, :7] @ traj.velocities[k]
            w = jacr[:, :7] @ traj.velocities[k]
            dv = float(np.linalg.norm(v - v_plan[k]))
            dw = float(np.linalg.norm(w - w_plan[k]))
            if dv > tolerance[0] or dw > tolerance[1]:
                raise TrajectoryError(
                    f"at t={traj.times[k]:.3f} s the {arm} arm's joint motion moves the hand "
                    f"at {np.linalg.norm(v):.3f} m/s and {np.linalg.norm(w):.3f} rad/s where "
                    f"the plan asks {np.linalg.norm(v_plan[k]):.3f} m/s and "
                    f"{np.linalg.norm(w_plan[k]):.3f} rad/s (off by {dv:.3f} m/s, "
                    f"{dw:.3f} rad/s; tolerance {tolerance[0]:g} m/s, {tolerance[1]:g} rad/s): "
                    "the IK jumps between solutions or misses the pose there; move the "
                    "action point, or export with --rate to sample the plan more finely")


def _plan_velocities(plan: Plan, arm: str, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    a = plan.arms[arm]
    if len(t) == len(plan.times) and np.array_equal(t, plan.times):
        return a.linear_velocities, a.angular_velocities
    v = np.column_stack([np.interp(t, plan.times, a.linear_velocities[:, j]) for j in range(3)])
    w = np.column_stack([np.interp(t, plan.times, a.angular_velocities[:, j]) for j in range(3)])
    return v, w


def check_trajectory(
    plan: Plan | None, trajectories: Mapping[str, ArmTrajectory], *,
    limits: JointLimits | None = None,
    plan_tolerance: tuple[float, float] | None = DEFAULT_PLAN_TOLERANCE,
) -> None:
    """Every check before writing: limits, then (with ``plan`` and ``plan_tolerance``)
    agreement with the plan's velocities."""
    lim = limits or JointLimits.baxter()
    for arm in ARMS:
        check_limits(trajectories[arm], lim)
    if plan is not None and plan_tolerance is not None:
        check_against_plan(plan, trajectories, tolerance=plan_tolerance)


# ---------------------------------------------------------------------- writing
def _duration(store: Typestore, seconds: float) -> Any:
    ns = round(seconds * _NS)
    return store.types["builtin_interfaces/msg/Duration"](sec=ns // _NS, nanosec=ns % _NS)


def trajectory_message(store: Typestore, traj: ArmTrajectory, stamp_ns: int = 0) -> Any:
    """``JointTrajectory`` of one arm (header stamp 0: start when received)."""
    T = store.types
    points = [
        T[JointTrajectoryPoint](
            positions=traj.positions[k].copy(), velocities=traj.velocities[k].copy(),
            accelerations=traj.accelerations[k].copy(), effort=np.zeros(0),
            time_from_start=_duration(store, float(traj.times[k])))
        for k in range(len(traj.times))
    ]
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // _NS, nanosec=stamp_ns % _NS),
        frame_id="")
    return T[JointTrajectory](header=header, joint_names=list(traj.joint_names), points=points)


def goal_message(store: Typestore, trajectory: Any, goal_time_tolerance: float = 0.5) -> Any:
    T = store.types
    multi = T["trajectory_msgs/msg/MultiDOFJointTrajectory"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
                                        frame_id=""),
        joint_names=[], points=[])
    return T[FollowJointTrajectoryGoal](
        trajectory=trajectory, multi_dof_trajectory=multi, path_tolerance=[],
        component_path_tolerance=[], goal_tolerance=[], component_goal_tolerance=[],
        goal_time_tolerance=_duration(store, goal_time_tolerance))


def _yaml_list(values: Any) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def goal_yaml(traj: ArmTrajectory, action: str, goal_time_tolerance: float = 0.5,
              file_name: str = "goal.yaml") -> str:
    """The goal as ``ros2 action send_goal`` takes it (YAML; floats written exactly); the
    first line is the command that sends it (``file_name``: this file's name)."""
    lines = [
        f"# ros2 action send_goal {action} control_msgs/action/FollowJointTrajectory "
        f"\"$(cat {shlex.quote(' '.join(file_name.split()))})\"",
        "trajectory:",
        "  header: {stamp: {sec: 0, nanosec: 0}, frame_id: ''}",
        "  joint_names: [" + ", ".join(json.dumps(n) for n in traj.joint_names) + "]",
        "  points:",
    ]
    for k in range(len(traj.times)):
        ns = round(float(traj.times[k]) * _NS)
        lines += [
            f"  - positions: {_yaml_list(traj.positions[k])}",
            f"    velocities: {_yaml_list(traj.velocities[k])}",
            f"    accelerations: {_yaml_list(traj.accelerations[k])}",
            f"    time_from_start: {{sec: {ns // _NS}, nanosec: {ns % _NS}}}",
        ]
    gt = round(goal_time_tolerance * _NS)
    lines.append(f"goal_time_tolerance: {{sec: {gt // _NS}, nanosec: {gt % _NS}}}")
    return "\n".join(lines) + "\n"


def default_controllers() -> dict[str, str]:
    """Controller names per arm: ``left_arm_controller``, ``right_arm_controller``."""
    return {arm: f"{arm}_arm_controller" for arm in ARMS}


def goal_yaml_path(bag: Path, arm: str) -> Path:
    return bag.with_name(f"{bag.name}.{arm}.goal.yaml")


def _check_trajectories(trajectories: object) -> dict[str, ArmTrajectory]:
    if not isinstance(trajectories, Mapping) or sorted(map(str, trajectories)) != sorted(ARMS):
        raise ValidationError(
            f"trajectories must be a mapping of both arms {list(ARMS)} -> ArmTrajectory "
            f"(from plan_trajectories), got {seen(trajectories)}")
    out = {}
    for arm in ARMS:
        traj = check_instance(f"trajectories[{arm!r}]", trajectories[arm], ArmTrajectory,
                              "pass what plan_trajectories returns")
        times = as_array(f"{arm} trajectory times", traj.times, (None,))
        m = len(times)
        if not 1 <= m <= MAX_EXPORT_SAMPLES or np.any(np.diff(times) <= 0) or times[0] < 0:
            raise ValidationError(
                f"the {arm} trajectory must have 1 to {MAX_EXPORT_SAMPLES} samples at "
                f"increasing times >= 0 s, got {m} samples ({seen(times)})")
        if times[-1] > 1e6:
            raise ValidationError(f"the {arm} trajectory lasts {times[-1]:g} s, beyond the "
                                  "limit of 1e6 s")
        arrays = {name: as_array(f"{arm} trajectory {name}", getattr(traj, name), (m, 7),
                                 max_abs=1e6)
                  for name in ("positions", "velocities", "accelerations")}
        names = traj.joint_names
        if isinstance(names, str) or not isinstance(names, Sequence):
            raise ValidationError(f"{arm} trajectory joint_names must be 7 names, got "
                                  f"{seen(names)}")
        joints = joint_names_for(arm, {a: names for a in ARMS})
        out[arm] = ArmTrajectory(arm, joints, times, arrays["positions"], arrays["velocities"],
                                 arrays["accelerations"])
    return out


def _check_custom(custom: object) -> dict[str, str]:
    if custom is None:
        return {}
    if not isinstance(custom, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in custom.items()):
        raise ValidationError(f"custom must be a mapping of strings to strings, got "
                              f"{seen(custom)}")
    return dict(custom)


def write_trajectory_bag(
    trajectories: Mapping[str, ArmTrajectory],
    path: str | os.PathLike[str],
    *,
    storage: str = "sqlite3",
    start_time: float | None = None,
    controllers: Mapping[str, str] | None = None,
    goal_time_tolerance: float = 0.5,
    custom: Mapping[str, str] | None = None,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> tuple[Path, dict[str, Path]]:
    """Write checked trajectories: the bag folder and the per-arm goal YAML files, all
    together or none (``inputs``: files the outputs may not be; see :func:`output_paths`)."""
    trajs = _check_trajectories(trajectories)
    storage = check_storage(storage)
    ctrl = check_controllers(controllers)
    tolerance = check_goal_time_tolerance(goal_time_tolerance)
    meta = _check_custom(custom)
    t0 = _start_ns(start_time)
    sources = _input_list(inputs)
    bag, yamls = output_paths(path, sources, storage)
    import sqlite3

    from rosbags.rosbag2 import WriterError

    try:
        _write_outputs(trajs, bag, yamls, sources, storage, ctrl, tolerance, meta, t0)
    except OSError as exc:  # a full disk, a vanished folder: nothing was changed
        raise OutputPathError(
            f"bag folder {str(bag)!r} cannot be written ({os_error_message(exc)}); nothing "
            "was changed") from exc
    except (WriterError, sqlite3.Error) as exc:
        text = " ".join(str(exc).split())[:200]
        raise OutputPathError(
            f"bag folder {str(bag)!r} cannot be written ({type(exc).__name__}: {text}); "
            "nothing was changed") from exc
    return bag, yamls


def _write_outputs(trajs: Mapping[str, ArmTrajectory], bag: Path, yamls: Mapping[str, Path],
                   sources: list[str | os.PathLike[str]], storage: str,
                   ctrl: Mapping[str, str], tolerance: float, meta: Mapping[str, str],
                   t0: int) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = typestore()
    with atomic_outputs([bag, *yamls.values()], inputs=sources, folders=[bag]) as temps:
        tmp_bag, tmp_yamls = temps[0], dict(zip(ARMS, temps[1:], strict=True))
        writer = Writer(tmp_bag, version=9, storage_plugin=StoragePlugin[storage.upper()])
        for key, value in meta.items():
            writer.set_custom_data(key, value)
        with writer:
            for arm in ARMS:
                msg = trajectory_message(store, trajs[arm])
                topic = f"/{ctrl[arm]}/joint_trajectory"
                conn = writer.add_connection(topic, JointTrajectory, typestore=store)
                writer.write(conn, t0, store.serialize_cdr(msg, JointTrajectory))
                goal = goal_message(store, msg, tolerance)
                gconn = writer.add_connection(f"/{ctrl[arm]}/follow_joint_trajectory/goal",
                                              FollowJointTrajectoryGoal, typestore=store)
                writer.write(gconn, t0, store.serialize_cdr(goal, FollowJointTrajectoryGoal))
        for arm in ARMS:
            tmp_yamls[arm].write_text(
                goal_yaml(trajs[arm], f"/{ctrl[arm]}/follow_joint_trajectory", tolerance,
                          yamls[arm].name), encoding="utf-8")


def export_trajectory(
    plan: Plan,
    path: str | os.PathLike[str],
    *,
    storage: str = "sqlite3",
    rate: float | None = None,
    joint_solver: JointSolver | None = None,
    joint_names: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
    controllers: Mapping[str, str] | None = None,
    start_time: float | None = None,
    limits: JointLimits | None = None,
    plan_tolerance: tuple[float, float] | None = DEFAULT_PLAN_TOLERANCE,
    goal_time_tolerance: float = 0.5,
    progress: Callable[[int, int], None] | None = None,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> tuple[Path, dict[str, Path]]:
    """Solve, check and write ``plan`` as ROS 2 joint trajectories (see the module).

    Every argument and every output path (the bag, ``<bag>.<arm>.goal.yaml``; none may be
    one of ``inputs``, e.g. the plan's file) is checked before the IK. ``rate``: Hz in
    (0, 1000]; ``goal_time_tolerance``: s in (0, 3600]; ``controllers``: relative ROS 2
    names per arm. ``plan_tolerance=None`` skips the comparison with the plan's velocities
    (for a ``joint_solver`` that is not Baxter's kinematics). The bag and the YAML files
    are written together or not at all. Returns the bag folder and each arm's goal file.
    """
    check_instance("plan", plan, Plan, "load it with Plan.from_parquet")
    storage = check_storage(storage)
    if rate is not None:
        rate = check_rate(rate, plan.duration)
    _check_callable("joint_solver", joint_solver)
    _check_callable("progress", progress)
    names = {arm: joint_names_for(arm, joint_names) for arm in ARMS}
    ctrl = check_controllers(controllers)
    if start_time is not None:
        _start_ns(start_time)
    if limits is not None:
        check_instance("limits", limits, JointLimits, "e.g. JointLimits.baxter(acceleration=20)")
    tolerance = _check_plan_tolerance(plan_tolerance)
    goal_tolerance = check_goal_time_tolerance(goal_time_tolerance)
    sources = _input_list(inputs)
    output_paths(path, sources, storage)
    trajs = plan_trajectories(plan, joint_solver, rate=rate, joint_names=names,
                              progress=progress)
    check_trajectory(plan, trajs, limits=limits, plan_tolerance=tolerance)
    meta = {"tooluse": json.dumps({"kind": "plan-trajectory", "tool": plan.tool,
                                   "tool_arm": plan.tool_arm, "method": plan.method})}
    return write_trajectory_bag(trajs, path, storage=storage, start_time=start_time,
                                controllers=ctrl, goal_time_tolerance=goal_tolerance,
                                custom=meta, inputs=sources)


def read_trajectories(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The messages of a bag written here, by topic (for checks); a missing or unreadable
    bag is a :class:`~tooluse.errors.BagError` naming it."""
    from rosbags.highlevel import AnyReader

    p = input_path(path, "bag")
    if not p.is_dir():
        why = "is a file" if p.exists() else "does not exist"
        raise BagError(f"bag {str(p)!r} {why}; pass the ROS 2 bag folder tooluse export "
                       "--ros2 --trajectory wrote")
    out: dict[str, Any] = {}
    try:
        with AnyReader([p], default_typestore=typestore()) as reader:
            for conn, _, raw in reader.messages():
                out[conn.topic] = reader.deserialize(raw, conn.msgtype)
    except ToolUseError:
        raise
    except Exception as exc:
        text = " ".join(str(exc).split())[:200]
        raise BagError(f"bag {str(p)!r} cannot be read ({type(exc).__name__}: {text}); it "
                       "may be truncated or not a bag") from exc
    return out


__all__ = [
    "BAXTER_POSITION_LIMITS",
    "BAXTER_VELOCITY_LIMITS",
    "DEFAULT_ACCELERATION_LIMITS",
    "MAX_ACCELERATION_LIMIT",
    "MAX_BAG_NAME",
    "MAX_GOAL_TIME_TOLERANCE",
    "STORAGES",
    "ArmTrajectory",
    "JointLimits",
    "TrajectoryError",
    "check_against_plan",
    "check_controller_name",
    "check_controllers",
    "check_joint_template",
    "check_limits",
    "check_trajectory",
    "derivatives",
    "export_trajectory",
    "goal_yaml",
    "joint_names_for",
    "output_paths",
    "plan_trajectories",
    "read_trajectories",
    "typestore",
    "write_trajectory_bag",
]
