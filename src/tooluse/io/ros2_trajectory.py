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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tooluse._atomic import atomic_write_text
from tooluse._schema import ARMS, check_arm
from tooluse.errors import ValidationError
from tooluse.frames import FloatArray
from tooluse.io import baxter
from tooluse.io.export import JointSolver, _bag_path, _start_ns, joint_trajectory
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

    @classmethod
    def baxter(cls, acceleration: FloatArray | float | None = None) -> JointLimits:
        acc = (DEFAULT_ACCELERATION_LIMITS if acceleration is None
               else np.broadcast_to(np.asarray(acceleration, dtype=np.float64), (7,)))
        if not np.all(np.asarray(acc) > 0):
            raise ValidationError(f"acceleration limits must be positive, got {acc!r}")
        return cls(BAXTER_POSITION_LIMITS[:, 0].copy(), BAXTER_POSITION_LIMITS[:, 1].copy(),
                   BAXTER_VELOCITY_LIMITS.copy(), np.array(acc, dtype=np.float64))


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


def joint_names_for(arm: str, names: Sequence[str] | Mapping[str, Sequence[str]] | None
                    ) -> tuple[str, ...]:
    """The 7 joint names of ``arm``: Baxter's by default, else from ``names`` (a mapping
    arm -> 7 names, or a pattern list of 7 containing ``{arm}``)."""
    check_arm("arm", arm)
    if names is None:
        return baxter.joint_names(arm)
    chosen = names[arm] if isinstance(names, Mapping) else [n.format(arm=arm) for n in names]
    out = tuple(str(n) for n in chosen)
    if len(out) != 7 or len(set(out)) != 7:
        raise ValidationError(f"joint names of the {arm} arm must be 7 distinct names, got "
                              f"{list(out)}")
    return out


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
    times, joints, _ = joint_trajectory(plan, joint_solver, rate=rate, progress=progress)
    rel = np.asarray(times, dtype=np.float64) - float(times[0])
    out = {}
    for arm in ARMS:
        at_plan = rate is None
        rest = (_at_rest(plan, arm, 0) if at_plan else True,
                _at_rest(plan, arm, -1) if at_plan else True)
        v, a = derivatives(rel, joints[arm], rest)
        out[arm] = ArmTrajectory(arm, joint_names_for(arm, joint_names), rel, joints[arm], v, a)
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
        f"\"$(cat {file_name})\"",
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


def write_trajectory_bag(
    trajectories: Mapping[str, ArmTrajectory],
    path: str | os.PathLike[str],
    *,
    storage: str = "sqlite3",
    start_time: float | None = None,
    controllers: Mapping[str, str] | None = None,
    goal_time_tolerance: float = 0.5,
    custom: Mapping[str, str] | None = None,
) -> tuple[Path, dict[str, Path]]:
    """Write checked trajectories: the bag folder and the per-arm goal YAML files."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    if storage not in ("sqlite3", "mcap"):
        raise ValidationError(f"storage must be 'sqlite3' or 'mcap', got {storage!r}")
    ctrl = {**default_controllers(), **dict(controllers or {})}
    store = typestore()
    t0 = _start_ns(start_time)
    p = Path(path)
    with _bag_path(p, True) as tmp:
        writer = Writer(tmp, version=9, storage_plugin=StoragePlugin[storage.upper()])
        for key, value in (custom or {}).items():
            writer.set_custom_data(key, value)
        with writer:
            for arm in ARMS:
                msg = trajectory_message(store, trajectories[arm])
                topic = f"/{ctrl[arm]}/joint_trajectory"
                conn = writer.add_connection(topic, JointTrajectory, typestore=store)
                writer.write(conn, t0, store.serialize_cdr(msg, JointTrajectory))
                goal = goal_message(store, msg, goal_time_tolerance)
                gconn = writer.add_connection(f"/{ctrl[arm]}/follow_joint_trajectory/goal",
                                              FollowJointTrajectoryGoal, typestore=store)
                writer.write(gconn, t0, store.serialize_cdr(goal, FollowJointTrajectoryGoal))
    yamls = {}
    for arm in ARMS:
        y = goal_yaml_path(p, arm)
        atomic_write_text(y, goal_yaml(trajectories[arm],
                                       f"/{ctrl[arm]}/follow_joint_trajectory",
                                       goal_time_tolerance, y.name))
        yamls[arm] = y
    return p, yamls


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
) -> tuple[Path, dict[str, Path]]:
    """Solve, check and write ``plan`` as ROS 2 joint trajectories (see the module).

    ``plan_tolerance=None`` skips the comparison with the plan's velocities (for a
    ``joint_solver`` that is not Baxter's kinematics). Returns the bag folder and the goal
    YAML file of each arm.
    """
    if rate is not None and not (rate > 0 and np.isfinite(rate)):
        raise ValidationError(f"rate must be a positive number of Hz, got {rate!r}")
    trajs = plan_trajectories(plan, joint_solver, rate=rate, joint_names=joint_names,
                              progress=progress)
    check_trajectory(plan, trajs, limits=limits, plan_tolerance=plan_tolerance)
    meta = {"tooluse": json.dumps({"kind": "plan-trajectory", "tool": plan.tool,
                                   "tool_arm": plan.tool_arm, "method": plan.method})}
    return write_trajectory_bag(trajs, path, storage=storage, start_time=start_time,
                                controllers=controllers, goal_time_tolerance=goal_time_tolerance,
                                custom=meta)


def read_trajectories(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``JointTrajectory`` messages of a bag written here, by topic (for checks)."""
    from rosbags.highlevel import AnyReader

    out: dict[str, Any] = {}
    with AnyReader([Path(path)], default_typestore=typestore()) as reader:
        for conn, _, raw in reader.messages():
            out[conn.topic] = reader.deserialize(raw, conn.msgtype)
    return out


__all__ = [
    "BAXTER_POSITION_LIMITS",
    "BAXTER_VELOCITY_LIMITS",
    "DEFAULT_ACCELERATION_LIMITS",
    "ArmTrajectory",
    "JointLimits",
    "TrajectoryError",
    "check_against_plan",
    "check_limits",
    "check_trajectory",
    "derivatives",
    "export_trajectory",
    "goal_yaml",
    "joint_names_for",
    "plan_trajectories",
    "read_trajectories",
    "typestore",
    "write_trajectory_bag",
]
