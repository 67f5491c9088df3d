"""Pose DMP: a position DMP and an orientation DMP sharing one phase and duration."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Self

import numpy as np
from numpy.typing import ArrayLike

from tooluse import _validate
from tooluse.dmp import _linear, _params
from tooluse.dmp._base import Hyperparameters, check_state_core, check_step
from tooluse.dmp._core import FloatArray, check_times
from tooluse.dmp.orientation import (
    OrientationDMP,
    angular_kinematics,
    chart,
    chart_one,
    hemisphere,
    log_chart_of_demo,
    orientation_outputs,
    unchart_one,
)
from tooluse.dmp.position import PositionDMP, check_positions
from tooluse.errors import FileFormatError, ValidationError
from tooluse.frames import Pose

_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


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


class PoseState(NamedTuple):
    """State of an online pose rollout; advance it with :meth:`PoseDMP.step`.

    ``core`` is one 6-D linear DMP state: position, then the orientation's log chart.
    """

    core: _linear.LinearState
    reference: FloatArray  # orientation chart reference (xyzw)
    sign: float

    @property
    def t(self) -> float:
        return self.core.t

    @property
    def position(self) -> FloatArray:
        return self.core.zu[0, :3]

    @property
    def velocity(self) -> FloatArray:
        return self.core.zu[1, :3]

    @property
    def acceleration(self) -> FloatArray:
        return self.core.xdd[:3]

    @property
    def quaternion(self) -> FloatArray:
        return unchart_one(self.reference, self.core.zu[0, 3:], self.sign)

    @property
    def angular_velocity(self) -> FloatArray:
        zu = self.core.zu
        return angular_kinematics(zu[0, 3:], zu[1, 3:], self.core.xdd[3:])[0]

    @property
    def angular_acceleration(self) -> FloatArray:
        zu = self.core.zu
        return angular_kinematics(zu[0, 3:], zu[1, 3:], self.core.xdd[3:])[1]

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


class PoseDMP(Hyperparameters):
    """Position (3-D) and orientation DMP learned and rolled out together.

    ``position`` and ``orientation`` are the two underlying DMPs; learned attributes
    ``start_`` / ``goal_`` are :class:`~tooluse.frames.Pose` objects.
    """

    def _setup(self, p: _linear.LinearParams) -> None:
        self.position = PositionDMP._with_params(p)
        self.orientation = OrientationDMP._with_params(p)
        self._joint: tuple[object, object, FloatArray] | None = None
        self._responses = _linear.ResponseCache()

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
        q, e = log_chart_of_demo(quaternions, len(t))
        # one 6-D fit (position and log chart share the phase and the operator)
        joint = _linear.fit(self.position._p, t, np.hstack([x, e]))
        self.position._m = _linear.split_model(joint, slice(0, 3))
        self.orientation._set_model(_linear.split_model(joint, slice(3, 6)), q)
        return self

    def _joint_weights(self) -> FloatArray:
        mp, mo = self.position.model_, self.orientation.model_
        cached = self._joint
        if cached is None or cached[0] is not mp or cached[1] is not mo:
            w = np.ascontiguousarray(np.concatenate([mp.weights, mo.weights], axis=1))
            cached = self._joint = (mp, mo, w)
        return cached[2]

    def _resolve(
        self,
        start: Pose | None,
        goal: Pose | None,
        duration: float | None,
        velocities: tuple[ArrayLike | None, ArrayLike | None, ArrayLike | None, ArrayLike | None],
    ) -> tuple[FloatArray, FloatArray, float, FloatArray, FloatArray, FloatArray, FloatArray]:
        """6-D start, goal, duration, start and moving-goal velocities; start and goal
        quaternions. ``velocities``: linear start, goal, then angular start, goal."""
        s = _check_pose("start", start)
        g = _check_pose("goal", goal)
        v_start, v_goal, w_start, w_goal = velocities
        x0, xg, tau, v0, vg = self.position._resolve(
            None if s is None else s.position,
            None if g is None else g.position,
            duration,
            v_start,
            v_goal,
        )
        q0, qg, e0, _, w0, wg = self.orientation._resolve(
            None if s is None else s.quaternion,
            None if g is None else g.quaternion,
            duration,
            w_start,
            w_goal,
        )
        return (
            np.concatenate([x0, e0]),
            np.concatenate([xg, _ZERO3]),
            tau,
            np.concatenate([v0, w0]),
            np.concatenate([vg, wg]),
            q0,
            qg,
        )

    def _rollout6(
        self,
        z0: FloatArray,
        zg: FloatArray,
        tau: float,
        dt: float,
        v0: FloatArray,
        vg: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        return _linear.rollout(
            self.position._p, self._joint_weights(), z0, zg, tau, dt, v0, vg, self._responses
        )

    def rollout_linear(
        self,
        start_position: FloatArray,
        start_quaternion: FloatArray,
        goal_position: FloatArray,
        goal_quaternion: FloatArray,
        duration: float,
        dt: float,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The 6-D linear rollout (position, then the log chart at ``goal_quaternion``):
        times, ``z``, ``zd``, ``zdd``, with the demonstrated velocities scaled to ``duration``.

        For callers that have validated everything (unit quaternions, finite vectors,
        ``duration`` and ``dt`` > 0) and map the chart back themselves with
        :func:`~tooluse.dmp.orientation.orientation_outputs` (as :meth:`rollout` does).
        """
        mp, mo = self.position.model_, self.orientation.model_
        scale = mp.duration / duration
        z0 = np.concatenate([start_position, chart_one(goal_quaternion, start_quaternion)])
        zg = np.concatenate([goal_position, _ZERO3])
        v0 = np.concatenate([mp.start_velocity, mo.start_velocity]) * scale
        return self._rollout6(z0, zg, duration, dt, v0, np.zeros(6))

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
        """Roll out from ``start`` to ``goal`` (Poses; None = the demo's).

        Position and orientation run as one 6-D linear DMP (one filter pass).
        """
        velocities = (start_velocity, goal_velocity, start_angular_velocity, goal_angular_velocity)
        z0, zg, tau, v0, vg, q0, qg = self._resolve(start, goal, duration, velocities)
        h = self.position._dt(dt)
        _validate.rollout_samples(tau, h)
        t, z, zd, zdd = self._rollout6(z0, zg, tau, h, v0, vg)
        q, omega, omega_dot = orientation_outputs(qg, q0, z[:, 3:], zd[:, 3:], zdd[:, 3:])
        return PoseTrajectory(t, z[:, :3], zd[:, :3], zdd[:, :3], q, omega, omega_dot)

    def start_state(
        self,
        start: Pose | None = None,
        goal: Pose | None = None,
        duration: float | None = None,
        *,
        start_velocity: ArrayLike | None = None,
        goal_velocity: ArrayLike | None = None,
        start_angular_velocity: ArrayLike | None = None,
        goal_angular_velocity: ArrayLike | None = None,
    ) -> PoseState:
        """The state at t = 0 of an online rollout (same arguments as :meth:`rollout`)."""
        velocities = (start_velocity, goal_velocity, start_angular_velocity, goal_angular_velocity)
        z0, zg, tau, v0, vg, q0, qg = self._resolve(start, goal, duration, velocities)
        core = _linear.start_state(self.position._p, self._joint_weights(), z0, zg, tau, v0, vg)
        return PoseState(core, qg, hemisphere(qg, z0[3:], q0))

    def step(self, state: PoseState, dt: float, goal: Pose | None = None) -> PoseState:
        """Advance by ``dt`` s; ``goal`` (a Pose) switches the goal online (filtered)."""
        _validate.check_instance("state", state, PoseState,
                                 "pass what start_state() or step() returned")
        check_state_core(state.core, self.position.n_basis, 6)
        h = check_step(state.core, dt)
        target = None
        if goal is not None:
            g = _check_pose("goal", goal)
            assert g is not None
            target = np.concatenate([g.position, chart(state.reference, g.quaternion)])
        core = _linear.step(self.position._p, self._joint_weights(), state.core, h, target)
        return PoseState(core, state.reference, state.sign)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict with ``schema_version`` (no pickle)."""
        return {
            "schema_version": _params.SCHEMA_VERSION,
            "kind": type(self).__name__,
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
            obj._joint = None
            obj._responses = _linear.ResponseCache()
            if obj.position._p != obj.orientation._p:
                raise FileFormatError(
                    "a PoseDMP's position and orientation parts have different params "
                    f"({obj.position._p} vs {obj.orientation._p}); re-save the model"
                )
        except KeyError as exc:
            raise FileFormatError(f"a PoseDMP dict lacks {exc}; re-save the model") from exc
        return obj

    def __repr__(self) -> str:
        return f"PoseDMP({self.position!r}, {self.orientation!r})"
