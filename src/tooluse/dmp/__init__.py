"""The DMP engine: position, orientation (unit quaternions) and pose DMPs.

Pastor et al. (2009) transformation system, learned from one demonstration by linear
least squares against the demonstrated positions, rolled out with an exact
discretisation. See ``docs/dmp.md`` for the equations and every choice made.

>>> import numpy as np
>>> from tooluse.dmp import PositionDMP
>>> t = np.linspace(0.0, 1.0, 101)
>>> x = np.stack([t, np.sin(np.pi * t)], axis=1)
>>> dmp = PositionDMP().fit(t, x)
>>> traj = dmp.rollout(goal=[2.0, 0.0], duration=2.0)
>>> bool(np.allclose(traj.positions[-1], [2.0, 0.0], atol=1e-3))
True
"""

from tooluse.dmp._params import SCHEMA_VERSION
from tooluse.dmp.basis import BASIS_KINDS
from tooluse.dmp.orientation import OrientationDMP, OrientationState, OrientationTrajectory
from tooluse.dmp.pose import PoseDMP, PoseState, PoseTrajectory
from tooluse.dmp.position import PositionDMP, PositionState, PositionTrajectory

__all__ = [
    "BASIS_KINDS",
    "SCHEMA_VERSION",
    "OrientationDMP",
    "OrientationState",
    "OrientationTrajectory",
    "PoseDMP",
    "PoseState",
    "PoseTrajectory",
    "PositionDMP",
    "PositionState",
    "PositionTrajectory",
]
