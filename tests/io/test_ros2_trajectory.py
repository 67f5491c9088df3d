"""ROS 2 trajectories: JointTrajectory and FollowJointTrajectory goals of a plan."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from tooluse.cli import app, main
from tooluse.frames import Pose
from tooluse.io.ros2_trajectory import (
    FollowJointTrajectoryGoal,
    JointLimits,
    JointTrajectory,
    TrajectoryError,
    derivatives,
    export_trajectory,
    goal_yaml_path,
    typestore,
)
from tooluse.plan import ArmPlan, Plan, PlanStep

runner = CliRunner()
START = 1_700_000_000.0


def _plan(m: int = 41, duration: float = 2.0, reach: float = 0.1) -> Plan:
    """The right hand moves ``reach`` m forward (minimum jerk) while the left holds."""
    t = np.linspace(0.0, duration, m)
    tau = t / duration
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration
    arms = {}
    for arm, side in (("left", 1.0), ("right", -1.0)):
        moving = arm == "right"
        x = 0.7 + (reach * s if moving else 0 * t)
        pos = np.column_stack([x, side * 0.25 + 0 * t, 0.15 + 0 * t])
        vel = np.column_stack([reach * ds if moving else 0 * t, 0 * t, 0 * t])
        quat = np.tile([0.0, 1.0, 0.0, 0.0], (m, 1))
        arms[arm] = ArmPlan(pos, quat, vel, np.zeros((m, 3)), np.ones(m))
    steps = (PlanStep("right", "motion", "mp0", 0.0, float(t[-1]), 1.0),)
    return Plan(times=t, arms=arms, steps=steps, action_point=Pose.identity(), tool="drill",
                tool_arm="right")


class LinearSolver:
    """q = a smooth function of the pose, so the expected joints are known exactly."""

    def __init__(self, gain: float = 1.0) -> None:
        self.gain = gain

    def q(self, arm: str, pose: Pose) -> np.ndarray:
        p = pose.position
        return np.array([p[0] - 0.7, 0.3 * p[1], 0.1 + self.gain * (p[0] - 0.7), 1.0 + p[2],
                         0.0, 0.5,
                         0.2 if arm == "left" else -0.2])

    def __call__(self, arm: str, pose: Pose, seed: np.ndarray | None) -> np.ndarray:
        return self.q(arm, pose)


def _read(path: Path) -> dict[str, list[tuple[int, Any]]]:
    from rosbags.highlevel import AnyReader

    out: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path], default_typestore=typestore()) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, ts, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ts, reader.deserialize(raw, conn.msgtype)))
    out["__types__"] = [(0, types)]
    return out


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_bags_carry_the_plans_samples_exactly(tmp_path: Path, storage: str) -> None:
    plan = _plan()
    solver = LinearSolver()
    bag, yamls = export_trajectory(plan, tmp_path / "traj", storage=storage, joint_solver=solver,
                                   start_time=START, plan_tolerance=None)
    msgs = _read(bag)
    types = msgs.pop("__types__")[0][1]
    for arm in ("left", "right"):
        topic = f"/{arm}_arm_controller/joint_trajectory"
        assert types[topic] == JointTrajectory
        assert types[f"/{arm}_arm_controller/follow_joint_trajectory/goal"] == (
            FollowJointTrajectoryGoal)
        [(stamp, traj)] = msgs[topic]
        assert stamp == round(START * 1e9)
        assert traj.joint_names == [f"{arm}_{j}" for j in
                                    ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
        q = np.array([solver.q(arm, plan.arms[arm].pose(k)) for k in range(len(plan.times))])
        rest = (True, True)
        v, a = derivatives(plan.times, q, rest)
        assert len(traj.points) == len(plan.times)
        for k, pt in enumerate(traj.points):
            np.testing.assert_array_equal(pt.positions, q[k])
            np.testing.assert_array_equal(pt.velocities, v[k])
            np.testing.assert_array_equal(pt.accelerations, a[k])
            ns = round(float(plan.times[k]) * 1e9)
            assert (pt.time_from_start.sec, pt.time_from_start.nanosec) == divmod(ns, 10**9)
        [(_, goal)] = msgs[f"/{arm}_arm_controller/follow_joint_trajectory/goal"]
        assert len(goal.trajectory.points) == len(plan.times)
        np.testing.assert_array_equal(goal.trajectory.points[-1].positions, q[-1])
        # the YAML goal holds the same numbers
        yaml = pytest.importorskip("yaml")
        doc = yaml.safe_load(yamls[arm].read_text())
        assert yamls[arm] == goal_yaml_path(bag, arm)
        assert doc["trajectory"]["joint_names"] == traj.joint_names
        np.testing.assert_array_equal(
            np.array([p["positions"] for p in doc["trajectory"]["points"]]), q)
        np.testing.assert_array_equal(
            np.array([p["accelerations"] for p in doc["trajectory"]["points"]]), a)
        assert yamls[arm].read_text().startswith(
            f"# ros2 action send_goal /{arm}_arm_controller/follow_joint_trajectory "
            "control_msgs/action/FollowJointTrajectory")


def test_velocities_are_the_derivative_of_the_positions() -> None:
    t = np.linspace(0.0, 1.0, 201)
    q = np.column_stack([np.sin(t), t**2])
    v, a = derivatives(t, q, (False, False))
    np.testing.assert_allclose(v[:, 0], np.cos(t), atol=1e-4)
    np.testing.assert_allclose(a[:, 1], 2.0, atol=1e-6)
    v, a = derivatives(t, q)
    assert np.all(v[[0, -1]] == 0) and np.all(a[[0, -1]] == 0)


@given(st.lists(st.floats(0.005, 0.2), min_size=3, max_size=30),
       st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3))
def test_derivatives_are_exact_for_quadratics_on_any_sample_times(
    steps: list[float], c2: float, c1: float, c0: float
) -> None:
    t = np.concatenate([[0.0], np.cumsum(steps)])
    q = (c2 * t**2 + c1 * t + c0)[:, None]
    v, a = derivatives(t, q, (False, False))
    np.testing.assert_allclose(v[:, 0], 2 * c2 * t + c1, atol=1e-7)
    if len(t) >= 3:
        np.testing.assert_allclose(a[:, 0], 2 * c2, atol=1e-5)


def test_real_ik_matches_the_plans_velocities_and_resamples(tmp_path: Path) -> None:
    plan = _plan()
    bag, _ = export_trajectory(plan, tmp_path / "traj", start_time=START, rate=40.0)
    msgs = _read(bag)
    [(_, traj)] = msgs["/right_arm_controller/joint_trajectory"]
    t = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in traj.points]
    np.testing.assert_allclose(np.diff(t), 0.025, atol=1e-9)
    assert t[-1] == pytest.approx(plan.duration)
    # the wrist moves the hand; the arm's joints change while it moves
    q = np.array([p.positions for p in traj.points])
    assert np.ptp(q, axis=0).max() > 0.05


def test_ik_that_jumps_is_refused_with_the_time(tmp_path: Path) -> None:
    from tooluse.io.export import sim_joint_solver

    real = sim_joint_solver()
    plan = _plan()

    def jumpy(arm: str, pose: Pose, seed: np.ndarray | None) -> np.ndarray:
        q = real(arm, pose, seed)
        if arm == "right" and pose.position[0] > 0.75:
            q = q.copy()
            q[0] += 0.02  # a small jump: within the velocity limits, not in the plan
        return q

    with pytest.raises(TrajectoryError, match=r"t=1\.\d+ s the right arm's joint motion"):
        export_trajectory(plan, tmp_path / "traj", joint_solver=jumpy,
                          limits=JointLimits.baxter(acceleration=1e6))
    assert not (tmp_path / "traj").exists()


def test_velocity_limit_names_the_joint_and_time(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryError,
                       match=r"right_e0 reaches a velocity of 2\.\d+ rad/s at t=0\.900 s"):
        export_trajectory(_plan(), tmp_path / "traj", joint_solver=LinearSolver(gain=22.0),
                          plan_tolerance=None, limits=JointLimits.baxter(acceleration=1e6))


def test_acceleration_and_position_limits(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryError, match="right_e0 reaches an acceleration"):
        export_trajectory(_plan(), tmp_path / "traj", joint_solver=LinearSolver(gain=5.0),
                          plan_tolerance=None, limits=JointLimits.baxter(acceleration=0.5))

    class OutOfRange(LinearSolver):
        def q(self, arm: str, pose: Pose) -> np.ndarray:
            q = super().q(arm, pose)
            q[3] = -0.2  # e1 below Baxter's -0.05
            return q

    with pytest.raises(TrajectoryError, match=r"left_e1 is at -0\.2000 rad at t=0\.000 s"):
        export_trajectory(_plan(), tmp_path / "traj", joint_solver=OutOfRange(),
                          plan_tolerance=None)


def test_joint_names_are_configurable(tmp_path: Path) -> None:
    names = [f"{{arm}}_joint_{k}" for k in range(1, 8)]
    bag, _ = export_trajectory(_plan(), tmp_path / "traj", joint_solver=LinearSolver(),
                               joint_names=names, plan_tolerance=None)
    msgs = _read(bag)
    [(_, traj)] = msgs["/left_arm_controller/joint_trajectory"]
    assert traj.joint_names == [f"left_joint_{k}" for k in range(1, 8)]
    from tooluse.errors import ValidationError

    with pytest.raises(ValidationError, match="7 distinct names"):
        export_trajectory(_plan(), tmp_path / "t2", joint_solver=LinearSolver(),
                          joint_names=["a"] * 7, plan_tolerance=None)


def test_cli_export_trajectory(tmp_path: Path) -> None:
    plan_file = tmp_path / "plan.parquet"
    _plan().to_parquet(plan_file)
    out = tmp_path / "traj"
    res = runner.invoke(app, ["export", str(plan_file), "-o", str(out), "--ros2", "--trajectory",
                              "--storage", "mcap", "--start-time", str(START), "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "FollowJointTrajectory" in res.output
    msgs = _read(out)
    assert "/right_arm_controller/joint_trajectory" in msgs
    assert (tmp_path / "traj.left.goal.yaml").is_file()
    with pytest.raises(SystemExit) as exc:
        main(["export", str(plan_file), "-o", str(tmp_path / "x"), "--trajectory"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["export", str(plan_file), "-o", str(tmp_path / "x"), "--ros2", "--trajectory",
              "--joint-names", "a,b"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["export", str(plan_file), "-o", str(tmp_path / "x"), "--ros2", "--trajectory",
              "--poses-only"])
    assert exc.value.code == 2
