"""Fuzz the model's public boundary (learn and plan arguments), the synthetic demonstration,
the baseline's straight line and poses: each call succeeds with finite output or raises a
ToolUseError with a one-line message."""

from __future__ import annotations

from typing import Any

import numpy as np
from fuzz_helpers import (
    assert_finite,
    count,
    fuzz_settings,
    junk,
    library_call,
    log_uniform,
    mostly,
    weird_floats,
)
from hypothesis import given
from hypothesis import strategies as st

from tooluse import _validate
from tooluse.baseline import min_jerk, straight_line
from tooluse.frames import Pose, compose, invert, yaw_pose
from tooluse.synthetic import synthetic_demo

good_poses = st.builds(
    lambda xyz, yaw: yaw_pose(xyz, yaw),
    st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
    st.floats(-np.pi, np.pi),
)
poses = mostly(good_poses, junk)
start_poses = mostly(
    st.none() | st.dictionaries(st.sampled_from(["left", "right"]), good_poses, max_size=2),
    st.dictionaries(st.one_of(st.sampled_from(["left", "right", "both", ""]), st.integers()),
                    st.one_of(good_poses, junk), max_size=2) | junk,
)
scales = mostly(log_uniform(0.005, 200.0), weird_floats | junk)
dts = mostly(log_uniform(1e-6, 20.0), weird_floats | junk)
methods = mostly(st.none() | st.sampled_from(["dmp", "sequential-cartesian",
                                              "sequential-joint"]), junk)
rules = mostly(st.none() | st.sampled_from(["follow-tool", "base"]), junk)


def _check_plan(plan: Any) -> None:
    assert len(plan.times) <= _validate.MAX_PLAN_SAMPLES
    assert np.all(np.diff(plan.times) >= 0)
    for arm, a in plan.arms.items():
        assert_finite(f"plan.{arm}", a)
        assert np.allclose(np.linalg.norm(a.quaternions, axis=1), 1.0)


@fuzz_settings(200)
@given(ap=poses, starts=start_poses, scale=scales, dt=dts, method=methods, rule=rules)
def test_plan_arguments(model: Any, ap: Any, starts: Any, scale: Any, dt: Any, method: Any,
                        rule: Any) -> None:
    count("model plan")
    # keep the accepted plans small enough to run many: a coarse dt when dt is a number
    if isinstance(dt, float) and 0 < dt < 0.002:
        dt = 0.002 if dt > 1e-5 else dt
    plan, err = library_call(lambda: model.plan(ap, starts, scale, dt=dt, method=method,
                                                return_rule=rule))
    if err is None:
        _check_plan(plan)


@fuzz_settings(40)
@given(
    n_basis=mostly(st.sampled_from(["auto", 5, 20]), st.integers(-5, 10**7) | junk),
    k=mostly(st.floats(50.0, 2000.0), weird_floats | junk),
    alpha=mostly(st.floats(2.0, 30.0), weird_floats),
    basis=mostly(st.sampled_from(["fourier", "rbf"]), junk),
    tolerance=mostly(st.just((0.03, 0.2)), st.tuples(weird_floats, weird_floats) | junk),
    clearance=mostly(st.none() | st.floats(0.01, 0.2), st.floats(-1, 2) | weird_floats | junk),
    frames=mostly(st.none(), st.dictionaries(st.one_of(st.text(max_size=10),
                                                          st.integers(-2, 6)),
                                                st.one_of(st.sampled_from(["action", "base",
                                                                           "start"]), junk),
                                                max_size=2) | junk),
)
def test_learn_arguments(demo: Any, n_basis: Any, k: Any, alpha: Any, basis: Any,
                         tolerance: Any, clearance: Any, frames: Any) -> None:
    count("model learn")
    from tooluse.model import ToolUseModel

    if n_basis == "auto":
        n_basis = 20  # "auto" fits up to four sizes; the boundary is the same
    model, err = library_call(lambda: ToolUseModel.learn(
        demo, n_basis=n_basis, K=k, alpha=alpha, basis=basis, return_tolerance=tolerance,
        release_clearance=clearance, frames=frames))
    if err is None:
        plan, err = library_call(lambda: model.plan(demo.action_point()))
        if err is None:
            _check_plan(plan)


@fuzz_settings(100)
@given(
    tool=mostly(st.sampled_from(["glue-pen", "drill", "tacker"]), junk),
    tool_arm=mostly(st.sampled_from(["left", "right"]), junk),
    rate=mostly(log_uniform(1.0, 400.0), weird_floats | junk),
    jitter=mostly(st.floats(0, 0.9), weird_floats),
    noise=mostly(st.floats(0, 0.01), weird_floats),
    move_time=mostly(log_uniform(1e-4, 5.0), weird_floats | junk),
    speed=mostly(log_uniform(1e-3, 10.0), weird_floats | junk),
    press_cycles=mostly(st.integers(1, 3), st.integers(-1, 0) | junk),
    seed=mostly(st.integers(0, 2**32), junk),
    chatter=st.booleans(),
)
def test_synthetic_demo_arguments(tool: Any, tool_arm: Any, rate: Any, jitter: Any,
                                  noise: Any, move_time: Any, speed: Any, press_cycles: Any,
                                  seed: Any, chatter: bool) -> None:
    count("synthetic demo")
    out, err = library_call(lambda: synthetic_demo(
        tool, tool_arm=tool_arm, rate=rate, jitter=jitter, noise=noise, move_time=move_time,
        speed=speed, press_cycles=press_cycles, seed=seed, chatter=chatter))
    if err is None:
        assert_finite("demo.times", out.demo.times)
        for arm in ("left", "right"):
            assert_finite(f"demo.{arm}", out.demo.arms[arm])


@fuzz_settings(100)
@given(start=poses, goal=poses,
       times=mostly(st.integers(1, 50).map(lambda n: np.linspace(0.0, 1.0, n)),
                    st.lists(weird_floats, max_size=6) | junk))
def test_straight_line(start: Any, goal: Any, times: Any) -> None:
    count("baseline straight line")
    out, err = library_call(lambda: straight_line(start, goal, times))
    if err is None:
        assert_finite("line", out)


@fuzz_settings(150)
@given(position=mostly(st.lists(st.floats(-5, 5), min_size=3, max_size=3),
                       st.lists(weird_floats, max_size=4) | junk),
       quaternion=mostly(st.sampled_from([[0, 0, 0, 1], [0.0, 1.0, 0.0, 0.0], [0.5] * 4]),
                         st.lists(weird_floats, max_size=5) | junk
                         | st.lists(st.floats(-1, 1), min_size=4, max_size=4)),
       rpy=mostly(st.lists(st.floats(-7, 7), min_size=3, max_size=3),
                  st.lists(weird_floats, max_size=4) | junk),
       data=st.one_of(junk, st.fixed_dictionaries({"position": junk, "quaternion_xyzw": junk})))
def test_poses(position: Any, quaternion: Any, rpy: Any, data: Any) -> None:
    count("frames pose")
    for make in (lambda: Pose(position, quaternion), lambda: Pose.from_xyz_rpy(position, rpy),
                 lambda: Pose.from_dict(data), lambda: yaw_pose(position, rpy)):
        pose, err = library_call(make)
        if err is None:
            assert_finite("pose", pose)
            assert abs(float(np.linalg.norm(pose.quaternion)) - 1.0) < 1e-9
    for batch in (lambda: compose(position, quaternion, position, quaternion),
                  lambda: invert(position, quaternion), lambda: min_jerk(rpy)):
        out, err = library_call(batch)
        if err is None:
            assert_finite("batch", list(out))


@fuzz_settings(80)
@given(min_duration=mostly(log_uniform(1e-3, 1.0), weird_floats | junk),
       overlap=mostly(st.sampled_from(["error", "split"]), junk),
       source=mostly(st.sampled_from(["auto", "command", "measured"]), junk),
       threshold=mostly(st.floats(0.05, 0.95), weird_floats | junk),
       hysteresis=mostly(st.floats(0.0, 0.04), weird_floats | junk))
def test_segment_options(demo: Any, min_duration: Any, overlap: Any, source: Any,
                         threshold: Any, hysteresis: Any) -> None:
    count("segment options")
    from tooluse.segment import segment

    seg, err = library_call(lambda: segment(
        demo, min_duration=min_duration, overlap=overlap, gripper_source=source,
        gripper_threshold=threshold, gripper_hysteresis=hysteresis))
    if err is None:
        assert all(s.start_index <= s.end_index for s in seg.segments)
        assert_finite("segments", [s.duration for s in seg.segments])
