import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse.demo import ArmRecording, Demonstration
from tooluse.errors import SegmentationError, ValidationError
from tooluse.segment import (
    SegmentOptions,
    debounce_activation,
    debounce_states,
    runs,
    segment,
    threshold_opening,
)
from tooluse.synthetic import synthetic_demo

TOOLS = ("glue-pen", "drill", "tacker")


def assert_matches(found, expected, tol: float = 0.0) -> None:
    assert [(s.arm, s.phase, s.kind) for s in found.segments] == [
        (e.arm, e.phase, e.kind) for e in expected
    ]
    for s, e in zip(found.segments, expected, strict=True):
        assert abs(s.t_start - e.t_start) <= tol, (s.label, s.t_start, e.t_start)
        assert abs(s.t_end - e.t_end) <= tol, (s.label, s.t_end, e.t_end)
        assert s.gripper_command == e.gripper_command


@pytest.mark.parametrize("tool", TOOLS)
def test_segments_exactly_where_generated(tool: str) -> None:
    s = synthetic_demo(tool)
    seg = segment(s.demo)
    assert_matches(seg, s.segments)
    assert seg.gripper_source["left"] == "command"
    labels = [x.label for x in seg.segments]
    assert labels[-3:] == [f"mp{labels[-1][2]}.before", f"mp{labels[-1][2]}.during",
                           f"mp{labels[-1][2]}.after"]
    # consecutive segments of one MP share their boundary sample
    for a, b in zip(seg.segments, seg.segments[1:], strict=False):
        if a.primitive == b.primitive:
            assert a.end_index == b.start_index


@given(
    st.sampled_from(TOOLS),
    st.floats(15.0, 400.0),
    st.floats(0.0, 0.8),
    st.booleans(),
    st.booleans(),
    st.booleans(),
    st.integers(0, 2**16),
)
@settings(max_examples=25)
def test_any_rate_jitter_and_edges(tool, rate, jitter, lead, trail, back, seed) -> None:
    s = synthetic_demo(tool, rate=rate, jitter=jitter, seed=seed, tool_return=back,
                       lead_idle=0.5 if lead else 0.0, trail_idle=0.5 if trail else 0.0)
    seg = segment(s.demo)
    assert_matches(seg, s.segments)
    if not lead:
        assert seg.segments[0].start_index == 0
    if not trail:
        assert seg.segments[-1].end_index == s.demo.n_samples - 1


@given(st.sampled_from(TOOLS), st.integers(2, 4), st.integers(0, 2**16))
@settings(max_examples=10)
def test_several_press_cycles_give_several_triples(tool, cycles, seed) -> None:
    s = synthetic_demo(tool, press_cycles=cycles, rate=100.0, jitter=0.3, seed=seed)
    seg = segment(s.demo)
    assert_matches(seg, s.segments)
    last_mp = seg.segments[-1].primitive
    phases = [x.phase for x in seg.segments if x.primitive == last_mp]
    assert phases == ["before", "during", "after"] * cycles
    assert [x.cycle for x in seg.segments if x.primitive == last_mp] == [
        c for c in range(cycles) for _ in range(3)
    ]
    for x, e in zip(seg.segments, s.segments, strict=True):
        if e.split_window is not None:  # the split falls in the rest between two presses
            assert e.split_window[0] <= x.t_end <= e.split_window[1]


@pytest.mark.parametrize("tool", TOOLS)
def test_chatter_and_noise_are_debounced(tool: str) -> None:
    s = synthetic_demo(tool, chatter=True, noise=1e-3, seed=11)
    seg = segment(s.demo)
    assert_matches(seg, s.segments, tol=0.045)
    assert any("bounce" in n for n in seg.notes)


def test_measured_opening_used_when_the_command_never_changes() -> None:
    s = synthetic_demo("glue-pen")
    d = s.demo
    left = d.arms["left"]
    flat = ArmRecording(left.positions, left.quaternions, left.gripper,
                        np.ones(d.n_samples), left.activation)
    d2 = Demonstration(d.times, {"left": flat, "right": d.arms["right"]},
                       d.action_point_positions, d.action_point_quaternions, d.tool, d.tool_arm)
    seg = segment(d2)
    assert seg.gripper_source["left"] == "measured"
    # the fingers lag the command (50 ms time constant): boundaries within 0.1 s
    assert_matches(seg, s.segments, tol=0.1)


def _two_arm_demo(act_l, act_r, grip_r=None, rate=100.0):
    n = len(act_l)
    t = np.arange(n) / rate
    pos = np.column_stack([np.linspace(0.5, 0.6, n), np.zeros(n), np.full(n, 0.2)])
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    g = np.ones(n)
    rec_l = ArmRecording(pos, q, g, g, np.asarray(act_l, bool))
    gr = g if grip_r is None else np.asarray(grip_r, float)
    rec_r = ArmRecording(pos, q, gr, gr, np.asarray(act_r, bool))
    return Demonstration(t, {"left": rec_l, "right": rec_r}, [0.7, 0, 0], [0, 0, 0, 1],
                         "glue-pen", "right")


def test_overlap_is_an_error_by_default_and_can_be_split() -> None:
    n = 100
    a = np.zeros(n, bool)
    b = np.zeros(n, bool)
    a[10:60] = True
    b[50:90] = True
    demo = _two_arm_demo(a, b)
    msg = r"both arms are active from t=0\.500.*overlap='split'"
    with pytest.raises(SegmentationError, match=msg):
        segment(demo)
    seg = segment(demo, overlap="split")
    assert [(s.arm, s.start_index, s.end_index) for s in seg.segments] == [
        ("left", 10, 49), ("right", 50, 89)
    ]
    # nested activation: the inner arm takes over, the outer resumes after it
    a[:] = False
    b[:] = False
    a[10:90] = True
    b[40:60] = True
    seg = segment(_two_arm_demo(a, b), overlap="split")
    assert [(s.arm, s.start_index, s.end_index) for s in seg.segments] == [
        ("left", 10, 39), ("right", 40, 59), ("left", 60, 89)
    ]


def test_tool_arm_gripper_changes_ignored_by_default() -> None:
    n = 200
    a = np.zeros(n, bool)
    b = np.zeros(n, bool)
    b[10:150] = True  # right is the tool arm
    g = np.ones(n)
    g[60:100] = 0.0
    demo = _two_arm_demo(a, b, grip_r=g)
    seg = segment(demo)
    assert [s.phase for s in seg.segments] == ["full"]
    assert any("ignored" in n for n in seg.notes)
    seg = segment(demo, tool_arm_gripper="split")
    assert [s.phase for s in seg.segments] == ["before", "during", "after"]
    assert [s.start_index for s in seg.segments] == [10, 60, 100]


def test_unpaired_gripper_change_splits_without_hold() -> None:
    n = 200
    a = np.zeros(n, bool)
    a[10:150] = True
    demo = _two_arm_demo(a, np.zeros(n, bool))
    left = demo.arms["left"]
    g = np.ones(n)
    g[80:] = 0.0
    rec = ArmRecording(left.positions, left.quaternions, g, g, left.activation)
    demo = Demonstration(demo.times, {"left": rec, "right": demo.arms["right"]},
                         demo.action_point_positions, demo.action_point_quaternions,
                         "glue-pen", "right")
    seg = segment(demo)
    assert [(s.phase, s.kind, s.gripper_command) for s in seg.segments] == [
        ("before", "motion", 1.0), ("after", "motion", 0.0)
    ]
    assert any("without its return" in n for n in seg.notes)


def test_short_pulses_only_give_a_clear_error() -> None:
    n = 100
    a = np.zeros(n, bool)
    a[10:15] = True  # 50 ms: bounce
    with pytest.raises(SegmentationError, match="min_duration"):
        segment(_two_arm_demo(a, np.zeros(n, bool)))
    seg = segment(_two_arm_demo(a, np.zeros(n, bool)), min_duration=0.01)
    assert len(seg.segments) == 1


def test_summary_lists_every_segment() -> None:
    s = synthetic_demo("tacker")
    seg = segment(s.demo)
    text = seg.summary()
    for x in seg.segments:
        assert x.label in text
    assert "idle" in text
    assert len(seg.rows()) == len(seg.segments)


def test_bad_options() -> None:
    with pytest.raises(ValidationError, match="overlap"):
        SegmentOptions(overlap="merge")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="min_duration"):
        SegmentOptions(min_duration=-1)
    with pytest.raises(ValidationError, match="unknown segmentation option"):
        segment(synthetic_demo().demo, minimum=0.2)


@given(st.lists(st.booleans(), min_size=1, max_size=60))
def test_runs_partition_the_signal(values) -> None:
    r = runs(np.array(values))
    assert r[0][0] == 0 and r[-1][1] == len(values) - 1
    for (_, a1, av), (b0, _, bv) in itertools.pairwise(r):
        assert b0 == a1 + 1 and av != bv
    rebuilt = np.concatenate([[v] * (b - a + 1) for a, b, v in r])
    assert np.array_equal(rebuilt, values)


@given(st.lists(st.booleans(), min_size=2, max_size=80), st.floats(0.0, 0.2))
def test_debounce_leaves_no_short_inner_runs(values, min_duration) -> None:
    t = np.arange(len(values)) * 0.01
    cleaned, _ = debounce_states(t, np.array(values), min_duration)
    rs = runs(cleaned)
    if len(rs) > 1:
        for a, b, _ in rs:
            dur = (t[b + 1] if b + 1 < len(t) else t[b] + 0.01) - t[a]
            assert dur >= min_duration - 1e-12
    act, _ = debounce_activation(t, np.array(values), min_duration)
    for a, b, v in runs(act):
        if v:
            dur = (t[b + 1] if b + 1 < len(t) else t[b] + 0.01) - t[a]
            assert dur >= min_duration - 1e-12


def test_threshold_with_hysteresis() -> None:
    g = np.array([1.0, 0.55, 0.45, 0.35, 0.45, 0.55, 0.65, 0.55])
    assert threshold_opening(g, 0.5, 0.1).tolist() == [
        True, True, True, False, False, False, True, True
    ]
    assert threshold_opening(g, 0.5, 0.0).tolist() == [
        True, True, False, False, False, True, True, True
    ]
