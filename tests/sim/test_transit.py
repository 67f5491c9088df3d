"""Replanning in the executor: collision-free joint transits, the plan's clock while a
transit runs, judging arrival before the next step, and resuming a sweep."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse._schema import ARMS
from tooluse.errors import ValidationError
from tooluse.sim import executor as ex
from tooluse.sim.collision import build_collision_model
from tooluse.sim.plan_check import (
    Transit,
    evaluate_sweep,
    plan_clock,
    schedule,
    sweep,
    transit_for,
)
from tooluse.sim.robot import NEUTRAL_Q
from tooluse.sim.scene import build_scene
from tooluse.sim.teacher import seen_action_point, teaching_script
from tooluse.sim.transit import (
    RESOLUTION,
    JointPathPlanner,
    path_at,
    path_lengths,
    peak_joint_speed,
)

TOOL = "drill"


@pytest.fixture(scope="module")
def scene():
    return build_scene(TOOL, "right", seen_action_point(TOOL))


@pytest.fixture(scope="module")
def plan(scene):
    neutral = {arm: scene.neutral_pose(arm) for arm in ARMS}
    return teaching_script(TOOL, seen_action_point(TOOL), neutral, seed=0).plan


@pytest.fixture(scope="module")
def swept(scene, plan):
    opt = ex.ExecutorOptions.noreplan()
    dt = 1.0 / opt.control_rate
    n = int(np.floor((plan.duration + opt.settle_time) / dt + 1e-9)) + 1
    sched = schedule(plan, n, dt)
    q0 = {arm: np.asarray(scene.neutral_q[arm], dtype=float) for arm in ARMS}
    result = sweep(plan, sched, ex.make_solvers(scene, opt), q0, posture=True)
    return sched, result, q0


# ------------------------------------------------------------------ the planner
def _blocked_pair(planner: JointPathPlanner, rng: np.random.Generator):
    """Two valid configurations of the button arm whose straight line is not valid."""
    lo, hi = planner.lower, planner.upper
    base = NEUTRAL_Q[planner.arm]
    for _ in range(400):
        a = np.clip(base + rng.normal(0.0, 0.6, 7), lo, hi)
        b = np.clip(base + rng.normal(0.0, 0.6, 7), lo, hi)
        planner._floor = {}
        if planner.valid(a) and planner.valid(b) and not planner.edge_valid(a, b):
            return a, b
    raise AssertionError("no blocked pair found")


def test_the_planner_goes_around_what_the_straight_line_goes_through(scene) -> None:
    cm = build_collision_model(scene)
    arm = scene.button_arm
    planner = JointPathPlanner(cm, arm, NEUTRAL_Q[scene.tool_arm])
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(3):
        a, b = _blocked_pair(planner, rng)
        path = planner.plan(a, b, np.random.default_rng(1))
        if path is None:
            continue
        found += 1
        np.testing.assert_array_equal(path[0], a)
        np.testing.assert_array_equal(path[-1], b)
        assert len(path) >= 3  # not the straight line, which is blocked
        # every configuration along it, at half the planner's own resolution, keeps the
        # margins the planner was asked to keep
        planner._floor = {cls: d - 1e-6 for cls, (d, _m) in planner.clearance_by_class(a).items()}
        for p, q in itertools.pairwise(path):
            n = int(np.ceil(np.max(np.abs(q - p)) / (RESOLUTION / 2)))
            for i in range(n + 1):
                assert planner.valid(p + (q - p) * (i / n))
    assert found >= 2


def test_the_planner_is_deterministic_for_a_seed(scene) -> None:
    cm = build_collision_model(scene)
    planner = JointPathPlanner(cm, scene.button_arm, NEUTRAL_Q[scene.tool_arm])
    a, b = _blocked_pair(planner, np.random.default_rng(3))
    one = planner.plan(a, b, np.random.default_rng(5))
    two = planner.plan(a, b, np.random.default_rng(5))
    assert (one is None) == (two is None)
    if one is not None:
        np.testing.assert_array_equal(one, two)


def test_the_planner_refuses_a_goal_inside_a_margin(scene) -> None:
    cm = build_collision_model(scene)
    arm = scene.button_arm
    planner = JointPathPlanner(cm, arm, NEUTRAL_Q[scene.tool_arm])
    rng = np.random.default_rng(11)
    for _ in range(500):
        q = np.clip(NEUTRAL_Q[arm] + rng.normal(0.0, 0.8, 7), planner.lower, planner.upper)
        if not planner.valid_goal(q):
            break
    else:
        raise AssertionError("no configuration inside a margin found")
    assert planner.plan(NEUTRAL_Q[arm], q, np.random.default_rng(0)) is None


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.floats(-2.0, 2.0), min_size=7, max_size=7), min_size=2,
                max_size=6), st.floats(0.0, 1.0))
def test_path_at_runs_from_the_first_to_the_last_waypoint(points, s) -> None:
    path = np.array(points)
    lengths = path_lengths(path)
    np.testing.assert_allclose(path_at(path, lengths, 0.0), path[0])
    np.testing.assert_allclose(path_at(path, lengths, 1.0), path[-1])
    q = path_at(path, lengths, s)
    assert q.shape == (7,) and np.all(np.isfinite(q))
    # the point lies on the path: within the bounding box of the waypoints
    assert np.all(q >= path.min(axis=0) - 1e-9) and np.all(q <= path.max(axis=0) + 1e-9)


def test_peak_speed_of_a_straight_move_is_the_minimum_jerk_peak() -> None:
    path = np.array([np.zeros(7), np.array([1.0, 0.5, 0, 0, 0, 0, -2.0])])
    np.testing.assert_allclose(peak_joint_speed(path, 2.0),
                               1.875 * np.abs(path[1]) / 2.0)


# ------------------------------------------------------------------ the plan's clock
def test_without_delays_the_plan_clock_is_the_executor_clock() -> None:
    ticks = np.arange(100) * 0.01
    assert plan_clock(ticks) is ticks
    tr = Transit("left", 1, 0.2, 0.4, 0.1)
    assert plan_clock(ticks, (tr,)) is ticks


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 0.4), st.floats(0.05, 0.3), st.floats(0.01, 1.0))
def test_a_delay_stretches_the_transit_and_shifts_what_follows(t0, span, delay) -> None:
    ticks = np.arange(0, 2.5, 0.01)
    tr = Transit("left", 1, t0, t0 + span, 0.1, delay)
    p = plan_clock(ticks, (tr,))
    assert np.all(np.diff(p) >= -1e-12)
    before = ticks <= t0
    np.testing.assert_allclose(p[before], ticks[before])
    after = ticks >= t0 + span + delay
    np.testing.assert_allclose(p[after], ticks[after] - delay, atol=1e-12)
    inside = (ticks > t0) & (ticks < t0 + span + delay)
    assert np.all((p[inside] >= t0 - 1e-12) & (p[inside] <= t0 + span + 1e-12))


# ------------------------------------------------------------------ transits and sweeps
def test_transit_for_keeps_the_path_near_both_ends(plan, swept) -> None:
    sched, _result, _q0 = swept
    arm = plan.tool_arm
    step = next(i for i, s in enumerate(plan.steps) if s.arm == arm and s.kind != "hold")
    inside = np.flatnonzero(sched.arm_step[arm] == step)
    pos = sched.targets[arm][0][inside]
    radius = 0.3 * float(np.max(np.linalg.norm(pos - pos[0], axis=1)))
    tr = transit_for(plan, sched, arm, step, radius)
    assert tr is not None
    assert plan.steps[step].t_start <= tr.t_start < tr.t_end <= plan.steps[step].t_end
    times = sched.plan_times[inside]
    kept = (times < tr.t_start) | (times >= tr.t_end)
    near = (np.linalg.norm(pos - pos[0], axis=1) <= radius) | (
        np.linalg.norm(pos - pos[-1], axis=1) <= radius)
    assert np.all(near[times < tr.t_start])
    assert np.all(np.linalg.norm(pos[times >= tr.t_end] - pos[-1], axis=1) <= radius)
    assert kept.any()
    # a radius that holds the whole step needs no transit; a hold never gets one
    assert transit_for(plan, sched, arm, step, 10.0) is None
    hold = next(i for i, s in enumerate(plan.steps) if s.kind == "hold")
    assert transit_for(plan, sched, plan.steps[hold].arm, hold, 0.01) is None


def test_a_resumed_sweep_is_the_sweep_from_the_start(scene, plan, swept) -> None:
    sched, result, q0 = swept
    opt = ex.ExecutorOptions.noreplan()
    for k in (1, len(sched.tick_times) // 3, 2 * len(sched.tick_times) // 3):
        again = sweep(plan, sched, ex.make_solvers(scene, opt), q0, posture=True,
                      resume=(result, k))
        for arm in ARMS:
            assert again.commands[arm].tobytes() == result.commands[arm].tobytes()
            assert again.position_error[arm].tobytes() == result.position_error[arm].tobytes()
        assert again.infeasible == result.infeasible
    with pytest.raises(ValidationError, match="resume tick"):
        sweep(plan, sched, ex.make_solvers(scene, opt), q0, resume=(result, 0))


def test_arrival_is_judged_before_the_arms_next_step(scene, plan, swept) -> None:
    sched, result, _q0 = swept
    cm = build_collision_model(scene)
    assert evaluate_sweep(plan, sched, result, cm, arrival="step-end").ok
    # the button arm lags 20 mm at the end of its first motion, then catches up
    arm = scene.button_arm
    step = next(i for i, s in enumerate(plan.steps) if s.arm == arm and s.kind != "hold")
    k_end = int(np.flatnonzero(sched.arm_step[arm] == step)[-1])
    later = np.flatnonzero(sched.arm_step[arm][k_end + 1:] >= 0)
    assert len(later) and later[0] > 1, "the step must be followed by a wait"
    lagging = _with_error(result, arm, range(k_end, k_end + 1), 0.02)
    strict = evaluate_sweep(plan, sched, lagging, cm, arrival="step-end")
    assert strict.reason == "unreachable" and strict.untracked == (arm, step)
    assert evaluate_sweep(plan, sched, lagging, cm, arrival="before-next-step").ok
    # still 20 mm off when it must move on: refused either way, naming the step
    k_next = k_end + int(later[0])
    stuck = _with_error(result, arm, range(k_end, k_next + 1), 0.02)
    waiting = evaluate_sweep(plan, sched, stuck, cm, arrival="before-next-step")
    assert waiting.reason == "unreachable" and waiting.untracked == (arm, step)
    assert plan.steps[step].label in waiting.message
    with pytest.raises(ValidationError, match="arrival"):
        evaluate_sweep(plan, sched, result, cm, arrival="late")


def _with_error(result, arm: str, ticks: range, error: float):  # type: ignore[no-untyped-def]
    import dataclasses

    perr = {a: v.copy() for a, v in result.position_error.items()}
    perr[arm][list(ticks)] = error
    return dataclasses.replace(result, position_error=perr)


def test_executor_options_name_their_replanning() -> None:
    assert ex.ExecutorOptions().arrival == "before-next-step"
    assert ex.ExecutorOptions().transit == "joint"
    old = ex.ExecutorOptions.for_execution("aware-noreplan")
    assert (old.arrival, old.transit) == ("step-end", "none")
    assert old.collision_avoidance and old.check_plan
    with pytest.raises(ValidationError, match="arrival"):
        ex.ExecutorOptions(arrival="soon")
    with pytest.raises(ValidationError, match="transit"):
        ex.ExecutorOptions(transit="fly")
    assert set(ex.EXECUTIONS) == {"aware", "aware-noreplan", "paper"}


def test_transit_radii_come_from_the_tool(scene) -> None:
    from tooluse.sim.collision import tool_radius
    from tooluse.sim.plan_check import FINGER_ZONE

    radii = ex.transit_radii(scene)
    r = tool_radius(scene.tool_spec)
    assert radii == sorted(radii, reverse=True)
    assert radii[0] == pytest.approx(max(r, FINGER_ZONE)) and radii[-1] == FINGER_ZONE


def test_transit_delay_keeps_the_joints_within_the_speed_fraction() -> None:
    path = np.array([np.zeros(7), np.array([0, 0, 0, 0, 3.0, 0, 0])])
    tr = Transit("left", 1, 1.0, 1.5, 0.1)
    delay = ex.transit_delay(tr, path, 0.01)
    assert delay > 0 and abs(delay / 0.01 - round(delay / 0.01)) < 1e-9
    slow = Transit("left", 1, 1.0, 1.5 + delay, 0.1)
    peak = peak_joint_speed(path, slow.t_end - slow.t_start)
    assert np.all(peak <= ex.TRANSIT_SPEED_FRACTION * ex.VELOCITY_LIMITS + 1e-9)
    assert ex.transit_delay(tr, np.stack([np.zeros(7), np.full(7, 1e-3)]), 0.01) == 0.0


# ------------------------------------------------------------------ the wider rules
def test_executor_options_name_the_wider_replanning() -> None:
    opt = ex.ExecutorOptions()
    assert (opt.replan_on, opt.transit_goals, opt.transit_close) == \
        ("untracked", "plain", "tracking")
    before = ex.ExecutorOptions(replan_on="unreachable", transit_goals="aware",
                                transit_close="fingers")
    assert before.transit == "joint" and before.arrival == "before-next-step"
    assert set(ex.REPLAN_ON) == {"unreachable", "untracked"}
    assert set(ex.TRANSIT_CLOSE) == {"fingers", "tracking"}
    for field, bad in (("replan_on", "always"), ("transit_goals", "any"),
                       ("transit_close", "touch")):
        with pytest.raises(ValidationError, match=field):
            ex.ExecutorOptions(**{field: bad})  # type: ignore[arg-type]


def test_the_untracked_step_is_named_behind_a_collision(scene, plan, swept) -> None:
    import dataclasses

    sched, result, _q0 = swept
    cm = build_collision_model(scene)
    arm = scene.button_arm
    step = next(i for i, s in enumerate(plan.steps) if s.arm == arm and s.kind != "hold")
    ks = np.flatnonzero(sched.arm_step[arm] == step)
    lagging = _with_error(result, arm, range(int(ks[-1]), int(ks[-1]) + 1), 0.02)
    # a configuration of the button arm inside the tool arm's body, some ticks later
    planner = JointPathPlanner(cm, arm, result.commands[scene.tool_arm][int(ks[-1]) + 8])
    rng = np.random.default_rng(2)
    for _ in range(2000):
        q = np.clip(NEUTRAL_Q[arm] + rng.normal(0.0, 1.0, 7), planner.lower, planner.upper)
        if min(d for d, _m in planner.clearance_by_class(q).values()) < -0.005:
            break
    else:
        raise AssertionError("no colliding configuration found")
    cmds = {a: v.copy() for a, v in lagging.commands.items()}
    cmds[arm][int(ks[-1]) + 1: int(ks[-1]) + 12] = q
    both = dataclasses.replace(lagging, commands=cmds)
    check = evaluate_sweep(plan, sched, both, cm, arrival="step-end")
    assert check.reason == "predicted_collision"  # the collision is still what is reported
    assert check.untracked == (arm, step)  # and the step that cannot be tracked is named
    assert evaluate_sweep(plan, sched, result, cm, arrival="step-end").untracked is None


def test_a_planner_for_the_approach_keeps_the_approach_margins(scene) -> None:
    from tooluse.sim.collision import FINGER_TOOL_MARGIN

    cm = build_collision_model(scene)
    arm = scene.button_arm
    free = JointPathPlanner(cm, arm, NEUTRAL_Q[scene.tool_arm])
    near = JointPathPlanner(cm, arm, NEUTRAL_Q[scene.tool_arm], phase="approach")
    assert (free.phase, near.phase) == ("free", "approach")
    q = NEUTRAL_Q[arm]
    cm.set_state({arm: q, scene.tool_arm: NEUTRAL_Q[scene.tool_arm]}, None)
    expect = {c.pair_class: (c.distance, c.margin) for c in cm.clearances(arm, "approach")}
    assert near.clearance_by_class(q) == expect
    # the approach margins: the fingers' to the tool's body, which the free ones do not have
    assert FINGER_TOOL_MARGIN in {ps.margin for ps in cm.pair_sets(arm, "approach")}
    assert FINGER_TOOL_MARGIN not in {ps.margin for ps in cm.pair_sets(arm, "free")}


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-1e-4, 1e-4), min_size=7, max_size=7),
       st.integers(0, 6), st.sampled_from([-1, 1]))
def test_plain_goals_are_projected_into_the_joint_range(offsets, joint, side) -> None:
    from tooluse.frames import Pose
    from tooluse.sim.ik import IKResult, shared_solver
    from tooluse.sim.plan_check import _plain_goals

    scene_ = _SCENE.get("s") or _SCENE.setdefault("s", build_scene(TOOL, "right"))
    ik = ex._aware_solver(scene_, ex.ExecutorOptions(), scene_.button_arm)
    lo, hi = ik._joint_range()
    # a candidate just past one joint stop (the QP's numerical tolerance), others inside
    q = np.clip(NEUTRAL_Q[ik.arm] + np.asarray(offsets), lo, hi)
    q[joint] = (hi if side > 0 else lo)[joint] + side * 1e-6
    plain = shared_solver(ik.arm)
    p, m = plain.fk_arrays(q)
    from scipy.spatial.transform import Rotation

    pose = Pose(p.copy(), Rotation.from_matrix(m).as_quat())
    inside = IKResult(np.clip(q, lo, hi), 0.0, 0.0, 1)
    out = _plain_goals(ik, pose, q, None, plain.solve_robust(pose, None),
                       [IKResult(q.copy(), 0.0, 0.0, 1), inside])
    assert len(out) == 2 + 2  # the candidates, plain IK from the command and from neutral
    for res in out:
        assert np.all(res.q >= lo) and np.all(res.q <= hi)
    np.testing.assert_array_equal(out[0].q, inside.q)  # projected onto the stop
    assert out[0].position_error < 1e-5 and out[0].converged
    assert out[1] is inside  # a candidate inside the range is kept as it is


_SCENE: dict[str, object] = {}


# ------------------------------------------------------------------ time scaling
def test_saturated_ticks_are_those_at_a_velocity_limit(plan, swept) -> None:
    import dataclasses

    from tooluse.sim.ik import VELOCITY_LIMITS
    from tooluse.sim.plan_check import saturated_ticks

    sched, result, _q0 = swept
    base = saturated_ticks(sched, result, VELOCITY_LIMITS)
    arm = "right"  # the tool arm: its commands stay below the limits in this plan
    cart = np.flatnonzero((sched.joint_step[arm] < 0) & ~base)
    k = int(cart[len(cart) // 2])
    assert not base[k:k + 5].any()
    cmds = {a: v.copy() for a, v in result.commands.items()}
    step = VELOCITY_LIMITS * sched.dt
    cmds[arm][k:, 4] += step[4]  # one tick at w0's limit
    cmds[arm][k + 3:, 0] += 0.9 * step[0]  # one below s0's
    sat = saturated_ticks(sched, dataclasses.replace(result, commands=cmds), VELOCITY_LIMITS)
    assert np.flatnonzero(sat & ~base).tolist() == [k]
    assert np.all(sat[base])


def test_time_scaling_leaves_a_plan_that_never_saturates_as_it_is(scene, plan, swept) -> None:
    import dataclasses

    sched, result, q0 = swept
    cm = build_collision_model(scene)
    check = evaluate_sweep(plan, sched, result, cm, arrival="before-next-step")
    opt = ex.ExecutorOptions(time_scaling="saturation")
    # the commands held still from the first tick: nothing saturates
    still = {a: np.repeat(v[:1], len(v), axis=0) for a, v in result.commands.items()}
    calm = dataclasses.replace(result, commands=still)
    out = ex._slow_saturated(scene, plan, opt, q0, cm, sched, calm, check)
    assert out[0] is sched and out[1] is calm and out[2] is check
    with pytest.raises(ValidationError, match="time_scaling"):
        ex.ExecutorOptions(time_scaling="fast")
    assert ex.ExecutorOptions().time_scaling == "saturation"  # the default in aware
    assert ex.ExecutorOptions.noreplan().time_scaling == "none"


@settings(max_examples=30, deadline=None)
@given(st.floats(0.5, 5.0), st.floats(0.05, 2.0), st.floats(0.0, 2.0))
def test_a_slowdown_spreads_its_stretch_and_shifts_what_follows(t0, span, delay) -> None:
    from tooluse.sim.plan_check import Slowdown

    ticks = np.arange(0.0, t0 + span + delay + 3.0, 0.01)
    sd = Slowdown(t0, t0 + span, delay)
    clock = plan_clock(ticks, (sd,))
    assert np.all(np.diff(clock) >= -1e-12)  # the plan's clock never runs back
    before = ticks <= t0
    np.testing.assert_allclose(clock[before], ticks[before], atol=1e-9)
    after = ticks >= t0 + span + delay
    np.testing.assert_allclose(clock[after], ticks[after] - delay, atol=1e-9)
    inside = (ticks > t0) & (ticks < t0 + span + delay)
    if inside.sum() > 2:  # inside it runs at span / (span + delay) of the executor's rate
        rate = np.diff(clock[inside]) / 0.01
        np.testing.assert_allclose(rate, span / (span + delay), rtol=1e-6, atol=1e-6)
