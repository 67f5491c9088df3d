"""Position DMP in any number of dimensions (Pastor et al. 2009 transformation system)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Self

import numpy as np
from numpy.typing import ArrayLike

from tooluse import _validate
from tooluse.dmp import _linear, _params
from tooluse.dmp._base import LinearDMP
from tooluse.dmp._core import FloatArray, check_times, rollout_grid
from tooluse.errors import ValidationError
from tooluse.frames import check_shape


@dataclass(frozen=True)
class PositionTrajectory:
    """A sampled rollout: ``times`` ``(N,)`` and ``(N, D)`` kinematics (SI units)."""

    times: FloatArray
    positions: FloatArray
    velocities: FloatArray
    accelerations: FloatArray

    @property
    def dt(self) -> float:
        """The step actually used (``duration / n_steps``, never above the requested dt)."""
        return float(self.times[1] - self.times[0]) if len(self.times) > 1 else 0.0


#: State of an online position rollout (``t``, ``x``, ``xd``, ``xdd``, ``goal`` ...);
#: advance it with :meth:`PositionDMP.step`. Immutable.
PositionState = _linear.LinearState


def check_positions(name: str, positions: ArrayLike, n: int) -> FloatArray:
    arr = _validate.as_array(name, positions, max_abs=_validate.MAX_MAGNITUDE)
    if arr.ndim == 1:
        raise ValidationError(
            f"{name} must have shape (N, D), got {arr.shape}; for one dimension pass "
            "positions.reshape(-1, 1)"
        )
    x = check_shape(name, arr, (n, None))
    if x.shape[1] < 1:
        raise ValidationError(f"{name} must have at least one dimension, got shape {x.shape}")
    return x


class PositionDMP(LinearDMP):
    """Discrete DMP for ``D``-dimensional positions.

    ``tau dv/dt = K(g - x) - D v - K(g - x0) s + K f(s)``, ``tau dx/dt = v``,
    ``tau ds/dt = -alpha s``, ``f(s) = sum_i w_i phi_i(s) s``; ``tau`` is the duration.
    Learned attributes (after :meth:`fit`): ``start_``, ``goal_``, ``duration_``, ``dt_``,
    ``weights_`` ``(n_basis, D)``, ``start_velocity_``, ``goal_velocity_``.
    """

    # -- learned attributes ----------------------------------------------------------
    @property
    def start_(self) -> FloatArray:
        return self.model_.start

    @property
    def goal_(self) -> FloatArray:
        return self.model_.goal

    @property
    def start_velocity_(self) -> FloatArray:
        return self.model_.start_velocity

    @property
    def goal_velocity_(self) -> FloatArray:
        return self.model_.goal_velocity

    @property
    def n_dims_(self) -> int:
        return int(self.model_.start.shape[0])

    # -- learning ----------------------------------------------------------------------
    def fit(self, times: ArrayLike, positions: ArrayLike) -> Self:
        """Learn from one demonstration: ``times`` ``(N,)`` s, ``positions`` ``(N, D)``."""
        t = check_times(times)
        x = check_positions("positions", positions, len(t))
        self._m = _linear.fit(self._p, t, x)
        return self

    # -- generalisation ----------------------------------------------------------------
    def _resolve(
        self,
        start: ArrayLike | None,
        goal: ArrayLike | None,
        duration: float | None,
        start_velocity: ArrayLike | None,
        goal_velocity: ArrayLike | None,
    ) -> tuple[FloatArray, FloatArray, float, FloatArray, FloatArray]:
        m = self.model_
        dims = self.n_dims_
        x0 = m.start if start is None else _params.vector("start", start, dims)
        g = m.goal if goal is None else _params.vector("goal", goal, dims)
        tau = self._duration(duration)
        scale = m.duration / tau  # keeps the demonstrated path under temporal scaling
        v0 = (
            m.start_velocity * scale
            if start_velocity is None
            else _params.vector("start_velocity", start_velocity, dims)
        )
        # the moving goal's velocity is the change from the demonstrated end velocity
        if goal_velocity is None:
            vg = np.zeros(dims)
        else:
            vg = _params.vector("goal_velocity", goal_velocity, dims) - m.goal_velocity * scale
        return x0, g, tau, v0, vg

    def rollout(
        self,
        start: ArrayLike | None = None,
        goal: ArrayLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        *,
        start_velocity: ArrayLike | None = None,
        goal_velocity: ArrayLike | None = None,
    ) -> PositionTrajectory:
        """Roll out from ``start`` to ``goal`` over ``duration`` s, sampled every ``dt`` s.

        Defaults are the demo's. The samples run from 0 to exactly ``duration``; the step is
        ``duration / ceil(duration / dt)`` (see :attr:`PositionTrajectory.dt`).
        ``start_velocity`` is the velocity at t = 0 and ``goal_velocity`` the one reached at
        t = ``duration`` (a moving goal); both default to the demonstrated ones scaled by
        ``duration_ / duration``, which keeps the path.
        """
        x0, g, tau, v0, vg = self._resolve(start, goal, duration, start_velocity, goal_velocity)
        return PositionTrajectory(*self._rollout(x0, g, tau, dt, v0, vg))

    def start_state(
        self,
        start: ArrayLike | None = None,
        goal: ArrayLike | None = None,
        duration: float | None = None,
        *,
        start_velocity: ArrayLike | None = None,
        goal_velocity: ArrayLike | None = None,
    ) -> PositionState:
        """The state at t = 0 of an online rollout (same arguments as :meth:`rollout`)."""
        args = self._resolve(start, goal, duration, start_velocity, goal_velocity)
        return self._start_state(*args)

    def step(self, state: PositionState, dt: float, goal: ArrayLike | None = None) -> PositionState:
        """Advance ``state`` by ``dt`` seconds; ``goal`` switches the goal online (filtered)."""
        self._check_state(state, _linear.LinearState)
        target = None if goal is None else _params.vector("goal", goal, state.zu.shape[1])
        return self._step(state, dt, target)

    def times_for(self, duration: float | None = None, dt: float | None = None) -> FloatArray:
        """The sample times :meth:`rollout` would use."""
        tau, h = self._duration(duration), self._dt(dt)
        _validate.rollout_samples(tau, h)
        return rollout_grid(tau, h)

    def _state_text(self) -> str:
        return f"fitted D={self.n_dims_}"
