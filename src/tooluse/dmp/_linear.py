"""The D-dimensional linear DMP shared by the position DMP and (in a log chart) the orientation DMP.

Functions only; :class:`LinearParams` and :class:`LinearModel` are plain frozen records.
See ``_core`` for the equations and their exact discretisation, ``docs/dmp.md`` for the
choices (fit against positions, basis over phase time, defaults of ``K`` and ``alpha``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy.interpolate import CubicSpline

from tooluse.dmp import basis as _basis
from tooluse.dmp._blas import single_threaded
from tooluse.dmp._core import (
    FloatArray,
    acceleration,
    discretise,
    endpoint_velocity,
    phase,
    rollout_grid,
    simulate,
)
from tooluse.errors import ValidationError

#: Singular values below ``RCOND * largest`` are dropped in the fit. The widened Fourier
#: basis is numerically redundant; this keeps the weights O(1e3) (so ``step`` and
#: ``rollout`` agree to ~1e-13) at no measurable cost in accuracy.
RCOND = 1e-9

#: Minimum number of uniform samples the fit works on (shorter demos are resampled).
FIT_SAMPLES = 1000


@dataclass(frozen=True)
class LinearParams:
    """Hyperparameters (not learned)."""

    n_basis: int
    basis: _basis.BasisKind
    K: float
    D: float
    alpha: float
    alpha_goal: float


@dataclass(frozen=True)
class LinearModel:
    """What a fit learns: weights ``(n_basis, D)`` and the demo's boundary conditions."""

    weights: FloatArray
    start: FloatArray
    goal: FloatArray
    start_velocity: FloatArray  # estimated from the first samples (a default only)
    goal_velocity: FloatArray  # the fitted DMP's own velocity at t = duration
    duration: float
    dt: float


class LinearState(NamedTuple):
    """State of an online rollout (see ``start_state`` / ``step``); immutable and cheap.

    ``zu`` stacks position, velocity and the transformation-system input at ``t``,
    shape ``(3, D)``, so one step is one small matrix product.
    """

    t: float
    zu: FloatArray
    xdd: FloatArray
    goal: FloatArray  # filtered goal
    goal_target: FloatArray
    start: FloatArray
    goal_velocity: FloatArray
    duration: float
    coef: FloatArray  # [W; goal; goal_velocity; start - goal]: u = step_vector @ coef

    @property
    def x(self) -> FloatArray:
        return self.zu[0]

    @property
    def xd(self) -> FloatArray:
        return self.zu[1]

    @property
    def position(self) -> FloatArray:
        return self.zu[0]

    @property
    def velocity(self) -> FloatArray:
        return self.zu[1]

    @property
    def acceleration(self) -> FloatArray:
        return self.xdd


@dataclass(frozen=True)
class _FitOperator:
    """What a fit on a uniform ``n``-sample grid needs, cached per ``(params, n)``.

    ``weights = data @ target - boundary @ [x0, tau v0, g, 0]``: ``data`` ``(n_basis, n)``
    is the pseudo-inverse of the positions-per-unit-weight operator with the end row
    folded in, ``boundary`` ``(n_basis, 4)`` is ``data`` applied to the unforced response
    (:func:`boundary_operator`); ``end_velocity`` is the end velocity per unit weight
    (in units of 1/duration) and ``fixed_end_velocity`` the unforced one per unit of
    ``[x0, tau v0, g, 0]`` (same units).
    """

    data: FloatArray
    boundary: FloatArray
    end_velocity: FloatArray
    fixed_end_velocity: FloatArray


@lru_cache(maxsize=32)
def _fit_operator(p: LinearParams, n: int) -> _FitOperator:
    """The fit operator on a uniform n-sample grid (see :class:`_FitOperator`).

    It does not depend on the duration (time enters only as ``t / tau``), so it is cached
    per grid size: a refit of a same-length demo is two matrix products.
    """
    grid = np.linspace(0.0, 1.0, n)
    disc = discretise(p.K, p.D, 1.0, 1.0 / (n - 1))
    cols = phase(grid, 1.0, p.alpha)[:, None] * _basis.grid_matrix(p.basis, p.n_basis, n)
    zero = np.zeros(p.n_basis)
    m, md = simulate(disc, cols, zero, zero)
    # one heavily weighted extra row pins the end of the rollout to the goal, so that a
    # noisy last stretch cannot leave the DMP short of (or past) the goal it was given
    m = np.vstack([m, end_weight(n) * m[-1:]])
    with single_threaded():  # multi-threaded, this SVD is ~100x slower on a busy machine
        pinv = np.asarray(np.linalg.pinv(m, rcond=RCOND), dtype=np.float64)
    # the end row repeats the last sample's residual: fold it into the last column
    data = np.ascontiguousarray(pinv[:, :n])
    data[:, -1] += end_weight(n) * pinv[:, n]
    bc = boundary_operator(p.K, p.D, p.alpha, n - 1)  # one substep: n - 1 >= 999 steps
    op = _FitOperator(
        data=data,
        boundary=np.ascontiguousarray(data @ bc[:n]),
        end_velocity=np.ascontiguousarray(md[-1]),
        fixed_end_velocity=np.ascontiguousarray(bc[2 * n - 1]),
    )
    for arr in (op.data, op.boundary, op.end_velocity, op.fixed_end_velocity):
        arr.setflags(write=False)
    return op


def clear_caches() -> None:
    """Empty the fit and rollout operator caches (for cold-start measurements)."""
    _fit_operator.cache_clear()
    boundary_operator.cache_clear()
    _basis.grid_matrix.cache_clear()


def end_weight(n: int) -> float:
    """Weight of the end-position row in the fit: outweighs all ``n`` samples together."""
    return 100.0 * math.sqrt(n)


def fit(p: LinearParams, t: FloatArray, x: FloatArray) -> LinearModel:
    """Least-squares weights that make the *rollout positions* match the demo ``x`` ``(N, D)``.

    ``t`` must be validated (strictly increasing, >= 5 samples). The rollout is linear in
    the weights, so matching positions (not twice-differentiated accelerations) is one
    linear least-squares problem, and it stays exact on noisy demos. Demos that are short
    (fewer than ``FIT_SAMPLES``) or not uniformly sampled are first resampled with a cubic
    spline onto a uniform grid of ``FIT_SAMPLES`` points, so that the forcing is pinned
    down between the recorded samples and any later ``dt`` reproduces the same path.

    The learned ``goal_velocity`` is the velocity the fitted DMP itself reaches at ``t = T``
    (the demo's end velocity as reproduced): no noisy derivative estimate is involved.
    """
    n = len(t)
    t = t - t[0]
    tau = float(t[-1])
    start = x[0].copy()
    goal = x[-1].copy()
    xd0 = endpoint_velocity(t, x, at_end=False)
    n_fit = max(n, FIT_SAMPLES)
    op = _fit_operator(p, n_fit)
    grid = np.linspace(0.0, tau, n_fit)
    if n_fit == n and bool(np.max(np.abs(t - grid)) <= 1e-9 * tau):
        target = x
    else:
        target = CubicSpline(t, x, axis=0)(grid)
    weights = op.data @ target
    c = np.stack([start, tau * xd0, goal, np.zeros_like(start)])
    weights = weights - op.boundary @ c
    goal_velocity = (op.fixed_end_velocity @ c + op.end_velocity @ weights) / tau
    return LinearModel(
        weights=np.ascontiguousarray(weights),
        start=start,
        goal=goal,
        start_velocity=xd0,
        goal_velocity=np.asarray(goal_velocity, dtype=np.float64),
        duration=tau,
        dt=tau / (n - 1),
    )


def split_model(m: LinearModel, columns: slice) -> LinearModel:
    """The model of a subset of the dimensions (fits are independent per dimension)."""
    return LinearModel(
        weights=np.ascontiguousarray(m.weights[:, columns]),
        start=m.start[columns].copy(),
        goal=m.goal[columns].copy(),
        start_velocity=m.start_velocity[columns].copy(),
        goal_velocity=m.goal_velocity[columns].copy(),
        duration=m.duration,
        dt=m.dt,
    )


def substeps_for(n: int) -> int:
    """Internal steps per output step for ``n`` output steps over the duration.

    The integration step never exceeds ``duration / (FIT_SAMPLES - 1)``, so a coarse
    ``dt`` only thins the output and the path does not depend on the sampling (the forcing
    is held linear over one step).
    """
    return max(1, math.ceil((FIT_SAMPLES - 1) / n - 1e-6))


def substeps(duration: float, dt: float) -> int:
    """:func:`substeps_for` for a step ``dt`` over ``duration`` (used by ``step``)."""
    return max(1, math.ceil(dt * (FIT_SAMPLES - 1) / duration - 1e-6))


def _fine_grid(n: int) -> tuple[int, int]:
    m = substeps_for(n)
    return m, n * m + 1


@lru_cache(maxsize=64)
def boundary_operator(K: float, D: float, alpha: float, n: int) -> FloatArray:
    """Read-only ``(3 (n + 1), 4)``: the unforced system's ``y``, ``y'``, ``y''`` at the
    ``n + 1`` output samples, per unit of ``[x0, tau v0, g, tau gd]``, in normalised time
    ``sigma = t / tau`` (``y(sigma) = x(t)``, ``y' = tau xd``, ``y'' = tau^2 xdd``).

    In normalised time the transformation system ``y'' = K (u - y) - D y'`` does not
    depend on the duration, and the unforced input
    ``u = x0 s + g (1 - s) + tau gd (sigma - 1 + D / K)`` is linear in the boundary
    conditions, so one operator per grid size serves every start, goal and duration.
    """
    m, nf = _fine_grid(n)
    sigma = np.linspace(0.0, 1.0, nf)
    s = np.exp(-alpha * sigma)
    u = np.stack([s, np.zeros(nf), 1.0 - s, sigma - 1.0 + D / K], axis=1)
    disc = discretise(K, D, 1.0, 1.0 / (nf - 1))
    y, yd = simulate(disc, u, np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]))
    y, yd, u = y[::m], yd[::m], u[::m]
    op = np.ascontiguousarray(np.concatenate([y, yd, K * (u - y) - D * yd]))
    op.setflags(write=False)
    return op


def forced_response(p: LinearParams, weights: FloatArray, n: int) -> FloatArray:
    """``(3 (n + 1), D)``: ``y``, ``y'``, ``y''`` of the forcing ``s B(s) W`` alone (zero
    initial state and boundary terms) at the ``n + 1`` output samples, normalised time.
    """
    m, nf = _fine_grid(n)
    forcing = phase(np.linspace(0.0, 1.0, nf), 1.0, p.alpha)[:, None] * (
        _basis.grid_matrix(p.basis, p.n_basis, nf) @ weights
    )
    zero = np.zeros(weights.shape[1])
    y, yd = simulate(discretise(p.K, p.D, 1.0, 1.0 / (nf - 1)), forcing, zero, zero)
    y, yd, forcing = y[::m], yd[::m], forcing[::m]
    r = np.concatenate([y, yd, p.K * (forcing - y) - p.D * yd])
    r.setflags(write=False)
    return r


#: Forced responses kept per DMP (one per output grid size).
RESPONSE_CACHE_SIZE = 8


class ResponseCache:
    """The forced responses of one weight matrix, per output grid size (bounded, FIFO).

    A rollout is ``forced response + boundary_operator @ [x0, tau v0, g, tau gd]``; the
    forced part depends only on the weights and the number of output steps, so replaying
    a DMP for new starts and goals (or durations with the same number of steps) reuses it.
    A new weight matrix (a refit) empties the cache.
    """

    __slots__ = ("_entries", "_weights")

    def __init__(self) -> None:
        self._weights: FloatArray | None = None
        self._entries: dict[int, FloatArray] = {}

    def get(self, p: LinearParams, weights: FloatArray, n: int) -> FloatArray:
        if self._weights is not weights:
            self._weights, self._entries = weights, {}
        r = self._entries.get(n)
        if r is None:
            if len(self._entries) >= RESPONSE_CACHE_SIZE:
                del self._entries[next(iter(self._entries))]
            r = self._entries[n] = forced_response(p, weights, n)
        return r


def rollout(
    p: LinearParams,
    weights: FloatArray,
    start: FloatArray,
    goal: FloatArray,
    duration: float,
    dt: float,
    start_velocity: FloatArray,
    goal_velocity: FloatArray,
    cache: ResponseCache | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Times ``(N,)`` and positions, velocities, accelerations ``(N, D)`` of a batch rollout.

    ``goal_velocity`` here is the velocity of the *moving goal*, i.e. the change of the end
    velocity relative to the learned one (the classes convert; 0 = as demonstrated).
    By superposition: the forced response (from ``cache`` when given) plus the boundary
    operator applied to ``[x0, tau v0, g, tau gd]``; both are exact discretisations on
    the fine grid of :func:`substeps_for`, sampled at the output times.
    """
    out = rollout_grid(duration, dt)
    n = len(out) - 1
    forced = forced_response(p, weights, n) if cache is None else cache.get(p, weights, n)
    bc = boundary_operator(p.K, p.D, p.alpha, n)
    c = np.stack([start, duration * start_velocity, goal, duration * goal_velocity])
    r = forced + bc @ c
    k = n + 1
    return out, r[:k], r[k : 2 * k] / duration, r[2 * k :] / (duration * duration)


@dataclass(frozen=True)
class _StepConstants:
    """Everything a step of length ``dt`` needs that does not change between steps."""

    transition: FloatArray  # (2, 4): z[k+1] = T @ [x, xd, u[k], u[k+1]]
    update: FloatArray  # (4, 4): [x, xd, u, xdd][k+1] = update @ [x, xd, u[k], u[k+1]]
    k_over_tau2: float
    d_over_tau: float
    goal_lead: float  # D tau / K - tau: offset of the moving goal's time argument
    inv_tau: float
    alpha_over_tau: float
    goal_decay: float


@lru_cache(maxsize=256)
def _step_constants(p: LinearParams, tau: float, dt: float) -> _StepConstants:
    disc = discretise(p.K, p.D, tau, dt)
    tr = np.concatenate([disc.phi, disc.g0[:, None], disc.g1[:, None]], axis=1)
    tr.setflags(write=False)
    accel_row = np.array([-p.K / tau**2, -p.D / tau, p.K / tau**2])
    update = np.zeros((4, 4))
    update[:2] = tr
    update[2, 3] = 1.0
    update[3] = accel_row @ update[:3]
    update.setflags(write=False)
    return _StepConstants(
        transition=tr,
        update=update,
        k_over_tau2=p.K / tau**2,
        d_over_tau=p.D / tau,
        goal_lead=p.D * tau / p.K - tau,
        inv_tau=1.0 / tau,
        alpha_over_tau=p.alpha / tau,
        goal_decay=math.exp(-p.alpha_goal * dt / tau),
    )


def _input_at(
    p: LinearParams,
    weights: FloatArray,
    t: float,
    start: FloatArray,
    goal: FloatArray,
    gd: FloatArray,
    tau: float,
) -> FloatArray:
    s = math.exp(-p.alpha * t / tau)
    b = _basis.evaluate_one(p.basis, p.n_basis, t / tau)
    return np.asarray(
        goal + (t - tau + p.D * tau / p.K) * gd - s * (goal - start) + s * (b @ weights)
    )


def start_state(
    p: LinearParams,
    weights: FloatArray,
    start: FloatArray,
    goal: FloatArray,
    duration: float,
    start_velocity: FloatArray,
    goal_velocity: FloatArray,
) -> LinearState:
    u = _input_at(p, weights, 0.0, start, goal, goal_velocity, duration)
    xdd = acceleration(p.K, p.D, duration, u, start, start_velocity)
    goal_copy = goal.copy()
    return LinearState(
        t=0.0,
        zu=np.stack([start, start_velocity, u]),
        xdd=xdd,
        goal=goal_copy,
        goal_target=goal_copy,
        start=start.copy(),
        goal_velocity=goal_velocity.copy(),
        duration=duration,
        coef=_step_coefficients(weights, goal_copy, goal_velocity, start),
    )


def _step_coefficients(
    weights: FloatArray, goal: FloatArray, gd: FloatArray, start: FloatArray
) -> FloatArray:
    return np.ascontiguousarray(np.vstack([weights, goal, gd, start - goal]))


def step(
    p: LinearParams,
    weights: FloatArray,
    state: LinearState,
    dt: float,
    goal_target: FloatArray | None = None,
) -> LinearState:
    """Advance ``state`` by ``dt`` seconds (exactly as the batch rollout does).

    A new ``goal_target`` is approached by the filtered goal
    ``tau dg/dt = alpha_goal (goal_target - g)`` (solved exactly over the step), so the
    input ``u``, hence the acceleration, stays continuous when the goal jumps.
    """
    if not 0.0 < dt < math.inf:
        raise ValidationError(f"dt must be a finite number > 0 (seconds), got {dt!r}")
    m = substeps(state.duration, dt)
    h = dt / m if m > 1 else dt
    c = _step_constants(p, state.duration, h)
    for _ in range(m):
        state = _substep(p, weights, state, h, c, goal_target)
    return state


def _substep(
    p: LinearParams,
    weights: FloatArray,
    state: LinearState,
    dt: float,
    c: _StepConstants,
    goal_target: FloatArray | None,
) -> LinearState:
    if goal_target is None and state.goal is state.goal_target:
        goal = target = state.goal  # settled goal: the filter is the identity
        coef = state.coef
    else:
        target = state.goal_target if goal_target is None else goal_target
        goal = target + (state.goal - target) * c.goal_decay
        if np.array_equal(goal, target):
            goal = target
        coef = _step_coefficients(weights, goal, state.goal_velocity, state.start)
    t1 = state.t + dt
    v = _basis.step_vector(
        p.basis, p.n_basis, t1 * c.inv_tau, math.exp(-c.alpha_over_tau * t1), t1 + c.goal_lead
    )
    u1 = v @ coef
    out = c.update @ np.concatenate((state.zu, u1[None, :]))
    zu, xdd1 = out[:3], out[3]
    return LinearState(
        t1, zu, xdd1, goal, target, state.start, state.goal_velocity, state.duration, coef
    )
