"""Pose DMP: a position DMP and an orientation DMP sharing one phase and duration."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike

from tooluse.dmp import _params
from tooluse.dmp._core import FloatArray, check_times
from tooluse.dmp.orientation import OrientationDMP, OrientationState, check_unit_quaternions
from tooluse.dmp.position import PositionDMP, PositionState, check_positions
from tooluse.errors import FileFormatError, ValidationError
from tooluse.frames import Pose


@dataclass(frozen=True)
class PoseTrajectory:
    """A sampled pose rollout (positions in m, quaternions xyzw, spatial angular rates)."""

    times: FloatArray
    positions: FloatArray
    velocities: FloatArray
    accelerations: FloatArray
    quaternions: FloatArray
    angular_velocities: FloatArray
    angular_accelerations: FloatArray

    def pose(self, index: int) -> Pose:
        """The pose at sample ``index``."""
        return Pose(self.positions[index].copy(), self.quaternions[index].copy())


@dataclass(frozen=True)
class PoseState:
    """State of an online pose rollout; advance it with :meth:`PoseDMP.step`."""

    position_state: PositionState
    orientation_state: OrientationState

    @property
    def t(self) -> float:
        return self.position_state.t

    @property
    def position(self) -> FloatArray:
        return self.position_state.position

    @property
    def velocity(self) -> FloatArray:
        return self.position_state.velocity

    @property
    def acceleration(self) -> FloatArray:
        return self.position_state.acceleration

    @property
    def quaternion(self) -> FloatArray:
        return self.orientation_state.quaternion

    @property
    def angular_velocity(self) -> FloatArray:
        return self.orientation_state.angular_velocity

    @property
    def pose(self) -> Pose:
        return Pose(self.position.copy(), self.quaternion)


def _check_pose(name: str, value: object) -> Pose | None:
    if value is None or isinstance(value, Pose):
        return value
    raise ValidationError(
        f"{name} must be a tooluse.frames.Pose or None, got {type(value).__name__}; "
        "build one with Pose(position_xyz, quaternion_xyzw)"
    )


class PoseDMP:
    """Position (3-D) and orientation DMP learned and rolled out together.

    ``position`` and ``orientation`` are the two underlying DMPs; learned attributes
    ``start_`` / ``goal_`` are :class:`~tooluse.frames.Pose` objects.
    """

    def __init__(
        self,
        n_basis: int = _params.DEFAULT_N_BASIS,
        basis: str = "fourier",
        K: float = _params.DEFAULT_K,
        D: float | None = None,
        alpha: float = _params.DEFAULT_ALPHA,
        alpha_goal: float = _params.DEFAULT_ALPHA_GOAL,
    ) -> None:
        self.position = PositionDMP(n_basis, basis, K, D, alpha, alpha_goal)
        self.orientation = OrientationDMP(n_basis, basis, K, D, alpha, alpha_goal)

    @property
    def start_(self) -> Pose:
        return Pose(self.position.start_.copy(), self.orientation.start_.copy())

    @property
    def goal_(self) -> Pose:
        return Pose(self.position.goal_.copy(), self.orientation.goal_.copy())

    @property
    def duration_(self) -> float:
        return self.position.duration_

    @property
    def dt_(self) -> float:
        return self.position.dt_

    @property
    def weights_(self) -> FloatArray:
        """``(n_basis, 6)``: position weights, then orientation (log chart) weights."""
        return np.concatenate([self.position.weights_, self.orientation.weights_], axis=1)

    def fit(self, times: ArrayLike, positions: ArrayLike, quaternions: ArrayLike) -> Self:
        """Learn from ``times`` (N,), ``positions`` (N, 3), ``quaternions`` (N, 4) xyzw."""
        t = check_times(times)
        x = check_positions("positions", positions, len(t))
        if x.shape[1] != 3:
            raise ValidationError(f"positions must have shape (N, 3) for a pose, got {x.shape}")
        check_unit_quaternions("quaternions", quaternions, len(t))
        self.position.fit(t, x)
        self.orientation.fit(t, quaternions)
        return self

    def rollout(
        self,
        start: Pose | None = None,
        goal: Pose | None = None,
        duration: float | None = None,
        dt: float | None = None,
        *,
        start_velocity: ArrayLike | None = None,
        goal_velocity: ArrayLike | None = None,
        start_angular_velocity: ArrayLike | None = None,
        goal_angular_velocity: ArrayLike | None = None,
    ) -> PoseTrajectory:
        """Roll out from ``start`` to ``goal`` (Poses; None = the demo's)."""
        s = _check_pose("start", start)
        g = _check_pose("goal", goal)
        p = self.position.rollout(
            None if s is None else s.position,
            None if g is None else g.position,
            duration,
            dt,
            start_velocity=start_velocity,
            goal_velocity=goal_velocity,
        )
        o = self.orientation.rollout(
            None if s is None else s.quaternion,
            None if g is None else g.quaternion,
            duration,
            dt,
            start_angular_velocity=start_angular_velocity,
            goal_angular_velocity=goal_angular_velocity,
        )
        return PoseTrajectory(
            p.times,
            p.positions,
            p.velocities,
            p.accelerations,
            o.quaternions,
            o.angular_velocities,
            o.angular_accelerations,
        )

    def start_state(
        self,
        start: Pose | None = None,
        goal: Pose | None = None,
        duration: float | None = None,
    ) -> PoseState:
        """The state at t = 0 of an online rollout."""
        s = _check_pose("start", start)
        g = _check_pose("goal", goal)
        return PoseState(
            self.position.start_state(
                None if s is None else s.position, None if g is None else g.position, duration
            ),
            self.orientation.start_state(
                None if s is None else s.quaternion, None if g is None else g.quaternion, duration
            ),
        )

    def step(self, state: PoseState, dt: float, goal: Pose | None = None) -> PoseState:
        """Advance by ``dt`` s; ``goal`` (a Pose) switches the goal online."""
        g = _check_pose("goal", goal)
        return PoseState(
            self.position.step(state.position_state, dt, None if g is None else g.position),
            self.orientation.step(state.orientation_state, dt, None if g is None else g.quaternion),
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict with ``schema_version`` (no pickle)."""
        return {
            "schema_version": _params.SCHEMA_VERSION,
            "type": type(self).__name__,
            "position": self.position.to_dict(),
            "orientation": self.orientation.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        d = _params.check_header(data, cls.__name__)
        obj = cls.__new__(cls)
        try:
            obj.position = PositionDMP.from_dict(d["position"])
            obj.orientation = OrientationDMP.from_dict(d["orientation"])
        except KeyError as exc:
            raise FileFormatError(f"a PoseDMP dict lacks {exc}; re-save the model") from exc
        return obj

    def __repr__(self) -> str:
        return f"PoseDMP({self.position!r}, {self.orientation!r})"
