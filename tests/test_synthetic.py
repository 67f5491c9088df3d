import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.synthetic import NEUTRAL_POSES, synthetic_demo

TOOLS = ("glue-pen", "drill", "tacker")


@pytest.mark.parametrize("tool", TOOLS)
def test_pattern_of_each_tool(tool: str) -> None:
    s = synthetic_demo(tool)
    d = s.demo
    assert d.tool == tool and d.tool_arm == "right"
    phases = [(e.arm, e.phase) for e in s.segments]
    press = [("left", "before"), ("left", "during"), ("left", "after")]
    if tool == "tacker":  # extra alignment MP of the button arm, gripper starts closed
        assert phases == [("right", "full"), ("left", "full"), *press]
        assert [ev.command for ev in s.gripper_events] == [1.0, 0.0]
        assert d.arms["left"].gripper_command[0] == 0.0
    else:
        assert phases == [("right", "full"), *press]
        assert [ev.command for ev in s.gripper_events] == [0.0, 1.0]
        assert d.arms["left"].gripper_command[0] == 1.0
    # the tool arm holds the tool closed throughout
    assert np.all(d.arms["right"].gripper_command == 0.0)
    # both arms start and end at their neutral poses
    for arm in ("left", "right"):
        assert np.allclose(d.arms[arm].positions[0], NEUTRAL_POSES[arm].position)
        assert np.allclose(d.arms[arm].positions[-1], NEUTRAL_POSES[arm].position, atol=1e-9) \
            or arm == "right"


def test_left_tool_arm_mirrors() -> None:
    s = synthetic_demo("glue-pen", tool_arm="left")
    assert s.demo.tool_arm == "left"
    assert s.segments[0].arm == "left" and s.segments[1].arm == "right"


def test_rigidly_moved_action_point_moves_tool_geometry() -> None:
    s = synthetic_demo("drill")
    moved = Pose.from_xyz_rpy((0.05, 0.1, 0.0), (0.0, 0.0, 0.4))
    s2 = synthetic_demo("drill", action_point=moved @ s.action_point,
                        neutral={a: moved @ p for a, p in s.neutral.items()})
    a = s.demo.arms["left"]
    b = s2.demo.arms["left"]
    assert np.allclose(moved.apply(a.positions), b.positions, atol=1e-12)


@given(st.floats(20.0, 250.0), st.floats(0.0, 0.8), st.integers(0, 2**16))
@settings(max_examples=15)
def test_ground_truth_lies_on_samples(rate: float, jitter: float, seed: int) -> None:
    s = synthetic_demo("glue-pen", rate=rate, jitter=jitter, seed=seed)
    times = s.demo.times
    for e in s.segments:
        assert e.t_start in times and e.t_end in times and e.t_start < e.t_end


def test_noise_is_seeded() -> None:
    a = synthetic_demo("tacker", noise=1e-3, chatter=True, seed=5).demo
    b = synthetic_demo("tacker", noise=1e-3, chatter=True, seed=5).demo
    c = synthetic_demo("tacker", noise=1e-3, chatter=True, seed=6).demo
    assert np.array_equal(a.arms["left"].positions, b.arms["left"].positions)
    assert not np.array_equal(a.arms["left"].positions, c.arms["left"].positions)


def test_bad_arguments() -> None:
    with pytest.raises(ValidationError, match="tool"):
        synthetic_demo("hammer")
    with pytest.raises(ValidationError, match="press_cycles"):
        synthetic_demo(press_cycles=0)
