"""Bags written by ROS's own ``rosbag`` (genpy serializers) are read exactly."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
from ros1tools import SYSTEM_PYTHON, needs_ros1

from tooluse.io import baxter
from tooluse.io.rosbag import read_bag

# Runs under /usr/bin/python3 with Debian's python3-rosbag: builds message classes from the
# definitions with genpy (which computes the MD5 sums itself) and writes with rosbag.Bag.
_WRITER = r"""
import json, sys
import genpy, genpy.dynamic, rosbag
defs = json.loads(sys.argv[2])
cls = {}
for name, text in defs.items():
    cls.update(genpy.dynamic.generate_dynamic(name, text))
EP, ES, DIO = cls["baxter_core_msgs/EndpointState"], cls["baxter_core_msgs/EndEffectorState"], \
    cls["baxter_core_msgs/DigitalIOState"]
MK, MKS = cls["ar_track_alvar_msgs/AlvarMarker"], cls["ar_track_alvar_msgs/AlvarMarkers"]
JS = cls["sensor_msgs/JointState"]
t0 = 1600000000
with rosbag.Bag(sys.argv[1], "w", compression="lz4", chunk_threshold=4096) as bag:
    for k in range(200):
        t = genpy.Time(t0, 10000000 * k)
        for arm, s in (("left", 1.0), ("right", -1.0)):
            m = EP()
            m.header.stamp, m.header.frame_id = t, "base"
            m.pose.position.x, m.pose.position.y, m.pose.position.z = 0.5 + 0.001 * k, s * 0.3, 0.1
            m.pose.orientation.x, m.pose.orientation.w = 0.6, 0.8
            m.wrench.force.z = 9.81
            bag.write("/robot/limb/%s/endpoint_state" % arm, m, t)
            g = ES(timestamp=t, id=65538, position=100.0 - 0.5 * k if arm == "left" else 0.0,
                   state="{}", command="go", command_sender="x")
            bag.write("/robot/end_effector/%s_gripper/state" % arm, g, t)
            pressed = (arm == "right" and k in (10, 11, 150)) or (arm == "left" and k == 160)
            bag.write("/robot/digital_io/%s_lower_button/state" % arm, DIO(state=int(pressed)), t)
        j = JS(name=["left_s0", "right_s0"], position=[0.01 * k, -0.01 * k])
        j.header.stamp = t
        bag.write("/robot/joint_states", j, t)
        mk = MK(id=4)
        mk.header.stamp, mk.header.frame_id = t, "base"
        mk.pose.header.frame_id = "base"
        mk.pose.pose.position.x, mk.pose.pose.orientation.w = 0.7, 1.0
        ms = MKS(markers=[mk])
        ms.header.stamp = t
        bag.write("/ar_pose_marker", ms, t)
"""


@needs_ros1
def test_read_a_bag_written_by_ros(tmp_path: Path) -> None:
    store = baxter.typestore(1)
    names = [baxter.EndpointState, baxter.EndEffectorState, baxter.DigitalIOState,
             baxter.AlvarMarker, baxter.AlvarMarkers, baxter.JointState]
    defs = {n.replace("/msg/", "/"): store.generate_msgdef(n)[0] for n in names}
    path = tmp_path / "ros.bag"
    res = subprocess.run([SYSTEM_PYTHON, "-c", _WRITER, str(path), json.dumps(defs)],
                         capture_output=True, text=True, check=False, timeout=120)
    assert res.returncode == 0, res.stderr
    # the writer's presses last one 10 ms sample: read them without the debounce
    demo = read_bag(path, tool="tacker", tool_arm="right", min_press=0.0)
    k = np.arange(200)
    np.testing.assert_array_equal(demo.times, k * 10_000_000 / 1e9)
    np.testing.assert_array_equal(demo.arms["left"].positions[:, 0], 0.5 + 0.001 * k)
    np.testing.assert_array_equal(demo.arms["right"].positions[:, 1], -0.3)
    np.testing.assert_array_equal(demo.arms["left"].quaternions[0], [0.6, 0.0, 0.0, 0.8])
    np.testing.assert_allclose(demo.arms["left"].gripper, (100.0 - 0.5 * k) / 100, atol=1e-7)
    np.testing.assert_array_equal(demo.arms["right"].activation, (k >= 10) & (k < 150))
    np.testing.assert_array_equal(demo.arms["left"].activation, k >= 160)
    np.testing.assert_array_equal(demo.joint_positions, np.column_stack([0.01 * k, -0.01 * k]))
    np.testing.assert_array_equal(demo.action_point().position, [0.7, 0.0, 0.0])
