"""Several scripted demonstrations (tooluse.sim.teach_many) and a model learned from them."""

import math

import numpy as np
import pytest

from tooluse.errors import ValidationError
from tooluse.experiment.trial import TrialSetup, n_demos
from tooluse.frames import Pose
from tooluse.sim.teach_many import DEMO_OFFSETS, demo_action_point, demo_file, teach_many


def test_demo_points_mirror_for_a_left_tool_arm_and_stay_in_the_grid() -> None:
    seen = Pose(np.array([0.75, -0.08, -0.03]), np.array([0.0, 0.0, 0.0, 1.0]))
    for off in DEMO_OFFSETS:
        r = demo_action_point(seen, off, "right")
        left = demo_action_point(Pose(seen.position * [1, -1, 1], seen.quaternion), off, "left")
        np.testing.assert_allclose(left.position, r.position * [1, -1, 1], atol=1e-12)
        assert -0.2 - 1e-9 <= off[0] <= 0.0 and -0.1 - 1e-9 <= off[1] <= 0.2 + 1e-9
        assert abs(off[2]) <= math.radians(30)
    assert demo_file("d", "drill", 0).name == "drill.parquet"
    assert demo_file("d", "drill", 2).name == "drill-2.parquet"


def test_bad_counts_are_refused() -> None:
    with pytest.raises(ValidationError, match="n \\(demonstrations\\)"):
        teach_many("drill", 0)
    with pytest.raises(ValidationError, match="demos must be"):
        n_demos(TrialSetup(options={"demos": 0}))
    assert n_demos(TrialSetup()) == 1


@pytest.mark.slow
def test_two_taught_demonstrations_give_a_model_with_data_frames() -> None:
    from tooluse.model import ToolUseModel
    from tooluse.sim.teacher import seen_action_point, teach

    demos = teach_many("glue-pen", 2, seed=3)
    first = teach("glue-pen", seen_action_point("glue-pen"), seed=3)
    np.testing.assert_array_equal(demos[0].arms["left"].positions,
                                  first.arms["left"].positions)  # demo 0: the paper's one
    assert not np.allclose(demos[0].action_point().position, demos[1].action_point().position)
    assert demos[1].metadata["teacher_seed"] == 4
    model = ToolUseModel.learn(demos)
    assert model.n_demos == 2
    assert all(s.frame_choice is not None for s in model.segments if s.kind == "motion")


def test_each_demonstration_tries_its_own_point_then_spares() -> None:
    from tooluse.sim.teach_many import PRIMARY, _candidates

    for k in range(1, 9):
        c = _candidates(k)
        assert sorted(c) == sorted(DEMO_OFFSETS)  # every offset, once
        if k <= PRIMARY:
            assert c[0] == DEMO_OFFSETS[k - 1] and c[1] in DEMO_OFFSETS[PRIMARY:]
    assert _candidates(1)[1] != _candidates(4)[1]  # refused points do not all share a spare
