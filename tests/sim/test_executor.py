"""The executor: follows plans, checks reachability first, records deterministic episodes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tooluse.errors import UnreachableError, ValidationError
from tooluse.frames import Pose
from tooluse.plan import PlanStep
from tooluse.sim.episode import Episode
from tooluse.sim.executor import ExecutorOptions, check_reachable, execute
from tooluse.sim.scene import build_scene

from . import STANDIN, keyframe_plan, shifted, standin_add_tool


@pytest.fixture(scope="module")
def scene():
    return build_scene("glue-pen", "right", tool_spec=STANDIN, tool_adder=standin_add_tool)


def _neutral(scene) -> dict[str, Pose]:
    return {arm: scene.neutral_pose(arm) for arm in ("left", "right")}


def _cartesian_plan(scene, offset=(0.06, 0.08, 0.08), interpolation="cartesian"):
    n = _neutral(scene)
    goal = shifted(n["right"], offset)
    keys = {"right": [(0.0, n["right"], 0.0), (2.0, goal, 0.0), (2.5, goal, 0.0)]}
    steps = (PlanStep("right", "motion", "mp0", 0.0, 2.0, 0.0, interpolation=interpolation),)
    return keyframe_plan(n, keys, steps)


def test_follows_a_cartesian_plan_within_a_few_mm(scene) -> None:
    plan = _cartesian_plan(scene)
    ep = execute(scene, plan)
    assert not ep.timed_out
    err = np.linalg.norm(ep.ee_positions["right"] - ep.target_positions["right"], axis=1)
    assert err.max() < 3e-3
    # it did move: the end is 12 cm from the start, at the goal
    goal = plan.arms["right"].positions[-1]
    assert np.linalg.norm(ep.ee_positions["right"][-1] - goal) < 1e-3
    assert np.linalg.norm(ep.ee_positions["right"][0] - goal) > 0.1
    # the other arm held still; the tool stayed in hand
    left = ep.ee_positions["left"]
    assert np.abs(left - left[0]).max() < 1e-3
    assert ep.tool_slip.max() < 1e-3
    np.testing.assert_allclose(np.diff(ep.times), 0.01, atol=1e-12)
    assert ep.step_index[0] == 0 and ep.step_index[-1] == -1


def test_joint_interpolation_reaches_the_goal_in_joint_space(scene) -> None:
    plan = _cartesian_plan(scene, interpolation="joint")
    ep = execute(scene, plan)
    assert not ep.timed_out
    goal = plan.arms["right"].positions[-1]
    assert np.linalg.norm(ep.ee_positions["right"][-1] - goal) < 2e-3
    # joint-space motion: every joint moves monotonically (min-jerk between two solutions)
    q = ep.joint_positions["right"][: 201]
    dq = np.diff(q, axis=0)
    moving = np.abs(q[-1] - q[0]) > 0.02
    for j in np.flatnonzero(moving):
        sign = np.sign(q[-1, j] - q[0, j])
        assert np.all(sign * dq[:, j] > -2e-3)


def test_unreachable_plan_raises_before_any_motion(scene) -> None:
    n = _neutral(scene)
    far = shifted(n["left"], (0.9, 0.6, 0.0))
    keys = {"left": [(0.0, n["left"], 1.0), (2.0, far, 1.0)]}
    steps = (PlanStep("left", "motion", "mp1.before", 0.0, 2.0, 1.0),)
    plan = keyframe_plan(n, keys, steps)
    scene.reset()
    q0 = scene.data.qpos.copy()
    with pytest.raises(UnreachableError) as info:
        execute(scene, plan)
    message = str(info.value)
    assert "left arm" in message and "mp1.before" in message and "mm" in message
    assert "end pose of step 0" in message
    np.testing.assert_array_equal(scene.data.qpos, q0)
    assert scene.data.time == 0.0


def test_check_reachable_returns_key_poses_with_errors(scene) -> None:
    keys = check_reachable(scene, _cartesian_plan(scene))
    assert [(k.arm, k.which) for k in keys] == [("right", "start"), ("right", "end")]
    assert all(k.position_error < 1e-3 for k in keys)


def test_same_plan_and_seed_give_identical_episodes(scene, tmp_path) -> None:
    plan = _cartesian_plan(scene)
    opt = ExecutorOptions(initial_joint_noise=0.002)
    a = execute(scene, plan, seed=7, options=opt)
    b = execute(scene, plan, seed=7, options=opt)
    c = execute(scene, plan, seed=8, options=opt)
    assert a.equals(b)
    assert not a.equals(c)
    path = a.to_parquet(tmp_path / "episode.parquet")
    back = Episode.from_parquet(path)
    assert back.equals(a)
    assert back.collisions == a.collisions


def test_short_time_budget_times_out(scene) -> None:
    ep = execute(scene, _cartesian_plan(scene), timeout=1.0)
    assert ep.timed_out
    assert ep.times[-1] <= 1.0 + 1e-9


def test_gripper_commands_move_the_fingers_and_opening_drops_the_tool(scene) -> None:
    n = _neutral(scene)
    keys = {
        "left": [(0.0, n["left"], 1.0), (1.0, n["left"], 0.0), (1.5, n["left"], 0.0)],
        "right": [(0.0, n["right"], 0.0), (0.8, n["right"], 0.0), (1.0, n["right"], 1.0),
                  (1.5, n["right"], 1.0)],
    }
    steps = (PlanStep("left", "motion", "close", 0.0, 1.0, 0.0),)
    ep = execute(scene, keyframe_plan(n, keys, steps))
    assert ep.gripper_opening["left"][0] > 0.95 and ep.gripper_opening["left"][-1] < 0.1
    assert ep.gripper_command["left"][-1] == 0.0
    assert ep.tool_slip[50] < 1e-3 and ep.tool_slip[-1] > 0.01  # released: it falls
    assert ep.metadata["tool_released"]


def test_collisions_are_recorded_with_groups(scene) -> None:
    ep = execute(scene, _cartesian_plan(scene))
    holding = [c for c in ep.collisions if c.groups == {"right_gripper", "tool"}]
    assert holding and holding[0].time == 0.0
    # a plan that drives the tool into the workpiece is recorded as a tool-workpiece contact
    n = _neutral(scene)
    p = scene.action_point.position
    down = Pose(np.array([p[0], p[1], p[2] + 0.05]), n["right"].quaternion)
    keys = {"right": [(0.0, n["right"], 0.0), (2.0, down, 0.0)]}
    plan = keyframe_plan(n, keys, (PlanStep("right", "motion", "mp0", 0.0, 2.0, 0.0),))
    ep = execute(scene, plan, options=ExecutorOptions.paper())
    hits = [c for c in ep.collisions if "workpiece" in c.groups or "table" in c.groups]
    assert hits and all(c.depth >= 0 for c in hits)
    # the collision-aware execution does not let it happen: refused before any motion
    from tooluse.sim.plan_check import PlanRejected

    with pytest.raises(PlanRejected, match="mp0"):
        execute(scene, plan)


def test_plan_for_another_tool_is_rejected(scene) -> None:
    plan = _cartesian_plan(scene)
    other = type(plan)(plan.times, plan.arms, plan.steps, plan.action_point, "drill", "right")
    with pytest.raises(ValidationError, match="build_scene"):
        execute(scene, other)


@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_min_jerk_is_monotone_from_0_to_1(a: float, b: float) -> None:
    from tooluse.sim.plan_check import _min_jerk

    assert _min_jerk(0.0) == 0.0 and _min_jerk(1.0) == 1.0
    lo, hi = sorted((a, b))
    assert _min_jerk(lo) <= _min_jerk(hi) + 1e-15
    assert _min_jerk(-1.0) == 0.0 and _min_jerk(2.0) == 1.0


@given(st.integers(0, 2**31 - 1))
def test_rotation_angle_matches_scipy(seed: int) -> None:
    from scipy.spatial.transform import Rotation

    from tooluse.sim.executor import _rotation_angle

    a, b = Rotation.random(2, random_state=seed)
    want = (a.inv() * b).magnitude()
    assert _rotation_angle(a.as_matrix(), b.as_matrix()) == pytest.approx(want, abs=1e-6)


@pytest.mark.slow
def test_cli_teach_learn_run_end_to_end(tmp_path) -> None:
    """``tooluse sim teach`` -> ``tooluse learn`` -> ``tooluse sim run`` on the real tools."""
    from typer.testing import CliRunner

    from tooluse.cli import app

    runner = CliRunner()
    demo, model, ep = tmp_path / "demo.parquet", tmp_path / "model.json", tmp_path / "ep.parquet"
    result = runner.invoke(app, ["sim", "teach", "--tool", "tacker", "-o", str(demo)])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["learn", str(demo), "-o", str(model)])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["sim", "run", str(model), "--action-point", "0.72", "0.05",
                                 "-0.14", "--yaw", "10", "--episode", str(ep)])
    assert "positioned" in result.output and result.exit_code in (0, 1)
    episode = Episode.from_parquet(ep)
    assert episode.tool == "tacker" and len(episode) > 100
    far = runner.invoke(app, ["sim", "run", str(model), "--action-point", "1.8", "0", "-0.14"])
    assert far.exit_code == 1 and "unreachable" in far.output


def test_records_a_contact_inside_the_margin_that_pushes(scene) -> None:
    """Regression: the arm links and the head have a 1 mm contact margin each, so the
    solver pushes an elbow off the head before the surfaces touch (dist > 0). The
    recorder dropped such contacts, hiding why an arm could not reach its target."""
    import mujoco

    from tooluse.sim.executor import _Recorder

    m, d = scene.model, scene.data
    head = m.geom("collision_head_link_1_col").id
    elbow = m.geom("right_upper_elbow_col").id
    margin = float(m.geom_margin[head] + m.geom_margin[elbow])
    assert margin > 0
    adr = scene.names.arm_qpos["right"]
    q = np.array([1.0, -0.99, -0.06, 1.49, 0.04, 1.08, 0.4])  # elbow towards the head
    lo, hi = 1.0, 1.7  # bisect s0 until the elbow is half the margin from the head
    for _ in range(40):
        q[0] = 0.5 * (lo + hi)
        d.qpos[adr] = q
        mujoco.mj_forward(m, d)
        gap = mujoco.mj_geomDistance(m, d, head, elbow, 0.5, None)
        lo, hi = (q[0], hi) if gap > 0.5 * margin else (lo, q[0])
    assert 0.0 < gap < margin
    pushing = [
        i for i in range(d.ncon)
        if {int(d.contact.geom[i][0]), int(d.contact.geom[i][1])} == {head, elbow}
    ]
    assert pushing and d.contact.exclude[pushing[0]] == 0  # the solver acts on it
    rec = _Recorder(scene, 1)
    rec.record(0.0)
    hits = [c for c in rec.collisions if {c.group_a, c.group_b} == {"torso", "right_arm"}]
    assert len(hits) == 1
    assert {hits[0].body_a, hits[0].body_b} == {"collision_head_link_1", "right_upper_elbow"}
    assert hits[0].depth == 0.0  # geometric penetration: none yet
    scene.reset()


def test_executor_option_overrides_are_parsed_by_the_fields_types() -> None:
    from tooluse.sim.executor import parse_overrides

    got = parse_overrides(["time_scaling=saturation", "hold_settled=False",
                           "ik_iterations=2", " settle_time = 2.5 "])
    assert got == {"time_scaling": "saturation", "hold_settled": False, "ik_iterations": 2,
                   "settle_time": 2.5}
    assert isinstance(got["settle_time"], float) and isinstance(got["ik_iterations"], int)
    opt = ExecutorOptions.for_execution("aware-noreplan", **got)
    assert (opt.time_scaling, opt.hold_settled, opt.transit) == ("saturation", False, "none")
    assert parse_overrides([]) == {}


@pytest.mark.parametrize(("items", "match"), [
    (["time_scaling"], "NAME=VALUE"),
    (["=saturation"], "NAME=VALUE"),
    (["bogus=1"], "not an ExecutorOptions field"),
    (["hold_settled=yes"], "must be true or false"),
    (["ik_iterations=1.5"], "must be an integer in"),
    (["settle_time=nan"], r"settle_time must be a number in \[0, 60\] s, got nan"),
    (["margins=0.01"], "set it from Python"),
    (["transit=none", "transit=joint"], "given twice"),
])
def test_bad_executor_option_overrides_are_refused(items: list[str], match: str) -> None:
    from tooluse.sim.executor import parse_overrides

    with pytest.raises(ValidationError, match=match):
        parse_overrides(items)


def test_an_unknown_override_of_a_named_execution_is_refused() -> None:
    with pytest.raises(ValidationError, match="not ExecutorOptions fields"):
        ExecutorOptions.for_execution("aware", time_scale="saturation")
    with pytest.raises(ValidationError, match="time_scaling"):
        ExecutorOptions.for_execution("paper", time_scaling="fast")
