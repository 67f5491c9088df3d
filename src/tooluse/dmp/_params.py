"""Hyperparameter validation and (de)serialisation helpers shared by the DMP classes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tooluse.dmp import basis as _basis
from tooluse.dmp._core import FloatArray, check_positive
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
    k = check_positive("K", K)
    d = 2.0 * math.sqrt(k) if D is None else check_positive("D", D)
    return LinearParams(
        n_basis=n,
        basis=kind,
        K=k,
        D=d,
        alpha=check_positive("alpha", alpha),
        alpha_goal=check_positive("alpha_goal", alpha_goal),
    )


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
    except (KeyError, TypeError, ValueError) as exc:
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
    return m


def check_header(data: object, kind: str) -> dict[str, Any]:
    """Check a serialised DMP's type and ``schema_version``; return it as a dict."""
    if not isinstance(data, dict):
        raise FileFormatError(f"a serialised {kind} must be a dict, got {type(data).__name__}")
    version = data.get("schema_version")
    if version != SCHEMA_VERSION:
        raise SchemaVersionError(
            f"{kind} has schema_version {version!r}; this tooluse reads version "
            f"{SCHEMA_VERSION}: upgrade tooluse or re-save the model"
        )
    if data.get("kind") != kind:
        raise FileFormatError(f"expected a serialised {kind}, got kind {data.get('kind')!r}")
    return data


def params_from_dict(data: dict[str, Any]) -> LinearParams:
    try:
        p = data["params"]
        return make_params(p["n_basis"], p["basis"], p["K"], p["D"], p["alpha"], p["alpha_goal"])
    except (KeyError, TypeError) as exc:
        raise FileFormatError(f"a DMP's 'params' entry is malformed ({exc!r})") from exc


def vector(name: str, value: object, dims: int) -> FloatArray:
    """A finite float vector of length ``dims``."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (dims,):
        raise ValidationError(f"{name} must have shape ({dims},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValidationError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def not_fitted(kind: str) -> ModelError:
    return ModelError(f"this {kind} is not fitted yet; call .fit(...) or load one with from_dict")
