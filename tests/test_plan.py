import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse.errors import FileFormatError, SchemaVersionError, ValidationError
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.plan import ArmPlan, Plan, PlanStep
from tooluse.synthetic import synthetic_demo

_MODEL = ToolUseModel.learn(synthetic_demo("drill").demo)


def plans_equal(a: Plan, b: Plan) -> bool:
    if not np.array_equal(a.times, b.times):
        return False
    for arm in ("left", "right"):
        for f in ("positions", "quaternions", "linear_velocities", "angular_velocities",
                  "gripper_command"):
            if not np.array_equal(getattr(a.arms[arm], f), getattr(b.arms[arm], f)):
                return False
        ja, jb = a.arms[arm].joint_reference, b.arms[arm].joint_reference
        if (ja is None) != (jb is None) or (
            ja is not None and not np.array_equal(ja, jb, equal_nan=True)
        ):
            return False
    return (a.steps, a.method, a.tool, a.tool_arm, dict(a.metadata)) == (
        b.steps, b.method, b.tool, b.tool_arm, dict(b.metadata)
    ) and a.action_point.distance_to(b.action_point) == (0.0, 0.0)


@given(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-3.0, 3.0),
       st.sampled_from(["dmp", "sequential-cartesian", "sequential-joint"]))
@settings(max_examples=8)
def test_parquet_round_trip_is_exact(tmp_path_factory, dx, dy, yaw, method) -> None:
    ap = Pose.from_xyz_rpy((0.72 + dx, dy, -0.06), (0.0, 0.0, yaw))
    plan = _MODEL.plan(ap, method=method)
    path = plan.to_parquet(tmp_path_factory.mktemp("p") / "plan.parquet")
    back = Plan.from_parquet(path)
    assert plans_equal(plan, back)


def test_sample_and_active_arm() -> None:
    plan = _MODEL.plan(Pose.from_xyz_rpy((0.72, 0.0, -0.06)))
    step = plan.steps[1]
    mid = 0.5 * (step.t_start + step.t_end)
    assert plan.active_arm(mid) == step.arm
    assert plan.active_arm(plan.duration + 1.0) is None
    pos, _, grip = plan.sample(step.arm, plan.times[5])
    assert np.array_equal(pos, plan.arms[step.arm].positions[5])
    assert grip == plan.arms[step.arm].gripper_command[5]
    pos, quat, _ = plan.sample("left", np.array([-1.0, 1e6]))  # clamped to the ends
    assert np.allclose(pos[0], plan.arms["left"].positions[0])
    assert np.allclose(pos[1], plan.arms["left"].positions[-1])
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0)


def _arm(m: int, **over) -> ArmPlan:
    f = {
        "positions": np.zeros((m, 3)), "quaternions": np.tile([0.0, 0, 0, 1], (m, 1)),
        "linear_velocities": np.zeros((m, 3)), "angular_velocities": np.zeros((m, 3)),
        "gripper_command": np.ones(m),
    }
    f.update(over)
    return ArmPlan(**f)


def test_validation() -> None:
    ap = Pose.identity()
    good = {"left": _arm(3), "right": _arm(3)}
    Plan(np.arange(3.0), good, (), ap, "drill", "right")
    with pytest.raises(ValidationError, match="strictly increasing"):
        Plan(np.array([0.0, 0.0, 1.0]), good, (), ap, "drill", "right")
    with pytest.raises(ValidationError, match="missing 'right'"):
        Plan(np.arange(3.0), {"left": _arm(3)}, (), ap, "drill", "right")
    with pytest.raises(ValidationError, match="quaternions"):
        Plan(np.arange(3.0), {"left": _arm(3, quaternions=np.ones((3, 4))),
                              "right": _arm(3)}, (), ap, "drill", "right")
    with pytest.raises(ValidationError, match="positions"):
        Plan(np.arange(3.0), {"left": _arm(3, positions=np.zeros((2, 3))),
                              "right": _arm(3)}, (), ap, "drill", "right")
    with pytest.raises(ValidationError, match="tool"):
        Plan(np.arange(3.0), good, (), ap, "Hammer drill", "right")
    with pytest.raises(ValidationError, match="arm"):
        Plan(np.arange(3.0), good, (PlanStep("middle", "motion", "x", 0, 1, 1.0),), ap,
             "drill", "right")


def test_bad_plan_files(tmp_path) -> None:
    plan = _MODEL.plan(Pose.from_xyz_rpy((0.72, 0.0, -0.06)))
    path = plan.to_parquet(tmp_path / "plan.parquet")
    table = pq.read_table(path)
    header = json.loads(table.schema.metadata[b"tooluse"])
    assert header["kind"] == "plan" and header["schema_version"] == 1
    other = tmp_path / "other.parquet"
    pq.write_table(table.replace_schema_metadata(
        {"tooluse": json.dumps({**header, "schema_version": 2})}), other)
    with pytest.raises(SchemaVersionError, match="schema_version 2"):
        Plan.from_parquet(other)
    synthetic_demo().demo.to_parquet(other)
    with pytest.raises(SchemaVersionError, match="not a 'plan'"):
        Plan.from_parquet(other)
    pq.write_table(table.drop(["left_wz"]), other)
    with pytest.raises(FileFormatError, match="left_wz"):
        Plan.from_parquet(other)
    other.write_bytes(path.read_bytes()[:100])
    with pytest.raises(FileFormatError, match="readable"):
        Plan.from_parquet(other)
    with pytest.raises(FileFormatError, match="does not exist"):
        Plan.from_parquet(tmp_path / "nope.parquet")
    pq.write_table(pa.table({"time": [0.0]}), other)
    with pytest.raises(FileFormatError, match="not a tooluse plan"):
        Plan.from_parquet(other)


def test_step_dict_round_trip() -> None:
    step = PlanStep("left", "hold", "mp1.during", 1.0, 1.6, 0.0, "cartesian", "action", 2)
    assert PlanStep.from_dict(step.to_dict()) == step


def test_corrupt_plan_metadata(tmp_path) -> None:
    plan = _MODEL.plan(Pose.from_xyz_rpy((0.72, 0.0, -0.06)))
    table = pq.read_table(plan.to_parquet(tmp_path / "plan.parquet"))
    other = tmp_path / "other.parquet"
    pq.write_table(table.replace_schema_metadata({"tooluse": "{oops"}), other)
    with pytest.raises(FileFormatError, match="corrupt"):
        Plan.from_parquet(other)
    header = json.loads(table.schema.metadata[b"tooluse"])
    del header["steps"]
    pq.write_table(table.replace_schema_metadata({"tooluse": json.dumps(header)}), other)
    with pytest.raises(FileFormatError, match="steps"):
        Plan.from_parquet(other)
