"""Bags in, plans out: Baxter recordings (ROS 1/ROS 2) as Demonstrations, Plans for Baxter.

- :func:`tooluse.io.rosbag.read_bag` reads a ``.bag`` or ROS 2 bag into a Demonstration;
- :func:`tooluse.io.export.export_plan` writes a Plan as a bag of Baxter joint/gripper
  commands, or as a ``joint_recorder.py`` CSV.

Nothing here needs a ROS installation (``rosbags`` does the reading and writing).
"""

from __future__ import annotations

from tooluse.io.export import (
    JointSolver,
    export_demonstration,
    export_plan,
    joint_trajectory,
    sim_joint_solver,
)
from tooluse.io.rosbag import TopicMap, bag_topics, read_bag

__all__ = [
    "JointSolver",
    "TopicMap",
    "bag_topics",
    "export_demonstration",
    "export_plan",
    "joint_trajectory",
    "read_bag",
    "sim_joint_solver",
]
