"""The robust learning configuration (issue 22) on demonstrations edited the way people
give them (:mod:`human_edits`), and the default configuration left as it was."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse.demo import ArmRecording
from tooluse.errors import ValidationError
from tooluse.frames import Pose, yaw_pose
from tooluse.model import ToolUseModel
from tooluse.model import robust as R
from tooluse.model.checks import fit_issues
from tooluse.model.frame_choice import choose
from tooluse.segment import segment
from tooluse.synthetic import synthetic_demo

sys.path.insert(0, str(Path(__file__).parent))
from human_edits import (
    correction_at_rest,
    cuff_early,
    cuff_late_off,
    find,
    insert_correction,
    overshoot,
    pause,
    start_away,
    tremor,
    two_presses,
)

#: a new action point, away from the demonstrated one
P_NEW = yaw_pose((0.80, 0.10, -0.02), 0.35)
FIELDS = ("positions", "quaternions", "linear_velocities", "angular_velocities",
          "gripper_command")


def _demo(tool: str = "drill"):  # type: ignore[no-untyped-def]
    return synthetic_demo(tool).demo


def _step_samples(plan, label: str):  # type: ignore[no-untyped-def]
    st_ = next(s for s in plan.steps if s.label == label)
    k = np.flatnonzero((plan.times >= st_.t_start) & (plan.times <= st_.t_end))
    return st_, k


def _peak_acceleration(plan, labels=("mp0", "mp1.before")) -> float:  # type: ignore[no-untyped-def]
    """m/s^2, the largest hand acceleration inside the approach motions (second
    differences of the planned positions, a few samples off each step's ends)."""
    out = 0.0
    for label in labels:
        st_, k = _step_samples(plan, label)
        k = k[3:-3]
        x = plan.arms[st_.arm].positions[k]
        dt = float(np.mean(np.diff(plan.times[k])))
        out = max(out, float(np.max(np.linalg.norm(np.diff(x, 2, axis=0), axis=1)) / dt**2))
    return out


# ---------------------------------------------------------------- the default is today's

def test_robust_false_is_the_default_bit_for_bit() -> None:
    d = _demo("glue-pen")
    a, b = ToolUseModel.learn(d), ToolUseModel.learn(d, robust=False)
    assert a.to_dict() == b.to_dict()
    assert "learn" not in a.metadata and "robust" not in a.metadata
    pa, pb = a.plan(P_NEW), b.plan(P_NEW)
    for arm in ("left", "right"):
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(pa.arms[arm], f), getattr(pb.arms[arm], f))
    r = ToolUseModel.learn(d, robust=True)
    assert r.metadata["learn"] == "robust"
    assert r.metadata["robust"]["constants"]["smooth_cutoff_hz"] == 4.0
    assert [s.label for s in r.segments] == [s.label for s in a.segments]


def test_robust_must_be_a_bool() -> None:
    for bad in (1, "yes", None, 0.0):
        with pytest.raises(ValidationError, match="robust must be True or False"):
            ToolUseModel.learn(_demo(), robust=bad)  # type: ignore[arg-type]


def test_robust_applies_to_the_baselines_too() -> None:
    d = cuff_early(_demo(), "mp1.before", 1.0)
    for method in ("sequential-cartesian", "sequential-joint"):
        plain = ToolUseModel.learn(d, method=method)
        rob = ToolUseModel.learn(d, method=method, robust=True)
        k = [s.label for s in plain.segments].index("mp1.before")
        assert rob.segments[k].duration < plain.segments[k].duration - 0.9
        assert rob.metadata["learn"] == "robust"


# ---------------------------------------------------------------- 1. smoothing

@settings(max_examples=60, deadline=None)
@given(distance=st.floats(0.02, 0.5), duration=st.floats(1.0, 3.0),
       lead=st.floats(0.2, 1.0), angle=st.floats(0.0, 1.2),
       axis=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.1, 1)))
def test_smoothing_changes_a_clean_minimum_jerk_motion_by_less_than_half_a_mm(
    distance: float, duration: float, lead: float, angle: float,
    axis: tuple[float, float, float],
) -> None:
    """Up to 0.5 m in >= 1 s (a peak speed of 0.94 m/s), the arm still for >= 0.2 s at
    the recording's ends: the 4 Hz low-pass moves the
    positions by < 0.5 mm and the orientations by < 0.1 deg."""
    t = np.arange(0.0, lead + duration + 0.5, 0.01)
    u = np.clip((t - lead) / duration, 0.0, 1.0)
    s = u**3 * (10 - 15 * u + 6 * u * u)
    a = np.asarray(axis) / np.linalg.norm(axis)
    pos = np.stack([0.6 + distance * s * a[0], 0.2 + distance * s * a[1],
                    0.1 + distance * s * a[2]], axis=1)
    from scipy.spatial.transform import Rotation

    quat = Rotation.from_rotvec(np.outer(angle * s, a)).as_quat()
    out = R.lowpass(t, pos)
    assert float(np.max(np.linalg.norm(out - pos, axis=1))) < 0.5e-3
    q = R.lowpass(t, quat)
    q /= np.linalg.norm(q, axis=1)[:, None]
    dots = np.clip(np.abs(np.sum(q * quat, axis=1)), 0, 1)
    assert float(np.max(2 * np.arccos(dots))) < math.radians(0.1)


def test_smoothing_leaves_the_signals_and_removes_tremor() -> None:
    d = _demo()
    t = tremor(d, rms=1e-3)
    s = R.smooth_demonstration(t)
    for arm in ("left", "right"):
        a, b = t.arms[arm], s.arms[arm]
        for f in ("gripper", "gripper_command", "activation"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
        residual = np.linalg.norm(b.positions - d.arms[arm].positions, axis=1)
        assert float(np.sqrt(np.mean(residual**2))) < 0.15e-3  # from 1 mm RMS
    np.testing.assert_array_equal(s.times, t.times)


# ---------------------------------------------------------------- 2. trimming

def test_trimming_removes_an_early_cuffs_still_second() -> None:
    d = _demo()
    early = cuff_early(d, "mp1.before", 1.0)
    assert find(early, "mp1.before").duration == pytest.approx(
        find(d, "mp1.before").duration + 1.0, abs=0.02)
    plain = ToolUseModel.learn(early)
    rob = ToolUseModel.learn(early, robust=True)
    clean = ToolUseModel.learn(d, robust=True)
    k = [s.label for s in rob.segments].index("mp1.before")
    info = rob.metadata["robust"]["segments"]["mp1.before"]
    assert info["trimmed_start_s"] >= 1.0
    assert rob.segments[k].duration == pytest.approx(clean.segments[k].duration, abs=0.03)
    assert plain.segments[k].duration > rob.segments[k].duration + 1.0
    late = ToolUseModel.learn(cuff_late_off(d, "mp0", 1.0), robust=True)
    assert late.metadata["robust"]["segments"]["mp0"]["trimmed_end_s"] >= 1.0
    assert late.segments[0].duration == pytest.approx(clean.segments[0].duration, abs=0.03)


def test_trimming_keeps_holds_and_a_pause_in_the_middle() -> None:
    d = pause(_demo(), "mp0", 0.8)
    rob = ToolUseModel.learn(d, robust=True)
    clean = ToolUseModel.learn(_demo(), robust=True)
    assert rob.segments[0].duration == pytest.approx(clean.segments[0].duration + 0.8,
                                                      abs=0.03)
    hold = rob.metadata["robust"]["segments"]["mp1.during"]
    assert hold["trimmed_start_s"] == 0.0 and hold["trimmed_end_s"] == 0.0


def _recording(pos: np.ndarray) -> ArmRecording:
    n = len(pos)
    return ArmRecording(positions=pos, quaternions=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
                        gripper=np.ones(n), gripper_command=np.ones(n),
                        activation=np.ones(n, dtype=bool))


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), lead=st.integers(0, 150), trail=st.integers(0, 150),
       n_move=st.integers(2, 200), distance=st.floats(0.0, 0.2),
       wobble=st.floats(0.0, 2.5e-3))
def test_trimming_never_removes_motion_above_the_thresholds(
    seed: int, lead: int, trail: int, n_move: int, distance: float, wobble: float,
) -> None:
    """Every sample farther than 3 mm from both the first and the last pose is kept, the
    kept part starts and ends within 3 mm of them, and never shrinks below 2 samples."""
    rng = np.random.default_rng(seed)
    u = np.concatenate([np.zeros(lead), np.linspace(0, 1, n_move), np.ones(trail)])
    pos = np.outer(u * distance, [1.0, 0.0, 0.0])
    pos += rng.uniform(-1, 1, pos.shape) * wobble / math.sqrt(3)
    times = np.arange(len(pos)) * 0.01
    rec = _recording(pos)
    lo, hi = R.trim_bounds(rec, times, 0, len(pos) - 1)
    assert 0 <= lo < hi <= len(pos) - 1
    d0 = np.linalg.norm(pos - pos[0], axis=1)
    d1 = np.linalg.norm(pos - pos[-1], axis=1)
    moving = np.flatnonzero((d0 > R.TRIM_DISTANCE) & (d1 > R.TRIM_DISTANCE))
    if len(moving):
        assert lo <= moving[0] and moving[-1] <= hi
    if (lo, hi) != (0, len(pos) - 1):
        assert d0[lo] <= R.TRIM_DISTANCE and d1[hi] <= R.TRIM_DISTANCE
        assert times[hi] - times[lo] >= R.MIN_TRIMMED_DURATION


def test_a_motion_that_never_moves_3_mm_is_kept_whole() -> None:
    pos = np.tile([0.6, 0.2, 0.1], (100, 1)) + np.linspace(0, 2e-3, 100)[:, None] * [1, 0, 0]
    assert R.trim_bounds(_recording(pos), np.arange(100) * 0.01, 0, 99) == (0, 99)


# ---------------------------------------------------------------- 3. merging

def test_a_correction_at_rest_is_merged_and_the_arm_returns_to_neutral() -> None:
    d = _demo()
    corrected = correction_at_rest(d, gap=1.0, duration=1.0, displacement=(0.0, 0.015, 0.01))
    raw = [s.label for s in segment(corrected).segments]
    assert raw[-1] == "mp2"  # the correction is a primitive of its own
    plain = ToolUseModel.learn(corrected)
    rob = ToolUseModel.learn(corrected, robust=True)
    assert [s.label for s in rob.segments] == [s.label for s in segment(d).segments]
    after = rob.segments[-1]
    assert after.label == "mp1.after" and after.frame == "start"
    merged = rob.metadata["robust"]["segments"]["mp1.after"]["merged"]
    assert len(merged) == 1 and merged[0]["displacement_m"] == pytest.approx(0.018, abs=2e-3)
    button = d.button_arm
    starts = {a: Pose(p.position + np.array([0.02, -0.03, 0.01]), p.quaternion)
              for a, p in plain.start_poses.items()}
    for model, worst in ((plain, None), (rob, 5e-3)):
        plan = model.plan(P_NEW, starts)
        miss = float(np.linalg.norm(plan.arms[button].positions[-1] - starts[button].position))
        if worst is None:
            assert miss > 0.02  # today: the correction is replayed in the action frame
        else:
            assert miss < worst


def test_merging_keeps_later_labels_as_without_the_correction() -> None:
    """A correction of the tool arm right after it placed the tool: today every later
    label is renumbered (mp1.before becomes mp2.before); merged into mp0, the button
    arm's primitive stays mp1."""
    d = _demo()
    mp0 = find(d, "mp0")
    corrected = insert_correction(d, d.tool_arm, mp0.end_index + 1, gap=0.3, duration=0.6,
                                  displacement=(0.0, 0.0, 0.004))
    clean_labels = [s.label for s in segment(d).segments]
    raw = [s.label for s in segment(corrected).segments]
    assert raw == ["mp0", "mp1", "mp2.before", "mp2.during", "mp2.after"]
    rob = ToolUseModel.learn(corrected, robust=True)
    assert [s.label for s in rob.segments] == clean_labels
    assert rob.metadata["robust"]["segments"]["mp0"]["merged"]
    # label-based frame overrides line up again
    over = ToolUseModel.learn(corrected, robust=True, frames={"mp1.after": "action"})
    assert over.segments[-1].label == "mp1.after" and over.segments[-1].frame == "action"


def test_a_large_or_late_second_activation_is_not_merged() -> None:
    d = _demo()
    far = correction_at_rest(d, displacement=(0.0, 0.06, 0.0))
    late = correction_at_rest(d, gap=3.5)
    for demo in (far, late):
        labels = [s.label for s in ToolUseModel.learn(demo, robust=True).segments]
        assert labels[-1] == "mp2"


def test_a_correction_separated_by_the_other_arm_or_a_gripper_change_is_not_merged() -> None:
    """mp0 (tool arm) then mp1 (button arm with a press) then mp2 (tool arm): mp2 follows
    an activation of the other arm, so it is not merged into mp0."""
    d = synthetic_demo("drill", tool_return=True).demo
    seg = segment(d)
    merged, absorbed = R.merge_corrections(R.smooth_demonstration(d), seg)
    assert [s.label for s in merged.segments] == [s.label for s in seg.segments]
    assert not absorbed


# ---------------------------------------------------------------- 4. first arrival

def test_an_overshoot_below_the_use_pose_is_not_reproduced() -> None:
    d = _demo()
    over = overshoot(d, "mp0", depth=0.015, direction=(0.0, 0.0, -1.0))
    for model, least in ((ToolUseModel.learn(over), None),
                         (ToolUseModel.learn(over, robust=True), -1e-3)):
        plan = model.plan(P_NEW)
        step, k = _step_samples(plan, "mp0")
        z = plan.arms[step.arm].positions[k, 2]
        dip = float(np.min(z) - z[-1])
        if least is None:
            assert dip < -0.012  # today the plan repeats the overshoot
        else:
            assert dip > least
    rob = ToolUseModel.learn(over, robust=True)
    info = rob.metadata["robust"]["segments"]["mp0"]
    assert info["cut_s"] is not None and info["cut_s"] > 0.3
    # the goal stays the final demonstrated pose (in the action frame)
    clean = ToolUseModel.learn(d)
    assert np.linalg.norm(rob.segments[0].goal.position
                          - clean.segments[0].goal.position) < R.TRIM_DISTANCE + 1e-4


def test_first_arrival_blend_ends_at_the_final_pose() -> None:
    d = overshoot(_demo(), "mp0")
    c = R.clean(d, segment(d))
    s = c.segmentation.segments[0]
    assert s.index in c.cuts
    t, p, q = c.piece(s)
    rec = c.demo.arms[s.arm]
    np.testing.assert_allclose(p[-1], rec.positions[s.end_index], atol=1e-12)
    assert np.all(np.diff(t) > 0)
    assert c.duration(s) == pytest.approx(float(t[-1]), abs=1e-9)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)


# ---------------------------------------------------------------- tremor

def test_tremor_is_not_learned() -> None:
    """1 mm of tremor: the robust plan's peak acceleration is the clean demonstration's
    robust plan's (today's default plan of the trembling demonstration is 2.5 times its
    clean one's), and its path within 0.3 mm of it."""
    d = _demo()
    shaky = tremor(d, rms=1e-3)
    plans = {name: m.plan(P_NEW) for name, m in (
        ("plain clean", ToolUseModel.learn(d)), ("plain shaky", ToolUseModel.learn(shaky)),
        ("robust clean", ToolUseModel.learn(d, robust=True)),
        ("robust shaky", ToolUseModel.learn(shaky, robust=True)))}
    acc = {k: _peak_acceleration(p) for k, p in plans.items()}
    assert acc["plain shaky"] > 2.0 * acc["plain clean"]
    assert acc["robust shaky"] == pytest.approx(acc["robust clean"], rel=0.1)
    a, b = plans["robust shaky"], plans["robust clean"]
    assert len(a.times) == len(b.times)
    for arm in ("left", "right"):
        gap = np.linalg.norm(a.arms[arm].positions - b.arms[arm].positions, axis=1)
        assert float(np.max(gap)) < 0.3e-3


# ---------------------------------------------------------------- 5. frame ties

def _goals(scores_mm: dict[str, float]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Three goals per frame whose position spread is ``scores_mm`` (RMS, mm)."""
    base = np.array([[1.0, 0.0, 0.0], [-0.5, 0.866, 0.0], [-0.5, -0.866, 0.0]])
    q = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    return {k: (0.5 + base * v * 1e-3, q) for k, v in scores_mm.items()}


def test_the_issues_tie_picks_base_with_robust_and_the_rule_without() -> None:
    goals = _goals({"action": 208.0, "base": 0.2, "start": 0.3})
    today = choose(goals, "action")
    assert today.frame == "action" and not today.clear
    rob = choose(goals, "action", prefer_best=True)
    assert rob.frame == "base" and not rob.clear and rob.rule == "action"
    assert "robust takes the best tied frame, base" in rob.reason
    # the rule among the tied, or not far enough off: the rule as today
    assert choose(goals, "start", prefer_best=True).frame == "start"
    near = _goals({"action": 4.0, "base": 0.2, "start": 0.3})  # 3.8 mm worse: < 5 mm
    assert choose(near, "action", prefer_best=True).frame == "action"
    ratio = _goals({"action": 20.0, "base": 8.0, "start": 9.0})  # 12 mm worse, x2.5 < x3
    assert choose(ratio, "action", prefer_best=True).frame == "action"


def _retreat_to(demo, offset):  # type: ignore[no-untyped-def]
    """The button arm's retreat edited to end ``offset`` (m, base frame) off its start."""
    from dataclasses import replace

    s = find(demo, "mp1.after")
    rec = demo.arms[s.arm]
    pos = rec.positions.copy()
    n = s.end_index - s.start_index
    u = np.linspace(0.0, 1.0, n + 1)
    pos[s.start_index:s.end_index + 1] += np.outer(u**3 * (10 - 15 * u + 6 * u * u), offset)
    pos[s.end_index + 1:] += offset
    return replace(demo, arms={**demo.arms, s.arm: replace(rec, positions=pos)})


def test_three_demonstrations_whose_retreat_ends_fixed_in_the_base_frame() -> None:
    """Issue 22's example: every demonstration from the same neutral pose, the retreat
    ends 10 cm above it (fixed in the base frame, beyond the return tolerance): base and
    start tie, the rule's action frame is far worse; robust takes the best tied one."""
    aps = (yaw_pose((0.72, 0.0, -0.06), 0.0), yaw_pose((0.80, 0.08, -0.04), 0.3),
           yaw_pose((0.68, -0.08, -0.08), -0.25))
    demos = [_retreat_to(synthetic_demo("drill", action_point=ap, seed=k).demo,
                         np.array([0.0, 0.0, 0.10])) for k, ap in enumerate(aps)]
    plain = ToolUseModel.learn(demos)
    rob = ToolUseModel.learn(demos, robust=True)
    k = [s.label for s in plain.segments].index("mp1.after")
    assert plain.segments[k].frame == "action"
    assert not plain.segments[k].frame_choice["clear"]  # type: ignore[index]
    choice = rob.segments[k].frame_choice
    assert choice is not None and rob.segments[k].frame in ("base", "start")
    assert rob.segments[k].frame == choice["best"]
    assert "robust takes the best tied frame" in rob.segments[k].frame_reason
    # the retreat now ends where the demonstrations did, at a new P'
    button = demos[0].button_arm
    want = plain.start_poses[button].position + np.array([0.0, 0.0, 0.10])
    for model, ok in ((plain, False), (rob, True)):
        end = model.plan(P_NEW).arms[button].positions[-1]
        assert (float(np.linalg.norm(end - want)) < 5e-3) == ok


def test_a_correction_in_one_of_several_demonstrations_lines_up_with_robust() -> None:
    """Today a correction in one of three demonstrations adds a primitive (mp2) and the
    structure check refuses them; robust merges it and learns from all three."""
    from tooluse.errors import ModelError

    aps = (yaw_pose((0.72, 0.0, -0.06), 0.0), yaw_pose((0.80, 0.08, -0.04), 0.3),
           yaw_pose((0.68, -0.08, -0.08), -0.25))
    demos = [synthetic_demo("drill", action_point=ap, seed=k).demo for k, ap in enumerate(aps)]
    demos[1] = correction_at_rest(demos[1], displacement=(0.01, 0.0, 0.01))
    with pytest.raises(ModelError, match="demonstration 1"):
        ToolUseModel.learn(demos)
    rob = ToolUseModel.learn(demos, robust=True)
    assert [s.label for s in rob.segments] == [s.label for s in segment(demos[0]).segments]
    per = rob.metadata["robust"]["demonstrations"]
    assert len(per) == 3 and per[1]["mp1.after"]["merged"] and not per[0]["mp1.after"]["merged"]


# ---------------------------------------------------------------- two presses

def test_two_presses_learn_with_both_configurations() -> None:
    d = two_presses(_demo("glue-pen"))
    labels = [s.label for s in segment(d).segments]
    assert labels[-3:] == ["mp1.before2", "mp1.during2", "mp1.after2"]
    for robust in (False, True):
        model = ToolUseModel.learn(d, robust=robust)
        assert [s.label for s in model.segments] == labels
        model.plan(P_NEW)


# ---------------------------------------------------------------- A.2: the basis size

def test_a_fit_that_misses_its_tolerance_is_recorded_and_warned() -> None:
    d = _demo()
    ok = ToolUseModel.learn(d)
    assert all(r["tolerance_met"] for r in ok.metadata["fit"].values())
    assert not fit_issues(ok)
    shaky = tremor(d, rms=3e-3, band=(8.0, 12.0))
    tight = ToolUseModel.learn(shaky, fit_tolerance=(1e-4, math.radians(0.25)))
    missed = {k: r for k, r in tight.metadata["fit"].items() if not r["tolerance_met"]}
    assert missed and all(r["n_basis"] == 400 for r in missed.values())
    assert all(r["position_error_m"] > 1e-4 for r in missed.values())
    issues = fit_issues(tight)
    assert {i.segment for i in issues} == set(missed) and all(i.kind == "fit" for i in issues)
    assert "stopped at 400 functions" in str(issues[0])
    # no numeric change: the same DMPs as before the record was kept
    fixed = ToolUseModel.learn(d, n_basis=50)
    assert "fit" not in fixed.metadata
    np.testing.assert_array_equal(fixed.segments[0].dmp.weights_, ok.segments[0].dmp.weights_)


def test_clean_checks_its_inputs() -> None:
    d = _demo()
    with pytest.raises(ValidationError, match="demo must be"):
        R.clean("demo.parquet", segment(d))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="segmentation must be"):
        R.clean(d, None)  # type: ignore[arg-type]


def test_a_demonstration_started_off_the_rest_pose_still_returns_to_rest() -> None:
    """Rule 6 (each arm's last motion is a return): a person starts 7 cm off the rest pose
    and ends at it; today the returns are learned in the action frame (their goals are
    farther than the return tolerance from where the arms started) and at P' the arms end
    far from where they started; robust returns them."""
    d = start_away(synthetic_demo("drill", tool_return=True).demo)
    plain = ToolUseModel.learn(d)
    rob = ToolUseModel.learn(d, robust=True)
    last = {s.arm: s for s in plain.segments if s.kind == "motion"}
    assert {s.frame for s in last.values()} == {"action"}
    last_rob = {s.arm: s for s in rob.segments if s.kind == "motion"}
    assert {s.frame for s in last_rob.values()} == {"start"}
    assert all("last motion" in s.frame_reason for s in last_rob.values())
    starts = {a: p for a, p in plain.start_poses.items()}
    for model, ok in ((plain, False), (rob, True)):
        plan = model.plan(P_NEW, starts)
        miss = max(float(np.linalg.norm(plan.arms[a].positions[-1] - starts[a].position))
                   for a in ("left", "right"))
        assert (miss < 2e-3) is ok, miss
    # on a demonstration that starts at rest, the rule changes no frame (the tool arm's
    # only motion, the approach, is no return)
    for clean in (_demo(), synthetic_demo("drill", tool_return=True).demo):
        assert ([s.frame for s in ToolUseModel.learn(clean).segments]
                == [s.frame for s in ToolUseModel.learn(clean, robust=True).segments])
