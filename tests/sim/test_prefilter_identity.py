"""The pair pre-filters (bounding spheres, the floor's height, and the compiled rows' boxes)
only skip work: an episode whose IK rows and clearances ask MuJoCo's exact distance of
*every* pair, in Python, comes out bit for bit as the pre-filtered one (compiled rows where
they build), on whatever machine the test runs (the frozen digests of
test_execution_identity.py hold per machine arithmetic only)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("mink")

from tooluse.sim import collision, ik

from .test_execution_identity import _episode, episode_digest


def _all_pairs(self: collision.PairArrays, data: object) -> np.ndarray:
    return np.ones(len(self), dtype=bool)


@pytest.mark.parametrize("case", [("drill", "right", "aware"), ("tacker", "left", "aware")])
def test_the_prefilters_change_no_sample(case: tuple[str, str, str],
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    fast = episode_digest(_episode(*case))
    # the Python queries (what runs without a C compiler), pre-filtered as they are
    monkeypatch.setattr(ik._PairLimit, "rows", ik._PairLimit.python_rows)
    monkeypatch.setattr(collision.PairArrays, "native_pairs", lambda self, model: None)
    assert episode_digest(_episode(*case)) == fast
    # and every pair asked
    monkeypatch.setattr(collision.PairArrays, "candidates", _all_pairs)
    assert episode_digest(_episode(*case)) == fast
