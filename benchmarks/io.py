"""Bag import speed: messages per second read into a Demonstration (ROS 1, sqlite3, mcap).

Writes a Baxter-like recording of ``--seconds`` of demonstration at 100 Hz (both arms'
endpoint and gripper states, both cuff buttons, markers, 19 joint states: 8 messages per
sample) with :func:`tooluse.io.export.export_demonstration`, then times
:func:`tooluse.io.rosbag.read_bag` on it (best of ``--repeat``). Target: >= 50,000 msg/s.

    .venv/bin/python benchmarks/io.py [--seconds 300] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from tooluse.demo import ArmRecording, Demonstration
from tooluse.io.export import export_demonstration
from tooluse.io.rosbag import bag_topics, read_bag

JOINTS = (*(f"left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")),
          *(f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")),
          "head_pan", "l_gripper_l_finger_joint", "l_gripper_r_finger_joint",
          "r_gripper_l_finger_joint", "r_gripper_r_finger_joint")


def recording(seconds: float, rate: float = 100.0, seed: int = 0) -> Demonstration:
    """A long two-arm recording with alternating activations and gripper cycles."""
    rng = np.random.default_rng(seed)
    n = int(seconds * rate)
    t = np.arange(n) / rate
    arms = {}
    for k, (arm, s) in enumerate((("left", 1.0), ("right", -1.0))):
        pos = np.column_stack([0.6 + 0.1 * np.sin(0.3 * t + k), s * (0.3 + 0.05 * np.cos(t)),
                               0.2 + 0.05 * np.sin(0.7 * t)])
        ang = 0.2 * np.sin(0.2 * t + k)
        quat = np.column_stack([np.cos(ang), np.sin(ang), 0 * t, 0 * t])
        period = (t // 5.0).astype(int)
        active = (period % 2) == k
        grip = np.where(((t % 5.0) > 2.0) & ((t % 5.0) < 3.0) & active, 0.0, 1.0)
        arms[arm] = ArmRecording(pos, quat, grip, grip, active)
    joints = rng.uniform(-1, 1, (n, len(JOINTS)))
    return Demonstration(times=t, arms=arms, action_point_positions=np.array([0.7, 0.0, -0.1]),
                         action_point_quaternions=np.array([0.0, 0.0, 0.0, 1.0]),
                         tool="glue-pen", tool_arm="right", joint_names=JOINTS,
                         joint_positions=joints)


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else path.stat().st_size


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=300.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    demo = recording(args.seconds)
    print(f"recording: {args.seconds:g} s at 100 Hz, {demo.n_samples} samples")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("ros1", "sqlite3", "mcap"):
            path = Path(tmp) / ("rec.bag" if kind == "ros1" else f"rec_{kind}")
            export_demonstration(demo, path, ros2=kind != "ros1",
                                 storage="mcap" if kind == "mcap" else "sqlite3")
            n_msgs = sum(n for _, n in bag_topics(path).values())
            best = float("inf")
            for _ in range(args.repeat):
                start = time.perf_counter()
                back = read_bag(path, tool="glue-pen", tool_arm="right")
                best = min(best, time.perf_counter() - start)
            assert back.n_samples == demo.n_samples
            rate = n_msgs / best
            verdict = "ok" if rate >= 50_000 else "BELOW the 50,000 msg/s target"
            print(f"{kind:8s} {n_msgs:9d} messages, {_size(path) / 1e6:7.1f} MB: "
                  f"{best:6.2f} s = {rate:10,.0f} msg/s ({verdict})")


if __name__ == "__main__":
    main()
