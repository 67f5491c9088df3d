"""Plans out to a real Baxter: command bags and ``joint_recorder.py`` CSV files.

:func:`export_plan` writes a :class:`~tooluse.plan.Plan` as

- a ROS 1 bag (or a ROS 2 bag with ``ros2=True``) of ``baxter_core_msgs/JointCommand`` on
  ``/robot/limb/{arm}/joint_command`` (position mode) and ``EndEffectorCommand`` "go"
  ``{"position": 0..100}`` on ``/robot/end_effector/{arm}_gripper/command`` (at the start
  and whenever the commanded opening changes), stamped for ``rosbag play``;
- or, with ``poses_only=True``, the end-effector targets as ``geometry_msgs/PoseStamped``
  on ``/tooluse/{arm}/ee_target`` (plus the gripper commands), when no IK is wanted;
- or a ``.csv`` in the layout of the Baxter SDK's ``joint_recorder.py``, which
  ``joint_trajectory_file_playback.py`` replays:
  ``time,left_s0,...,left_w2,left_gripper,right_s0,...,right_w2,right_gripper``
  (seconds from the start; gripper 0 closed .. 100 open).

Joint values come from a ``joint_solver(arm, pose, q_seed) -> q (7,)``: by default
:func:`sim_joint_solver`, the mink IK on the simulated Baxter (``tooluse.sim.ik``), seeded
with the previous solution. :func:`export_demonstration` writes a Demonstration as a
Baxter-like recording (the topics :func:`tooluse.io.rosbag.read_bag` reads).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import time as _time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tooluse._atomic import atomic_folder, atomic_path
from tooluse._paths import (
    check_output_path,
    folder_entries,
)
from tooluse._schema import ARMS
from tooluse._validate import as_float, seen
from tooluse.demo import Demonstration
from tooluse.errors import (
    MissingDependencyError,
    UnreachableError,
    ValidationError,
)
from tooluse.frames import FloatArray, Pose
from tooluse.io import baxter
from tooluse.plan import Plan

JointSolver = Callable[[str, Pose, "NDArray[np.float64] | None"], "NDArray[np.float64]"]
_NS = 1_000_000_000
#: Highest resampling rate (Hz) of :func:`export_plan` (Baxter's joint controllers: 1 kHz).
MAX_EXPORT_RATE = 1000.0
#: Most samples per arm an export may hold (one hour at 500 Hz).
MAX_EXPORT_SAMPLES = 1_800_000
#: How long an exported cuff-button press is held (s), at most half-way to the next toggle.
EXPORT_PRESS_LENGTH = 0.1
#: Latest bag start time (s since the epoch): ROS 1 stores seconds as uint32.
MAX_START_TIME = float(2**32 - 1)


def sim_joint_solver(
    position_tolerance: float = 0.005, orientation_tolerance: float = float(np.deg2rad(3.0))
) -> JointSolver:
    """IK on the simulated Baxter (``tooluse.sim.ik``) as a joint solver.

    Raises :class:`~tooluse.errors.UnreachableError` for a pose it cannot reach within
    the tolerances (m, rad).
    """
    try:
        from tooluse.sim import ik
    except ImportError as exc:  # pragma: no cover - mujoco/mink are core dependencies
        raise MissingDependencyError("mink", "sim", "exporting joint commands") from exc

    def solve(arm: str, pose: Pose, q_seed: NDArray[np.float64] | None) -> NDArray[np.float64]:
        q, pos_err, rot_err = ik.solve(None, arm, pose, q_seed)
        if pos_err > position_tolerance or rot_err > orientation_tolerance:
            again = ik.solve(None, arm, pose, None) if q_seed is not None else None
            if again is not None and again[1] <= position_tolerance and (
                again[2] <= orientation_tolerance
            ):
                return np.asarray(again[0], dtype=np.float64)
            raise UnreachableError(
                f"the {arm} arm cannot reach the pose at position "
                f"{np.round(pose.position, 4).tolist()} (IK is off by {pos_err * 1000:.1f} mm "
                f"and {np.rad2deg(rot_err):.1f} deg, beyond {position_tolerance * 1000:g} mm / "
                f"{np.rad2deg(orientation_tolerance):g} deg); move the action point closer, or "
                "export poses only (--poses-only)"
            )
        return np.asarray(q, dtype=np.float64)

    return solve


def check_rate(rate: object, duration: float) -> float:
    """A resampling rate (Hz): a number in (0, :data:`MAX_EXPORT_RATE`] that gives at most
    :data:`MAX_EXPORT_SAMPLES` samples over ``duration`` (checked before allocating)."""
    r = as_float("rate", rate, low=0.0, low_open=True, unit="Hz")
    if r > MAX_EXPORT_RATE:
        raise ValidationError(
            f"rate {r:g} Hz is above {MAX_EXPORT_RATE:g} Hz (Baxter's joint controllers run at "
            "1 kHz); pass a lower --rate"
        )
    n = duration * r + 2
    if n > MAX_EXPORT_SAMPLES:
        raise ValidationError(
            f"rate {r:g} Hz over the plan's {duration:.6g} s gives {n:.3g} samples, more than "
            f"{MAX_EXPORT_SAMPLES}; pass a lower --rate"
        )
    return r


def _sample_times(plan: Plan, rate: float | None) -> FloatArray:
    if rate is None:
        return np.asarray(plan.times, dtype=np.float64)
    rate = check_rate(rate, plan.duration)
    t = np.arange(plan.times[0], plan.times[-1], 1.0 / rate)
    if len(t) == 0:
        return np.asarray(plan.times[-1:], dtype=np.float64)
    return np.append(t, plan.times[-1]) if plan.times[-1] - t[-1] > 1e-9 else t


def plan_samples(
    plan: Plan, rate: float | None = None
) -> tuple[FloatArray, dict[str, tuple[FloatArray, FloatArray, FloatArray]]]:
    """Times and, per arm, (positions, quaternions, gripper command 0..1) to export."""
    times = _sample_times(plan, rate)
    if rate is None:
        out = {
            arm: (plan.arms[arm].positions, plan.arms[arm].quaternions,
                  plan.arms[arm].gripper_command)
            for arm in ARMS
        }
    else:
        out = {arm: plan.sample(arm, times) for arm in ARMS}
    return times, out


def joint_trajectory(
    plan: Plan,
    joint_solver: JointSolver | None = None,
    *,
    rate: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[FloatArray, dict[str, FloatArray], dict[str, FloatArray]]:
    """Joint angles for every exported sample: ``(times, {arm: (M, 7)}, {arm: gripper 0..1})``.

    Each solve is seeded with the previous sample's solution; a sample whose pose equals
    the previous one (the holding arm) reuses it.
    """
    solver = joint_solver or sim_joint_solver()
    times, samples = plan_samples(plan, rate)
    joints: dict[str, FloatArray] = {}
    total = 2 * len(times)
    done = 0
    for arm in ARMS:
        pos, quat, _ = samples[arm]
        q_all = np.empty((len(times), 7))
        q_prev: NDArray[np.float64] | None = None
        for k in range(len(times)):
            if k and q_prev is not None and np.array_equal(pos[k], pos[k - 1]) and (
                np.array_equal(quat[k], quat[k - 1])
            ):
                q_all[k] = q_prev
            else:
                q = np.asarray(solver(arm, Pose(pos[k], quat[k]), q_prev), dtype=np.float64)
                if q.shape != (7,) or not np.all(np.isfinite(q)):
                    raise ValidationError(
                        f"joint_solver returned {q!r} for the {arm} arm at t={times[k]:.3f} s; "
                        "it must return 7 finite joint angles (rad)"
                    )
                q_all[k] = q
                q_prev = q
            done += 1
            if progress is not None and done % 200 == 0:
                progress(done, total)
        joints[arm] = q_all
    if progress is not None:
        progress(total, total)
    return times, joints, {arm: samples[arm][2] for arm in ARMS}


def write_joint_csv(
    path: str | os.PathLike[str],
    times: FloatArray,
    joints: Mapping[str, FloatArray],
    grippers: Mapping[str, FloatArray],
) -> Path:
    """Write a ``joint_recorder.py`` CSV (time from 0 s; gripper 0..1 scaled to 0..100)."""
    cols = ["time"]
    blocks = [np.asarray(times, dtype=np.float64)[:, None] - float(times[0])]
    for arm in ARMS:
        cols += [*baxter.joint_names(arm), f"{arm}_gripper"]
        blocks += [np.asarray(joints[arm]), 100.0 * np.asarray(grippers[arm])[:, None]]
    body = np.hstack(blocks)
    lines = [",".join(cols)] + [",".join(repr(float(v)) for v in row) for row in body]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return Path(path)


def _changes(values: FloatArray) -> NDArray[np.int64]:
    """Indices where a command starts or changes (by more than 1e-4 of full range)."""
    v = np.asarray(values, dtype=np.float64)
    keep = np.concatenate([[True], np.abs(np.diff(v)) > 1e-4])
    return np.flatnonzero(keep)


class _BagWriter:
    """A small wrapper over rosbags' ROS 1 / ROS 2 writers that serializes messages."""

    def __init__(self, path: Path, ros2: bool, storage: str) -> None:
        self.ros = 2 if ros2 else 1
        self.store = baxter.typestore(self.ros)
        if ros2:
            from rosbags.rosbag2 import StoragePlugin, Writer

            if storage not in ("sqlite3", "mcap"):
                raise ValidationError(f"storage must be 'sqlite3' or 'mcap', got {seen(storage)}")
            self.writer: Any = Writer(path, version=9,
                                      storage_plugin=StoragePlugin[storage.upper()])
        else:
            from rosbags.rosbag1 import Writer as Writer1

            self.writer = Writer1(path)
        self.serialize = self.store.serialize_cdr if ros2 else self.store.serialize_ros1
        self.conns: dict[str, Any] = {}
        self.events: list[tuple[int, int, str, str, Any]] = []

    @property
    def T(self) -> Mapping[str, Any]:
        return self.store.types

    def time(self, ns: int) -> Any:
        return self.T["builtin_interfaces/msg/Time"](sec=ns // _NS, nanosec=ns % _NS)

    def header(self, ns: int, frame: str) -> Any:
        cls = self.T["std_msgs/msg/Header"]
        if self.ros == 1:
            return cls(seq=0, stamp=self.time(ns), frame_id=frame)
        return cls(stamp=self.time(ns), frame_id=frame)

    def pose(self, position: FloatArray, quaternion: FloatArray) -> Any:
        T = self.T
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](*map(float, position)),
            orientation=T["geometry_msgs/msg/Quaternion"](*map(float, quaternion)),
        )

    def add(self, ns: int, topic: str, msgtype: str, msg: Any) -> None:
        self.events.append((ns, len(self.events), topic, msgtype, msg))

    def write(self, custom: Mapping[str, str] | None = None) -> None:
        self.events.sort(key=lambda e: (e[0], e[1]))
        if self.ros == 2:
            for key, value in (custom or {}).items():
                self.writer.set_custom_data(key, value)
        with self.writer:
            for ns, _, topic, msgtype, msg in self.events:
                conn = self.conns.get(topic)
                if conn is None:
                    conn = self.writer.add_connection(topic, msgtype, typestore=self.store)
                    self.conns[topic] = conn
                self.writer.write(conn, ns, self.serialize(msg, msgtype))


@contextlib.contextmanager
def _bag_path(path: Path, ros2: bool) -> Iterator[Path]:
    """A temporary bag path that replaces ``path`` on success (a ROS 2 bag is a folder whose
    storage file is named after it, so it is written under its final name in a temporary
    folder beside ``path``)."""
    if not ros2:
        with atomic_path(path) as tmp:
            yield tmp
        return
    with atomic_folder(path, what="bag folder", kind="ROS 2 bag",
                       replaceable=earlier_ros2_bag) as inner:
        yield inner


def earlier_ros2_bag(folder: Path) -> str | None:
    """``None`` if ``folder`` holds a ROS 2 bag and nothing else (``metadata.yaml`` and its
    storage files, named after the folder), which an export may replace; else why not."""
    if not (folder / "metadata.yaml").is_file():
        return "no metadata.yaml: it is not a ROS 2 bag"
    entries = folder_entries(folder)
    if entries is None:
        return "it holds a symbolic link or too many files"
    storage = re.compile(re.escape(folder.name) + r"(_\d+)?\.(db3|mcap)(-shm|-wal|-journal)?")
    stray = [e for e in entries if e != "metadata.yaml" and not storage.fullmatch(e)]
    return f"it holds {stray[0]!r} besides the bag" if stray else None


def _start_ns(start_time: float | None) -> int:
    if start_time is None:
        return _time.time_ns()
    t = as_float("start_time", start_time, low=0.0, high=MAX_START_TIME, unit="s",
                 fix="pass seconds since the epoch (ROS time)")
    return round(t * _NS)


def _check_gripper_id(gripper_id: object) -> int:
    if isinstance(gripper_id, bool) or not isinstance(gripper_id, int | np.integer) or not (
        0 <= int(gripper_id) < 2**32
    ):
        raise ValidationError(
            f"gripper_id must be an integer in [0, 2**32), got {seen(gripper_id)}"
        )
    return int(gripper_id)


def _gripper_command_msg(w: _BagWriter, gripper_id: int, opening: float, seq: int) -> Any:
    return w.T[baxter.EndEffectorCommand](
        id=gripper_id,
        command="go",
        args=json.dumps({"position": round(100.0 * float(np.clip(opening, 0.0, 1.0)), 4)}),
        sender="tooluse",
        sequence=seq,
    )


def export_plan(
    plan: Plan,
    path: str | os.PathLike[str],
    *,
    joint_solver: JointSolver | None = None,
    ros2: bool = False,
    storage: str = "sqlite3",
    poses_only: bool = False,
    rate: float | None = None,
    start_time: float | None = None,
    gripper_id: int = baxter.ELECTRIC_GRIPPER_ID,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write ``plan`` to ``path``: a ``.csv`` (joint_recorder layout), or a bag (see module).

    Args:
        joint_solver: ``(arm, pose, q_seed) -> q (7,)``; default :func:`sim_joint_solver`.
        ros2: write a ROS 2 bag folder (``storage`` "sqlite3" or "mcap") instead of ROS 1.
        poses_only: write PoseStamped targets instead of joint commands (bags only).
        rate: resample the plan at this rate (Hz); default: the plan's own samples.
        start_time: bag time (s since the epoch) of the plan's first sample; default now.
        gripper_id: ``EndEffectorCommand.id`` (the gripper's hardware id).
    """
    p = Path(path)
    if not isinstance(plan, Plan):
        raise ValidationError(f"plan must be a tooluse Plan, got {type(plan).__name__}")
    if p.suffix.lower() == ".csv":
        check_output_path(p, what="export path")
        if poses_only:
            raise ValidationError(
                f"{str(p)!r}: a joint_recorder CSV holds joint angles; drop --poses-only or "
                "write a bag (.bag) for pose targets"
            )
        times, joints, grippers = joint_trajectory(plan, joint_solver, rate=rate,
                                                   progress=progress)
        return write_joint_csv(p, times, joints, grippers)

    if ros2 and storage not in ("sqlite3", "mcap"):
        raise ValidationError(f"storage must be 'sqlite3' or 'mcap', got {seen(storage)}")
    t0 = _start_ns(start_time)
    gripper_id = _check_gripper_id(gripper_id)
    if rate is not None:
        check_rate(rate, plan.duration)
    check_output_path(p, what="export path", folder=ros2)
    with _bag_path(p, ros2) as tmp:
        w = _BagWriter(tmp, ros2, storage)
        if poses_only:
            times, samples = plan_samples(plan, rate)
            grippers = {arm: samples[arm][2] for arm in ARMS}
            for arm in ARMS:
                pos, quat, _ = samples[arm]
                for k, t in enumerate(times):
                    ns = t0 + round((t - times[0]) * _NS)
                    msg = w.T[baxter.PoseStamped](header=w.header(ns, "base"),
                                                  pose=w.pose(pos[k], quat[k]))
                    w.add(ns, f"/tooluse/{arm}/ee_target", baxter.PoseStamped, msg)
        else:
            times, joints, grippers = joint_trajectory(plan, joint_solver, rate=rate,
                                                       progress=progress)
            for arm in ARMS:
                names = list(baxter.joint_names(arm))
                for k, t in enumerate(times):
                    ns = t0 + round((t - times[0]) * _NS)
                    msg = w.T[baxter.JointCommand](mode=baxter.POSITION_MODE,
                                                   command=joints[arm][k].copy(), names=names)
                    w.add(ns, f"/robot/limb/{arm}/joint_command", baxter.JointCommand, msg)
        for arm in ARMS:
            for seq, k in enumerate(_changes(grippers[arm])):
                ns = t0 + round((times[k] - times[0]) * _NS)
                w.add(ns, f"/robot/end_effector/{arm}_gripper/command",
                      baxter.EndEffectorCommand,
                      _gripper_command_msg(w, gripper_id, float(grippers[arm][k]), seq))
        w.write({"tooluse": json.dumps({"kind": "plan-export", "tool": plan.tool,
                                        "tool_arm": plan.tool_arm, "method": plan.method,
                                        "poses_only": poses_only})})
    return p


def export_demonstration(
    demo: Demonstration,
    path: str | os.PathLike[str],
    *,
    ros2: bool = False,
    storage: str = "sqlite3",
    start_time: float = 1_700_000_000.0,
    marker_id: int = 0,
    gripper_id: int = baxter.ELECTRIC_GRIPPER_ID,
) -> Path:
    """Write ``demo`` as a Baxter recording that :func:`~tooluse.io.rosbag.read_bag` reads.

    Both arms' endpoint states, gripper states (``100 * gripper``) and the markers (in the
    base frame, id ``marker_id``) are stamped at the demonstration's sample times; each
    activation toggle becomes a press of the arm's ``lower_button`` at that sample (the
    release is published half-way to the next sample); gripper commands are published
    where they change; joint states when the demonstration has them.

    Each press is held for :data:`EXPORT_PRESS_LENGTH` (at most half the time to the next
    toggle), so that the import's debounce (``min_press``, 0.05 s by default) keeps it.
    """
    p = Path(path)
    if not isinstance(demo, Demonstration):
        raise ValidationError(f"demo must be a tooluse Demonstration, got {type(demo).__name__}")
    if ros2 and storage not in ("sqlite3", "mcap"):
        raise ValidationError(f"storage must be 'sqlite3' or 'mcap', got {seen(storage)}")
    t0 = _start_ns(start_time)
    gripper_id = _check_gripper_id(gripper_id)
    if isinstance(marker_id, bool) or not isinstance(marker_id, int) or not (
        0 <= marker_id < 2**32
    ):
        raise ValidationError(
            f"marker_id must be an integer in [0, 2**32), got {seen(marker_id)}"
        )
    check_output_path(p, what="export path", folder=ros2)
    ns = t0 + np.round((demo.times - demo.times[0]) * _NS).astype(np.int64)
    press_ns = round(EXPORT_PRESS_LENGTH * _NS)
    with _bag_path(p, ros2) as tmp:
        w = _BagWriter(tmp, ros2, storage)
        T = w.T
        vec = T["geometry_msgs/msg/Vector3"]
        zero_twist = T["geometry_msgs/msg/Twist"](linear=vec(0.0, 0.0, 0.0),
                                                  angular=vec(0.0, 0.0, 0.0))
        zero_wrench = T["geometry_msgs/msg/Wrench"](force=vec(0.0, 0.0, 0.0),
                                                    torque=vec(0.0, 0.0, 0.0))
        input_only = "isInputOnly" if w.ros == 1 else "is_input_only"
        for arm in ARMS:
            rec = demo.arms[arm]
            for k in range(demo.n_samples):
                t = int(ns[k])
                w.add(t, f"/robot/limb/{arm}/endpoint_state", baxter.EndpointState,
                      T[baxter.EndpointState](header=w.header(t, "base"),
                                              pose=w.pose(rec.positions[k], rec.quaternions[k]),
                                              twist=zero_twist, wrench=zero_wrench))
                w.add(t, f"/robot/end_effector/{arm}_gripper/state", baxter.EndEffectorState,
                      T[baxter.EndEffectorState](
                          timestamp=w.time(t), id=gripper_id, enabled=1, calibrated=1, ready=1,
                          moving=0, gripping=0, missed=0, error=0, reverse=0,
                          position=float(100.0 * rec.gripper[k]), force=0.0, state="{}",
                          command="", command_sender="", command_sequence=0))
            act = np.asarray(rec.activation, dtype=bool)
            toggles = np.concatenate([[act[0]], act[1:] != act[:-1]])
            press_at = ns[toggles]
            after = np.append(press_at[1:], ns[-1] + 2 * press_ns)
            release = press_at + np.maximum(np.minimum(press_ns, (after - press_at) // 2), 1)
            held = np.searchsorted(press_at, ns, side="right") - 1
            pressed = (held >= 0) & (ns < release[np.maximum(held, 0)])
            topic = f"/robot/digital_io/{arm}_lower_button/state"
            for k in range(demo.n_samples):
                w.add(int(ns[k]), topic, baxter.DigitalIOState,
                      T[baxter.DigitalIOState](state=int(pressed[k]), **{input_only: True}))
            for r in release.tolist():
                w.add(int(r), topic, baxter.DigitalIOState,
                      T[baxter.DigitalIOState](state=0, **{input_only: True}))
            for seq, k in enumerate(_changes(rec.gripper_command)):
                w.add(int(ns[k]), f"/robot/end_effector/{arm}_gripper/command",
                      baxter.EndEffectorCommand,
                      _gripper_command_msg(w, gripper_id, float(rec.gripper_command[k]), seq))
        for k in range(demo.n_samples):
            t = int(ns[k])
            ps = T[baxter.PoseStamped](header=w.header(t, "base"),
                                       pose=w.pose(demo.action_point_positions[k],
                                                   demo.action_point_quaternions[k]))
            marker = T[baxter.AlvarMarker](header=w.header(t, "base"), id=marker_id,
                                           confidence=0, pose=ps)
            w.add(t, "/ar_pose_marker", baxter.AlvarMarkers,
                  T[baxter.AlvarMarkers](header=w.header(t, "base"), markers=[marker]))
        if demo.joint_positions is not None:
            names = list(demo.joint_names)
            n = len(names)
            for k in range(demo.n_samples):
                t = int(ns[k])
                w.add(t, "/robot/joint_states", baxter.JointState,
                      T[baxter.JointState](header=w.header(t, ""), name=names,
                                           position=demo.joint_positions[k].copy(),
                                           velocity=np.zeros(n), effort=np.zeros(n)))
        w.write({"tooluse": json.dumps({"kind": "demonstration-export", "tool": demo.tool,
                                        "tool_arm": demo.tool_arm})})
    return p


__all__ = [
    "JointSolver",
    "export_demonstration",
    "export_plan",
    "joint_trajectory",
    "plan_samples",
    "sim_joint_solver",
    "write_joint_csv",
]
