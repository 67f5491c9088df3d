"""The follow-tool return rule: learn-time data, the blend, and the properties it promises."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.model import (
    DEFAULT_RELEASE_CLEARANCE,
    PHASE_SAMPLES,
    LearnedSegment,
    ToolUseModel,
)
from tooluse.model.return_rule import FORCED_RELEASE_FRACTION, ReleaseWeight, blend
from tooluse.plan import Plan
from tooluse.synthetic import SyntheticDemo, synthetic_demo

_CACHE: dict[tuple[str, float | None], tuple[SyntheticDemo, ToolUseModel]] = {}
FIELDS = ("positions", "quaternions", "linear_velocities", "angular_velocities",
          "gripper_command")


def learned(tool: str = "drill", r: float | None = None) -> tuple[SyntheticDemo, ToolUseModel]:
    if (tool, r) not in _CACHE:
        s = synthetic_demo(tool)
        _CACHE[tool, r] = (s, ToolUseModel.learn(s.demo, release_clearance=r))
    return _CACHE[tool, r]


def retreat(model: ToolUseModel) -> LearnedSegment:
    (seg,) = [s for s in model.segments if s.follow is not None]
    return seg


def rows_of(plan: Plan, index: int) -> np.ndarray:
    """Plan rows of the step replaying segment ``index`` (its boundary rows included)."""
    step = next(s for s in plan.steps if s.segment_index == index)
    return np.flatnonzero((plan.times >= step.t_start - 1e-12) & (plan.times <= step.t_end + 1e-12))


def demo_distance(s: SyntheticDemo, seg: LearnedSegment) -> tuple[np.ndarray, np.ndarray]:
    """Demo sample indices of ``seg`` and the hand's running-max distance from its start."""
    d = s.demo
    idx = np.flatnonzero((d.times >= seg.demo_t_start) & (d.times <= seg.demo_t_end))
    p = d.arms[seg.arm].positions[idx]
    return idx, np.maximum.accumulate(np.linalg.norm(p - p[0], axis=1))


def angle(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    return (Rotation.from_quat(qa).inv() * Rotation.from_quat(qb)).magnitude()


def action_frame_rollout(model: ToolUseModel, plan: Plan, seg: LearnedSegment, ap: Pose):
    """A, recomputed through the public PoseDMP/Pose API: the retreat's action-frame DMP from
    where the arm is (in P') to its demonstrated goal, mapped to the base frame by P'."""
    rows = rows_of(plan, seg.index)
    here = plan.arms[seg.arm].pose(rows[0])
    duration = plan.times[rows[-1]] - plan.times[rows[0]]
    assert seg.follow is not None
    traj = seg.follow.dmp.rollout(start=ap.inverse() @ here, goal=seg.follow.goal,
                                  duration=duration, dt=plan.metadata["dt"])
    assert len(traj.times) == len(rows)
    pos = ap.apply(traj.positions)
    quat = (ap.rotation * Rotation.from_quat(traj.quaternions)).as_quat()
    return rows, pos, quat


# --------------------------------------------------------------------------- learning
def test_learn_stores_the_follow_data_for_retreats_only() -> None:
    s, model = learned("drill")
    assert model.release_clearance == DEFAULT_RELEASE_CLEARANCE == 0.06
    assert model.can_follow_tool and model.default_return_rule == "follow-tool"
    for seg in model.segments:
        assert (seg.follow is not None) == (seg.phase == "after" and seg.frame != "action")
    seg = retreat(model)
    f = seg.follow
    assert f is not None and seg.label == "mp1.after" and seg.frame == "start"
    assert f.distance.shape == (PHASE_SAMPLES,) and f.distance[0] == 0.0
    assert np.all(np.diff(f.distance) >= 0.0)
    _, d = demo_distance(s, seg)
    assert f.distance[-1] == pytest.approx(d[-1], abs=1e-12)
    # the follow DMP lives in the action frame: its goal is the demo's end seen from P
    ap = s.demo.action_point()
    end = s.demo.arms[seg.arm].pose(int(np.searchsorted(s.demo.times, seg.demo_t_end)))
    dp, da = f.goal.distance_to(ap.inverse() @ end)
    assert dp < 1e-12 and da < 1e-7
    assert f.dmp.position.n_basis == seg.dmp.position.n_basis  # type: ignore[union-attr]
    # multi-press: the retreats between presses are learned in the action frame already
    multi = ToolUseModel.learn(synthetic_demo("glue-pen", press_cycles=3).demo)
    afters = [x for x in multi.segments if x.phase == "after"]
    assert len(afters) == 3 and [x.follow is not None for x in afters] == [False, False, True]


def test_release_clearance_from_argument_metadata_or_default() -> None:
    s = synthetic_demo("glue-pen")
    d = s.demo
    tagged = type(d)(d.times, d.arms, d.action_point_positions, d.action_point_quaternions,
                     d.tool, d.tool_arm, metadata={"release_clearance": 0.045})
    assert ToolUseModel.learn(tagged).release_clearance == 0.045
    assert ToolUseModel.learn(tagged, release_clearance=0.08).release_clearance == 0.08
    assert ToolUseModel.learn(d).release_clearance == DEFAULT_RELEASE_CLEARANCE
    for bad in (0.0, -0.01, 1.0, 2.5, math.nan, math.inf, "far", True):
        with pytest.raises(ValidationError, match="release_clearance must be a finite"):
            ToolUseModel.learn(d, release_clearance=bad)  # type: ignore[arg-type]
    wrong = type(d)(d.times, d.arms, d.action_point_positions, d.action_point_quaternions,
                    d.tool, d.tool_arm, metadata={"release_clearance": 60})
    with pytest.raises(ValidationError, match=r"demo.metadata\['release_clearance'\].*60"):
        ToolUseModel.learn(wrong)


def test_bad_return_rule() -> None:
    s, model = learned("drill")
    with pytest.raises(ValidationError, match="return_rule must be one of"):
        model.plan(s.demo.action_point(), return_rule="teleport")


# --------------------------------------------------------------------------- replay
def test_at_the_seen_action_point_follow_tool_equals_base() -> None:
    s, model = learned("drill")
    ap = s.demo.action_point()
    follow, base = model.plan(ap), model.plan(ap, return_rule="base")
    assert follow.metadata["return_rule"] == "follow-tool"
    assert follow.metadata["release_clearance"] == 0.06
    assert base.metadata["return_rule"] == "base" and base.metadata["release_clearance"] is None
    np.testing.assert_array_equal(follow.times, base.times)
    arm = retreat(model).arm
    for a in ("left", "right"):
        fa, ba = follow.arms[a], base.arms[a]
        # the DMP is SE(3)-equivariant: both rollouts agree up to the fits' round-off
        np.testing.assert_allclose(fa.positions, ba.positions, rtol=0, atol=1e-8)
        assert angle(fa.quaternions, ba.quaternions).max() < 1e-8
        np.testing.assert_allclose(fa.linear_velocities, ba.linear_velocities, rtol=0, atol=1e-7)
        np.testing.assert_allclose(fa.angular_velocities, ba.angular_velocities, rtol=0,
                                   atol=1e-7)
        if a != arm:
            for f in FIELDS:
                np.testing.assert_array_equal(getattr(fa, f), getattr(ba, f))


@pytest.mark.parametrize("shift, yaw", [((0.15, 0.0, 0.0), 0.0), ((0.0, -0.15, 0.02), 0.0),
                                        ((0.08, 0.1, 0.0), 0.6)])
def test_the_return_follows_the_tool_then_goes_home(shift, yaw) -> None:
    s, model = learned("drill")
    seg = retreat(model)
    ap = s.demo.action_point()
    moved = Pose.from_xyz_rpy(shift, (0.0, 0.0, yaw))
    p2 = Pose(ap.position + moved.position, (moved.rotation * ap.rotation).as_quat())
    follow, base = model.plan(p2), model.plan(p2, return_rule="base")
    step = next(x for x in follow.steps if x.segment_index == seg.index)
    rows = rows_of(follow, seg.index)
    # where the demonstrated hand is still within r of where it left the button, the plan is
    # the demonstration rigidly moved with the tool (to the DMP's fit accuracy)
    idx, d = demo_distance(s, seg)
    near = idx[d <= 0.9 * model.release_clearance]
    u = (s.demo.times[near] - seg.demo_t_start) / (seg.demo_t_end - seg.demo_t_start)
    t = step.t_start + u * (step.t_end - step.t_start)
    tool_move = p2 @ ap.inverse()
    rec = s.demo.arms[seg.arm]
    want_p = tool_move.apply(rec.positions[near])
    want_q = (tool_move.rotation * Rotation.from_quat(rec.quaternions[near])).as_quat()
    pos, quat, _ = follow.sample(seg.arm, t)
    assert np.linalg.norm(pos - want_p, axis=1).max() < 1e-3
    assert np.degrees(angle(quat, want_q).max()) < 0.5
    # ... which the base-frame rollout alone does not do: next to the button it is already
    # heading for the old path (measured 100-135 mm off for these moves)
    bpos, _, _ = base.sample(seg.arm, t)
    assert np.linalg.norm(bpos - want_p, axis=1).max() > 0.05
    # starts exactly where the arm is and ends exactly where the base return ends: the
    # arm's start pose
    a, b = follow.arms[seg.arm], base.arms[seg.arm]
    np.testing.assert_array_equal(a.positions[rows[0]], b.positions[rows[0]])
    np.testing.assert_array_equal(a.positions[rows[-1]], b.positions[rows[-1]])
    np.testing.assert_array_equal(a.quaternions[rows[-1]], b.quaternions[rows[-1]])
    end = a.pose(rows[-1])
    assert end.distance_to(model.start_poses[seg.arm])[0] < 1e-3
    # only the retreat changes
    before = follow.times < step.t_start
    for f in FIELDS:
        for arm in ("left", "right"):
            np.testing.assert_array_equal(getattr(follow.arms[arm], f)[before],
                                          getattr(base.arms[arm], f)[before])


def test_rows_are_the_action_frame_rollout_while_w_is_one() -> None:
    _, model = learned("glue-pen")
    seg = retreat(model)
    p2 = Pose.from_xyz_rpy((0.80, 0.10, -0.04), (0.0, 0.0, 0.6))
    plan, base = model.plan(p2), model.plan(p2, return_rule="base")
    rows, pos, quat = action_frame_rollout(model, plan, seg, p2)
    assert seg.follow is not None
    w, _ = ReleaseWeight(seg.follow.distance, model.release_clearance or 0.0)(
        np.linspace(0.0, 1.0, len(rows)))
    one, zero = w == 1.0, w == 0.0
    assert one.sum() > 10 and zero.sum() > 10 and np.all(np.diff(w) <= 0.0)
    a = plan.arms[seg.arm]
    assert np.abs(a.positions[rows[one]] - pos[one]).max() < 1e-9
    assert angle(a.quaternions[rows[one]], quat[one]).max() < 1e-9
    assert np.abs(a.positions[rows[~one]] - pos[~one]).max() > 1e-3  # then it leaves A
    for f in ("positions", "quaternions", "linear_velocities", "angular_velocities"):
        np.testing.assert_array_equal(getattr(a, f)[rows[zero]],
                                      getattr(base.arms[seg.arm], f)[rows[zero]])


@given(st.sampled_from(["drill", "glue-pen", "tacker"]), st.floats(-0.2, 0.2),
       st.floats(-0.2, 0.2), st.floats(-40.0, 40.0))
@settings(max_examples=15)
def test_follow_tool_properties_for_random_action_points(tool, dx, dy, yaw_deg) -> None:
    """For any P' (+-0.2 m, +-40 deg): while the demonstrated hand is within r of the button
    the return is the tool-relative rollout A (to 1e-9 m), w never increases, and the return
    starts where the arm is and ends exactly where the base return ends."""
    s, model = learned(tool)
    seg = retreat(model)
    ap = s.demo.action_point()
    p2 = Pose.from_xyz_rpy(ap.position + np.array([dx, dy, 0.0]),
                           (0.0, 0.0, 0.1 + math.radians(yaw_deg)))
    plan, base = model.plan(p2), model.plan(p2, return_rule="base")
    rows, pos, quat = action_frame_rollout(model, plan, seg, p2)
    assert seg.follow is not None
    u = np.linspace(0.0, 1.0, len(rows))
    w, _ = ReleaseWeight(seg.follow.distance, model.release_clearance or 0.0)(u)
    d = np.interp(u, np.linspace(0.0, 1.0, PHASE_SAMPLES), seg.follow.distance)
    r = model.release_clearance
    assert np.all(np.diff(w) <= 0.0) and np.all((w >= 0.0) & (w <= 1.0))
    near = d <= r - 1e-6
    assert np.all(w[near] == 1.0) and np.all(w[d >= 2 * r + 1e-6] == 0.0)
    a = plan.arms[seg.arm]
    assert np.linalg.norm(a.positions[rows[near]] - pos[near], axis=1).max() < 1e-9
    assert angle(a.quaternions[rows[near]], quat[near]).max() < 1e-9
    # the boundary row is where the previous segment left the arm, in both rules
    np.testing.assert_array_equal(a.positions[rows[0]], base.arms[seg.arm].positions[rows[0]])
    np.testing.assert_array_equal(a.quaternions[rows[0]], base.arms[seg.arm].quaternions[rows[0]])
    for f in ("positions", "quaternions"):
        np.testing.assert_array_equal(getattr(a, f)[-1], getattr(base.arms[seg.arm], f)[-1])


def test_velocities_are_the_derivatives_of_the_blended_path() -> None:
    """Central differences of the plan converge to its velocities at second order."""
    s, model = learned("drill")
    seg = retreat(model)
    p2 = Pose.from_xyz_rpy(s.action_point.position + np.array([0.1, -0.1, 0.0]), (0, 0, 0.8))
    errors = []
    for dt in (0.004, 0.001):
        plan = model.plan(p2, dt=dt)
        rows = rows_of(plan, seg.index)
        t, a = plan.times[rows], plan.arms[seg.arm]
        fd = (a.positions[rows[2:]] - a.positions[rows[:-2]]) / (t[2:] - t[:-2])[:, None]
        rot = Rotation.from_quat(a.quaternions[rows])
        wfd = (rot[2:] * rot[:-2].inv()).as_rotvec() / (t[2:] - t[:-2])[:, None]
        errors.append((np.abs(fd - a.linear_velocities[rows[1:-1]]).max(),
                       np.abs(wfd - a.angular_velocities[rows[1:-1]]).max()))
    (lin0, ang0), (lin1, ang1) = errors
    assert lin1 < lin0 / 10 and ang1 < ang0 / 10  # 16x expected for second order
    assert lin1 < 5e-3 and ang1 < 2e-2


def test_forced_release_when_the_hand_never_gets_2r_away() -> None:
    s, model = learned("drill", r=0.4)  # the demonstrated hand gets ~0.48 m away: < 2 r
    seg = retreat(model)
    assert seg.follow is not None
    weight = ReleaseWeight(seg.follow.distance, 0.4)
    assert weight.forced
    u = np.linspace(0.0, 1.0, 401)
    w, dw = weight(u)
    assert w[-1] == 0.0 and dw[-1] == 0.0 and np.all(np.diff(w) <= 0.0)
    assert np.all(w[u <= 1.0 - FORCED_RELEASE_FRACTION][:50] == 1.0)
    p2 = Pose.from_xyz_rpy(s.action_point.position + np.array([0.1, 0.05, 0.0]), (0, 0, 0.4))
    plan, base = model.plan(p2), model.plan(p2, return_rule="base")
    a, b = plan.arms[seg.arm], base.arms[seg.arm]
    np.testing.assert_array_equal(a.positions[-1], b.positions[-1])
    np.testing.assert_array_equal(a.quaternions[-1], b.quaternions[-1])
    assert not ReleaseWeight(seg.follow.distance, 0.06).forced


def test_baselines_keep_start_and_goal_only() -> None:
    _, model = learned("drill")
    p2 = Pose.from_xyz_rpy((0.8, 0.05, -0.05), (0.0, 0.0, 0.5))
    for method in ("sequential-cartesian", "sequential-joint"):
        a = model.plan(p2, method=method, return_rule="follow-tool")
        b = model.plan(p2, method=method, return_rule="base")
        c = model.plan(p2, method=method)
        assert a.metadata["return_rule"] == b.metadata["return_rule"] == "base"
        for arm in ("left", "right"):
            for f in FIELDS:
                np.testing.assert_array_equal(getattr(a.arms[arm], f), getattr(b.arms[arm], f))
                np.testing.assert_array_equal(getattr(a.arms[arm], f), getattr(c.arms[arm], f))


# --------------------------------------------------------------------------- the blend itself
def _rotations(t: np.ndarray, q0: Rotation, rate: np.ndarray, wobble: float) -> tuple[
    np.ndarray, np.ndarray
]:
    """Smooth test orientations R(t) = Exp(t rate + wobble sin t) q0 and their spatial rates."""
    rv = np.outer(t, rate) + wobble * np.outer(np.sin(3 * t), [0.3, -0.2, 0.5])
    rot = Rotation.from_rotvec(rv) * q0
    h = 1e-6
    rp = Rotation.from_rotvec(np.outer(t + h, rate) + wobble * np.outer(np.sin(3 * (t + h)),
                                                                         [0.3, -0.2, 0.5])) * q0
    rm = Rotation.from_rotvec(np.outer(t - h, rate) + wobble * np.outer(np.sin(3 * (t - h)),
                                                                         [0.3, -0.2, 0.5])) * q0
    omega = (rp * rm.inv()).as_rotvec() / (2 * h)
    return rot.as_quat(), omega


@pytest.mark.parametrize("offset_deg", [1e-5, 3.0, 90.0, 160.0])
def test_blend_rates_match_finite_differences(offset_deg: float) -> None:
    """The closed-form angular velocity of slerp(b, a, w(t)) (left Jacobians) agrees with
    central differences of the blended quaternions, for small and large angles between a
    and b (the series branches and the general ones)."""
    rng = np.random.default_rng(1)
    q0 = Rotation.from_quat(rng.normal(size=4))
    qa0 = Rotation.from_rotvec(math.radians(offset_deg) * np.array([0.6, 0.0, 0.8])) * q0
    out = []
    for n in (2001, 8001):
        t = np.linspace(0.0, 1.0, n)
        w = 1.0 - (10 * t**3 - 15 * t**4 + 6 * t**5)
        wdot = -(30 * t**2 - 60 * t**3 + 30 * t**4)
        qa, oa = _rotations(t, qa0, np.array([0.2, 0.1, -0.3]), 0.2)
        qb, ob = _rotations(t, q0, np.array([-0.1, 0.4, 0.2]), 0.1)
        pa, pb = np.outer(t, [1.0, 0, 0]), np.outer(t * t, [0, 1.0, 0])
        va, vb = np.tile([1.0, 0, 0], (n, 1)), np.outer(2 * t, [0, 1.0, 0])
        pos, vel, quat, omega = blend(t, w, wdot, (pa, va, qa, oa), (pb, vb, qb, ob))
        rot = Rotation.from_quat(quat)
        wfd = (rot[2:] * rot[:-2].inv()).as_rotvec() / (t[2:] - t[:-2])[:, None]
        vfd = (pos[2:] - pos[:-2]) / (t[2:] - t[:-2])[:, None]
        out.append((np.abs(wfd - omega[1:-1]).max(), np.abs(vfd - vel[1:-1]).max()))
        # the ends are a's and b's, bit for bit
        np.testing.assert_array_equal(quat[0], qa[0] if qa[0] @ qb[0] >= 0 else -qa[0])
        np.testing.assert_array_equal(quat[-1], qb[-1])
        np.testing.assert_array_equal(omega[-1], ob[-1])
        # the slerp: the blended rotation is w of the way from b to a
        mid = n // 3
        rel_ab = (Rotation.from_quat(qb[mid]).inv() * Rotation.from_quat(qa[mid])).magnitude()
        rel_b = (Rotation.from_quat(qb[mid]).inv() * rot[mid]).magnitude()
        assert rel_b == pytest.approx(w[mid] * rel_ab, rel=1e-9, abs=1e-12)
    (w0, v0), (w1, v1) = out
    assert w1 < 1e-5 and v1 < 1e-5
    assert w1 <= w0 / 8 + 1e-12 and v1 <= v0 / 8 + 1e-12
