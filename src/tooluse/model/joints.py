"""The posture reference: the demonstrated joint configuration of each segment.

A pose DMP fixes the end-effector only; Baxter's arm has 7 joints, so the elbow can take
many positions for one hand pose. The teacher's joints are recorded with the demonstration
(``Demonstration.joint_names`` / ``joint_positions``); the model keeps, for every segment
(motion and hold), the segment arm's 7 joints (Baxter's order s0, s1, e0, e1, w0, w1, w2,
found by name: ``{arm}_{s0..w2}``) on the fixed phase grid (:mod:`tooluse.model.phase`), and
the plan gives them at the same phase as ``ArmPlan.joint_reference``: a posture target for
the executor's IK (not a joint command: the hand pose of a moved P' needs other joints).
"""

from __future__ import annotations

import numpy as np

from tooluse.demo import Demonstration
from tooluse.frames import FloatArray
from tooluse.model.phase import resample
from tooluse.plan import JOINT_SUFFIXES

#: NaN row: "no reference" (an arm before its first segment, or with no recorded joints).
NO_REFERENCE = np.full(len(JOINT_SUFFIXES), np.nan)
NO_REFERENCE.setflags(write=False)


def arm_joint_columns(demo: Demonstration, arm: str) -> list[int] | None:
    """Columns of ``demo.joint_positions`` holding ``arm``'s joints s0..w2, or None when the
    demonstration has no joint positions or lacks one of them."""
    if demo.joint_positions is None:
        return None
    names = list(demo.joint_names)
    wanted = [f"{arm}_{j}" for j in JOINT_SUFFIXES]
    if not all(n in names for n in wanted):
        return None
    return [names.index(n) for n in wanted]


def segment_joints(
    demo: Demonstration, columns: list[int] | None, start_index: int, end_index: int
) -> FloatArray | None:
    """The arm's joints over samples ``start_index..end_index`` on the phase grid ``(G, 7)``."""
    if columns is None or demo.joint_positions is None:
        return None
    sl = slice(start_index, end_index + 1)
    return resample(demo.times[sl], demo.joint_positions[sl][:, columns])
