"""A synthetic Baxter recording written with the rosbags writer (ROS 1, ROS 2 sqlite3/mcap).

The scenario (glue-pen-like, right arm holds the tool, left arm presses its button):

- right cuff button pressed at 0.5 s (S_right on), right arm moves, pressed at 3.6 s (off);
- left button at 4.0 s (S_left on), left arm approaches, its gripper is commanded closed at
  6.0 s (closes over 0.5 s), commanded open at 7.0 s, the arm leaves, button at 9.6 s (off).

Endpoint states: 100 Hz, the left arm's 3 ms after the right arm's; gripper states and
buttons at 50 Hz; markers (id 7 = action point, id 3 a distractor) at 30 Hz in the camera
frame, with ``base -> head -> camera`` in /tf_static; joint states at 100 Hz.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from tooluse.frames import Pose
from tooluse.io import baxter

T0 = 1_700_000_000 * 10**9  # header/receive clock at the first right endpoint state (ns)
DURATION = 10.0
LEFT_OFFSET_NS = 3_000_000
PRESSES = {"right": (0.5, 3.6), "left": (4.0, 9.6)}
PRESS_LENGTH = 0.1
COMMANDS = {"left": ((6.0, 0.0), (7.0, 100.0))}  # (time, position 0..100)
CAMERA_FRAME = "camera_rgb_optical_frame"
BASE_FROM_HEAD = Pose.from_xyz_rpy([0.06, 0.0, 0.69], [0.0, 0.0, 0.05])
HEAD_FROM_CAMERA = Pose.from_xyz_rpy([0.12, 0.02, 0.15], [-2.2, 0.0, -1.57])
CAMERA_FROM_MARKER = Pose.from_xyz_rpy([0.05, -0.1, 1.1], [0.3, -0.2, 0.4])
MARKER_ID = 7
JOINTS = (*baxter.joint_names("left"), *baxter.joint_names("right"), "head_pan", "torso_t0")


@dataclass
class Source:
    """What was written, for the tests to compare against."""

    right_t: np.ndarray  # ns
    left_t: np.ndarray
    poses: dict[str, np.ndarray]  # (N, 7)
    grip_t: np.ndarray
    grip: dict[str, np.ndarray]  # 0..100
    button_t: np.ndarray
    buttons: dict[str, np.ndarray]  # bool pressed
    joint_t: np.ndarray
    joints: np.ndarray
    marker_t: np.ndarray
    action_point: Pose
    messages: int


def _arm_poses(arm: str, t: np.ndarray) -> np.ndarray:
    s = 1.0 if arm == "left" else -1.0
    pos = np.column_stack([
        0.6 + 0.1 * np.sin(0.5 * t), s * (0.3 + 0.05 * np.cos(0.7 * t)), 0.2 + 0.02 * t
    ])
    rot = Rotation.from_euler("xyz", np.column_stack([np.pi + 0.1 * np.sin(t), 0.2 * np.cos(t),
                                                      s * 0.3 * t / DURATION]))
    return np.hstack([pos, rot.as_quat()])


def _gripper(arm: str, t: np.ndarray) -> np.ndarray:
    if arm == "right":
        return np.zeros_like(t)  # closed on the tool throughout
    g = np.full_like(t, 100.0)
    closing = (t >= 6.0) & (t < 6.5)
    g[closing] = 100.0 * (1 - (t[closing] - 6.0) / 0.5)
    g[(t >= 6.5) & (t < 7.0)] = 0.0
    opening = (t >= 7.0) & (t < 7.5)
    g[opening] = 100.0 * (t[opening] - 7.0) / 0.5
    return np.round(g, 3).astype(np.float32).astype(np.float64)  # float32 on the wire


def _pressed(arm: str, t: np.ndarray, blips: tuple[tuple[str, float, float], ...] = ()
             ) -> np.ndarray:
    out = np.zeros(len(t), dtype=bool)
    for p in PRESSES[arm]:
        out |= (t >= p) & (t < p + PRESS_LENGTH)
    for b_arm, start, length in blips:
        if b_arm == arm:
            out |= (t >= start) & (t < start + length)
    return out


def _time(store: Any, ns: int) -> Any:
    return store.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def write_synthetic_bag(path: Path, kind: str, *, stamps: bool = True,
                        skip: tuple[str, ...] = (), compression: str | None = None,
                        shuffle_joint_names: bool = False,
                        blips: tuple[tuple[str, float, float], ...] = ()) -> Source:
    """Write the scenario to ``path`` as ``kind`` "ros1", "sqlite3" or "mcap"; return it.

    ``compression`` ("bz2"/"lz4", ROS 1) compresses the chunks; ``shuffle_joint_names``
    publishes every 7th joint state with its joints in reverse order; ``blips`` adds
    ``(arm, start s, length s)`` chatters of a cuff button (a pressed message at the start
    and a released one at its end, besides the 50 Hz states).
    """
    ros = 1 if kind == "ros1" else 2
    store = baxter.typestore(ros)
    T = store.types
    header_cls = T["std_msgs/msg/Header"]

    def header(ns: int, frame: str = "base") -> Any:
        stamp = _time(store, ns if stamps else 0)
        return header_cls(seq=0, stamp=stamp, frame_id=frame) if ros == 1 else header_cls(
            stamp=stamp, frame_id=frame)

    def vec(cls: str, *v: float) -> Any:
        return T[cls](*v)

    right_t = T0 + np.arange(int(DURATION * 100)) * 10_000_000
    left_t = right_t + LEFT_OFFSET_NS
    grip_t = T0 + np.arange(int(DURATION * 50)) * 20_000_000 + 1_000_000
    button_t = T0 + np.arange(int(DURATION * 50)) * 20_000_000 + 7_000_000
    joint_t = T0 + np.arange(int(DURATION * 100)) * 10_000_000 + 5_000_000
    marker_t = T0 + np.arange(int(DURATION * 30)) * 33_000_000 + 2_000_000
    secs = {k: (v - T0) / 1e9 for k, v in
            dict(right=right_t, left=left_t, grip=grip_t, button=button_t, joint=joint_t).items()}
    poses = {"right": _arm_poses("right", secs["right"]), "left": _arm_poses("left", secs["left"])}
    grip = {a: _gripper(a, secs["grip"]) for a in ("left", "right")}
    buttons = {a: _pressed(a, secs["button"], blips) for a in ("left", "right")}
    joints = np.sin(np.outer(secs["joint"], np.arange(1, len(JOINTS) + 1) * 0.1))

    events: list[tuple[int, str, str, Any]] = []
    for arm, ts in (("right", right_t), ("left", left_t)):
        for ns, p in zip(ts, poses[arm], strict=True):
            msg = T[baxter.EndpointState](
                header=header(int(ns)),
                pose=T["geometry_msgs/msg/Pose"](
                    position=vec("geometry_msgs/msg/Point", *p[:3]),
                    orientation=vec("geometry_msgs/msg/Quaternion", *p[3:])),
                twist=T["geometry_msgs/msg/Twist"](
                    linear=vec("geometry_msgs/msg/Vector3", 0.1, 0.2, 0.3),
                    angular=vec("geometry_msgs/msg/Vector3", 0.4, 0.5, 0.6)),
                wrench=T["geometry_msgs/msg/Wrench"](
                    force=vec("geometry_msgs/msg/Vector3", 1.0, 2.0, 3.0),
                    torque=vec("geometry_msgs/msg/Vector3", 4.0, 5.0, 6.0)),
            )
            events.append((int(ns), f"/robot/limb/{arm}/endpoint_state", baxter.EndpointState,
                           msg))
    for arm in ("left", "right"):
        for ns, g in zip(grip_t, grip[arm], strict=True):
            msg = T[baxter.EndEffectorState](
                timestamp=_time(store, int(ns) if stamps else 0), id=65538, enabled=1,
                calibrated=1, ready=1, moving=0, gripping=int(g < 50), missed=0, error=0,
                reverse=0, position=float(g), force=30.0, state='{"x": 1}', command="go",
                command_sender="teacher", command_sequence=3)
            events.append((int(ns), f"/robot/end_effector/{arm}_gripper/state",
                           baxter.EndEffectorState, msg))
        kw = {"isInputOnly" if ros == 1 else "is_input_only": True}
        for ns, pressed in zip(button_t, buttons[arm], strict=True):
            msg = T[baxter.DigitalIOState](state=int(pressed), **kw)
            events.append((int(ns), f"/robot/digital_io/{arm}_lower_button/state",
                           baxter.DigitalIOState, msg))
        for b_arm, start, length in blips:
            if b_arm == arm:
                for at, state in ((start, 1), (start + length, 0)):
                    events.append((T0 + round(at * 1e9),
                                   f"/robot/digital_io/{arm}_lower_button/state",
                                   baxter.DigitalIOState, T[baxter.DigitalIOState](
                                       state=state, **kw)))
    for arm, cmds in COMMANDS.items():
        for k, (sec, pos) in enumerate(cmds):
            msg = T[baxter.EndEffectorCommand](
                id=65538, command="go", args=json.dumps({"position": pos}), sender="teacher",
                sequence=k)
            events.append((T0 + int(sec * 1e9), f"/robot/end_effector/{arm}_gripper/command",
                           baxter.EndEffectorCommand, msg))
    pose_msg = T["geometry_msgs/msg/Pose"]
    for k, (ns, q) in enumerate(zip(joint_t, joints, strict=True)):
        order = slice(None, None, -1) if shuffle_joint_names and k % 7 == 3 else slice(None)
        msg = T[baxter.JointState](header=header(int(ns), ""), name=list(JOINTS)[order],
                                   position=q[order].copy(), velocity=np.zeros(len(JOINTS)),
                                   effort=np.ones(len(JOINTS)))
        events.append((int(ns), "/robot/joint_states", baxter.JointState, msg))

    def marker(mid: int, pose: Pose, ns: int) -> Any:
        ps = T["geometry_msgs/msg/PoseStamped"](
            header=header(ns, CAMERA_FRAME),
            pose=pose_msg(position=vec("geometry_msgs/msg/Point", *pose.position),
                          orientation=vec("geometry_msgs/msg/Quaternion", *pose.quaternion)))
        return T[baxter.AlvarMarker](header=header(ns, CAMERA_FRAME), id=mid, confidence=0,
                                     pose=ps)

    distractor = Pose.from_xyz_rpy([0.3, 0.1, 0.9])
    for k, ns in enumerate(marker_t):
        found = [marker(MARKER_ID, CAMERA_FROM_MARKER, int(ns))] if k % 5 else []
        found.append(marker(3, distractor, int(ns)))
        msg = T[baxter.AlvarMarkers](header=header(int(ns), CAMERA_FRAME), markers=found)
        events.append((int(ns), "/ar_pose_marker", baxter.AlvarMarkers, msg))

    def transform(parent: str, child: str, pose: Pose) -> Any:
        return T["geometry_msgs/msg/TransformStamped"](
            header=header(T0, parent), child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=vec("geometry_msgs/msg/Vector3", *pose.position),
                rotation=vec("geometry_msgs/msg/Quaternion", *pose.quaternion)))

    tf = T[baxter.TFMessage](transforms=[transform("base", "head", BASE_FROM_HEAD),
                                         transform("head", CAMERA_FRAME, HEAD_FROM_CAMERA)])
    events.append((T0 - 1000, "/tf_static", baxter.TFMessage, tf))
    events = [e for e in events if e[1] not in skip]
    events.sort(key=lambda e: e[0])

    serialize = store.serialize_ros1 if ros == 1 else store.serialize_cdr
    if ros == 1:
        from rosbags.rosbag1 import Writer as W1

        writer: Any = W1(path)
        if compression:
            writer.set_compression(W1.CompressionFormat[compression.upper()])
    else:
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as W2

        writer = W2(path, version=9, storage_plugin=StoragePlugin[kind.upper()])
    conns: dict[str, Any] = {}
    with writer:
        for ns, topic, typ, msg in events:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, typ, typestore=store)
            writer.write(conns[topic], ns, serialize(msg, typ))
    return Source(
        right_t=right_t, left_t=left_t, poses=poses, grip_t=grip_t, grip=grip,
        button_t=button_t, buttons=buttons, joint_t=joint_t, joints=joints, marker_t=marker_t,
        action_point=BASE_FROM_HEAD @ HEAD_FROM_CAMERA @ CAMERA_FROM_MARKER,
        messages=len(events),
    )
