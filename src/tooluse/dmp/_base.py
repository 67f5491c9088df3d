"""What the position and orientation DMP classes share: hyperparameters, the learned
linear model, the rollout cache, persistence and ``repr``.

A subclass adds its own ``fit``, argument resolution and outputs; the hooks are
:meth:`LinearDMP._learned_extra` / :meth:`LinearDMP._load_extra` (extra learned entries
in ``to_dict``) and :meth:`LinearDMP._state_text` (``repr``).
"""

from __future__ import annotations

import math
from typing import Any, Self

from tooluse import _validate
from tooluse.dmp import _linear, _params
from tooluse.dmp._core import FloatArray
from tooluse.errors import ValidationError


def check_state_core(core: object, n_basis: int, dims: int) -> None:
    """An online rollout's linear state fits a DMP of ``n_basis`` terms in ``dims`` dims."""
    try:
        vector = (dims,)
        ok = (
            type(core) is _linear.LinearState
            and core.zu.shape == (3, dims) and core.coef.shape == (n_basis + 3, dims)
            and core.goal.shape == vector and core.goal_target.shape == vector
            and core.start.shape == vector and core.goal_velocity.shape == vector
            and core.xdd.shape == vector
            and _validate.is_number(core.t) and math.isfinite(core.t)
            and _validate.is_number(core.duration)
            and _validate.MIN_DURATION <= core.duration <= _validate.MAX_DURATION
        )
    except AttributeError:  # fields that are not arrays
        ok = False
    if not ok:
        raise ValidationError(
            f"state does not belong to this DMP ({n_basis} basis functions, {dims} dims); "
            "pass what this DMP's start_state() or step() returned"
        )


def check_step(state: _linear.LinearState, dt: object) -> float:
    """``dt`` of one online step: in ``[MIN_DT, MAX_DT]`` and not needing more than
    ``MAX_ROLLOUT_SAMPLES`` internal substeps (checked before looping)."""
    h = _validate.check_dt("dt", dt)
    n = h * (_linear.FIT_SAMPLES - 1) / state.duration
    if not n <= _validate.MAX_ROLLOUT_SAMPLES:
        raise ValidationError(
            f"dt {h:g} s is {h / state.duration:.3g} times the DMP's duration "
            f"{state.duration:g} s and would need {n:.3g} substeps, more than the limit of "
            f"{_validate.MAX_ROLLOUT_SAMPLES}; step in smaller increments"
        )
    return h


class Hyperparameters:
    """The constructor every DMP class shares: validates the hyperparameters once and hands
    them to :meth:`_setup`."""

    def __init__(
        self,
        n_basis: int = _params.DEFAULT_N_BASIS,
        basis: str = "fourier",
        K: float = _params.DEFAULT_K,
        D: float | None = None,
        alpha: float = _params.DEFAULT_ALPHA,
        alpha_goal: float = _params.DEFAULT_ALPHA_GOAL,
    ) -> None:
        self._setup(_params.make_params(n_basis, basis, K, D, alpha, alpha_goal))

    def _setup(self, p: _linear.LinearParams) -> None:
        raise NotImplementedError

    @classmethod
    def _with_params(cls, p: _linear.LinearParams) -> Self:
        """An unfitted instance with validated hyperparameters ``p``."""
        obj = cls.__new__(cls)
        obj._setup(p)
        return obj


class LinearDMP(Hyperparameters):
    """Base of :class:`~tooluse.dmp.PositionDMP` and :class:`~tooluse.dmp.OrientationDMP`."""

    def _setup(self, p: _linear.LinearParams) -> None:
        self._p = p
        self._m: _linear.LinearModel | None = None
        self._responses = _linear.ResponseCache()

    # -- hyperparameters ---------------------------------------------------------------
    @property
    def n_basis(self) -> int:
        return self._p.n_basis

    @property
    def basis(self) -> str:
        return self._p.basis

    @property
    def K(self) -> float:
        return self._p.K

    @property
    def D(self) -> float:
        return self._p.D

    @property
    def alpha(self) -> float:
        return self._p.alpha

    @property
    def alpha_goal(self) -> float:
        return self._p.alpha_goal

    # -- learned attributes ----------------------------------------------------------
    @property
    def model_(self) -> _linear.LinearModel:
        if self._m is None:
            raise _params.not_fitted(type(self).__name__)
        return self._m

    @property
    def weights_(self) -> FloatArray:
        return self.model_.weights

    @property
    def duration_(self) -> float:
        return self.model_.duration

    @property
    def dt_(self) -> float:
        return self.model_.dt

    # -- shared pieces of rollout / start_state / step -------------------------------------
    def _duration(self, duration: float | None) -> float:
        if duration is None:
            return self.model_.duration
        return _validate.check_duration("duration", duration)

    def _dt(self, dt: float | None) -> float:
        """The step (s): the demo's by default, else a validated one."""
        return self.model_.dt if dt is None else _validate.check_dt("dt", dt)

    def _check_state(self, state: object, kind: type) -> None:
        """``state`` is a ``kind`` of a DMP shaped like this one (a :meth:`start_state`)."""
        _validate.check_instance("state", state, kind,
                                 "pass what start_state() or step() returned")
        core = getattr(state, "core", state)
        check_state_core(core, self._p.n_basis, self.model_.weights.shape[1])

    def _rollout(
        self,
        start: FloatArray,
        goal: FloatArray,
        duration: float,
        dt: float | None,
        start_velocity: FloatArray,
        goal_velocity: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The linear DMP's batch rollout (resolved arguments; cached forced response)."""
        dt = self._dt(dt)
        _validate.rollout_samples(duration, dt)
        return _linear.rollout(
            self._p, self.model_.weights, start, goal, duration, dt,
            start_velocity, goal_velocity, self._responses,
        )  # fmt: skip

    def _start_state(
        self,
        start: FloatArray,
        goal: FloatArray,
        duration: float,
        start_velocity: FloatArray,
        goal_velocity: FloatArray,
    ) -> _linear.LinearState:
        return _linear.start_state(
            self._p, self.model_.weights, start, goal, duration, start_velocity, goal_velocity
        )

    def _step(
        self, state: _linear.LinearState, dt: float, target: FloatArray | None
    ) -> _linear.LinearState:
        return _linear.step(self._p, self.model_.weights, state, check_step(state, dt), target)

    # -- persistence ---------------------------------------------------------------------
    def _learned_extra(self) -> dict[str, Any]:
        """Entries a subclass adds to ``to_dict()["learned"]``."""
        return {}

    def _load_extra(self, learned: dict[str, Any] | None) -> None:
        """Read what :meth:`_learned_extra` wrote (``self._m`` is set when ``learned`` is)."""

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict with ``schema_version`` (no pickle)."""
        learned = None
        if self._m is not None:
            learned = _params.model_to_dict(self._m) | self._learned_extra()
        return {
            "schema_version": _params.SCHEMA_VERSION,
            "kind": type(self).__name__,
            "params": _params.params_to_dict(self._p),
            "learned": learned,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        d = _params.check_header(data, cls.__name__)
        obj = cls._with_params(_params.params_from_dict(d))
        learned = d.get("learned")
        if learned is not None:
            obj._m = _params.model_from_dict(learned, obj._p.n_basis)
        obj._load_extra(learned)
        return obj

    def _state_text(self) -> str:
        return "fitted"

    def __repr__(self) -> str:
        p = self._p
        state = "unfitted" if self._m is None else self._state_text()
        return (
            f"{type(self).__name__}(n_basis={p.n_basis}, basis={p.basis!r}, K={p.K:g}, "
            f"D={p.D:g}, alpha={p.alpha:g}, alpha_goal={p.alpha_goal:g}; {state})"
        )
