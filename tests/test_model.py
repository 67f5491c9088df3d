import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tooluse.errors import FileFormatError, ModelError, SchemaVersionError, ValidationError
from tooluse.frames import Pose
from tooluse.model import ToolUseModel
from tooluse.plan import Plan
from tooluse.synthetic import SyntheticDemo, synthetic_demo

TOOLS = ("glue-pen", "drill", "tacker")
_CACHE: dict[str, tuple[SyntheticDemo, ToolUseModel]] = {}


def learned(tool: str) -> tuple[SyntheticDemo, ToolUseModel]:
    if tool not in _CACHE:
        s = synthetic_demo(tool)
        _CACHE[tool] = (s, ToolUseModel.learn(s.demo))
    return _CACHE[tool]


def deviation(
    s: SyntheticDemo, model: ToolUseModel, plan: Plan, frames=("action", "start", "base")
):
    """Largest position (m) and angle (deg) gap between the plan and the demo, motions only."""
    d = s.demo
    worst_p, worst_a = 0.0, 0.0
    for step in plan.steps:
        seg = model.segments[step.segment_index]
        if step.kind != "motion" or seg.frame not in frames:
            continue
        inside = (d.times >= seg.demo_t_start) & (d.times <= seg.demo_t_end)
        t = d.times[inside] - seg.demo_t_start + step.t_start
        pos, quat, _ = plan.sample(step.arm, t)
        rec = d.arms[step.arm]
        worst_p = max(worst_p, float(np.linalg.norm(pos - rec.positions[inside], axis=1).max()))
        da = (Rotation.from_quat(quat).inv() * Rotation.from_quat(rec.quaternions[inside]))
        worst_a = max(worst_a, float(np.degrees(da.magnitude().max())))
    return worst_p, worst_a


def pose_at(plan: Plan, arm: str, t: float) -> Pose:
    pos, quat, _ = plan.sample(arm, t)
    return Pose(pos, quat)


@pytest.mark.parametrize("tool", TOOLS)
def test_plan_at_the_seen_action_point_reproduces_the_demo(tool: str) -> None:
    s, model = learned(tool)
    plan = model.plan(s.demo.action_point())
    dp, da = deviation(s, model, plan)
    assert dp <= 1e-3 and da <= 0.5
    assert plan.method == "dmp"
    assert [st.label for st in plan.steps] == [seg.label for seg in model.segments]
    # idle time is left out, the steps tile the plan
    assert math.isclose(plan.duration, model.duration, abs_tol=1e-9)
    for a, b in zip(plan.steps, plan.steps[1:], strict=False):
        assert a.t_end == b.t_start
    assert np.max(np.diff(plan.times)) <= 0.01 + 1e-12


@pytest.mark.parametrize("tool", TOOLS)
def test_frame_rule(tool: str) -> None:
    _, model = learned(tool)
    frames = {seg.label: seg.frame for seg in model.segments}
    last = model.segments[-1]
    assert last.phase == "after" and last.frame == "start"  # back to neutral: base frame
    assert all(f == "action" for label, f in frames.items() if label != last.label)
    assert "start pose" in last.frame_reason


@given(
    st.sampled_from(TOOLS),
    st.floats(-0.15, 0.15), st.floats(-0.15, 0.15), st.floats(-0.05, 0.05),
    st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-math.pi, math.pi),
)
@settings(max_examples=12)
def test_rigidly_moved_action_point_moves_the_plan(tool, dx, dy, dz, roll, pitch, yaw) -> None:
    s, model = learned(tool)
    moved = Pose.from_xyz_rpy((dx, dy, dz), (roll, pitch, yaw))  # full SE(3)
    p2 = moved @ s.action_point
    s2 = synthetic_demo(tool, action_point=p2,
                        neutral={a: moved @ pose for a, pose in s.neutral.items()})
    plan = model.plan(p2, start_poses=s2.neutral)
    dp, da = deviation(s2, model, plan, frames=("action",))
    assert dp <= 1e-3 and da <= 0.5


@given(
    st.sampled_from(TOOLS),
    st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-0.8, 0.8),
    st.floats(0.5, 2.0),
)
@settings(max_examples=12)
def test_goals_reached_for_a_new_action_point(tool, dx, dy, yaw, scale) -> None:
    s, model = learned(tool)
    p2 = Pose.from_xyz_rpy(s.action_point.position + np.array([dx, dy, 0.0]), (0.0, 0.0, 0.1 + yaw))
    plan = model.plan(p2, duration_scale=scale)
    for step in plan.steps:
        seg = model.segments[step.segment_index]
        reached = pose_at(plan, step.arm, step.t_end)
        if step.kind == "motion":
            goal = model.goal_for(seg.index, p2, model.start_poses)
            dpos, dang = reached.distance_to(goal)
            assert dpos <= 1e-3 and math.degrees(dang) <= 0.5, step.label
            assert math.isclose(step.t_end - step.t_start, seg.duration * scale, rel_tol=1e-9)
        else:  # holds keep their demonstrated duration and the arm's pose
            assert math.isclose(step.t_end - step.t_start, seg.duration, rel_tol=1e-9)
            before = pose_at(plan, step.arm, step.t_start)
            assert before.distance_to(reached)[0] < 1e-12
    # the approach turns with P': the tool arm's goal in P' frame is the learned one
    tool_goal = pose_at(plan, model.tool_arm, plan.steps[0].t_end)
    rel = p2.inverse() @ tool_goal
    assert rel.distance_to(model.segments[0].goal)[0] < 1e-3


def test_plan_chains_from_the_given_start_poses_without_jumps() -> None:
    s, model = learned("tacker")
    starts = {a: Pose(p.position + np.array([0.03, -0.02, 0.05]), p.quaternion) for a, p in
              s.neutral.items()}
    plan = model.plan(s.demo.action_point(), start_poses=starts)
    for arm in ("left", "right"):
        a = plan.arms[arm]
        assert a.pose(0).distance_to(starts[arm])[0] < 1e-12
        jumps = np.linalg.norm(np.diff(a.positions, axis=0), axis=1)
        assert jumps.max() < 0.02  # < 2 m/s at 100 Hz: no discontinuity
    # the return-to-start motion goes to the plan's start pose of that arm
    end = plan.arms[model.button_arm].pose(len(plan.times) - 1)
    assert end.distance_to(starts[model.button_arm])[0] < 1e-3


def test_gripper_commands_follow_the_schedule() -> None:
    s, model = learned("glue-pen")
    plan = model.plan(s.demo.action_point())
    during = next(st for st in plan.steps if st.kind == "hold")
    assert during.gripper_command == 0.0  # the glue pen is pressed by closing
    arm = during.arm
    mid = 0.5 * (during.t_start + during.t_end)
    assert plan.sample(arm, mid)[2] == 0.0
    assert plan.sample(arm, during.t_start - 0.05)[2] == 1.0
    assert plan.sample(arm, during.t_end + 0.05)[2] == 1.0
    assert np.all(plan.arms[model.tool_arm].gripper_command == 0.0)
    assert plan.active_arm(mid) == arm
    _, tacker = learned("tacker")
    hold = next(st for st in tacker.plan(s.demo.action_point()).steps if st.kind == "hold")
    assert hold.gripper_command == 1.0  # the tacker is pressed by opening


def test_idle_arm_holds_its_pose() -> None:
    s, model = learned("drill")
    plan = model.plan(s.demo.action_point())
    first = plan.steps[0]
    inside = plan.times < first.t_end  # the boundary sample starts the next step
    other = plan.arms[model.button_arm]
    assert np.all(other.positions[inside] == other.positions[0])
    assert np.all(other.linear_velocities[inside] == 0.0)


@pytest.mark.parametrize("method", ["sequential-cartesian", "sequential-joint"])
def test_baselines_share_goals_frames_and_timing(method: str) -> None:
    s, model = learned("drill")
    p2 = Pose.from_xyz_rpy((0.75, 0.05, -0.06), (0.0, 0.0, 0.5))
    dmp = model.plan(p2)
    base = model.plan(p2, method=method)
    baseline_model = ToolUseModel.learn(s.demo, method=method)
    assert all(seg.dmp is None for seg in baseline_model.segments)
    from_baseline = baseline_model.plan(p2)
    assert from_baseline.method == method
    assert np.allclose(from_baseline.arms["left"].positions, base.arms["left"].positions)
    assert base.method == method
    assert [(a.label, a.t_start, a.t_end, a.frame, a.gripper_command) for a in dmp.steps] == [
        (b.label, b.t_start, b.t_end, b.frame, b.gripper_command) for b in base.steps
    ]
    want = "joint" if method == "sequential-joint" else "cartesian"
    assert {st.interpolation for st in base.steps if st.kind == "motion"} == {want}
    for a, b in zip(dmp.steps, base.steps, strict=True):
        pa, pb = pose_at(dmp, a.arm, a.t_end), pose_at(base, b.arm, b.t_end)
        assert pa.distance_to(pb)[0] < 1e-3
    # a straight line: the middle of each motion lies on the chord
    for step in base.steps:
        if step.kind != "motion":
            continue
        p0 = pose_at(base, step.arm, step.t_start).position
        p1 = pose_at(base, step.arm, step.t_end).position
        pm = pose_at(base, step.arm, 0.5 * (step.t_start + step.t_end)).position
        assert np.allclose(pm, 0.5 * (p0 + p1), atol=1e-4)
    # and the DMP keeps the demonstrated (curved) shape, so the two differ
    assert deviation(s, model, model.plan(s.demo.action_point(), method=method))[0] > 0.02
    with pytest.raises(ModelError, match="no DMPs"):
        baseline_model.plan(p2, method="dmp")


def test_baseline_velocities_are_consistent_with_positions() -> None:
    s, model = learned("glue-pen")
    plan = model.plan(s.demo.action_point(), method="sequential-cartesian")
    a = plan.arms[model.tool_arm]
    step = plan.steps[0]
    inside = (plan.times > step.t_start + 0.05) & (plan.times < step.t_end - 0.05)
    fd = np.gradient(a.positions[:, 0], plan.times)
    assert np.allclose(fd[inside], a.linear_velocities[inside, 0], atol=2e-3)


def test_frame_overrides() -> None:
    s, _ = learned("glue-pen")
    model2 = ToolUseModel.learn(s.demo, frames={"mp1.after": "action", 0: "base"})
    assert model2.segments[-1].frame == "action" and model2.segments[0].frame == "base"
    assert model2.segments[0].frame_reason == "set by the user"
    p2 = Pose.from_xyz_rpy((0.8, 0.0, -0.06), (0.0, 0.0, 0.6))
    plan = model2.plan(p2)
    # the tool arm's goal now stays where it was demonstrated in the base frame
    end0 = pose_at(plan, model2.tool_arm, plan.steps[0].t_end)
    assert end0.distance_to(model2.segments[0].goal)[0] < 1e-3
    with pytest.raises(ValidationError, match="does not exist"):
        ToolUseModel.learn(s.demo, frames={"mp9": "base"})
    with pytest.raises(ValidationError, match="use one of"):
        ToolUseModel.learn(s.demo, frames={"mp0": "world"})


def test_multi_press_and_noisy_demos_learn_and_replay() -> None:
    s = synthetic_demo("glue-pen", press_cycles=2)
    model = ToolUseModel.learn(s.demo)
    assert [seg.phase for seg in model.segments].count("during") == 2
    dp, da = deviation(s, model, model.plan(s.demo.action_point()))
    assert dp <= 1e-3 and da <= 0.5
    noisy = synthetic_demo("tacker", noise=5e-4, chatter=True, seed=2, rate=60.0, jitter=0.3)
    m = ToolUseModel.learn(noisy.demo)
    plan = m.plan(noisy.demo.action_point())
    assert len(plan.steps) == len(noisy.segments)


def test_save_load_round_trip_is_exact(tmp_path) -> None:
    _, model = learned("tacker")
    path = model.save(tmp_path / "model.json")
    loaded = ToolUseModel.load(path)
    assert loaded.to_dict() == model.to_dict()
    p2 = Pose.from_xyz_rpy((0.7, 0.1, -0.05), (0.0, 0.0, -0.4))
    a, b = model.plan(p2), loaded.plan(p2)
    assert np.array_equal(a.times, b.times)
    for arm in ("left", "right"):
        for f in ("positions", "quaternions", "linear_velocities", "angular_velocities",
                  "gripper_command"):
            assert np.array_equal(getattr(a.arms[arm], f), getattr(b.arms[arm], f))
    data = json.loads(path.read_text())
    assert data["schema_version"] == 3 and data["tool"] == "tacker"
    assert data["tool_arm"] == "right" and data["button_arm"] == "left"
    assert '"weights"' in json.dumps(data["segments"][0]["dmp"])  # the DMP engine's layout


def test_bad_model_files(tmp_path) -> None:
    _, model = learned("glue-pen")
    data = model.to_dict()
    with pytest.raises(FileFormatError, match="does not exist"):
        ToolUseModel.load(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text(model.to_json()[:200])
    with pytest.raises(FileFormatError, match="truncated or corrupt"):
        ToolUseModel.load(bad)
    bad.write_text(json.dumps({**data, "schema_version": 99}))
    with pytest.raises(SchemaVersionError, match="schema_version 99"):
        ToolUseModel.load(bad)
    bad.write_text(json.dumps({**data, "kind": "plan"}))
    with pytest.raises(SchemaVersionError, match="not a 'model'"):
        ToolUseModel.load(bad)
    broken = dict(data)
    del broken["segments"]
    bad.write_text(json.dumps(broken))
    with pytest.raises(FileFormatError, match="segments"):
        ToolUseModel.load(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(FileFormatError, match="JSON object"):
        ToolUseModel.load(bad)


def test_save_is_atomic(tmp_path, monkeypatch) -> None:
    _, model = learned("glue-pen")
    path = model.save(tmp_path / "m.json")
    before = path.read_text()

    def boom(self):
        raise RuntimeError("disk full")

    monkeypatch.setattr(ToolUseModel, "to_json", boom)
    with pytest.raises(RuntimeError):
        model.save(path)
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]


def test_bad_plan_arguments() -> None:
    s, model = learned("glue-pen")
    p = s.demo.action_point()
    with pytest.raises(ValidationError, match="duration_scale"):
        model.plan(p, duration_scale=0.0)
    with pytest.raises(ValidationError, match="dt"):
        model.plan(p, dt=-1.0)
    with pytest.raises(ValidationError, match="method"):
        model.plan(p, method="rrt")
    with pytest.raises(ValidationError, match="Pose"):
        model.plan((0.7, 0.0, 0.0))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="start_poses"):
        model.plan(p, start_poses={"middle": p})
    with pytest.raises(ValidationError, match="method"):
        ToolUseModel.learn(s.demo, method="gmm")


def test_quaternion_sign_flips_and_left_tool_arm() -> None:
    from tooluse.demo import ArmRecording, Demonstration

    s = synthetic_demo("drill", tool_arm="left")
    d = s.demo
    rng = np.random.default_rng(0)
    arms = {}
    for arm, rec in d.arms.items():
        flips = np.where(rng.random(d.n_samples) < 0.3, -1.0, 1.0)[:, None]
        arms[arm] = ArmRecording(rec.positions, rec.quaternions * flips, rec.gripper,
                                 rec.gripper_command, rec.activation)
    flipped = Demonstration(d.times, arms, d.action_point_positions,
                            d.action_point_quaternions, d.tool, d.tool_arm)
    model = ToolUseModel.learn(flipped)
    assert model.tool_arm == "left" and model.segments[0].arm == "left"
    dp, da = deviation(s, model, model.plan(d.action_point()))
    assert dp <= 1e-3 and da <= 0.5


def test_low_rate_demo_with_very_short_segments() -> None:
    s = synthetic_demo("glue-pen", rate=12.0, dwell=0.05, press_time=0.2, move_time=0.15)
    model = ToolUseModel.learn(s.demo)  # motions of 3-4 samples are resampled for the DMP
    p2 = Pose.from_xyz_rpy((0.8, 0.0, -0.06), (0.0, 0.0, 0.4))
    plan = model.plan(p2)
    for step in plan.steps:
        if step.kind == "motion":
            goal = model.goal_for(step.segment_index, p2, model.start_poses)
            assert pose_at(plan, step.arm, step.t_end).distance_to(goal)[0] < 1e-3


@given(st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1))
@settings(max_examples=40)
def test_array_pose_helpers_match_pose(a: int, b: int) -> None:
    from tooluse.model import _compose, _distance

    ra, rb = np.random.default_rng(a), np.random.default_rng(b)
    pa = Pose(ra.uniform(-1, 1, 3), Rotation.random(random_state=a).as_quat())
    pb = Pose(rb.uniform(-1, 1, 3), Rotation.random(random_state=b).as_quat())
    ref = pa @ pb
    got = Pose(*_compose(pa.position, pa.quaternion, pb.position, pb.quaternion))
    dp, da = got.distance_to(ref)
    assert dp < 1e-12 and da < 1e-7
    d_ref = pa.distance_to(pb)
    d_got = _distance(pa.position, pa.quaternion, pb.position, pb.quaternion)
    assert abs(d_ref[0] - d_got[0]) < 1e-12 and abs(d_ref[1] - d_got[1]) < 1e-6


@pytest.mark.parametrize("tool", TOOLS)
def test_tool_arm_returning_to_neutral(tool: str) -> None:
    s = synthetic_demo(tool, tool_return=True)
    model = ToolUseModel.learn(s.demo)
    last = model.segments[-1]
    assert last.arm == model.tool_arm and last.frame == "start"
    dp, da = deviation(s, model, model.plan(s.demo.action_point()))
    assert dp <= 1e-3 and da <= 0.5
    plan = model.plan(Pose.from_xyz_rpy((0.78, 0.05, -0.06), (0.0, 0.0, 0.5)))
    end = plan.arms[model.tool_arm].pose(len(plan.times) - 1)
    assert end.distance_to(model.start_poses[model.tool_arm])[0] < 1e-3


def test_plan_quaternions_are_sign_continuous() -> None:
    _, model = learned("tacker")
    plan = model.plan(Pose.from_xyz_rpy((0.7, 0.1, -0.05), (0.0, 0.0, 2.5)))
    for arm in ("left", "right"):
        q = plan.arms[arm].quaternions
        assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0.0)


def test_auto_basis_reproduces_a_stop_and_go_segment() -> None:
    """Regression: 50 Fourier terms left ~17 mm of error on the teacher's multi-via-point
    approach; ``n_basis="auto"`` grows the basis until the segment is reproduced."""
    from scipy.spatial.transform import Rotation

    from tooluse.model import DEFAULT_FIT_TOLERANCE, _fit_pose_dmp, reproduction_error

    t = np.linspace(0.0, 8.0, 801)
    vias = np.array([[0.6, -0.2, 0.1], [0.7, 0.0, 0.0], [0.72, 0.05, -0.05], [0.6, 0.1, 0.05],
                     [0.65, 0.12, -0.1], [0.75, 0.0, 0.1], [0.6, -0.1, 0.0], [0.7, 0.1, 0.05],
                     [0.62, 0.0, -0.05], [0.7, -0.05, 0.0]])
    knots = np.linspace(0.0, 8.0, len(vias))
    pos = np.empty((len(t), 3))
    for k in range(len(vias) - 1):
        m = (t >= knots[k]) & (t <= knots[k + 1])
        u = (t[m] - knots[k]) / (knots[k + 1] - knots[k])
        s = 10 * u**3 - 15 * u**4 + 6 * u**5
        pos[m] = vias[k] + s[:, None] * (vias[k + 1] - vias[k])
    quat = Rotation.from_euler("z", (0.3 * np.sin(t))[:, None]).as_quat()
    fixed = _fit_pose_dmp(t, pos, quat, 50, DEFAULT_FIT_TOLERANCE)
    auto = _fit_pose_dmp(t, pos, quat, "auto", DEFAULT_FIT_TOLERANCE)
    err_fixed = reproduction_error(fixed, t, pos, quat)
    err_auto = reproduction_error(auto, t, pos, quat)
    assert err_fixed[0] > DEFAULT_FIT_TOLERANCE[0]  # the case that needs more terms
    assert err_auto[0] <= DEFAULT_FIT_TOLERANCE[0]
    assert err_auto[1] <= DEFAULT_FIT_TOLERANCE[1]
    assert auto.position.n_basis > 50


@pytest.mark.parametrize("jitter", [False, True])
def test_reproduction_error_equals_the_slerp_reference(jitter: bool) -> None:
    """The closed-form check (uniform demos) and the slerp one (jittered timestamps) both give
    what interpolating the rollout with scipy's Slerp gives."""
    from scipy.spatial.transform import Rotation, Slerp

    from tooluse.dmp import PoseDMP
    from tooluse.model import reproduction_error

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 2.0, 201)
    if jitter:
        t[1:-1] += rng.uniform(-2e-3, 2e-3, len(t) - 2)
    u = t / t[-1]
    pos = np.stack([0.3 * u, 0.1 * np.sin(3 * u), 0.05 * u**2], axis=1)
    quat = Rotation.from_rotvec(np.outer(np.sin(2 * u), [0.2, -0.1, 0.4])).as_quat()
    dmp = PoseDMP().fit(t, pos, quat)
    traj = dmp.rollout()
    tt = t - t[0]
    ref_pos = np.stack([np.interp(tt, traj.times, traj.positions[:, k]) for k in range(3)], axis=1)
    ref_q = Slerp(traj.times, Rotation.from_quat(traj.quaternions.copy()))(tt)
    ref = (
        float(np.max(np.linalg.norm(ref_pos - pos, axis=1))),
        float(np.max((ref_q.inv() * Rotation.from_quat(quat)).magnitude())),
    )
    got = reproduction_error(dmp, t, pos, quat)
    assert got[0] == pytest.approx(ref[0], rel=1e-9, abs=1e-12)
    assert got[1] == pytest.approx(ref[1], rel=1e-6, abs=1e-10)


def test_cached_and_fresh_models_plan_the_same() -> None:
    """Plans reuse each DMP's cached forced response; a freshly loaded model has none."""
    _, model = learned("glue-pen")
    p1 = Pose.from_xyz_rpy((0.7, 0.1, -0.05), (0.0, 0.0, 0.4))
    p2 = Pose.from_xyz_rpy((0.75, -0.05, 0.0), (0.0, 0.0, -0.3))
    model.plan(p1)  # fills the caches
    warm = model.plan(p2, duration_scale=1.5)
    warm_again = model.plan(p2, duration_scale=1.5)
    cold = ToolUseModel.from_dict(model.to_dict()).plan(p2, duration_scale=1.5)
    for arm in ("left", "right"):
        for name in ("positions", "quaternions", "linear_velocities", "angular_velocities"):
            a = getattr(warm.arms[arm], name)
            np.testing.assert_array_equal(a, getattr(warm_again.arms[arm], name))
            np.testing.assert_allclose(a, getattr(cold.arms[arm], name), rtol=0, atol=1e-12)


@given(st.integers(0, 2**32 - 2))
@settings(max_examples=25)
def test_compose_rows_equals_frames_compose(seed: int) -> None:
    from tooluse.frames import compose
    from tooluse.model import _compose_rows

    rng = np.random.default_rng(seed)
    pa, qa = rng.normal(size=3), Rotation.random(random_state=seed).as_quat()
    pb, qb = rng.normal(size=(7, 3)), Rotation.random(7, random_state=seed + 1).as_quat()
    p_ref, q_ref = compose(pa, qa, pb, qb)
    p, q = _compose_rows(pa, qa, pb, qb)
    np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(q, q_ref, rtol=0, atol=1e-14)
