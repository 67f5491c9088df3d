"""Learning from several demonstrations: structure check, frames from the data, the joint
fit, the weight statistics, the plan's confidence figures and the schema-3 files."""

from __future__ import annotations

import itertools
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse.errors import FileFormatError, ModelError, ValidationError
from tooluse.frames import Pose, yaw_pose
from tooluse.model import ToolUseModel
from tooluse.model._kernels import _compose_rows
from tooluse.model.confidence import mahalanobis
from tooluse.model.frame_choice import CLEAR_RATIO, choose, spread
from tooluse.segment import segment
from tooluse.synthetic import NEUTRAL_POSES, synthetic_demo

sys.path.insert(0, str(Path(__file__).parent))
from frame_draws import TRUE_FRAMES, draw, wrong_rule

FIELDS = ("positions", "quaternions", "linear_velocities", "angular_velocities",
          "gripper_command")
APS = (yaw_pose((0.72, 0.0, -0.06), 0.0), yaw_pose((0.80, 0.08, -0.04), 0.3),
       yaw_pose((0.68, -0.08, -0.08), -0.25))
SHIFTS = (Pose.from_xyz_rpy((0, 0, 0), (0, 0, 0)),
          Pose.from_xyz_rpy((-0.04, 0.03, 0.02), (0, 0, 0.1)),
          Pose.from_xyz_rpy((0.03, -0.05, 0.0), (0.05, 0, -0.1)))
_CACHE: dict[tuple[str, str], tuple[list, ToolUseModel]] = {}


def demos_and_model(tool: str = "drill", neutral: str = "fixed") -> tuple[list, ToolUseModel]:
    """Three synthetic demonstrations at APS (speeds 1, 0.8, 1.2) and their model.
    ``neutral``: the arms' start poses are the same for all (``"fixed"``), move rigidly
    with P (``"rigid"``: whole demonstrations rigidly moved, identical in the action frame)
    or are shifted independently of P (``"shifted"``, by SHIFTS)."""
    if (tool, neutral) not in _CACHE:
        demos = []
        for k, ap in enumerate(APS):
            poses = None
            if neutral != "fixed":
                move = ap @ APS[0].inverse() if neutral == "rigid" else SHIFTS[k]
                poses = {a: move @ p for a, p in NEUTRAL_POSES.items()}
            demos.append(synthetic_demo(tool, action_point=ap, neutral=poses, seed=k,
                                        speed=(1.0, 0.8, 1.2)[k]).demo)
        _CACHE[tool, neutral] = (demos, ToolUseModel.learn(demos))
    return _CACHE[tool, neutral]


# ---------------------------------------------------------------- one demonstration

def test_a_sequence_of_one_is_the_one_demonstration_bit_for_bit() -> None:
    demo = synthetic_demo("glue-pen", press_cycles=2).demo
    a, b = ToolUseModel.learn(demo), ToolUseModel.learn([demo])
    assert a.to_dict() == b.to_dict() and not b.demonstrations and b.n_demos == 1
    p = yaw_pose((0.78, 0.02, -0.05), 0.4)
    pa, pb = a.plan(p), b.plan(p)
    assert "confidence" not in pb.metadata and pa.metadata == pb.metadata
    for arm in ("left", "right"):
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(pa.arms[arm], f), getattr(pb.arms[arm], f))


def test_learn_rejects_what_is_not_demonstrations() -> None:
    with pytest.raises(ModelError, match="non-empty sequence"):
        ToolUseModel.learn([])
    with pytest.raises(ValidationError, match=r"demos\[1\]"):
        ToolUseModel.learn([synthetic_demo("drill").demo, "b.parquet"])  # type: ignore[list-item]
    with pytest.raises(ValidationError, match=r"tool.*several demonstrations"):
        ToolUseModel.learn(synthetic_demo("drill").demo, frames={"mp1.before": "tool"})


# ---------------------------------------------------------------- structure

def test_demonstrations_that_segment_differently_are_refused_with_both_tables() -> None:
    one = synthetic_demo("drill").demo
    two = synthetic_demo("drill", press_cycles=2, seed=1).demo
    with pytest.raises(ModelError) as err:
        ToolUseModel.learn([one, one, two])
    text = str(err.value)
    assert "demonstration 2" in text and "demonstration 0" in text
    assert "segment 4: mp1.before2 left motion before open in demonstration 2" in text
    assert text.count("primitives,") == 2  # both segment tables
    assert "mp1.before2" in text
    tacker = synthetic_demo("tacker").demo
    with pytest.raises(ModelError, match="shows the tacker"):
        ToolUseModel.learn([one, tacker])
    left = synthetic_demo("drill", tool_arm="left").demo
    with pytest.raises(ModelError, match="left arm"):
        ToolUseModel.learn([one, left])


def test_a_missing_segment_is_named() -> None:
    full = synthetic_demo("drill", tool_return=True).demo
    short = synthetic_demo("drill").demo
    with pytest.raises(ModelError, match=r"segment \d: \(none: it ends here\) in demonstration 1"):
        ToolUseModel.learn([full, short])


# ---------------------------------------------------------------- frames from the data

def test_frame_recovery_rate_on_random_draws() -> None:
    """3 demonstrations, 2 mm / 1 deg noise, a rule that is always wrong: the data must
    choose the true frame (action, tool, base-invariant, start) in >= 99 % of draws."""
    rng = np.random.default_rng(2026)
    hits, total = 0, 0
    for _ in range(150):
        goals = draw(rng, 3)
        for true in TRUE_FRAMES:
            hits += choose(goals[true], wrong_rule(true)).frame == true
            total += 1
    assert hits / total >= 0.99


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), true=st.sampled_from(TRUE_FRAMES),
       n=st.integers(3, 5))
def test_the_true_frame_wins_whenever_the_frames_are_told_apart(seed: int, true: str,
                                                                  n: int) -> None:
    goals = draw(np.random.default_rng(seed), n)[true]
    choice = choose(goals, wrong_rule(true))
    spreads = {k: spread(*v).score for k, v in goals.items()}
    others = min(v for k, v in spreads.items() if k != true)
    if others > 4 * CLEAR_RATIO * spreads[true]:  # separated far beyond the noise
        assert choice.frame == true and choice.clear
    assert set(choice.to_dict()["candidates"]) == set(goals)


def test_no_clear_winner_falls_back_to_the_rule_and_says_so() -> None:
    rng = np.random.default_rng(0)
    p = rng.normal(0, 0.001, (3, 3))
    q = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    c = choose({"action": (p, q), "base": (p * 1.2, q), "start": (p * 10.0, q)}, "start")
    assert not c.clear and c.frame == "start" and c.best == "action"
    assert "no clear winner" in c.reason and "falls back to the rule" in c.reason


def test_learned_frames_are_recorded_and_the_synthetic_ones_are_right() -> None:
    _, model = demos_and_model("drill")
    by = {s.label: s for s in model.segments}
    # the tool arm's approach: the goal is P-relative (base and start spread ~ the APs')
    assert by["mp0"].frame == "action" and by["mp0"].frame_choice["clear"]
    # the button approach: action and tool coincide (the tool is exactly at P) -> rule
    assert by["mp1.before"].frame == "action" and not by["mp1.before"].frame_choice["clear"]
    assert set(by["mp1.before"].frame_choice["candidates"]) == {"action", "tool", "base",
                                                               "start"}
    assert "tool" not in by["mp0"].frame_choice["candidates"]  # the tool arm's own
    # the return: base and start coincide (same neutral pose) -> the rule's "start"
    assert by["mp1.after"].frame == "start" and by["mp1.after"].start_offset is None
    assert by["mp1.during"].frame_choice is None


def test_moved_start_poses_make_the_return_a_start_frame_segment() -> None:
    _, model = demos_and_model("drill", neutral="shifted")
    ret = next(s for s in model.segments if s.label == "mp1.after")
    assert ret.frame == "start" and ret.frame_choice["clear"]
    assert ret.start_offset is not None
    assert np.linalg.norm(ret.start_offset.position) < 1e-6  # it returns to the start itself
    assert np.degrees(2 * np.arccos(min(1.0, abs(ret.start_offset.quaternion[3])))) < 1e-4
    assert model.segments[0].frame == "action" and model.segments[0].frame_choice["clear"]


# ---------------------------------------------------------------- joint fit

def _in_frame(model: ToolUseModel, demos: list, label: str) -> list:
    s = next(x for x in model.segments if x.label == label)
    out = []
    for d, ap in zip(demos, APS, strict=True):
        x = segment(d).segments[s.index]
        r = d.arms[s.arm]
        sl = slice(x.start_index, x.end_index + 1)
        t = d.times[sl] - d.times[x.start_index]
        p, q = r.positions[sl], r.quaternions[sl]
        if s.frame == "action":
            fi = ap.inverse()
            p, q = _compose_rows(fi.position, fi.quaternion, p, q)
        out.append((t, p, q))
    return out


def _reproduce(model: ToolUseModel, label: str, piece: tuple) -> tuple[float, float]:
    s = next(x for x in model.segments if x.label == label)
    t, p, q = piece
    tr = s.dmp.rollout(Pose(p[0], q[0]), Pose(p[-1], q[-1]), duration=float(t[-1]),
                       dt=float(t[-1]) / (len(t) - 1))
    dpos = float(np.max(np.linalg.norm(tr.positions - p, axis=1)))
    dang = float(np.max(2 * np.arccos(np.clip(np.abs(np.sum(tr.quaternions * q, axis=1)),
                                               0, 1))))
    return dpos, dang


@pytest.mark.parametrize("tool", ["drill", "tacker"])
def test_the_joint_fit_reproduces_demonstrations_alike_in_their_frame(tool: str) -> None:
    """Rigidly moved demonstrations at three speeds: identical in the action frame up to
    timing (the segment boundaries fall on 100 Hz samples: up to 0.4 % of the phase, ~1 mm
    here), so the joint DMP reproduces each within 2 mm / 0.5 deg."""
    demos, model = demos_and_model(tool, neutral="rigid")
    for s in model.segments:
        if s.kind == "motion" and s.frame == "action":
            for piece in _in_frame(model, demos, s.label):
                dpos, dang = _reproduce(model, s.label, piece)
                assert dpos <= 2e-3 and dang <= math.radians(0.5), (s.label, dpos, dang)


def test_the_joint_fit_reproduces_each_demonstration_as_well_as_their_mean_path() -> None:
    """Demonstrations whose paths differ in the frame (the tool arm starts from the same
    neutral pose for every P): each is reproduced within its own distance from the mean
    path plus 2 mm (the DMP's start term fades within the first 10 % of the phase)."""
    demos, model = demos_and_model("drill")
    for label in ("mp0", "mp1.before"):
        pieces = _in_frame(model, demos, label)
        grid = np.linspace(0, 1, 200)
        paths = [np.stack([np.interp(grid, t / t[-1], p[:, k]) for k in range(3)], axis=1)
                 for t, p, _ in pieces]
        mean = np.mean(paths, axis=0)
        for piece, path in zip(pieces, paths, strict=True):
            dpos, _ = _reproduce(model, label, piece)
            own = float(np.max(np.linalg.norm(path - mean, axis=1)))
            assert dpos <= own + 2e-3, (label, dpos, own)
        s = next(x for x in model.segments if x.label == label)
        assert s.variation is not None and s.variation.path_spread > 0.01


def test_weight_statistics_are_the_per_demo_fits() -> None:
    demos, model = demos_and_model("drill", neutral="rigid")
    s = model.segments[0]
    v = s.variation
    assert v is not None and v.n_demos == 3 and v.weight_deviations.shape == (
        3, s.dmp.position.n_basis, 6)
    np.testing.assert_allclose(v.weight_deviations.sum(axis=0), 0.0, atol=1e-9)
    cov = v.weight_covariance()
    assert cov.shape == (6 * s.dmp.position.n_basis,) * 2
    assert np.linalg.matrix_rank(cov, tol=1e-9 * max(1.0, np.abs(cov).max())) <= 2
    np.testing.assert_allclose(v.durations, [t[-1] for t, _, _ in _in_frame(model, demos,
                                                                             s.label)])
    assert s.duration == pytest.approx(float(np.mean(v.durations)))


# ---------------------------------------------------------------- confidence

def test_plans_carry_confidence_figures() -> None:
    _, model = demos_and_model("drill")
    p = model.plan(yaw_pose((0.75, 0.0, -0.06), 0.0))
    conf = p.metadata["confidence"]
    assert conf["n_demos"] == 3 and set(conf["segments"]) == {s.label for s in model.segments}
    row = conf["segments"]["mp0"]
    assert {"mahalanobis", "nearest_m", "goal_spread_mm", "goal_spread_deg",
            "path_spread_mm", "frame"} <= set(row)
    json.dumps(conf)  # goes into the plan file's metadata


@settings(max_examples=30, deadline=None)
@given(direction=st.lists(st.floats(-1, 1), min_size=3, max_size=3),
       yaw=st.floats(-0.5, 0.5))
def test_the_figure_grows_with_distance_from_the_demonstrated_points(
    direction: list[float], yaw: float
) -> None:
    v = np.asarray(direction)
    if np.linalg.norm(v) < 1e-3:
        return
    v = v / np.linalg.norm(v)
    centre = np.mean([a.position for a in APS], axis=0)
    figures = [mahalanobis(yaw_pose(centre + a * v, yaw * a), APS)
               for a in (0.0, 0.05, 0.1, 0.2, 0.4)]
    assert all(b > a for a, b in itertools.pairwise(figures))
    assert mahalanobis(APS[0], APS) < 2.0 < figures[-1]


# ---------------------------------------------------------------- replay

def test_plans_reach_every_goal_and_tool_frame_segments_follow_the_tool() -> None:
    demos, _ = demos_and_model("drill")
    model = ToolUseModel.learn(demos, frames={"mp1.before": "tool"})
    seg = next(s for s in model.segments if s.label == "mp1.before")
    assert seg.frame == "tool" and seg.frame_reason.startswith("set by the user")
    ap = yaw_pose((0.76, 0.04, -0.05), 0.2)
    plan = model.plan(ap)
    for step in plan.steps:
        if step.kind != "motion":
            continue
        goal = model.goal_for(step.segment_index, ap, model.start_poses)
        k = int(np.searchsorted(plan.times, step.t_end - 1e-9))
        arm = plan.arms[step.arm]
        assert np.linalg.norm(arm.positions[k] - goal.position) < 1e-3, step.label
    # the button goal in the tool frame: where the tool arm's hand is, times the offset
    tool_end = model.goal_for(0, ap, model.start_poses)
    expected = tool_end @ seg.goal
    got = model.goal_for(seg.index, ap, model.start_poses)
    np.testing.assert_allclose(got.position, expected.position, atol=1e-12)


# ---------------------------------------------------------------- files

def test_schema_3_round_trip_and_old_schemas(tmp_path) -> None:
    _, model = demos_and_model("tacker", neutral="rigid")
    path = model.save(tmp_path / "multi.json")
    data = json.loads(path.read_text())
    assert data["schema_version"] == 3 and len(data["demonstrations"]) == 3
    back = ToolUseModel.load(path)
    assert back.to_dict() == model.to_dict()
    ap = yaw_pose((0.74, 0.03, -0.05), 0.1)
    a, b = model.plan(ap), back.plan(ap)
    assert a.metadata["confidence"] == b.metadata["confidence"]
    for arm in ("left", "right"):
        for f in FIELDS:
            np.testing.assert_allclose(getattr(a.arms[arm], f), getattr(b.arms[arm], f),
                                       rtol=0, atol=1e-12)
    # a schema-2 file (what the code before wrote for one demonstration) still loads
    single = ToolUseModel.learn(synthetic_demo("drill").demo).to_dict()
    old = {k: v for k, v in single.items() if k != "demonstrations"}
    old["schema_version"] = 2
    old["segments"] = [{k: v for k, v in s.items()
                        if k not in ("start_offset", "frame_choice", "variation")}
                       for s in single["segments"]]
    (tmp_path / "v2.json").write_text(json.dumps(old))
    loaded = ToolUseModel.load(tmp_path / "v2.json")
    assert loaded.to_dict() == single
    # a schema-2 file cannot carry the schema-3 fields
    (tmp_path / "bad.json").write_text(json.dumps({**data, "schema_version": 2}))
    with pytest.raises(FileFormatError, match="schema-3 segment fields"):
        ToolUseModel.load(tmp_path / "bad.json")


def test_several_demonstrations_are_held_to_the_same_argument_limits() -> None:
    """The learning options of several demonstrations are validated as for one (n_basis,
    tolerances, gains) before any fit."""
    from tooluse.errors import ValidationError
    from tooluse.model import ToolUseModel
    from tooluse.synthetic import synthetic_demo

    demos = [synthetic_demo("drill", seed=k).demo for k in (0, 1)]
    with pytest.raises(ValidationError, match=r"n_basis must be an integer in \[1, 1000\]"):
        ToolUseModel.learn(demos, n_basis=10**7)
    with pytest.raises(ValidationError, match="K must be a number in"):
        ToolUseModel.learn(demos, K=1e300)
    with pytest.raises(ValidationError, match="fit_tolerance"):
        ToolUseModel.learn(demos, fit_tolerance=0.1)  # type: ignore[arg-type]
