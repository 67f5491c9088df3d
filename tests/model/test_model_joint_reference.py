"""The demonstrated joints in the model and the plan (the executor's posture reference)."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from tooluse.demo import Demonstration
from tooluse.errors import FileFormatError, ValidationError
from tooluse.frames import Pose
from tooluse.model import PHASE_SAMPLES, ToolUseModel
from tooluse.plan import JOINT_SUFFIXES, ArmPlan, Plan
from tooluse.segment import segment
from tooluse.synthetic import synthetic_demo

ARMS = ("left", "right")


def with_joints(demo: Demonstration, arms=ARMS, seed: int = 0) -> Demonstration:
    """The demo with 7 smooth joint signals per arm, in a shuffled column order."""
    rng = np.random.default_rng(seed)
    names = [f"{a}_{j}" for a in arms for j in JOINT_SUFFIXES] + ["head_pan"]
    order = rng.permutation(len(names))
    names = [names[i] for i in order]
    k = np.arange(len(names))
    q = 0.3 * np.sin(np.outer(demo.times, 0.4 + 0.05 * k) + k) + 0.1 * k
    return Demonstration(demo.times, demo.arms, demo.action_point_positions,
                         demo.action_point_quaternions, demo.tool, demo.tool_arm,
                         joint_names=tuple(names), joint_positions=q)


def demo_joints(demo: Demonstration, arm: str, index: int) -> np.ndarray:
    cols = [list(demo.joint_names).index(f"{arm}_{j}") for j in JOINT_SUFFIXES]
    assert demo.joint_positions is not None
    return demo.joint_positions[index, cols]


_CACHE: dict[str, tuple[Demonstration, ToolUseModel]] = {}


def learned(tool: str = "tacker") -> tuple[Demonstration, ToolUseModel]:
    if tool not in _CACHE:
        demo = with_joints(synthetic_demo(tool).demo)
        _CACHE[tool] = (demo, ToolUseModel.learn(demo))
    return _CACHE[tool]


@pytest.mark.parametrize("scale", [1.0, 1.7])
def test_shapes_and_phase_alignment(scale: float) -> None:
    demo, model = learned("tacker")
    seg = segment(demo)
    assert model.has_joint_reference
    for s, learned_seg in zip(seg.segments, model.segments, strict=True):
        assert learned_seg.joints is not None and learned_seg.joints.shape == (PHASE_SAMPLES, 7)
        np.testing.assert_array_equal(learned_seg.joints[0],
                                      demo_joints(demo, s.arm, s.start_index))
        np.testing.assert_array_equal(learned_seg.joints[-1],
                                      demo_joints(demo, s.arm, s.end_index))
    p2 = Pose.from_xyz_rpy((0.8, 0.05, -0.05), (0.0, 0.0, 0.5))
    plan = model.plan(p2, duration_scale=scale)
    n = len(plan.times)
    for arm in ARMS:
        ref = plan.arms[arm].joint_reference
        assert ref is not None and ref.shape == (n, 7)
    for step, s in zip(plan.steps, seg.segments, strict=True):
        row = int(np.searchsorted(plan.times, step.t_start))
        assert plan.times[row] == step.t_start
        # a segment's first row: the demonstrated joints at the segment's first index
        np.testing.assert_array_equal(plan.arms[step.arm].joint_reference[row],
                                      demo_joints(demo, s.arm, s.start_index))
        # while the other arm acts, this one holds the joints where its last segment ended
        other = "left" if step.arm == "right" else "right"
        done = [x for x, y in zip(seg.segments, plan.steps, strict=True)
                if x.arm == other and y.t_end <= step.t_start]
        inside = (plan.times >= step.t_start) & (plan.times < step.t_end)
        held = plan.arms[other].joint_reference[inside]
        if done:
            np.testing.assert_array_equal(held, np.tile(demo_joints(demo, other,
                                                                    done[-1].end_index),
                                                        (len(held), 1)))
        else:  # no segment yet: no reference
            assert np.all(np.isnan(held))
    # the plan's last row: the last segment's last index
    last = seg.segments[-1]
    np.testing.assert_array_equal(plan.arms[last.arm].joint_reference[-1],
                                  demo_joints(demo, last.arm, last.end_index))


def test_reference_at_the_same_phase_inside_a_segment() -> None:
    demo, model = learned("drill")
    seg = segment(demo).segments[0]
    plan = model.plan(demo.action_point(), duration_scale=2.0)
    step = plan.steps[0]
    ref = plan.arms[step.arm].joint_reference
    for u in (0.1, 0.37, 0.5, 0.9):
        row = round(u * (len(plan.times[plan.times <= step.t_end]) - 1))
        uu = (plan.times[row] - step.t_start) / (step.t_end - step.t_start)
        t_demo = seg.t_start + uu * (seg.t_end - seg.t_start)
        want = [np.interp(t_demo, demo.times, demo.joint_positions[:, c])  # type: ignore[index]
                for c in [list(demo.joint_names).index(f"{step.arm}_{j}") for j in JOINT_SUFFIXES]]
        np.testing.assert_allclose(ref[row], want, atol=2e-3)  # the phase grid's resolution


def test_baselines_carry_the_same_reference() -> None:
    demo, model = learned("drill")
    p2 = Pose.from_xyz_rpy((0.78, 0.0, -0.05), (0.0, 0.0, 0.3))
    dmp = model.plan(p2)
    for method in ("sequential-cartesian", "sequential-joint"):
        base = model.plan(p2, method=method)
        from_baseline = ToolUseModel.learn(demo, method=method).plan(p2)
        for arm in ARMS:
            np.testing.assert_array_equal(base.arms[arm].joint_reference,
                                          dmp.arms[arm].joint_reference)
            np.testing.assert_array_equal(from_baseline.arms[arm].joint_reference,
                                          dmp.arms[arm].joint_reference)


def test_no_joints_no_reference_and_a_missing_arm_is_nan() -> None:
    plain = synthetic_demo("glue-pen").demo
    model = ToolUseModel.learn(plain)
    assert not model.has_joint_reference
    assert all(s.joints is None for s in model.segments)
    plan = model.plan(plain.action_point())
    assert not plan.has_joint_reference
    with pytest.raises(ValidationError, match="no joint reference"):
        plan.sample_joint_reference("left", 0.0)
    only_right = with_joints(plain, arms=("right",))
    m2 = ToolUseModel.learn(only_right)
    p2 = m2.plan(plain.action_point())
    assert np.all(np.isnan(p2.arms["left"].joint_reference))
    right = p2.arms["right"].joint_reference
    assert right is not None and not np.any(np.isnan(right))  # the tool arm acts first


def test_parquet_round_trip_and_column_names(tmp_path) -> None:
    _, model = learned("tacker")
    plan = model.plan(Pose.from_xyz_rpy((0.7, -0.05, -0.06), (0.0, 0.0, -0.3)))
    path = plan.to_parquet(tmp_path / "plan.parquet")
    names = pq.read_table(path).column_names
    for arm in ARMS:
        assert [c for c in names if c.startswith(f"{arm}_ref_")] == [
            f"{arm}_ref_{j}" for j in JOINT_SUFFIXES]
    back = Plan.from_parquet(path)
    for arm in ARMS:
        np.testing.assert_array_equal(back.arms[arm].joint_reference,
                                      plan.arms[arm].joint_reference)  # NaN == NaN here
    assert back.metadata == plan.metadata
    table = pq.read_table(path)
    pq.write_table(table.drop(["left_ref_e1"]), tmp_path / "partial.parquet")
    with pytest.raises(FileFormatError, match="left_ref_e1"):
        Plan.from_parquet(tmp_path / "partial.parquet")
    plain = ToolUseModel.learn(synthetic_demo("drill").demo)
    path2 = plain.plan(Pose.from_xyz_rpy((0.7, 0.0, -0.06))).to_parquet(tmp_path / "p2.parquet")
    assert not any("_ref_" in c for c in pq.read_table(path2).column_names)
    assert Plan.from_parquet(path2).arms["left"].joint_reference is None


def test_sample_joint_reference() -> None:
    _, model = learned("drill")
    plan = model.plan(Pose.from_xyz_rpy((0.75, 0.02, -0.06), (0.0, 0.0, 0.2)))
    arm = model.button_arm
    ref = plan.arms[arm].joint_reference
    assert ref is not None
    np.testing.assert_array_equal(plan.sample_joint_reference(arm, plan.times), ref)
    assert plan.sample_joint_reference(arm, plan.times[7]).shape == (7,)
    first = int(np.argmax(~np.isnan(ref[:, 0])))  # the button arm's first row with a reference
    assert first > 0 and np.all(np.isnan(ref[:first]))
    k = first + 5
    mid = 0.5 * (plan.times[k] + plan.times[k + 1])
    np.testing.assert_allclose(plan.sample_joint_reference(arm, mid), 0.5 * (ref[k] + ref[k + 1]),
                               rtol=0, atol=1e-15)
    # NaN is kept: between the last NaN row and the first valid one there is no reference
    gap = 0.5 * (plan.times[first - 1] + plan.times[first])
    assert np.all(np.isnan(plan.sample_joint_reference(arm, gap)))
    np.testing.assert_array_equal(plan.sample_joint_reference(arm, [-1.0, 1e9]), ref[[0, -1]])


def test_plan_validates_the_joint_reference() -> None:
    m = 3
    arm = ArmPlan(np.zeros((m, 3)), np.tile([0.0, 0, 0, 1], (m, 1)), np.zeros((m, 3)),
                  np.zeros((m, 3)), np.ones(m))
    ok = ArmPlan(arm.positions, arm.quaternions, arm.linear_velocities, arm.angular_velocities,
                 arm.gripper_command, np.full((m, 7), np.nan))
    Plan(np.arange(3.0), {"left": ok, "right": arm}, (), Pose.identity(), "drill", "right")
    for bad, match in ((np.zeros((m, 6)), "shape"), (np.full((m, 7), np.inf), "infinite")):
        wrong = ArmPlan(arm.positions, arm.quaternions, arm.linear_velocities,
                        arm.angular_velocities, arm.gripper_command, bad)
        with pytest.raises(ValidationError, match=match):
            Plan(np.arange(3.0), {"left": wrong, "right": arm}, (), Pose.identity(), "drill",
                 "right")
