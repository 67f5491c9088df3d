"""Issue 26: ``ToolUseModel.learn`` with lists of demonstrations or segmentations of the
wrong types, lengths or recordings raises ValidationError / ModelError with a one-line
message before any fit (it raised TypeError, AttributeError, IndexError, StopIteration)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from tooluse.errors import ModelError, ValidationError
from tooluse.frames import yaw_pose
from tooluse.model import ToolUseModel
from tooluse.model.multi import MAX_DEMONSTRATIONS
from tooluse.segment import segment
from tooluse.synthetic import synthetic_demo

D0 = synthetic_demo("drill").demo
D1 = synthetic_demo("drill", action_point=yaw_pose((0.8, 0.08, -0.04), 0.3), seed=1).demo
DG = synthetic_demo("glue-pen", press_cycles=2).demo
S0, S1, SG = segment(D0), segment(D1), segment(DG)


@pytest.mark.parametrize(("demo", "segmentation", "error", "match"), [
    # the segmentations of a list
    ([D0], [], ValidationError, "0 segmentations for 1 demonstrations"),
    ([D0], 3, ValidationError, "segmentation must be None, a Segmentation or a sequence"),
    ([D0], [3], ValidationError, r"segmentation\[0\] must be a tooluse.segment.Segmentation"),
    ([D0], [None], ValidationError, r"segmentation\[0\] must be"),
    ([D0], [S0, S1], ValidationError, "2 segmentations for 1 demonstrations"),
    ([D0, D1], 3, ValidationError, "segmentation must be None"),
    ([D0, D1], "ab", ValidationError, "segmentation must be None"),
    ([D0, D1], {0: S0, 1: S1}, ValidationError, "segmentation must be None"),
    ([D0, D1], (s for s in (S0, S1)), ValidationError, "segmentation must be None"),
    ([D0, D1], [S0, 3], ValidationError, r"segmentation\[1\] must be"),
    ([D0, D1], [None, None], ValidationError, r"segmentation\[0\] must be"),
    ([D0, D1], [S0], ValidationError, "1 segmentations for 2 demonstrations"),
    ([D0, D1], S0, ValidationError, "1 segmentations for 2 demonstrations"),
    # a segmentation of another recording
    ([D0, D1], [SG, SG], ValidationError, r"segmentation\[0\]\.segments\[\d\] spans"),
    (D0, SG, ValidationError, r"segmentation\.segments\[\d\] spans the samples"),
    ([D0], [SG], ValidationError, r"segmentation\[0\]"),
    # the demonstrations of a list
    ([], None, ModelError, "non-empty sequence"),
    ([D0, None], None, ValidationError, r"demos\[1\] must be a tooluse.demo.Demonstration"),
    ([None, D0], None, ValidationError, r"demos\[0\]"),
    ([D0, [D1]], None, ValidationError, r"demos\[1\]"),
    ([D0, "b.parquet"], None, ValidationError, r"demos\[1\]"),
    ([D0, DG], None, ModelError, "learn one model per tool"),
    ({1, 2}, None, ValidationError, "non-empty sequence"),
    (np.array([1.0, 2.0]), None, ValidationError, "non-empty sequence"),
    (b"ab", None, ValidationError, "non-empty sequence"),
    ((d for d in (D0, D1)), None, ValidationError, "non-empty sequence"),
    (D0, [S0], ValidationError, "segmentation must be a Segmentation"),
])
def test_wrong_lists_are_clear_errors(demo: Any, segmentation: Any, error: type,
                                      match: str) -> None:
    with pytest.raises(error, match=match) as err:
        ToolUseModel.learn(demo, segmentation=segmentation)
    assert "\n" not in str(err.value)


def test_too_many_demonstrations_are_refused_before_segmenting() -> None:
    with pytest.raises(ValidationError, match=f"limit of {MAX_DEMONSTRATIONS}"):
        ToolUseModel.learn([D0] * (MAX_DEMONSTRATIONS + 1))


def test_a_segmentation_of_other_times_is_refused() -> None:
    import dataclasses

    shifted = dataclasses.replace(S0, segments=tuple(
        dataclasses.replace(s, t_start=s.t_start + 0.5) for s in S0.segments))
    with pytest.raises(ValidationError, match="not a segmentation of this demonstration"):
        ToolUseModel.learn(D0, segmentation=shifted)
    junk = dataclasses.replace(S0, segments=(1, 2))
    with pytest.raises(ValidationError, match=r"segments\[0\] must be a tooluse.segment.Segment"):
        ToolUseModel.learn([D0, D1], segmentation=[junk, S1])
    bad = dataclasses.replace(S0, segments=3)
    with pytest.raises(ValidationError, match="segments must be a sequence"):
        ToolUseModel.learn(D0, segmentation=bad)


def test_demonstrations_that_segment_differently_give_a_one_line_error() -> None:
    two = synthetic_demo("drill", press_cycles=2, seed=1).demo
    with pytest.raises(ModelError) as err:
        ToolUseModel.learn([D0, two])
    assert "\n" not in str(err.value) and str(err.value).count("primitives,") == 2


def test_good_lists_still_learn() -> None:
    one = ToolUseModel.learn([D0], segmentation=[S0], n_basis=10)
    assert one.to_dict() == ToolUseModel.learn(D0, segmentation=S0, n_basis=10).to_dict()
    two = ToolUseModel.learn((D0, D1), segmentation=(S0, S1), n_basis=10)
    assert two.n_demos == 2
    assert ToolUseModel.learn([D0, D1], n_basis=10).to_dict() == two.to_dict()
