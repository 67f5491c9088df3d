"""The segmentation study of human-like demonstrations (issue 22)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from tooluse.errors import ValidationError
from tooluse.experiment.segmentation import (
    deviation,
    intended_labels,
    segmentation_study,
    study_markdown,
)

FIVE = ("mp0", "mp1.before", "mp1.during", "mp1.after", "mp2")


def test_intended_labels_repeat_the_press_phases_per_press_given() -> None:
    assert intended_labels(SimpleNamespace(intended_labels=FIVE, presses_given=1)) == FIVE
    two = intended_labels(SimpleNamespace(intended_labels=FIVE, presses_given=2))
    assert two == ("mp0", "mp1.before", "mp1.during", "mp1.after", "mp1.before2",
                   "mp1.during2", "mp1.after2", "mp2")


def test_deviation_kinds() -> None:
    assert deviation(FIVE, FIVE) is None
    assert deviation((*FIVE, "mp3"), FIVE) == "extra primitive"
    assert deviation(("mp0", "mp1", "mp2.before", "mp2.during", "mp2.after", "mp3"),
                     FIVE) == "extra primitive"
    assert deviation(FIVE[:4], FIVE) == "missing primitive"
    two = intended_labels(SimpleNamespace(intended_labels=FIVE, presses_given=2))
    assert deviation(FIVE, two) == "press count"
    assert deviation(("mp0", "mp1.before", "mp1.during", "mp1.after", "mp9"), FIVE) == \
        "other labels"


def test_a_small_study_counts_every_demonstration() -> None:
    cells = segmentation_study(["drill"], ["high"], n=12, first_seed=3)
    assert [(c.config, c.n) for c in cells] == [("default", 12), ("robust", 12)]
    for c in cells:
        assert c.matched + sum(c.deviations.values()) == c.n
    default, robust = cells
    # robust merges corrections: it never matches fewer than today's segmentation
    assert robust.matched >= default.matched
    assert "| drill | high | robust |" in study_markdown(cells)


@pytest.mark.parametrize("kwargs", [{"n": 0}, {"n": 10**9}, {"first_seed": -1},
                                    {"levels": ["x"]}, {"tools": "drill"}])
def test_bad_arguments(kwargs: dict[str, object]) -> None:
    args: dict[str, object] = {"tools": ["drill"], "levels": ["typical"], "n": 2, **kwargs}
    with pytest.raises(ValidationError):
        segmentation_study(**args)  # type: ignore[arg-type]
