"""Hyperparameter validation and (de)serialisation helpers shared by the DMP classes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tooluse import _validate
from tooluse.dmp import basis as _basis
from tooluse.dmp._core import FloatArray
from tooluse.dmp._linear import LinearModel, LinearParams
from tooluse.errors import FileFormatError, ModelError, SchemaVersionError, ValidationError

#: Version of the dict written by ``to_dict``; ``from_dict`` reads only this one.
SCHEMA_VERSION = 1

#: Defaults, chosen in docs/dmp.md: 50 terms reproduce a demo to < 1e-6 of its extent and a
#: new goal is reached to < 1e-4 of the extent at the end of the duration.
DEFAULT_N_BASIS = 50
DEFAULT_K = 625.0
DEFAULT_ALPHA = 12.0
DEFAULT_ALPHA_GOAL = 10.0


def make_params(
    n_basis: object,
    basis: object,
    K: object,
    D: object | None,
    alpha: object,
    alpha_goal: object,
) -> LinearParams:
    kind, n = _basis.check_basis(basis, n_basis)
    k = _gain("K", K, _validate.GAIN_RANGE, "the stiffness (default 625)")
    d = 2.0 * math.sqrt(k) if D is None else _gain(
        "D", D, _validate.DAMPING_RANGE, "the damping (None: critical, 2 sqrt(K))"
    )
    return LinearParams(
        n_basis=n,
        basis=kind,
        K=k,
        D=d,
        alpha=_gain("alpha", alpha, _validate.DECAY_RANGE, "the phase decay (default 12)"),
        alpha_goal=_gain(
            "alpha_goal", alpha_goal, _validate.DECAY_RANGE, "the goal filter (default 10)"
        ),
    )


def _gain(name: str, value: object, bounds: tuple[float, float], what: str) -> float:
    return _validate.as_float(name, value, low=bounds[0], high=bounds[1], fix=f"{name} is {what}")


def params_to_dict(p: LinearParams) -> dict[str, Any]:
    return {
        "n_basis": p.n_basis,
        "basis": p.basis,
        "K": p.K,
        "D": p.D,
        "alpha": p.alpha,
        "alpha_goal": p.alpha_goal,
    }


def model_to_dict(m: LinearModel) -> dict[str, Any]:
    return {
        "weights": m.weights.tolist(),
        "start": m.start.tolist(),
        "goal": m.goal.tolist(),
        "start_velocity": m.start_velocity.tolist(),
        "goal_velocity": m.goal_velocity.tolist(),
        "duration": m.duration,
        "dt": m.dt,
    }


def model_from_dict(data: dict[str, Any], n_basis: int) -> LinearModel:
    try:
        weights = np.asarray(data["weights"], dtype=np.float64)
        m = LinearModel(
            weights=weights,
            start=np.asarray(data["start"], dtype=np.float64),
            goal=np.asarray(data["goal"], dtype=np.float64),
            start_velocity=np.asarray(data["start_velocity"], dtype=np.float64),
            goal_velocity=np.asarray(data["goal_velocity"], dtype=np.float64),
            duration=float(data["duration"]),
            dt=float(data["dt"]),
        )
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise FileFormatError(
            f"a DMP's 'learned' entry is malformed ({exc!r}); re-save the model"
        ) from exc
    dims = m.start.shape
    ok = (
        weights.ndim == 2
        and weights.shape[0] == n_basis
        and len(dims) == 1
        and all(a.shape == dims for a in (m.goal, m.start_velocity, m.goal_velocity))
        and weights.shape[1] == dims[0]
    )
    if not ok:
        raise FileFormatError(
            f"a DMP's learned arrays have inconsistent shapes (weights {weights.shape}, "
            f"start {dims}, n_basis {n_basis}); re-save the model"
        )
    check_learned(m)
    return m


#: Largest absolute learned weight accepted from a file (fitted ones are O(1e3) times the
#: data's extent).
MAX_WEIGHT = 1e12


def check_learned(m: LinearModel) -> None:
    """A stored model is as valid as a freshly fitted one: finite, within the limits."""
    limits = _validate.MAX_MAGNITUDE
    for name in ("start", "goal", "start_velocity", "goal_velocity"):
        _validate.as_array(f"a DMP's learned {name}", getattr(m, name), max_abs=limits,
                           fix="re-save the model")
    _validate.as_array("a DMP's learned weights", m.weights, max_abs=MAX_WEIGHT,
                       fix="re-save the model")
    duration = _validate.check_duration("a DMP's learned duration", m.duration)
    dt = _validate.as_float("a DMP's learned dt", m.dt, low=0.0, low_open=True, unit="s",
                            fix="re-save the model")
    if duration / dt > _validate.MAX_FIT_SAMPLES:
        raise FileFormatError(
            f"a DMP's learned dt {dt:g} s gives {duration / dt:.3g} samples over its duration "
            f"{duration:g} s, more than {_validate.MAX_FIT_SAMPLES}; re-save the model"
        )


def check_header(data: object, kind: str) -> dict[str, Any]:
    """Check a serialised DMP's type and ``schema_version``; return it as a dict."""
    if not isinstance(data, dict):
        raise FileFormatError(f"a serialised {kind} must be a dict, got {type(data).__name__}")
    version = data.get("schema_version")
    if isinstance(version, bool) or not (isinstance(version, int) and version == SCHEMA_VERSION):
        raise SchemaVersionError(
            f"{kind} has schema_version {_validate.seen(version)}; this tooluse reads version "
            f"{SCHEMA_VERSION}: upgrade tooluse or re-save the model"
        )
    if not (isinstance(data.get("kind"), str) and data.get("kind") == kind):
        raise FileFormatError(
            f"expected a serialised {kind}, got kind {_validate.seen(data.get('kind'))}"
        )
    return data


def params_from_dict(data: dict[str, Any]) -> LinearParams:
    try:
        p = data["params"]
        return make_params(p["n_basis"], p["basis"], p["K"], p["D"], p["alpha"], p["alpha_goal"])
    except (KeyError, TypeError) as exc:
        raise FileFormatError(f"a DMP's 'params' entry is malformed ({exc!r})") from exc


def vector(name: str, value: object, dims: int) -> FloatArray:
    """A finite float vector of length ``dims`` with entries within ``MAX_MAGNITUDE``."""
    return _validate.as_array(name, value, (dims,), max_abs=_validate.MAX_MAGNITUDE)


def angular_velocity(name: str, value: object) -> FloatArray:
    """A finite angular velocity ``(3,)`` (rad/s) of norm at most ``MAX_ANGULAR_VELOCITY``."""
    w = _validate.as_array(name, value, (3,))
    limit = _validate.MAX_ANGULAR_VELOCITY
    norm = float(np.linalg.norm(w)) if float(np.max(np.abs(w))) <= limit else math.inf
    if norm > limit:
        raise ValidationError(
            f"{name} is {_validate.seen(w)} rad/s, of norm beyond the limit of "
            f"{limit:g} rad/s; pass an angular velocity in rad/s"
        )
    return w


def not_fitted(kind: str) -> ModelError:
    return ModelError(f"this {kind} is not fitted yet; call .fit(...) or load one with from_dict")
