"""mink IK: reachable targets to 1 mm / 1 deg, unreachable ones reported, limits kept."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse.frames import Pose
from tooluse.sim.ik import VELOCITY_LIMITS, ArmIK, reachability, solve
from tooluse.sim.robot import NEUTRAL_Q

SOLVERS = {arm: ArmIK(arm) for arm in ("left", "right")}


def _random_config(arm: str, seed: int, spread: float) -> np.ndarray:
    ik = SOLVERS[arm]
    lo, hi = ik.model.jnt_range[:, 0], ik.model.jnt_range[:, 1]
    rng = np.random.default_rng(seed)
    return np.clip(NEUTRAL_Q[arm] + rng.uniform(-spread, spread, 7), lo + 0.02, hi - 0.02)


@settings(max_examples=40)
@given(st.sampled_from(["left", "right"]), st.integers(0, 2**31 - 1))
def test_reaches_random_reachable_targets(arm: str, seed: int) -> None:
    # solve_robust: a single solve from neutral can stall in a local minimum (regression:
    # left arm, seed 33687 stays 36 mm off from neutral and converges after a restart)
    ik = SOLVERS[arm]
    target = ik.fk(_random_config(arm, seed, 0.6))
    result = ik.solve_robust(target)
    assert result.converged
    assert result.position_error <= 1e-3
    assert result.orientation_error <= np.deg2rad(1.0)
    # the error it reports is the true error of the joints it returns
    dp, _ = ik.fk(result.q).distance_to(target)
    assert dp == pytest.approx(result.position_error, abs=1e-9)
    lo, hi = ik.model.jnt_range[:, 0], ik.model.jnt_range[:, 1]
    assert np.all(result.q >= lo - 1e-6) and np.all(result.q <= hi + 1e-6)


def test_module_solve_matches_interface() -> None:
    target = SOLVERS["right"].fk(_random_config("right", 3, 0.4))
    q, dp, da = solve(None, "right", target)
    assert q.shape == (7,) and dp <= 1e-3 and da <= np.deg2rad(1.0)


def test_unreachable_target_reports_how_far_off() -> None:
    far = Pose.from_xyz_rpy([2.0, -1.5, 0.5])
    dp, da = reachability(None, "right", far)
    assert da >= 0.0
    assert dp > 0.5
    near = SOLVERS["left"].fk(NEUTRAL_Q["left"])
    assert reachability(None, "left", near)[0] < 1e-6


def test_track_respects_velocity_limits_and_converges() -> None:
    ik = SOLVERS["right"]
    q = NEUTRAL_Q["right"].copy()
    target = ik.fk(_random_config("right", 11, 0.5))
    dt = 0.01
    for _ in range(300):
        q_next = ik.track(target, q, dt, iterations=1)
        assert np.all(np.abs(q_next - q) <= VELOCITY_LIMITS * dt + 1e-9)
        q = q_next
    dp, da = ik.fk(q).distance_to(target)
    assert dp < 1e-3 and da < np.deg2rad(1.0)
