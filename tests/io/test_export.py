"""Export: plans as Baxter command bags (ROS 1/ROS 2), pose targets, joint_recorder CSV."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ros1tools import needs_ros1, read_with_rosbag

from tooluse.errors import UnreachableError, ValidationError
from tooluse.frames import Pose
from tooluse.io import baxter
from tooluse.io.export import export_plan, joint_trajectory, sim_joint_solver
from tooluse.plan import ArmPlan, Plan, PlanStep

START = 1_700_000_000.0


def _plan(m: int = 41, dt: float = 0.05) -> Plan:
    """The right arm moves while the left holds; the left gripper closes at 1 s."""
    t = np.arange(m) * dt
    arms = {}
    for arm, s in (("left", 1.0), ("right", -1.0)):
        moving = arm == "right"
        pos = np.column_stack([0.7 + (0.1 * t / t[-1] if moving else 0 * t),
                               s * 0.25 + 0 * t, 0.15 + 0 * t])
        quat = np.tile([0.0, 1.0, 0.0, 0.0], (m, 1))
        grip = np.where(t < 1.0, 1.0, 0.0) if arm == "left" else np.ones(m)
        arms[arm] = ArmPlan(pos, quat, np.zeros((m, 3)), np.zeros((m, 3)), grip)
    steps = (PlanStep("right", "motion", "mp0", 0.0, float(t[-1]), 1.0),)
    return Plan(times=t, arms=arms, steps=steps, action_point=Pose.identity(), tool="glue-pen",
                tool_arm="right")


class FakeSolver:
    """q encodes the pose (and the seed it was given), so the export is checkable exactly."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, bool]] = []

    def __call__(self, arm: str, pose: Pose, seed: np.ndarray | None) -> np.ndarray:
        self.calls.append((arm, seed is not None))
        return np.array([*pose.position, *pose.quaternion[:3], 1.0 if arm == "left" else 2.0])


def _read_rosbags(path: Path) -> dict[str, list[tuple[int, Any]]]:
    from rosbags.highlevel import AnyReader

    out: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path], default_typestore=baxter.typestore(2)) as reader:
        for conn, ts, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ts, reader.deserialize(raw, conn.msgtype)))
    return out


def _expected_q(plan: Plan, arm: str) -> np.ndarray:
    a = plan.arms[arm]
    return np.column_stack([a.positions, a.quaternions[:, :3],
                            np.full(len(plan.times), 1.0 if arm == "left" else 2.0)])


@pytest.mark.parametrize("kind", ["ros1", "sqlite3", "mcap"])
def test_joint_command_bag(tmp_path: Path, kind: str) -> None:
    plan = _plan()
    path = tmp_path / ("plan.bag" if kind == "ros1" else "plan")
    solver = FakeSolver()
    export_plan(plan, path, joint_solver=solver, ros2=kind != "ros1",
                storage="mcap" if kind == "mcap" else "sqlite3", start_time=START)
    msgs = _read_rosbags(path)
    for arm in ("left", "right"):
        cmds = msgs[f"/robot/limb/{arm}/joint_command"]
        assert len(cmds) == len(plan.times)
        stamps = np.array([ts for ts, _ in cmds])
        np.testing.assert_array_equal(stamps, round(START * 1e9) + np.round(plan.times * 1e9))
        assert all(m.mode == baxter.POSITION_MODE for _, m in cmds)
        assert all(list(m.names) == list(baxter.joint_names(arm)) for _, m in cmds)
        np.testing.assert_array_equal(np.array([m.command for _, m in cmds]),
                                      _expected_q(plan, arm))
    grip = msgs["/robot/end_effector/left_gripper/command"]
    assert [(m.command, json.loads(m.args)["position"]) for _, m in grip] == [("go", 100.0),
                                                                               ("go", 0.0)]
    assert grip[1][0] == round(START * 1e9) + round(1.0 * 1e9)
    assert grip[0][1].id == baxter.ELECTRIC_GRIPPER_ID
    assert len(msgs["/robot/end_effector/right_gripper/command"]) == 1
    # the holding left arm is solved once and reused; the moving arm is seeded each step
    assert solver.calls.count(("left", False)) == 1
    assert solver.calls.count(("left", True)) == 0
    assert solver.calls.count(("right", True)) == len(plan.times) - 1


def test_poses_only(tmp_path: Path) -> None:
    plan = _plan()
    path = tmp_path / "poses.bag"
    export_plan(plan, path, poses_only=True, start_time=START)
    msgs = _read_rosbags(path)
    assert not any("joint_command" in t for t in msgs)
    for arm in ("left", "right"):
        got = msgs[f"/tooluse/{arm}/ee_target"]
        pos = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                        for _, m in got])
        np.testing.assert_array_equal(pos, plan.arms[arm].positions)
        assert {m.header.frame_id for _, m in got} == {"base"}
        assert got[3][1].header.stamp.sec * 10**9 + got[3][1].header.stamp.nanosec == got[3][0]


def test_resampling(tmp_path: Path) -> None:
    plan = _plan()
    path = tmp_path / "rate.bag"
    export_plan(plan, path, poses_only=True, rate=100.0, start_time=START)
    got = _read_rosbags(path)["/tooluse/right/ee_target"]
    assert len(got) == 201  # 2 s at 100 Hz, both ends included
    x = np.array([m.pose.position.x for _, m in got])
    np.testing.assert_allclose(x, 0.7 + 0.1 * np.arange(201) / 200, atol=1e-12)
    with pytest.raises(ValidationError, match="rate"):
        export_plan(plan, tmp_path / "bad.bag", poses_only=True, rate=-1.0)


def test_joint_recorder_csv(tmp_path: Path) -> None:
    plan = _plan()
    path = tmp_path / "plan.csv"
    export_plan(plan, path, joint_solver=FakeSolver())
    lines = path.read_text().splitlines()
    assert lines[0] == (
        "time,left_s0,left_s1,left_e0,left_e1,left_w0,left_w1,left_w2,left_gripper,"
        "right_s0,right_s1,right_e0,right_e1,right_w0,right_w1,right_w2,right_gripper"
    )
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 0], plan.times)
    np.testing.assert_array_equal(data[:, 1:8], _expected_q(plan, "left"))
    np.testing.assert_array_equal(data[:, 8], 100 * plan.arms["left"].gripper_command)
    np.testing.assert_array_equal(data[:, 9:16], _expected_q(plan, "right"))
    with pytest.raises(ValidationError, match="poses-only"):
        export_plan(plan, tmp_path / "p.csv", poses_only=True)


def test_bad_solver_output(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="7 finite joint angles"):
        export_plan(_plan(), tmp_path / "x.bag", joint_solver=lambda a, p, s: np.zeros(6))
    assert not (tmp_path / "x.bag").exists()  # nothing half-written


def test_sim_ik_solver_reaches_the_poses() -> None:
    ik = pytest.importorskip("tooluse.sim.ik", reason="tooluse.sim.ik is not built")
    from tooluse.sim.scene import neutral_grip_pose

    neutral = {arm: neutral_grip_pose(arm) for arm in ("left", "right")}
    m = 6
    t = np.arange(m) * 0.1
    arms = {}
    for arm, p in neutral.items():
        pos = p.position + np.outer(t, [0.05, 0.0, 0.0])
        arms[arm] = ArmPlan(pos, np.tile(p.quaternion, (m, 1)), np.zeros((m, 3)),
                            np.zeros((m, 3)), np.ones(m))
    plan = Plan(times=t, arms=arms, steps=(), action_point=Pose.identity(), tool="drill",
                tool_arm="right")
    _times, joints, _ = joint_trajectory(plan, sim_joint_solver())
    for arm in ("left", "right"):
        solver = ik.ArmIK(arm)
        for k in range(m):
            err = solver.fk(joints[arm][k]).distance_to(plan.arms[arm].pose(k))
            assert err[0] < 0.005 and err[1] < np.deg2rad(3)
    far = Pose(np.array([3.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
    with pytest.raises(UnreachableError, match="cannot reach"):
        sim_joint_solver()("left", far, None)


@needs_ros1
def test_ros_reads_the_exported_bag(tmp_path: Path) -> None:
    plan = _plan()
    path = tmp_path / "plan.bag"
    export_plan(plan, path, joint_solver=FakeSolver(), start_time=START)
    data = read_with_rosbag(path)
    assert data["connections"]["/robot/limb/left/joint_command"] == [
        "baxter_core_msgs/JointCommand", "19bfec8434dd568ab3c633d187c36f2e"]
    assert data["connections"]["/robot/end_effector/left_gripper/command"] == [
        "baxter_core_msgs/EndEffectorCommand", "c003234e90416f2ca02ac7837c42cbb7"]
    right = [(t, m) for topic, t, m in data["messages"]
             if topic == "/robot/limb/right/joint_command"]
    np.testing.assert_array_equal(np.array([m["command"] for _, m in right]),
                                  _expected_q(plan, "right"))
    assert {m["mode"] for _, m in right} == {1}
    assert right[0][1]["names"] == list(baxter.joint_names("right"))
    assert [t for t, _ in right] == [round(START * 1e9) + round(x * 1e9) for x in plan.times]


def test_recording_to_baxter_commands(tmp_path: Path) -> None:
    """The whole path: Baxter bag -> Demonstration -> model -> plan for a new P' -> CSV."""
    synthetic = pytest.importorskip("tooluse.synthetic", reason="tooluse.synthetic not built")
    model = pytest.importorskip("tooluse.model", reason="tooluse.model not built")
    pytest.importorskip("tooluse.sim.ik", reason="tooluse.sim.ik not built")
    from tooluse.io.export import export_demonstration
    from tooluse.io.rosbag import read_bag

    bag = export_demonstration(synthetic.synthetic_demo("glue-pen").demo, tmp_path / "rec.bag",
                               marker_id=5)
    demo = read_bag(bag, tool="glue-pen", tool_arm="right", marker_id=5)
    new_p = Pose.from_xyz_rpy([0.72, -0.05, 0.0], [0.0, 0.0, 0.1])
    plan = model.learn(demo).plan(new_p)
    out = export_plan(plan, tmp_path / "plan.csv", rate=20.0)
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape[1] == 17 and np.all(np.isfinite(data))
    assert data[-1, 0] == pytest.approx(plan.duration)
    from tooluse.sim.ik import ArmIK

    for arm, cols in (("left", slice(1, 8)), ("right", slice(9, 16))):
        fk = ArmIK(arm)
        for row in (0, len(data) // 2, len(data) - 1):
            pos, quat, grip = plan.sample(arm, plan.times[0] + data[row, 0])
            err = fk.fk(data[row, cols]).distance_to(Pose(pos, quat))
            assert err[0] < 0.005 and err[1] < np.deg2rad(3)
            assert data[row, cols.stop] == pytest.approx(100 * grip)
